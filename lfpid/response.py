"""Step responses per joint, and their figures of merit as python-control's `step_info` reads
them from a simulated response.

A control engineer judges a joint loop by its step from a steady state: `step_responses` holds
the robot at its nominal pose for `STEP_STEPS` periods (from rest, the integral winding up against
gravity), then steps one joint at a time by `STEP_SHARE` of its range (at most `STEP_RAD`, or
`STEP_M` on a prismatic joint), the others held, for `STEP_STEPS` periods more. `step_info` gives, from
the response y(t) of a step from y0 towards y_final (the reference):

- rise time: from the first time y covers `RISE[0]` of the step to the first time it covers `RISE[1]`;
- settling time: the last time |y - y_final| lies outside `SETTLING` of the step;
- overshoot: the largest excursion beyond y_final, in % of the step;
- steady-state error: |y - y_final| at the end, in % of the step.

A response that never reaches a fraction has no rise time (None); one that never settles has the
run's length as its settling time.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np


#: The step: share of the joint's range, and its most (rad, m); the hold before it and the run
#: after it, each in periods at 240 Hz (2 s; as long at any rate).
STEP_SHARE, STEP_RAD, STEP_M, STEP_STEPS = 0.1, 0.1, 0.01, 480
#: The rise band and the settling band (shares of the step), python-control's defaults.
RISE, SETTLING = (0.1, 0.9), 0.02


class StepInfo(NamedTuple):
    """One joint's step response: seconds, and % of the step."""

    joint: str
    step: float                     #: rad, or m on a prismatic joint
    rise_time: float | None
    settling_time: float
    overshoot_pct: float
    steady_state_error_pct: float
    stable: bool


@dataclass(frozen=True)
class StepReference:
    """q_ref(t) = offset + step for t > start: a step at `start` (s) from rest at `offset`."""

    offset: np.ndarray
    step: np.ndarray
    start: float = 0.0

    def at(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, float)[..., None]
        q = self.offset + self.step * (t > self.start)
        return q, np.zeros_like(q)


def step_info(t: np.ndarray, y: np.ndarray, y0: float, y_final: float) -> tuple[float | None, float, float, float]:
    """(rise time, settling time, overshoot %, steady-state error %) of the response y(t).

    >>> t = np.arange(5) * 0.1
    >>> step_info(t, np.array([0.0, 0.5, 0.95, 1.1, 1.0]), 0.0, 1.0)
    (0.1, 0.4, 10.000000000000009, 0.0)
    """
    size = y_final - y0
    covered = (y - y0) / size
    first = [np.flatnonzero(covered >= f) for f in RISE]
    rise = float(t[first[1][0]] - t[first[0][0]]) if all(len(f) for f in first) else None
    outside = np.flatnonzero(np.abs(y - y_final) > SETTLING * abs(size))
    end = float(t[-1] + (t[1] - t[0] if len(t) > 1 else 0.0))     # never settled: the run's length
    settling = 0.0 if not len(outside) else float(t[outside[-1] + 1]) if outside[-1] + 1 < len(t) else end
    overshoot = max(0.0, float(np.max(covered) - 1.0) * 100.0)
    return rise, settling, overshoot, float(abs(y[-1] - y_final) / abs(size) * 100.0)


def step_size(joint, nominal: float) -> float:
    """The step of a joint: `STEP_SHARE` of its range, at most `STEP_RAD` (`STEP_M`), towards its larger side."""
    top = STEP_RAD if joint.revolute else STEP_M
    if np.isfinite(joint.lower) and np.isfinite(joint.upper):
        room = max(joint.upper - nominal, nominal - joint.lower)
        size = min(top, STEP_SHARE * (joint.upper - joint.lower), 0.9 * room)
        return size if joint.upper - nominal >= nominal - joint.lower else -size
    return top


def step_responses(robot, controller, steps: int | None = None, setting=None) -> list[tuple[StepInfo, object]]:
    """Each joint stepped in turn (the module docstring) for `steps` periods after as long a hold
    (None: `STEP_STEPS` at 240 Hz, as long at the robot's rate), in `setting` (None: the book's):
    its `StepInfo`, and its `Trace` from the last period before the step."""
    from . import bullet  # PyBullet: the step records and their arithmetic load without it
    from .settings import BOOK
    from .simulation import Plant, rollout  # PyBullet, numba: the step records and their arithmetic load without them
    out, steps = [], robot.rate.periods(STEP_STEPS) if steps is None else steps
    with bullet.client() as cid:
        plant = Plant(robot, cid)
        for i, joint in enumerate(robot.joints):
            step = np.zeros(robot.n_dof)
            step[i] = step_size(joint, float(robot.nominal[i]))
            ref = StepReference(np.asarray(robot.nominal, float), step, steps * robot.rate.dt)
            trace = _from(rollout(robot, controller, ref, 2 * steps, setting or BOOK, plant=plant), steps)
            if joint.locked:            # limits of one value: PyBullet holds it, no step to take
                rise, settle, over, sse = None, 0.0, 0.0, 0.0
            elif trace.stable:
                rise, settle, over, sse = step_info(trace.t, trace.q[:, i], robot.nominal[i], robot.nominal[i] + step[i])
            else:
                rise, settle, over, sse = None, steps * robot.rate.dt, float("inf"), float("inf")
            out.append((StepInfo(joint.name, float(step[i]), rise, settle, over, sse, trace.stable), trace))
    return out


def _from(trace, k: int):
    """`trace` from period k on (all of it when it diverged before)."""
    import dataclasses
    if trace.steps <= k:
        return trace
    return dataclasses.replace(trace, q_ref=trace.q_ref[k:], q=trace.q[k:], tau=trace.tau[k:],
                               gains=None if trace.gains is None else trace.gains[k:], steps=trace.steps - k)
