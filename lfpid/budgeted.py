"""`lfpid tune --budget SECONDS`: the search of `lfpid.tuning` within the seconds a user gives,
its candidates judged and checked, never worse than the zero-shot prediction or the default PID.

The candidates are the prediction as it is (its full per-joint theta), the default PID, Z-N and
the search's best. The zero-shot prediction and the default PID (`GUARANTEES`) go through the
stability check first, as `lfpid tune` without a budget would put them (every back-off it
allows), and are judged on the check's own references, all of them and as long as its runs (the
search's two short ones would rank a candidate that fits them above one that tracks better
elsewhere). The search then spends what is left of the seconds; Z-N and its best are judged as
they are, and, best first, checked (at most `SEARCH_BACKOFFS` back-offs) while judged better than
the best that passed. The answer is the best judged of those that passed: never worse,
on the check's references, than the zero-shot prediction or the default PID, whichever passes.

The seconds run from the caller's start (`started`: the command's), so that loading the robot
and scaling its task are spent from them. Given seconds, `budget_evaluations` turns what is left
into an evaluation count once, from the measured cost of scoring the candidates, with the final
checks set aside, and the clock stops the search too where evaluations cost more than that: a
time budget is only as repeatable as the machine's speed. Given an evaluation count instead, the
answer is the same for the same seed on any machine.
"""
from __future__ import annotations

import math
import sys
import time
from typing import NamedTuple

import numpy as np

from . import bullet, seeds
from .baselines import ziegler_nichols
from .controller import Theta
from .errors import LfpidError
from .labelling import PENALTY, theta_from_z
from .references import PAPER_TASK, Task
from .robots import Robot
from .selection import held_by_pid
from .settings import BOOK, Setting
from .simulation import Plant
from .stability import CHECK_STEPS, MAX_BACKOFFS, Refused, check_references, check_runs, checked_prediction
from .tuning import SEARCH_REFERENCES, SEARCH_STEPS, SearchObjective, search_references, search_from

#: Full stability checks (each back-off level is one) the seconds budget sets aside for the end.
CHECKS_SET_ASIDE = 3
#: The candidates a search starts from, checked before it: it never hands out worse than them.
GUARANTEES = ("zero-shot", "default PID")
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
    its score after the check, the score of every candidate judged (both RMSE on the check's
    references; a guarantee's after its check), the evaluations the search spent, and the seconds
    it took."""

    name: str
    theta: Theta
    backoff: float
    score: float
    candidates: dict[str, float]
    evaluations: int
    seconds: float


def budget_evaluations(seconds_left: float, seconds_per_evaluation: float, check_seconds: float) -> int:
    """The evaluations that fit in `seconds_left` once the final checks (`check_seconds`) are set aside."""
    return max(0, int((seconds_left - check_seconds) / max(seconds_per_evaluation, 1e-9)))


def budgeted_search(robot: Robot, prediction: Theta, seconds: float | None = None, evaluations: int | None = None,
                    seed: int = 0, task: Task = PAPER_TASK, zn: Theta | None = None,
                    progress: bool = False, started: float | None = None, setting: Setting = BOOK) -> Tuned:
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
    :param started: the `time.perf_counter()` the budget runs from (the command's start, so that
        what ran before the search, the robot's loading and the task's scaling, is spent from it);
        now when None
    :param setting: the loop's regime in the check's runs (its latency, its encoders); the search
        scores candidates in the book's
    :return: the chosen candidate (`Tuned`; its seconds from `started`)
    :raises Refused: when no candidate passes the check
    """
    if (seconds is None) == (evaluations is None):
        raise LfpidError("give the search a budget in seconds or in evaluations, not both")
    if seconds is not None and not seconds > 0:
        raise LfpidError(f"--budget must be a positive number of seconds, not {seconds}")
    t0 = time.perf_counter() if started is None else started

    def say(line: str) -> None:
        if progress:
            print(f"lfpid tune: {time.perf_counter() - t0:5.1f} s  {line}", file=sys.stderr, flush=True)

    if zn is None:
        with np.errstate(divide="ignore", invalid="ignore"):
            zn = Theta.of_pid(robot, ziegler_nichols(robot, seed=seed).gains)
        say("Z-N experiment done")
    refs = search_references(robot, task)
    rng = seeds.tune_search(seed)
    with bullet.client() as cid:
        plant = Plant(robot, cid)
        obj = SearchObjective(robot, refs, robot.rate.periods(SEARCH_STEPS), plant, task.held)
        # the choice is judged on the check's own references, as long as its runs: the search's two
        # short ones rank a candidate that fits them above one that tracks better elsewhere
        judge = SearchObjective(robot, [ref for _, ref in check_references(robot, task=task)], robot.rate.periods(CHECK_STEPS),
                                plant, task.held)
        starts = {name: held_by_pid(th, task.held) for name, th in
                  (("zero-shot", prediction), ("default PID", Theta.default(robot.n_dof)), ("Z-N", zn))}
        choice = _Choice(robot, task, judge, say, setting)
        for name in GUARANTEES:             # what the search must not do worse than, checked as tune does
            choice.consider(name, starts[name], MAX_BACKOFFS)
        t1 = time.perf_counter()
        scored = [Candidate(name, th, obj.score(th) if np.all(np.isfinite(th.pack())) else math.inf)
                  for name, th in starts.items()]
        per_eval = (time.perf_counter() - t1) / len(scored)
        say("candidates scored: " + ", ".join(f"{c.name} {c.score:.3g}" for c in scored))
        deadline = None
        if evaluations is None:
            passes = CHECKS_SET_ASIDE + 2               # the final checks, and judging Z-N and the search's best
            check = passes * check_runs() * CHECK_STEPS / (SEARCH_REFERENCES * SEARCH_STEPS) * per_eval
            evaluations = budget_evaluations(seconds - (time.perf_counter() - t0), per_eval, check)
            # runs that diverged early made the candidates cheap: the clock also stops the search
            deadline = t0 + seconds - check
        best = search_from(obj, robot, prediction, zn, evaluations, rng, say, deadline)
        others = [c for c in scored if c.name not in GUARANTEES]
        if best is not None:
            found = held_by_pid(theta_from_z(best, robot.n_dof), task.held)
            others.append(Candidate("search", found, obj.score(found)))
        spent = obj.evaluations
        judged = sorted((c._replace(score=choice.judge_score(c.name, c.theta)) for c in others
                         if math.isfinite(c.score)), key=lambda c: c.score)
        for cand in judged:
            if cand.score >= PENALTY or (choice.best is not None and cand.score >= choice.best.score):
                break           # nothing after it can beat what passed (a back-off only slows the loop)
            if seconds is not None and time.perf_counter() - t0 > seconds and choice.best is not None:
                break           # out of time with an answer in hand
            choice.consider(cand.name, cand.theta, SEARCH_BACKOFFS)
    return choice.answer(spent, time.perf_counter() - t0)


class _Choice:
    """The best candidate of a search that passed the check, judged on the check's references
    (`judge`), and every candidate's judged score."""

    def __init__(self, robot: Robot, task: Task, judge: SearchObjective, say, setting: Setting):
        self.robot, self.task, self.judge, self.say, self.setting = robot, task, judge, say, setting
        self.best: Tuned | None = None
        self.judged: dict[str, float] = {}
        self.refusals: list[str] = []

    def judge_score(self, name: str, theta: Theta) -> float:
        """`theta` judged as it is, before any check, and recorded under `name`."""
        self.judged[name] = self.judge.score(theta)
        return self.judged[name]

    def consider(self, name: str, theta: Theta, backoffs: int) -> None:
        """Check a candidate (at most `backoffs` back-offs) and keep it when it passes, judged the best."""
        try:
            checked, c = checked_prediction(self.robot, theta, task=self.task, backoffs=backoffs, setting=self.setting)
        except Refused as refusal:
            self.refusals.append(f"{name}: {refusal}")
            return
        # passed unchanged and judged before: the same runs again would give the same score
        score = self.judged[name] = (self.judged[name] if c == 1.0 and name in self.judged
                                     else self.judge.score(checked))
        self.say(f"{name} passes the check (back-off {c:.3g}, judged {score:.3g})")
        if self.best is None or score < self.best.score:
            self.best = Tuned(name, checked, c, score, {}, 0, 0.0)

    def answer(self, evaluations: int, seconds: float) -> Tuned:
        if self.best is None:
            raise Refused(f"no stable controller for {self.robot.name}: no candidate of the search passes the "
                          f"check ({self.refusals[0] if self.refusals else 'every candidate diverged'})")
        return self.best._replace(candidates=dict(self.judged), evaluations=evaluations, seconds=seconds)
