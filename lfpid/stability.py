"""The stability check of a controller `lfpid` hands out: an LF-PID must not diverge on the task.

The labels sit next to the stability boundary (the best tracking gains are the largest stable
ones), so a regression of them can land beyond it. `checked_prediction` runs a theta on references
that span the task of Sec 3.4: four corner references, on which every joint visits each corner of
the distribution (amplitude 0.2 or 0.8 rad, frequency 0.1 or 0.5 Hz) once, a quarter of the
joints at each corner on each reference, and `EXTRA_RUNS` random references, all from the check's
own stream (`seeds.stability_check`, never a test seed). A reference with every joint at the
hardest corner at once is not among them: on Franka its effort limits fall short of the torque
that motion takes, whatever the gains, and the run's error passes pi, which no back-off cures.

- It must stay stable on each of them both as it is and with every gain scaled up by
  `GAIN_MARGIN`, so that it keeps a margin against a plant a little off its model.
- It must hold the robot: on a still reference at the nominal pose, an error that ever exceeds
  `HOLD_RAD` (`HOLD_M` on a prismatic joint) fails too, as when the effort limits cannot carry
  the robot against gravity (the divergence test alone would pass an arm hanging from a joint).
  It must also bring the robot back to that pose from `KICKS` kicked starts (every joint `KICK`
  of its range off the nominal pose, signs drawn): an upright pendulum starts on its unstable
  equilibrium, where a weak loop holds it by symmetry alone.
- It must track (`not_tracked`): on every reference of the check, at gains x1, each joint's mean
  |error| stays below `TRACK_RATIO` times the reference's own mean swing |q_ref - q0| (2A/pi), the
  error of a joint that stood still at the reference's centre. A run that stays bounded at an
  error of the reference's size is no working controller.

While a run diverges, the loop is slowed down by the bandwidth back-off of
`controller.bandwidth_scaled`. When no back-off passes the check refuses, naming the run that
failed; a controller that does not track is refused at once, since a slower loop tracks worse.
Whether the robot's actuators can do the task at all is `lfpid.feasibility`'s question, asked
before this check. This is not part of the paper's method; the book reports raw and checked
predictions side by side.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from . import bullet, seeds
from .controller import Controller, Theta, inv_softplus
from .errors import LfpidError
from .feasibility import Infeasible, demand, feasible_task, shortfall, worst_shortfall
from .rate import DT
from .references import PAPER_TASK, TASKS, Reference, Task, fitted_reference
from .robots import Robot
from .settings import BOOK, Setting
from .simulation import Plant, rollout
from .trace import Failure, Trace

#: Random references beyond the corners, control periods per run (as long as the book's evaluation
#: episodes: a run that diverges late must be seen), bandwidth factor per back-off
#: and the most back-offs tried.
EXTRA_RUNS, CHECK_STEPS, BACKOFF, MAX_BACKOFFS = 6, 2400, 0.7, 8
#: The gain margin: the controller must also be stable with Kp, Ki and Kd all scaled by this.
GAIN_MARGIN = 1.5
#: The largest error a run of the check may show: rad, and m on a prismatic joint.
HOLD_RAD, HOLD_M = 1.0, 0.1
#: Kicked holds: how many, and how far off the nominal pose each joint starts (share of its span).
KICKS, KICK = 2, 0.001
#: A joint tracks a reference when its mean |error| is below this share of the reference's mean
#: swing 2A/pi: half the error of standing still at the reference's centre.
TRACK_RATIO = 0.5
#: The corners of the reference distribution of Sec 3.4: (amplitude rad, frequency Hz).
CORNERS = PAPER_TASK.corners


class Refused(LfpidError):
    """No back-off of a prediction passes the check: `lfpid` hands out no controller for the robot."""


def check_references(robot: Robot, extra: int = EXTRA_RUNS, task: Task = PAPER_TASK) -> list[tuple[str, Reference]]:
    """The check's references of `task`, each with its label: the four corner references, on which
    joint i takes corner (k + o_i) mod 4 of the task's corners on reference k (o_i drawn, phases
    drawn; an amplitude beyond a joint's range is scaled into it, as in `random_reference`), then
    `extra` random references of the task. The draws do not depend on the task's scale."""
    rng = seeds.stability_check()
    n = robot.n_dof
    shift = rng.permutation(n) % len(task.corners)          # a quarter of the joints at each corner
    corners = np.array(task.corners)
    refs = []
    for k in range(len(corners)):
        a, f = corners[(k + shift) % len(corners)].T
        refs.append((f"corner reference {k + 1}", task.still(
            robot, fitted_reference(robot, a, f, rng.uniform(0, 2 * np.pi, size=n), task.amplitude[1]))))
    return refs + [(f"random reference {k + 1}", task.reference(robot, rng)) for k in range(extra)]


def task_for(robot: Robot, mode: str = "paper", held: tuple[int, ...] = ()) -> Task:
    """The task a controller for `robot` is checked on, the `held` joints still: "paper", the task
    of Sec 3.4, refused (`Infeasible`) when a reference of the stability check asks more than a
    limit of some joint; or "feasible", `feasible_task` on the check's references."""
    seconds = CHECK_STEPS * DT
    base = Task(1.0, tuple(held)) if held else PAPER_TASK
    if mode == "feasible":
        return feasible_task(robot, lambda task: check_references(robot, task=task), seconds, base)
    if mode != "paper":
        raise LfpidError(f"unknown task {mode!r}: one of {', '.join(TASKS)}")
    if (worst := worst_shortfall(robot, check_references(robot, task=base), seconds, task=base)) is not None:
        label, why = worst
        raise Infeasible(f"{robot.name} cannot do the paper's task: on {label}, {why.text()} "
                         "(--task feasible scales the references to what it can do)")
    return base


def with_gain_factor(theta: Theta, factor: float) -> Theta:
    """The same LF-PID with every base gain (Kp, Ki, Kd of every joint) times `factor`."""
    return Theta(inv_softplus(factor * theta.gains), theta.s, theta.c)


def check_runs(extra: int = EXTRA_RUNS) -> int:
    """The runs of one level of the check: the holds, then every reference at gains x1 and x margin."""
    return 1 + KICKS + 2 * (len(CORNERS) + extra)


def not_held(robot: Robot, trace: Trace) -> Failure | None:
    """The first joint whose error exceeds `HOLD_RAD` / `HOLD_M` in a stable run, at its largest, or None."""
    limit = np.where(robot.revolute, HOLD_RAD, HOLD_M)
    err = np.abs(trace.error)
    over = np.flatnonzero(err.max(axis=0) > limit)
    if over.size == 0:
        return None
    j = int(over[0])
    step = int(np.argmax(err[:, j]))
    return Failure(step, j, robot.joints[j].name, "held error", float(trace.error[step, j]), float(limit[j]), trace.dt)


def not_tracked(robot: Robot, trace: Trace, reference: Reference, ratio: float = TRACK_RATIO) -> Failure | None:
    """The joint that tracks `reference` worst, if its mean |error| exceeds `ratio` times the
    reference's mean swing 2A/pi on that joint; None when every joint tracks (a still joint, A = 0,
    is judged by `not_held` instead)."""
    swing = 2 / np.pi * np.asarray(reference.amplitude, float)
    mae = np.abs(trace.error).mean(axis=0)
    moving = swing > 0
    excess = np.where(moving, mae / np.where(moving, swing, 1.0), 0.0)
    j = int(np.argmax(excess))
    if excess[j] <= ratio:
        return None
    return Failure(trace.steps, j, robot.joints[j].name, "tracking", float(mae[j]), float(ratio * swing[j]), trace.dt)


def kicked_starts(robot: Robot) -> list[np.ndarray]:
    """`KICKS` poses `KICK` of each joint's span off the nominal pose, signs drawn
    (`seeds.stability_kicks`), kept inside the span."""
    rng = seeds.stability_kicks()
    lo, hi = np.array([j.span() for j in robot.joints]).T
    signs = rng.choice((-1.0, 1.0), size=(KICKS, robot.n_dof))
    return [np.clip(robot.nominal + KICK * (hi - lo) * s, lo, hi) for s in signs]


def still_reference(robot: Robot) -> Reference:
    """The still reference at the nominal pose: zero amplitude on every joint."""
    n = robot.n_dof
    return Reference(np.zeros(n), np.zeros(n), np.zeros(n), robot.nominal.copy())


def first_failure(robot: Robot, theta: Theta, refs: list[tuple[str, Reference]], steps: int, margin: float,
                  plant: Plant, track: float = TRACK_RATIO, setting: Setting = BOOK) -> tuple[str, Failure] | None:
    """The first run of the check that fails, as (what ran, why), or None: the still reference held
    within `HOLD_RAD` / `HOLD_M` (`not_held`) from the nominal pose and from the `kicked_starts`,
    then each of `refs` with theta as it is, none diverging and every joint tracking within
    `track` (`not_tracked`; inf: no tracking bound), then with its gains times `margin`, none
    diverging; every run in `setting` (the book's; the acceptance test's delay as its latency)."""
    ctl = Controller.lfpid(robot, theta)
    still = still_reference(robot)
    for k, q0 in enumerate([None, *kicked_starts(robot)]):
        trace = rollout(robot, ctl, still, steps, setting, plant=plant, q0=q0)
        why = trace.failure if not trace.stable else not_held(robot, trace)
        if why is not None:
            start = "the nominal pose" if q0 is None else f"kicked start {k}"
            return f"{start}, held still, gains x1", why
    for factor in (1.0, margin):
        ctl = Controller.lfpid(robot, theta if factor == 1.0 else with_gain_factor(theta, factor))
        for label, ref in refs:
            trace = rollout(robot, ctl, ref, steps, setting, plant=plant)
            why = trace.failure if not trace.stable else (not_tracked(robot, trace, ref, track) if factor == 1.0
                                                           else None)
            if why is not None:
                return f"{label}, gains x{factor:g}", why
    return None


def checked_prediction(robot: Robot, theta: Theta, steps: int | None = None, margin: float = GAIN_MARGIN,
                       extra: int = EXTRA_RUNS, task: Task = PAPER_TASK,
                       track: float = TRACK_RATIO, backoffs: int | None = None,
                       setting: Setting = BOOK) -> tuple[Theta, float]:
    """A zero-shot prediction made safe to deploy, and the bandwidth factor c it needed (1: none).

    Parameters
    ----------
    robot, theta
        The robot and the predicted LF-PID parameters.
    steps
        The length of the check's runs in control periods (None: `CHECK_STEPS` at 240 Hz, as long
        at the robot's rate); its references are `check_references`'.
    margin
        The gain factor the controller must also be stable at (1: no margin).
    extra
        Random references beyond the four corners.
    task
        The task whose references the check runs (`check_references`).
    track
        The tracking bound (`not_tracked`; inf: none).
    backoffs
        The most back-offs tried (None: `MAX_BACKOFFS`).
    setting
        The loop's regime in every run (the book's; `Setting.latency` delays the torque).

    Returns
    -------
    (Theta, float)
        `theta` with its base gains at c = 0.7^k times the bandwidth, for the smallest k whose
        runs all pass (`first_failure` finds none), and c.

    Raises
    ------
    Refused
        If the simulated plant diverges on its own (`Robot.plant`: the URDF's explicit damping,
        named with its joint), or a run still fails after `backoffs` back-offs, or a joint does not
        track: one line naming the run, the joint, the criterion and the step.
    """
    if margin < 1:
        raise LfpidError(f"the gain margin must be at least 1, not {margin}")
    if robot.plant is not None and not robot.plant.stable:       # no back-off can cure the plant
        raise Refused(f"no stable controller for {robot.name}: {robot.plant.text()}")
    refs = check_references(robot, extra, task)
    steps = robot.rate.periods(CHECK_STEPS) if steps is None else steps
    with bullet.client() as cid:
        plant = Plant(robot, cid)
        for k in range((MAX_BACKOFFS if backoffs is None else backoffs) + 1):
            c = BACKOFF ** k
            trial = theta.with_bandwidth(c)
            failed = first_failure(robot, trial, refs, steps, margin, plant, track, setting)
            if failed is None:
                return trial, c
            if failed[1].criterion == "tracking":       # a slower loop only tracks worse
                break
    run, why = failed
    raise Refused(f"no stable controller for {robot.name}: after {k} back-offs (bandwidth x{c:.3g}) "
                  f"the run on {run} fails: {why.text()}")


def divergence_checked(robot: Robot, theta: Theta, **check) -> tuple[Theta, float]:
    """`checked_prediction` without its tracking bound: the start the paper's pipeline needs on
    every platform (PPO in chapter 06, the sweep in chapter 07), a controller that neither
    diverges nor drops the robot. How well it tracks is what those chapters measure."""
    return checked_prediction(robot, theta, track=math.inf, **check)


class Verdict(NamedTuple):
    """What one run says of its controller (`run_verdict`), with the lines that say why."""

    verdict: str                        #: "infeasible", "diverged", "failed to track", "not accepted" or "tracks"
    unstable_because: str | None
    infeasible_because: str | None
    not_tracking_because: str | None
    not_accepted_because: str | None = None   #: the acceptance test's first failure (`judged`)

    def judged(self, acceptance) -> Verdict:
        """This run's verdict beside the controller's acceptance test (`acceptance.Acceptance`): a
        run that tracks with a controller the test refuses is "not accepted", with its first
        failure; "tracks" is left for a controller an engineer would deploy."""
        if self.verdict != "tracks" or acceptance.accepted:
            return self
        return self._replace(verdict="not accepted", not_accepted_because=acceptance.failures[0])


def run_verdict(robot: Robot, trace: Trace, reference: Reference) -> Verdict:
    """"infeasible" when `reference` asks more than a joint's effort or velocity limit
    (`feasibility.shortfall`: no controller could follow it, whatever the run did), else
    "diverged", "failed to track" (`not_tracked`) or "tracks"."""
    with bullet.client() as cid:
        short = shortfall(robot, demand(robot, reference, trace.steps * trace.dt, cid, robot.load(cid)))
    lost = not_tracked(robot, trace, reference) if trace.stable else None
    word = ("infeasible" if short is not None else "diverged" if not trace.stable
            else "failed to track" if lost is not None else "tracks")
    return Verdict(word, trace.failure.text() if trace.failure else None, short.text() if short else None,
                   lost.text() if lost else None)


def checked_or_refused(robot: Robot, theta: Theta, **check) -> tuple[Theta | None, float | None, str | None]:
    """`checked_prediction` for a table that counts refusals: (theta, c, None), or (None, None,
    the refusal's line) when no back-off passes."""
    try:
        return (*checked_prediction(robot, theta, **check), None)
    except Refused as refusal:
        return None, None, str(refusal)
