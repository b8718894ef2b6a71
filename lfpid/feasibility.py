"""Task feasibility: can the robot's actuators do what a reference asks, whatever the controller?
A reference q_ref(t) asks each joint for the torque of the inverse dynamics along it (gravity,
Coriolis and the torque that accelerates the chain as the reference does) plus the joint's
damping at the reference's speed and its friction: `demand`. A joint whose effort limit lies
below that peak cannot follow the reference with any gains: its error is set by the actuator, and
a "stable" run at an error of the reference's own size says nothing about the controller. Nor
can a joint whose URDF velocity limit lies below the reference's peak speed. Over a task, speeds
are bounded exactly (`fastest_demand`), and torques are found along the stability check's
references, whose corner references put every joint at each corner of the task's ranges.

`shortfall` names the joint that falls shortest (the largest ratio of need to limit), and
`feasible_task` scales the task of Sec 3.4 down (`references.Task`) until every reference of the
stability check asks at most `HEADROOM` of every limit, leaving the rest for feedback. Below
`MIN_SCALE` of the paper's task nothing useful is left to tune for: the robot is refused, named
by its joint and limit.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from . import bullet
from .bullet import pb
from .errors import LfpidError
from .references import PAPER_TASK, Reference, Task, fastest_speed
from .robots import Robot

#: Share of an effort or velocity limit a reference of the feasible task may ask: the rest is
#: left to the feedback that corrects errors.
HEADROOM = 0.8
#: The smallest share of the paper's task (`Task.scale`) `feasible_task` offers.
MIN_SCALE = 0.1
#: Bisection steps of `feasible_task` (scale resolution (1 - MIN_SCALE) / 2^steps).
BISECTIONS = 10
#: Inverse-dynamics samples per second of reference (the fastest reference has a 2 s period).
SAMPLES_PER_S = 24


class Demand(NamedTuple):
    """What a reference asks of each joint at its peak: torque (n,) in N m (N) and speed (n,) in rad/s (m/s)."""

    torque: np.ndarray
    speed: np.ndarray


@dataclass(frozen=True)
class Shortfall:
    """A joint that cannot do what the task asks: the `limit` ("effort" or "velocity") it would
    need `needed` of, in `unit`, against its URDF's (or fallback's) `value`."""

    joint: int
    name: str
    limit: str
    needed: float
    value: float
    unit: str

    @property
    def ratio(self) -> float:
        return self.needed / self.value

    def text(self) -> str:
        return (f"joint {self.joint + 1} ({self.name}) needs {self.needed:.3g} {self.unit} "
                f"against its {self.limit} limit of {self.value:.3g} {self.unit}")


class Infeasible(LfpidError):
    """The robot cannot do the task with any controller: named by its joint and limit."""


def demand(robot: Robot, reference: Reference, seconds: float, cid: int, body: int) -> Demand:
    """The peak torque and speed `reference` asks of each joint over `seconds`, by inverse dynamics
    on `body` (`robot` loaded as its own body in client `cid`) at SAMPLES_PER_S samples per second."""
    t = np.linspace(0.0, seconds, max(2, int(seconds * SAMPLES_PER_S) + 1))
    w = 2 * np.pi * reference.frequency
    arg = w * t[:, None] + reference.phase
    q = reference.amplitude * np.sin(arg) + reference.offset
    qd = reference.amplitude * w * np.cos(arg)
    qdd = -reference.amplitude * w * w * np.sin(arg)
    torque = np.zeros(robot.n_dof)
    for k in range(len(t)):
        tau = pb.calculateInverseDynamics(body, q[k].tolist(), qd[k].tolist(), qdd[k].tolist(), physicsClientId=cid)
        torque = np.maximum(torque, np.abs(tau) + robot.damping * np.abs(qd[k]) + robot.friction)
    return Demand(torque, np.abs(qd).max(axis=0))


def shortfall(robot: Robot, need: Demand, headroom: float = 1.0) -> Shortfall | None:
    """The joint whose need most exceeds `headroom` times its limit, or None when every joint can
    do it. An effort limit applies to the torque, a URDF velocity limit (where given) to the speed."""
    units = [("N m", "rad/s") if j.revolute else ("N", "m/s") for j in robot.joints]
    velocity = np.array([j.velocity for j in robot.joints])
    worst = None
    for i, j in enumerate(robot.joints):
        for limit, needed, value, unit in (("effort", need.torque[i], robot.effort[i], units[i][0]),
                                           ("velocity", need.speed[i], velocity[i], units[i][1])):
            if needed > headroom * value and (worst is None or needed / value > worst.ratio):
                worst = Shortfall(i, j.name, limit, float(needed), float(value), unit)
    return worst


def fastest_demand(robot: Robot, task: Task) -> Demand:
    """The speed bound of every reference of `task` (`references.fastest_speed`, exact; 0 on a
    held joint), no torque."""
    lo, hi = np.array([j.span() for j in robot.joints]).T
    speed = fastest_speed(lo, hi, task)
    speed[list(task.held)] = 0.0
    return Demand(np.zeros(robot.n_dof), speed)


def worst_shortfall(robot: Robot, references: list[tuple[str, Reference]], seconds: float,
                    headroom: float = 1.0, task: Task | None = None) -> tuple[str, Shortfall] | None:
    """The reference, with its `shortfall`, that most exceeds `headroom` of a limit, or None; with
    `task`, its fastest reference's speed (`fastest_demand`) is judged first, as "the fastest
    reference of the task"."""
    worst = None
    if task is not None and (short := shortfall(robot, fastest_demand(robot, task), headroom)) is not None:
        worst = ("the fastest reference of the task", short)
    for label, need in demands(robot, references, seconds):
        short = shortfall(robot, need, headroom)
        if short is not None and (worst is None or short.ratio > worst[1].ratio):
            worst = (f"the check's {label}", short)
    return worst


def demands(robot: Robot, references: list[tuple[str, Reference]], seconds: float):
    """(label, `demand`) of each labelled reference over `seconds`, the robot loaded once."""
    with bullet.client() as cid:
        body = robot.load(cid)
        for label, ref in references:
            yield label, demand(robot, ref, seconds, cid, body)


def exceeded(robot: Robot, need: Demand, headroom: float = 1.0) -> set[int]:
    """The joints whose `need` exceeds `headroom` times an effort or a URDF velocity limit."""
    velocity = np.array([j.velocity for j in robot.joints])
    return set(np.flatnonzero((need.torque > headroom * robot.effort) | (need.speed > headroom * velocity)).tolist())


def feasible_task(robot: Robot, references, seconds: float, base: Task = PAPER_TASK) -> Task:
    """The paper's task (`base`: its held joints kept) when no joint needs more than a limit on its
    references; else the largest task (`Task.scale` in [MIN_SCALE, 1), by bisection) on whose
    references every joint needs at most HEADROOM of each limit. `references(task)` gives the
    labelled references a task is judged on (the stability check's).

    Raises
    ------
    Infeasible
        When even `MIN_SCALE` of the task asks more, naming the joint and the limit.
    """
    def fits(scale: float):
        task = replace(base, scale=scale)
        return worst_shortfall(robot, references(task), seconds, HEADROOM, task)

    if worst_shortfall(robot, references(base), seconds, task=base) is None:
        return base
    if (short := fits(MIN_SCALE)) is not None:
        label, why = short
        raise Infeasible(f"{robot.name} cannot do even {MIN_SCALE:.0%} of the task: on {label}, {why.text()}")
    lo, hi = MIN_SCALE, 1.0
    for _ in range(BISECTIONS):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if fits(mid) is None else (lo, mid)
    return replace(base, scale=lo)
