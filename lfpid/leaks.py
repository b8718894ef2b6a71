"""The stability check's leak rate: how often a controller it let out diverges where it is used.

For every robot of a set (zoo robots of several kinds, the platforms), each controller under
study goes through what `lfpid tune` does with it: the task's feasibility
(`stability.task_for`, the paper's task), then the stability check
(`stability.checked_prediction`). A controller let out then runs on `fresh` references drawn as
`lfpid evaluate --seed s` draws them (s = 0 .. fresh - 1), which the check never ran. A run that
diverges there is a leak; one that stays bounded but does not follow its reference
(`stability.not_tracked`) is counted apart.

The controllers are the default PID, the predictions given (a meta-network's zero-shot
prediction), and probes: points of the labeller's subspace drawn at random
(`seeds.leak_probe`), which land anywhere from sluggish to far beyond the stability boundary, so
that the check meets controllers at its edge as a regression of labels produces them.
"""
from __future__ import annotations

import math
import os
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

from . import bullet, seeds
from .cache import code_key, content_key
from .controller import Controller, Theta
from .errors import LfpidError
from .feasibility import Infeasible
from .parallel import Unit, resume
from .references import random_reference
from .robots import load_robot, resolve_urdf
from .simulation import Plant, rollout

#: The outcomes of a controller on a robot.
LET_OUT, REFUSED, INFEASIBLE = "let out", "refused", "infeasible"


class LeakRow(NamedTuple):
    """One controller on one robot: what the check said, and what its fresh runs did."""

    robot: str
    kind: str
    n_dof: int
    controller: str
    outcome: str                #: LET_OUT, REFUSED or INFEASIBLE
    why: str | None             #: the refusal's line
    backoff: float | None
    runs: int                   #: fresh runs (0 unless let out)
    diverged: int
    untracked: int              #: bounded runs that did not follow their reference
    failures: list[str]         #: why each diverged run failed
    check_seconds: float


def probes(n_dof: int, count: int, robot: str) -> dict[str, Theta]:
    """`count` random points of the labeller's subspace, uniform in its bounds, as thetas."""
    from .labelling import BOUNDS, theta_from_z  # scipy.optimize (labelling): only the probes need it
    lo, hi = np.array(BOUNDS).T
    rng = seeds.leak_probe(robot)
    return {f"probe {k + 1}": theta_from_z(rng.uniform(lo, hi), n_dof) for k in range(count)}


def robot_leaks(urdf: str, kind: str, predictions: dict[str, list[float]], probe_count: int, fresh: int,
                steps: int) -> list[dict]:
    """Every controller on one robot (the default PID, `predictions` by name, `probe_count`
    probes) through the feasibility test and the check, then on `fresh` references of `steps`
    control periods when let out. Rows as dicts (`LeakRow`)."""
    # late-bound: tests/test_leaks.py swaps stability.checked_prediction
    from .stability import Refused, checked_prediction, not_tracked, task_for
    robot = load_robot(urdf)
    thetas = {"default PID": Theta.default(robot.n_dof),
              **{name: Theta.unpack(np.array(th), robot.n_dof) for name, th in predictions.items()},
              **probes(robot.n_dof, probe_count, robot.name)}
    refs = [random_reference(robot, seeds.evaluation(s)) for s in range(fresh)]
    rows = []
    try:
        task_for(robot)
        infeasible = None
    except Infeasible as exc:
        infeasible = str(exc)
    with bullet.client() as cid:
        plant = Plant(robot, cid)
        for name, theta in thetas.items():
            base = dict(robot=robot.name, kind=kind, n_dof=robot.n_dof, controller=name)
            if infeasible is not None:
                rows.append(LeakRow(**base, outcome=INFEASIBLE, why=infeasible, backoff=None, runs=0, diverged=0,
                                    untracked=0, failures=[], check_seconds=0.0))
                continue
            t0 = time.perf_counter()
            try:
                checked, c = checked_prediction(robot, theta)
            except Refused as refusal:
                rows.append(LeakRow(**base, outcome=REFUSED, why=str(refusal), backoff=None, runs=0, diverged=0,
                                    untracked=0, failures=[], check_seconds=time.perf_counter() - t0))
                continue
            seconds = time.perf_counter() - t0
            ctl = Controller.lfpid(robot, checked)
            failures, untracked = [], 0
            for s, ref in enumerate(refs):
                trace = rollout(robot, ctl, ref, steps, plant=plant)
                if not trace.stable:
                    failures.append(f"seed {s}: {trace.failure.text()}")
                elif not_tracked(robot, trace, ref) is not None:
                    untracked += 1
            rows.append(LeakRow(**base, outcome=LET_OUT, why=None, backoff=c, runs=len(refs), diverged=len(failures),
                                untracked=untracked, failures=failures, check_seconds=seconds))
    return [r._asdict() for r in rows]


def study(robots: list[tuple[str, str]], predictors: dict, out: str | os.PathLike, probe_count: int, fresh: int,
          steps: int, workers: int = 1, scheduler: str | None = None, progress: bool = True) -> list[LeakRow]:
    """`robot_leaks` for every (urdf, kind) of `robots`, in parallel, each robot's rows written to
    out/leaks/<robot>.json as they finish; a robot whose rows exist with the same key is not
    redone. `predictors` maps a name to a function from a `Robot` to its predicted Theta."""
    units = []
    for urdf, kind in robots:
        robot = load_robot(urdf)
        task = {"urdf": urdf, "kind": kind, "probe_count": probe_count, "fresh": fresh, "steps": steps,
                "predictions": {n: p(robot).pack().tolist() for n, p in predictors.items()}}
        key = content_key(Path(resolve_urdf(urdf)[1]).read_bytes(), task["predictions"],
                          (kind, probe_count, fresh, steps), code_key("leaks"))
        units.append(Unit(Path(out) / "leaks" / f"{robot.name}.json", key, task))
    records = resume(units, _leak_record, workers, scheduler, progress, desc="leaks")
    return [LeakRow(**r) for rec in records for r in rec["rows"]]


def _leak_record(**task) -> dict:
    return {"rows": robot_leaks(**task)}


class LeakRate(NamedTuple):
    """The leak rate of one class of robots: controllers let out, refused, infeasible; fresh runs,
    diverged runs, their share and its exact (Clopper-Pearson) 95 % upper bound; bounded runs that
    did not track."""

    kind: str
    robots: int
    let_out: int
    refused: int
    infeasible: int
    runs: int
    diverged: int
    rate: float
    rate_upper95: float
    untracked: int


def leak_rates(rows: list[LeakRow]) -> list[LeakRate]:
    """`LeakRate` per kind of robot, in their first-seen order, then over all of them ("all")."""
    from scipy.stats import binomtest  # scipy.stats: only the summary needs it
    if not rows:
        raise LfpidError("no leak rows to summarise")
    kinds = list(dict.fromkeys(r.kind for r in rows))

    def rate(kind: str, sel: list[LeakRow]) -> LeakRate:
        runs, diverged = sum(r.runs for r in sel), sum(r.diverged for r in sel)
        upper = binomtest(diverged, runs).proportion_ci(method="exact").high if runs else math.nan
        return LeakRate(kind, len({r.robot for r in sel}), sum(r.outcome == LET_OUT for r in sel),
                        sum(r.outcome == REFUSED for r in sel), sum(r.outcome == INFEASIBLE for r in sel), runs,
                        diverged, diverged / runs if runs else math.nan, float(upper), sum(r.untracked for r in sel))

    return [rate(k, [r for r in rows if r.kind == k]) for k in kinds] + [rate("all", rows)]
