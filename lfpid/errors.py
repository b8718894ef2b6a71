"""The two exception types the command line turns into a single error line: `LfpidError`, bad
input a user can fix (exit 2), and `UnitError`, a unit of a long stage that failed (exit 1)."""


class LfpidError(ValueError):
    """Bad input a user can fix (unknown robot, malformed file, wrong DOF count, NaN values)."""


class UnitError(RuntimeError):
    """A unit of a long stage (a variant's label, a PPO run, a sweep cell) failed: the message
    names the stage, the unit and the cause. Not a ValueError, so that scipy's optimisers, which
    turn an objective's ValueError or TypeError into a message of their own about map-like
    callables, let it through."""


def unmasked(objective, what: str):
    """`objective` as scipy's optimisers may call it: a ValueError or TypeError it raises (which
    `differential_evolution` reports as a malformed map-like callable, hiding the cause) comes out
    as a `UnitError` naming `what`, the point and the cause. Other exceptions (a search's own
    budget signal) pass unchanged."""
    def call(x):
        try:
            return objective(x)
        except (TypeError, ValueError) as exc:
            point = [round(float(v), 4) for v in x]
            raise UnitError(f"{what} at {point}: {type(exc).__name__}: {exc}") from exc
    return call
