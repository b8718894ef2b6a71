"""The search of `lfpid tune --budget` (`lfpid.budgeted`): the labeller's, warm-started at the
zero-shot prediction, and what a warm start is worth.

The search is the labeller's (`lfpid.labelling`): seeded DE over the 9-D subspace, Nelder-Mead
as its polish. Its population is seeded around the prediction: member 0 is the prediction
projected into the subspace (`project`), members 1 and 2 the default PID and Z-N, the rest drawn
around member 0 (`SPREAD` of each bound's width, clipped to the bounds). Its objective is the
RMSE over the stability check's own corner references (`stability.check_references`), the first
`SEARCH_REFERENCES` of them over `SEARCH_STEPS` periods (`SearchObjective`); joints the task holds
(`references.Task.held`, `lfpid.selection`) run the default PID in every evaluation.

Determinism. DE and Nelder-Mead draw from `seeds.tune_search(seed)`. Given an evaluation count
the search stops after it, and is the same for the same seed on any machine.

What the warm start is worth. `search_curve` runs the same search (one implementation, `_run`)
for a fixed count of evaluations from one of `STARTS` (the prediction, the default PID, or DE's
latin hypercube), without candidates or checks, and reads the best score so far at checkpoints;
`evaluations_to_reach` says when a curve first gets down to a target score.
"""
from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from scipy.optimize import differential_evolution, minimize
from scipy.stats import qmc

from . import bullet, seeds
from .controller import S_MAX, S_MIN, Controller, Theta
from .errors import LfpidError, unmasked
from .labelling import BOUNDS, MUTATION, PENALTY, RECOMBINATION, default_z, theta_from_z, tie_break, TIE_BREAK
from .metrics import rmse_floor
from .references import PAPER_TASK, Task
from .robots import Robot
from .selection import held_by_pid
from .simulation import Plant, rollout
from .stability import check_references

#: The search's references: the check's first corner references, this many, over SEARCH_STEPS periods.
SEARCH_REFERENCES, SEARCH_STEPS = 2, 1200
#: DE population; spread of the members drawn around the prediction (share of each bound's width).
POPULATION, SPREAD = 8, 0.1
#: Share of the evaluations left to Nelder-Mead after DE.
POLISH_SHARE = 0.3


def project(theta: Theta) -> np.ndarray:
    """A full theta's nearest point of the 9-D subspace: the median of each normalised gain and
    each input scale over joints (log10), and the least-squares amplitude of the textbook rule
    table (`manual_fuzzy_theta`'s biases) in its consequent biases; clipped to `BOUNDS`.

    The scales are those the controller runs: a predicted scale outside (S_MIN, S_MAX), zero or
    negative among them, is clipped there first, as `Controller.lfpid` clips it."""
    lo, hi = np.array(BOUNDS).T
    unit = theta_from_z(np.r_[default_z()[:6], 1.0, 1.0, 1.0], theta.n).c[..., 3]     # the table at amplitude 1
    b = theta.c[..., 3]
    amp = [float(np.sum(b[g] * unit[g]) / max(np.sum(unit[g] ** 2), 1e-12)) for g in range(3)]
    z = np.r_[np.log10(np.median(theta.gains, axis=1)), np.log10(np.median(np.clip(theta.s, S_MIN, S_MAX), axis=0)), amp]
    return np.clip(z, lo, hi)


class SearchObjective:
    """RMSE over the search's references, counting evaluations; a diverged run scores as in the
    labeller. The `held` joints (`selection`) run the default PID whatever theta says."""

    def __init__(self, robot: Robot, refs: list, steps: int, plant: Plant, held: tuple[int, ...] = ()):
        self.robot, self.refs, self.steps, self.plant, self.held = robot, refs, steps, plant, held
        self.evaluations = 0

    def score(self, theta: Theta) -> float:
        self.evaluations += 1
        ctl = Controller.lfpid(self.robot, held_by_pid(theta, self.held))
        total = 0.0
        for ref in self.refs:
            tr = rollout(self.robot, ctl, ref, self.steps, plant=self.plant)
            if not tr.stable:
                return PENALTY * (2.0 - tr.steps / self.steps)
            total += rmse_floor(tr.error, tr.revolute, self.steps) ** 2
        return math.sqrt(total / len(self.refs))

    def scored(self, z: np.ndarray) -> tuple[float, float]:
        """One evaluation at a point z of the subspace: its score (RMSE) and the search's objective
        (the score with the labeller's tie-break)."""
        raw = self.score(theta_from_z(z, self.robot.n_dof))
        return raw, raw * (1.0 + TIE_BREAK * tie_break(z))

    def __call__(self, z: np.ndarray) -> float:
        return self.scored(z)[1]


#: The starts `search_curve` compares: the population `budgeted_search` seeds (around the
#: prediction), the same around the default PID, and the labeller's latin hypercube over the bounds.
STARTS = ("warm at the prediction", "warm at the default PID", "DE from scratch")


class Curve(NamedTuple):
    """One search's best so far against its evaluations (`search_curve`).

    `evaluations` are the checkpoints, evaluation counts from 1 (the first evaluation is checkpoint
    1); at each, `scores` holds the lowest score (`SearchObjective.score`, RMSE in deg or mm, without
    the tie-break) among the evaluations up to it, `thetas` the theta that scored it, and `seconds`
    the wall time from the search's start to that evaluation. `spent` is the evaluations the search
    made in all (the budget, unless Nelder-Mead converged before it)."""

    start: str
    evaluations: tuple[int, ...]
    scores: tuple[float, ...]
    thetas: tuple[Theta, ...]
    seconds: tuple[float, ...]
    spent: int


class _Spent(Exception):
    """The search's evaluations are spent."""


def search_references(robot: Robot, task: Task) -> list:
    """The search's references: the stability check's first `SEARCH_REFERENCES` corner references."""
    return [ref for _, ref in check_references(robot, task=task)[:SEARCH_REFERENCES]]


def search_scores(robot: Robot, thetas: Sequence[Theta], task: Task = PAPER_TASK) -> list[float]:
    """Each theta's score on the search's references (`SearchObjective.score`): what `Curve.scores`
    holds, for controllers the search did not make (the zero-shot prediction as it is, say)."""
    with bullet.client() as cid:
        obj = SearchObjective(robot, search_references(robot, task), robot.rate.periods(SEARCH_STEPS), Plant(robot, cid))
        return [obj.score(th) for th in thetas]


def search_curve(robot: Robot, start: str, prediction: Theta | None, evaluations: int, checkpoints: Sequence[int],
                 seed: int = 0, task: Task = PAPER_TASK, zn: Theta | None = None) -> Curve:
    """The search of `budgeted_search` (the same DE settings, objective, references and polish
    share, stream `seeds.tune_search(seed)`) run for `evaluations` evaluations from `start`, its
    best so far read at `checkpoints` (`Curve`).

    The starts (`STARTS`) differ in DE's initial population only:

    - "warm at the prediction": as `budgeted_search` seeds it: member 0 the projected prediction
      (`project`), member 1 the default PID, member 2 Z-N when `zn` is given (drawn like the rest
      otherwise), the rest drawn around member 0 (`SPREAD`);
    - "warm at the default PID": the same draws around `default_z()`, member 0 the default PID;
    - "DE from scratch": the labeller's latin hypercube over `BOUNDS`, `POPULATION` members, from
      the same stream; it knows nothing of the prediction.

    The first checkpoint of a warm start is therefore its member 0's score. No candidate is scored
    beside the search and no stability check is run: every evaluation is the search's.

    :param robot: the robot
    :param start: one of `STARTS`
    :param prediction: the zero-shot theta (only "warm at the prediction" reads it)
    :param evaluations: the search's evaluations (at least 22: one DE generation after the initial population)
    :param checkpoints: increasing evaluation counts from 1 to `evaluations` at which the best so far
        is read; one past the evaluations made (Nelder-Mead converged early) reads the final best
    :param seed: the search's stream (`seeds.tune_search`)
    :param task: the task the references are drawn from
    :param zn: Z-N's theta, member 2 of "warm at the prediction" (left out when None)
    :return: the curve (`Curve`)
    """
    if start not in STARTS:
        raise LfpidError(f"unknown start {start!r}: one of {', '.join(STARTS)}")
    if _generations(evaluations) < 1:
        raise LfpidError(f"{evaluations} evaluations leave no room for a DE generation")
    marks = [int(k) for k in checkpoints]
    if not marks or marks[0] < 1 or marks[-1] > evaluations or np.any(np.diff(marks) <= 0):
        raise LfpidError(f"checkpoints must be increasing evaluation counts from 1 to {evaluations}")
    rng = seeds.tune_search(seed)
    if start == STARTS[0]:
        if prediction is None or not np.all(np.isfinite(prediction.pack())):
            raise LfpidError("a warm start at the prediction needs a finite prediction")
        centre = project(prediction)
        pinned = [centre, default_z()]
        if zn is not None and np.all(np.isfinite(zn.pack())):
            pinned.append(project(zn))
        init = _population(rng, centre, pinned)
    elif start == STARTS[1]:
        init = _population(rng, default_z(), [default_z()])
    else:
        lo, hi = np.array(BOUNDS).T
        init = qmc.scale(qmc.LatinHypercube(d=len(BOUNDS), rng=rng).random(POPULATION), lo, hi)
    trace: list = []
    with bullet.client() as cid:
        obj = SearchObjective(robot, search_references(robot, task), robot.rate.periods(SEARCH_STEPS), Plant(robot, cid))
        t0 = time.perf_counter()
        _run(obj, init, evaluations, rng, lambda line: None, trace=trace)
        spent = obj.evaluations
    lowest = []                                             # index of the best score over trace[:k + 1]
    for k, (raw, _, _) in enumerate(trace):
        lowest.append(k if not lowest or raw < trace[lowest[-1]][0] else lowest[-1])
    last = [min(m, len(trace)) - 1 for m in marks]          # the evaluation each checkpoint reads at
    at = [lowest[k] for k in last]
    return Curve(start, tuple(marks), tuple(float(trace[i][0]) for i in at),
                 tuple(theta_from_z(trace[i][1], robot.n_dof) for i in at),
                 tuple(trace[k][2] - t0 for k in last), spent)


def evaluations_to_reach(curve: Curve, target_score: float) -> int | None:
    """The first checkpoint (an evaluation count) at which `curve`'s best score is at or below
    `target_score`; None when it never is."""
    return next((k for k, s in zip(curve.evaluations, curve.scores) if s <= target_score), None)


def _generations(evaluations: int) -> int:
    """DE's generations within `evaluations` once `POLISH_SHARE` is left to Nelder-Mead (the initial
    population counts as one generation); below 1 there is no room for a search."""
    return (evaluations - int(evaluations * POLISH_SHARE)) // POPULATION - 1


def _population(rng: np.random.Generator, centre: np.ndarray, pinned: Sequence[np.ndarray]) -> np.ndarray:
    """`POPULATION` members drawn around `centre` (`SPREAD` of each bound's width, clipped to the
    bounds), the first ones replaced by the `pinned` points, in order."""
    lo, hi = np.array(BOUNDS).T
    init = np.clip(centre + rng.normal(0.0, SPREAD, (POPULATION, len(BOUNDS))) * (hi - lo), lo, hi)
    for k, z in enumerate(pinned):
        init[k] = z
    return init


def search_from(obj: SearchObjective, robot: Robot, prediction: Theta, zn: Theta, evaluations: int,
            rng: np.random.Generator, say, deadline: float | None = None) -> np.ndarray | None:
    """DE then Nelder-Mead over the subspace from the population around the prediction, within
    `evaluations` (and before the perf_counter `deadline`, when given); the best z, or None when
    the budget leaves no room for a generation."""
    if _generations(evaluations) < 1:
        say(f"no room for a search ({evaluations} evaluations)")
        return None
    centre = project(prediction)
    pinned = [centre, default_z()] + ([project(zn)] if np.all(np.isfinite(zn.pack())) else [])
    return _run(obj, _population(rng, centre, pinned), evaluations, rng, say, deadline)


def _run(obj: SearchObjective, init: np.ndarray, evaluations: int, rng: np.random.Generator, say,
         deadline: float | None = None, trace: list | None = None) -> np.ndarray:
    """The search itself, for `_search` and `search_curve`: DE from the population `init` for
    `_generations(evaluations)` generations, then Nelder-Mead from DE's best with what is left of
    `evaluations` (stopped at the perf_counter `deadline`, when given). Returns the z of the lowest
    objective; appends (score, z, perf_counter) of every evaluation, in order, to `trace` when given."""
    budget = obj.evaluations + evaluations
    best = {"z": init[0], "f": math.inf}

    def counted(z):
        if obj.evaluations >= budget or (deadline is not None and time.perf_counter() > deadline):
            raise _Spent
        raw, f = obj.scored(z)
        if f < best["f"]:
            best.update(z=np.array(z), f=f)
        if trace is not None:
            trace.append((raw, np.array(z), time.perf_counter()))
        return f

    try:
        res = differential_evolution(unmasked(counted, f"the search objective on {obj.robot.name}"), BOUNDS,
                                     maxiter=_generations(evaluations), init=init, tol=0.0,
                                     mutation=MUTATION, recombination=RECOMBINATION, rng=rng, polish=False)
        say(f"DE: {res.nfev} evaluations, best {res.fun:.3g}")
        minimize(counted, res.x, method="Nelder-Mead", bounds=BOUNDS,
                 options={"maxfev": max(1, budget - obj.evaluations), "xatol": 1e-4, "fatol": 1e-6})
    except _Spent:
        pass
    say(f"search: {evaluations} evaluations, best {best['f']:.3g}")
    return best["z"]
