"""The stability check of a zero-shot prediction: an LF-PID handed to a user must not diverge.

The labels sit next to the stability boundary (the best tracking gains are the largest stable
ones), so a regression of them can land beyond it. `checked_prediction` runs a theta on
references of its own stream (`seeds.stability_check`, never a test seed) and, while a run
diverges, slows the loop down by the bandwidth back-off of `controller.bandwidth_scaled`. This is
not part of the paper's method; the book reports raw and checked predictions side by side.
"""
from __future__ import annotations

from . import bullet, seeds
from .controller import Controller, Theta
from .errors import LfpidError
from .robots import Robot
from .simulation import Plant, random_reference, rollout

#: Runs, control periods per run, bandwidth factor per back-off and the most back-offs tried.
CHECK_RUNS, CHECK_STEPS, BACKOFF, MAX_BACKOFFS = 2, 2000, 0.7, 8


def checked_prediction(robot: Robot, theta: Theta, seed: int = seeds.STABILITY_SEED, runs: int = CHECK_RUNS,
                       steps: int = CHECK_STEPS) -> tuple[Theta, float]:
    """A zero-shot prediction made safe to deploy, and the bandwidth factor c it needed (1: none).

    Parameters
    ----------
    robot, theta
        The robot and the predicted LF-PID parameters.
    seed, runs, steps
        The check's reference stream, its number of runs and their length (control periods).

    Returns
    -------
    (Theta, float)
        `theta` with its base gains at c = 0.7^k times the bandwidth, for the smallest k whose
        runs all stay stable, and c.

    Raises
    ------
    LfpidError
        If the runs still diverge after `MAX_BACKOFFS` back-offs.
    """
    rng = seeds.stability_check(seed)
    refs = [random_reference(robot, rng) for _ in range(runs)]
    with bullet.client() as cid:
        plant = Plant(robot, cid)
        for k in range(MAX_BACKOFFS + 1):
            c = BACKOFF ** k
            trial = theta.with_bandwidth(c)
            if all(rollout(robot, Controller.lfpid(robot, trial), ref, steps, plant=plant).stable for ref in refs):
                return trial, c
    raise LfpidError(f"the prediction for {robot.name} stays unstable after {MAX_BACKOFFS} back-offs")
