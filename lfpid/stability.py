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
  Only the still reference is held to it: tracking a fast reference with a large error is no
  instability.

While a run fails, the loop is slowed down by the bandwidth back-off of
`controller.bandwidth_scaled`. When no back-off passes the check refuses, naming the run that
failed. This is not part of the paper's method; the book reports raw and checked predictions side
by side.
"""
from __future__ import annotations

import itertools

import numpy as np

from . import bullet, seeds
from .controller import Controller, Theta, inv_softplus
from .errors import LfpidError
from .robots import Robot
from .simulation import Failure, Plant, Trace, rollout
from .references import AMPLITUDE, FREQUENCY, Reference, fitted_reference, random_reference

#: Random references beyond the corners, control periods per run (as long as the book's evaluation
#: episodes: a run that diverges late must be seen), bandwidth factor per back-off
#: and the most back-offs tried.
EXTRA_RUNS, CHECK_STEPS, BACKOFF, MAX_BACKOFFS = 6, 2400, 0.7, 8
#: The gain margin: the controller must also be stable with Kp, Ki and Kd all scaled by this.
GAIN_MARGIN = 1.5
#: The largest error a run of the check may show: rad, and m on a prismatic joint.
HOLD_RAD, HOLD_M = 1.0, 0.1
#: The corners of the reference distribution of Sec 3.4: (amplitude rad, frequency Hz).
CORNERS = tuple(itertools.product(AMPLITUDE, FREQUENCY))


class Refused(LfpidError):
    """No back-off of a prediction passes the check: `lfpid` hands out no controller for the robot."""


def check_references(robot: Robot, extra: int = EXTRA_RUNS) -> list[tuple[str, Reference]]:
    """The check's references, each with its label: the four corner references, on which joint i
    takes corner (k + o_i) mod 4 of `CORNERS` on reference k (o_i drawn, phases drawn; an amplitude
    beyond a joint's range is scaled into it, as in `random_reference`), then `extra` random
    references of Sec 3.4."""
    rng = seeds.stability_check()
    n = robot.n_dof
    shift = rng.permutation(n) % len(CORNERS)          # a quarter of the joints at each corner
    corners = np.array(CORNERS)
    refs = []
    for k in range(len(CORNERS)):
        a, f = corners[(k + shift) % len(CORNERS)].T
        refs.append((f"corner reference {k + 1}", fitted_reference(robot, a, f, rng.uniform(0, 2 * np.pi, size=n))))
    return refs + [(f"random reference {k + 1}", random_reference(robot, rng)) for k in range(extra)]


def with_gain_factor(theta: Theta, factor: float) -> Theta:
    """The same LF-PID with every base gain (Kp, Ki, Kd of every joint) times `factor`."""
    return Theta(inv_softplus(factor * theta.gains), theta.s, theta.c)


def not_held(robot: Robot, trace: Trace) -> Failure | None:
    """The first joint whose error exceeds `HOLD_RAD` / `HOLD_M` in a stable run, at its largest, or None."""
    limit = np.where(robot.revolute, HOLD_RAD, HOLD_M)
    err = np.abs(trace.error)
    over = np.flatnonzero(err.max(axis=0) > limit)
    if over.size == 0:
        return None
    j = int(over[0])
    step = int(np.argmax(err[:, j]))
    return Failure(step, j, robot.joints[j].name, "held error", float(trace.error[step, j]), float(limit[j]))


def still_reference(robot: Robot) -> Reference:
    """The still reference at the nominal pose: zero amplitude on every joint."""
    n = robot.n_dof
    return Reference(np.zeros(n), np.zeros(n), np.zeros(n), robot.nominal.copy())


def first_failure(robot: Robot, theta: Theta, refs: list[tuple[str, Reference]], steps: int, margin: float,
                  plant: Plant) -> tuple[str, Failure] | None:
    """The first run of the check that fails, as (what ran, why), or None: the still reference held
    within `HOLD_RAD` / `HOLD_M` (`not_held`), then each of `refs` with theta as it is and with its
    gains times `margin`, none diverging."""
    ctl = Controller.lfpid(robot, theta)
    trace = rollout(robot, ctl, still_reference(robot), steps, plant=plant)
    why = trace.failure if not trace.stable else not_held(robot, trace)
    if why is not None:
        return "the nominal pose, held still, gains x1", why
    for factor in (1.0, margin):
        ctl = Controller.lfpid(robot, theta if factor == 1.0 else with_gain_factor(theta, factor))
        for label, ref in refs:
            trace = rollout(robot, ctl, ref, steps, plant=plant)
            if not trace.stable:
                return f"{label}, gains x{factor:g}", trace.failure
    return None


def checked_prediction(robot: Robot, theta: Theta, steps: int = CHECK_STEPS,
                       margin: float = GAIN_MARGIN, extra: int = EXTRA_RUNS) -> tuple[Theta, float]:
    """A zero-shot prediction made safe to deploy, and the bandwidth factor c it needed (1: none).

    Parameters
    ----------
    robot, theta
        The robot and the predicted LF-PID parameters.
    steps
        The length of the check's runs (control periods); its references are `check_references`'.
    margin
        The gain factor the controller must also be stable at (1: no margin).
    extra
        Random references beyond the four corners.

    Returns
    -------
    (Theta, float)
        `theta` with its base gains at c = 0.7^k times the bandwidth, for the smallest k whose
        runs all stay stable (`first_failure` finds none), and c.

    Raises
    ------
    Refused
        If a run still fails after `MAX_BACKOFFS` back-offs: one line naming the run, the joint,
        the criterion and the step.
    """
    if margin < 1:
        raise LfpidError(f"the gain margin must be at least 1, not {margin}")
    refs = check_references(robot, extra)
    with bullet.client() as cid:
        plant = Plant(robot, cid)
        for k in range(MAX_BACKOFFS + 1):
            c = BACKOFF ** k
            trial = theta.with_bandwidth(c)
            failed = first_failure(robot, trial, refs, steps, margin, plant)
            if failed is None:
                return trial, c
    run, why = failed
    raise Refused(f"no stable controller for {robot.name}: after {MAX_BACKOFFS} back-offs (bandwidth x{c:.3g}) "
                     f"the run on {run} fails: {why.text()}")


def checked_or_refused(robot: Robot, theta: Theta, **check) -> tuple[Theta | None, float | None, str | None]:
    """`checked_prediction` for a table that counts refusals: (theta, c, None), or (None, None,
    the refusal's line) when no back-off passes."""
    try:
        return (*checked_prediction(robot, theta, **check), None)
    except Refused as refusal:
        return None, None, str(refusal)
