"""`lfpid tune --budget SECONDS`: the labeller's search, warm-started at the zero-shot prediction,
within the seconds a user gives, and never worse than the default PID.

The search is the labeller's (`lfpid.labelling`): seeded DE over the 9-D subspace, Nelder-Mead
as its polish. Its population is seeded around the prediction: member 0 is the prediction
projected into the subspace (`project`), members 1 and 2 the default PID and Z-N, the rest drawn
around member 0 (`SPREAD` of each bound's width, clipped to the bounds). Its objective is the
RMSE over the stability check's own corner references (`stability.check_references`), so the
search optimises what the check then judges.

The candidates are the prediction as it is (its full per-joint theta), the default PID, Z-N and
the search's best. Each is scored on the same references, then, best first, passed through the
stability check on the task (backed off by at most `SEARCH_BACKOFFS` levels, the default PID by as
many as the check allows, and re-scored then) until the next one's score cannot beat the best
that passed; that one is the answer. Since the default PID is a candidate, the answer scores no
worse than it on those references whenever the default PID passes the check. Once the seconds
are spent, only the default PID is still checked, and only while nothing has passed.

Determinism. DE and Nelder-Mead draw from `seeds.tune_search(seed)`. Given an evaluation count
(`evaluations`) the search stops after it, and is the same for the same seed on any machine.
Given seconds, `budget_evaluations` turns them into a count once, from the measured cost of
scoring the candidates, and the clock stops the search too where evaluations cost more than
that: a time budget is only as repeatable as the machine's speed.
"""
from __future__ import annotations

import math
import sys
import time
from typing import NamedTuple

import numpy as np
from scipy.optimize import differential_evolution, minimize

from . import bullet, seeds
from .controller import Controller, Theta
from .errors import LfpidError
from .labelling import BOUNDS, MUTATION, PENALTY, RECOMBINATION, default_z, theta_from_z, tie_break, TIE_BREAK
from .metrics import rmse_floor
from .references import PAPER_TASK, Task
from .robots import Robot
from .simulation import Plant, rollout

#: The search's references: the check's first corner references, this many, over SEARCH_STEPS periods.
SEARCH_REFERENCES, SEARCH_STEPS = 2, 1200
#: DE population; spread of the members drawn around the prediction (share of each bound's width).
POPULATION, SPREAD = 8, 0.1
#: Share of the evaluations left to Nelder-Mead after DE.
POLISH_SHARE = 0.3
#: Full stability checks (each back-off level is one) the seconds budget sets aside for the end.
CHECKS_SET_ASIDE = 3
#: The most back-offs a searched candidate may need: one that needs more has lost its advantage,
#: and each level costs a whole check.
SEARCH_BACKOFFS = 2


class Candidate(NamedTuple):
    """One controller the search tried: its name, theta, and score (RMSE on the search's references, deg or mm)."""

    name: str
    theta: Theta
    score: float


class Tuned(NamedTuple):
    """What `budgeted_search` returns: the chosen candidate's name, its checked theta, its back-off,
    its score after the check, every candidate's score before it, the evaluations the search spent,
    and the seconds it took."""

    name: str
    theta: Theta
    backoff: float
    score: float
    candidates: dict[str, float]
    evaluations: int
    seconds: float


def project(theta: Theta) -> np.ndarray:
    """A full theta's nearest point of the 9-D subspace: the median of each normalised gain and
    each input scale over joints (log10), and the least-squares amplitude of the textbook rule
    table (`manual_fuzzy_theta`'s biases) in its consequent biases; clipped to `BOUNDS`."""
    lo, hi = np.array(BOUNDS).T
    unit = theta_from_z(np.r_[default_z()[:6], 1.0, 1.0, 1.0], theta.n).c[..., 3]     # the table at amplitude 1
    b = theta.c[..., 3]
    amp = [float(np.sum(b[g] * unit[g]) / max(np.sum(unit[g] ** 2), 1e-12)) for g in range(3)]
    z = np.r_[np.log10(np.median(theta.gains, axis=1)), np.log10(np.median(theta.s, axis=0)), amp]
    return np.clip(z, lo, hi)


class SearchObjective:
    """RMSE over the search's references, counting evaluations; a diverged run scores as in the labeller."""

    def __init__(self, robot: Robot, refs: list, steps: int, plant: Plant):
        self.robot, self.refs, self.steps, self.plant = robot, refs, steps, plant
        self.evaluations = 0

    def score(self, theta: Theta) -> float:
        self.evaluations += 1
        ctl = Controller.lfpid(self.robot, theta)
        total = 0.0
        for ref in self.refs:
            tr = rollout(self.robot, ctl, ref, self.steps, plant=self.plant)
            if not tr.stable:
                return PENALTY * (2.0 - tr.steps / self.steps)
            total += rmse_floor(tr.error, tr.revolute, self.steps) ** 2
        return math.sqrt(total / len(self.refs))

    def __call__(self, z: np.ndarray) -> float:
        return self.score(theta_from_z(z, self.robot.n_dof)) * (1.0 + TIE_BREAK * tie_break(z))


class _Spent(Exception):
    """The search's evaluations are spent."""


def budget_evaluations(seconds_left: float, seconds_per_evaluation: float, check_seconds: float) -> int:
    """The evaluations that fit in `seconds_left` once the final checks (`check_seconds`) are set aside."""
    return max(0, int((seconds_left - check_seconds) / max(seconds_per_evaluation, 1e-9)))


def budgeted_search(robot: Robot, prediction: Theta, seconds: float | None = None, evaluations: int | None = None,
                    seed: int = 0, task: Task = PAPER_TASK, zn: Theta | None = None,
                    progress: bool = False) -> Tuned:
    """Tune `robot` from `prediction` within `seconds` of wall time, or exactly `evaluations`
    search evaluations (one of them), as the module docstring says.

    :param robot: the robot
    :param prediction: the zero-shot theta the search starts from
    :param seconds: the wall-time budget, the candidates and the final checks included
    :param evaluations: the search's evaluations instead (deterministic for a seed)
    :param seed: the search's stream (`seeds.tune_search`)
    :param task: the task the references and the check are drawn from
    :param zn: Z-N's theta (computed here when None, within the budget)
    :param progress: a line per stage on stderr
    :return: the chosen candidate (`Tuned`)
    :raises Refused: when no candidate passes the check
    """
    from .stability import CHECK_STEPS, MAX_BACKOFFS, Refused, check_references, check_runs, checked_prediction
    if (seconds is None) == (evaluations is None):
        raise LfpidError("give the search a budget in seconds or in evaluations, not both")
    if seconds is not None and not seconds > 0:
        raise LfpidError(f"--budget must be a positive number of seconds, not {seconds}")
    t0 = time.perf_counter()

    def say(line: str) -> None:
        if progress:
            print(f"lfpid tune: {time.perf_counter() - t0:5.1f} s  {line}", file=sys.stderr, flush=True)

    if zn is None:
        from .baselines import ziegler_nichols
        with np.errstate(divide="ignore", invalid="ignore"):
            zn = Theta.of_pid(robot, ziegler_nichols(robot, seed=seed).gains)
        say("Z-N experiment done")
    refs = [ref for _, ref in check_references(robot, task=task)[:SEARCH_REFERENCES]]
    rng = seeds.tune_search(seed)
    with bullet.client() as cid:
        obj = SearchObjective(robot, refs, SEARCH_STEPS, Plant(robot, cid))
        t1 = time.perf_counter()
        starts = {"zero-shot": prediction, "default PID": Theta.default(robot.n_dof), "Z-N": zn}
        scored = [Candidate(name, th, obj.score(th) if np.all(np.isfinite(th.pack())) else math.inf)
                  for name, th in starts.items()]
        per_eval = (time.perf_counter() - t1) / len(scored)
        say("candidates scored: " + ", ".join(f"{c.name} {c.score:.3g}" for c in scored))
        deadline = None
        if evaluations is None:
            check = CHECKS_SET_ASIDE * check_runs() * CHECK_STEPS / (SEARCH_REFERENCES * SEARCH_STEPS) * per_eval
            evaluations = budget_evaluations(seconds - (time.perf_counter() - t0), per_eval, check)
            # runs that diverged early made the candidates cheap: the clock also stops the search
            deadline = t0 + seconds - check
        best = _search(obj, robot, prediction, zn, evaluations, rng, say, deadline)
        if best is not None:
            scored.append(Candidate("search", theta_from_z(best, robot.n_dof), obj.score(theta_from_z(best, robot.n_dof))))
        spent = obj.evaluations
        chosen, refusals = None, []
        for cand in sorted(scored, key=lambda c: c.score):
            if not math.isfinite(cand.score) or cand.score >= PENALTY or (chosen and cand.score >= chosen.score):
                break           # nothing after it can beat what passed (a back-off only slows the loop)
            late = seconds is not None and time.perf_counter() - t0 > seconds
            if late and chosen is not None:
                break           # out of time with an answer in hand
            if late and cand.name != "default PID" and any(k.name == "default PID" for k in scored):
                continue        # out of time: only the default PID, the guarantee, is still checked
            try:
                theta, c = checked_prediction(robot, cand.theta, task=task,
                                              backoffs=MAX_BACKOFFS if cand.name == "default PID" else SEARCH_BACKOFFS)
            except Refused as refusal:
                refusals.append(f"{cand.name}: {refusal}")
                continue
            score = cand.score if c == 1.0 else obj.score(theta)
            say(f"{cand.name} passes the check (back-off {c:.3g}, score {score:.3g})")
            if chosen is None or score < chosen.score:
                chosen = Tuned(cand.name, theta, c, score, {k.name: k.score for k in scored}, spent, 0.0)
    if chosen is None:
        raise Refused(f"no stable controller for {robot.name}: no candidate of the search passes the check "
                      f"({refusals[0] if refusals else 'every candidate diverged'})")
    return chosen._replace(seconds=time.perf_counter() - t0)


def _search(obj: SearchObjective, robot: Robot, prediction: Theta, zn: Theta, evaluations: int,
            rng: np.random.Generator, say, deadline: float | None = None) -> np.ndarray | None:
    """DE then Nelder-Mead over the subspace from the population around the prediction, within
    `evaluations` (and before the perf_counter `deadline`, when given); the best z, or None when
    the budget leaves no room for a generation."""
    lo, hi = np.array(BOUNDS).T
    polish = int(evaluations * POLISH_SHARE)
    generations = (evaluations - polish) // POPULATION - 1
    if generations < 1:
        say(f"no room for a search ({evaluations} evaluations)")
        return None
    centre = project(prediction)
    init = np.clip(centre + rng.normal(0.0, SPREAD, (POPULATION, len(BOUNDS))) * (hi - lo), lo, hi)
    init[0], init[1] = centre, default_z()
    if np.all(np.isfinite(zn.pack())):
        init[2] = project(zn)
    budget = obj.evaluations + evaluations
    best = {"z": centre, "f": math.inf}

    def counted(z):
        if obj.evaluations >= budget or (deadline is not None and time.perf_counter() > deadline):
            raise _Spent
        f = obj(z)
        if f < best["f"]:
            best.update(z=np.array(z), f=f)
        return f

    try:
        res = differential_evolution(counted, BOUNDS, maxiter=generations, init=init, tol=0.0, mutation=MUTATION,
                                     recombination=RECOMBINATION, rng=rng, polish=False)
        say(f"DE: {res.nfev} evaluations, best {res.fun:.3g}")
        minimize(counted, res.x, method="Nelder-Mead", bounds=BOUNDS,
                 options={"maxfev": max(1, budget - obj.evaluations), "xatol": 1e-4, "fatol": 1e-6})
    except _Spent:
        pass
    say(f"search: {evaluations} evaluations, best {best['f']:.3g}")
    return best["z"]
