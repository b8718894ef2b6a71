"""Named settings: the regime a closed loop runs in, the book's or the one of the authors' released code.

The paper's absolute numbers (7.51 deg zero-shot on Franka, 5.91 deg on Laikago) come from a
regime that differs from the book's in every part of the loop. A `Setting` names those parts, so
that one pipeline runs in either regime and the gap can be taken apart one factor at a time:

| field             | "book" (default)                           | "released"                                   |
| ----------------- | ------------------------------------------ | -------------------------------------------- |
| `actuation`       | "torque": Eq. 1 as TORQUE_CONTROL           | "position": PyBullet POSITION_CONTROL         |
| `gains`           | "per_joint": one (Kp, Ki, Kd) per joint     | "shared": one Kp and one Kd for every joint   |
| `units`           | "book": normalised x per-joint gain unit    | "raw": the numbers go to the actuator as-is   |
| `force`           | "urdf": each joint's effort limit           | 100.0: N m (N) on every joint                 |
| `reference`       | "book": `random_reference`, inside limits   | "released": 0.3 sin(2 pi 0.5 t + 0.5 i)       |
| `start`           | "reference": on the reference at t = 0      | "zero": at rest at q = 0                      |
| `velocity_target` | "reference": q_dot_ref (position only)      | "zero": PyBullet's default target velocity    |
| `metric`          | "book": revolute in deg, prismatic in mm    | "released": every joint, m x 180/pi as "deg"  |
| `divergence`      | "book": `lfpid.simulation.DIVERGED_*`       | "nonfinite": only a non-finite state          |

`start`, `velocity_target` and `divergence` are not among the factors the paper's gap is usually
put down to, but they are part of the released loop: its reset puts every joint at 0, it passes
no target velocities, and it has no divergence test (at Kp = 1 its position motor closes most of
Laikago's initial 0.3 rad offset in one step, at up to 58 rad/s, which the book's 50 rad/s test would
call diverged). They are fields of their own so that their share of the gap can be measured too.

Both regimes apply the torque in the period it is computed and read the joints exactly. `latency`
delays the torque by whole periods, as a robot's bus and drives do (the acceptance test runs its
steps and hold with its own delay); `encoder_counts` has the controller read each revolute joint
as an encoder of that many counts per revolution reports it, its speed the difference of two
readings over the period (the run's log keeps the true positions).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .errors import LfpidError

#: The released reference q_ref,i(t) = A sin(2 pi f t + i phi) on movable joint i: rad, Hz, rad.
RELEASED_AMPLITUDE, RELEASED_FREQUENCY, RELEASED_PHASE_STEP = 0.3, 0.5, 0.5
#: The released code's force on every joint (N m, or N on a prismatic joint).
RELEASED_FORCE = 100.0
#: The released code's episode length (control periods at 240 Hz).
RELEASED_STEPS = 2000
#: Control periods of a book-setting evaluation run (`lfpid evaluate`, `lfpid.evaluate`): 10 s at 240 Hz.
EVALUATION_STEPS = 2400
#: The most periods of actuation latency a loop may have (`Setting.latency`), and the most encoder
#: counts per revolution (`Setting.encoder_counts`: 2^32, far finer than any joint encoder).
MAX_LATENCY, MAX_ENCODER_COUNTS = 16, 2 ** 32

_CHOICES = {
    "actuation": ("torque", "position"),
    "gains": ("per_joint", "shared"),
    "units": ("book", "raw"),
    "reference": ("book", "released"),
    "start": ("reference", "zero"),
    "velocity_target": ("reference", "zero"),
    "metric": ("book", "released"),
    "divergence": ("book", "nonfinite"),
}


@dataclass(frozen=True)
class Setting:
    """The regime of a closed loop (module docstring). Every field defaults to the book's choice."""

    actuation: str = "torque"
    gains: str = "per_joint"
    units: str = "book"
    force: str | float = "urdf"         #: "urdf" or a force limit (N m, N) applied to every joint
    reference: str = "book"
    start: str = "reference"
    velocity_target: str = "reference"
    metric: str = "book"
    divergence: str = "book"
    latency: int = 0                    #: control periods between a torque's computation and its application
    encoder_counts: int = 0             #: counts per revolution of every revolute joint's encoder (0: exact)

    def __post_init__(self):
        for name, allowed in _CHOICES.items():
            if getattr(self, name) not in allowed:
                raise LfpidError(f"setting {name} must be one of {', '.join(allowed)}, not {getattr(self, name)!r}")
        if not (isinstance(self.latency, int) and 0 <= self.latency <= MAX_LATENCY):
            raise LfpidError(f"setting latency must be a whole number of periods in [0, {MAX_LATENCY}], "
                             f"not {self.latency!r}")
        if not (isinstance(self.encoder_counts, int) and 0 <= self.encoder_counts <= MAX_ENCODER_COUNTS):
            raise LfpidError(f"setting encoder_counts must be a whole number in [0, {MAX_ENCODER_COUNTS}], "
                             f"not {self.encoder_counts!r}")
        if self.force != "urdf":
            if isinstance(self.force, str) or not (isinstance(self.force, (int, float)) and math.isfinite(self.force)
                                                   and self.force > 0):
                raise LfpidError(f"setting force must be 'urdf' or a positive number, not {self.force!r}")
            object.__setattr__(self, "force", float(self.force))

    def as_dict(self) -> dict:
        return asdict(self)

    def effort(self, robot) -> np.ndarray:
        """Force limit per joint (n,), N m or N: the URDF's effort, or the setting's fixed force."""
        return robot.effort if self.force == "urdf" else np.full(robot.n_dof, float(self.force))

    def pid_gains(self, robot, kp, kd, ki=0.0) -> np.ndarray:
        """The controller gains (3, n), rows Kp, Ki, Kd, of the setting's gain sharing and units.

        Parameters
        ----------
        robot
            The plant's model.
        kp, kd, ki
            "shared": one number each; "per_joint": a number or an array (n,) each. In "book"
            units they are normalised and multiplied by `gain_units`; in "raw" units they are
            the actuator's own numbers (N m/rad ... under torque, PyBullet's positionGain and
            velocityGain under position actuation).

        Raises
        ------
        LfpidError
            Shared gains given per joint, a wrong joint count, or a negative or non-finite gain.
        """
        from .controller import gain_units     # here: the CLI's parser reads this module, and controller loads numba
        n = robot.n_dof
        rows = []
        for label, g in (("Kp", kp), ("Ki", ki), ("Kd", kd)):
            g = np.asarray(g, float)
            if self.gains == "shared" and g.ndim != 0:
                raise LfpidError(f"shared gains take one {label} for every joint, not {g.size} values")
            if g.ndim > 1 or (g.ndim == 1 and g.size != n):
                raise LfpidError(f"{label} needs one value or {n} (one per joint), not {g.size}")
            if not np.all(np.isfinite(g)) or np.any(g < 0):
                raise LfpidError(f"{label} must be finite and non-negative, not {g.tolist()}")
            rows.append(np.broadcast_to(g, (n,)))
        gains = np.array(rows)
        return gains * gain_units(robot) if self.units == "book" else gains

    def controller(self, robot, kp, kd, ki=0.0):
        """The (PD by default) controller of `pid_gains`, saturated at the setting's `effort`.

        Under position actuation only its gains matter (see `lfpid.simulation.ClosedLoop`); under
        torque actuation the saturation at `effort` is where a fixed force overrides the URDF.
        Returns an `lfpid.controller.Controller`."""
        from .controller import Controller  # numba: the CLI's parser reads this module
        return Controller(self.pid_gains(robot, kp, kd, ki), self.effort(robot), dt=robot.rate.dt)


#: The two named settings; "book" is every stage's default.
SETTINGS: dict[str, Setting] = {
    "book": Setting(),
    "released": Setting(actuation="position", gains="shared", units="raw", force=RELEASED_FORCE,
                        reference="released", start="zero", velocity_target="zero", metric="released",
                        divergence="nonfinite"),
}
BOOK = SETTINGS["book"]


def setting(name: str) -> Setting:
    """The named setting; an unknown name is an `LfpidError`.

    Examples
    --------
    >>> setting("released").force, setting("released").gains, setting("book").actuation
    (100.0, 'shared', 'torque')
    """
    if name not in SETTINGS:
        raise LfpidError(f"unknown setting {name!r}: give one of {', '.join(SETTINGS)}")
    return SETTINGS[name]
