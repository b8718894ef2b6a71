"""Zero-shot transfer beyond the three platforms: every controller of the book on robots no
training saw, on the same fresh references.

For each robot (a test-zoo robot of `lfpid.zoo`, or a platform) these controllers run:

- **Meta-LF-PID**: the meta-network's zero-shot prediction, checked (`stability.checked_prediction`),
  and, under other names, the predictions of other meta-networks (chapter 11's "Meta-LF-PID
  (widened)", trained with `widening.training_set` too);
- **default PID**, **manual fuzzy-PID**, **Z-N** (`baselines.ziegler_nichols`): the baselines,
  commissioned as a careful engineer would bring them up on a new robot, by the same check and
  bandwidth back-off (on Kuka and Laikago they pass it unchanged; on Franka the hand-set gains do
  not track the fingers and are refused);
- **DE**: the labelling optimiser (`labelling.label_variant`) tuned on that robot, checked too.

Each runs on `references` fresh references of Sec 3.4 from the robot's own stream
(`seeds.transfer_reference`), which neither the check nor any training uses. A controller the
check refuses counts as failed on every reference; a run that diverges counts as failed. A
controller's MAE on a robot is the mean over its references, and exists only when every run
stayed stable: a failure is never averaged away.

The training that covers real robots is `lfpid.widening`'s. The model `lfpid tune` ships is
chosen between the networks (`choose`) on the rows of a validation zoo.
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import asdict
from pathlib import Path
from typing import NamedTuple

import numpy as np

from . import bullet, seeds
from .acceptance import accept
from .baselines import ziegler_nichols
from .cache import code_key, content_key
from .profile import Budget
from .controller import Controller, Theta, manual_fuzzy_theta
from .errors import LfpidError
from .feasibility import Infeasible
from .parallel import Unit, resume
from .references import random_reference
from .robots import load_robot, resolve_urdf
from .simulation import Plant, rollout
from .stability import checked_or_refused, task_for
from .transferrow import AcceptanceFigures, ControllerRun, RobotRow, Tuning

#: The baselines, and every row's controllers after the predictions.
BASELINES = ("default PID", "manual fuzzy-PID", "Z-N")
#: The tuned controllers: what `lfpid tune` writes, and the per-robot optimum it is measured against.
TUNED, OPTIMUM = "Meta-LF-PID", "DE"
CONTROLLERS = (TUNED, *BASELINES, OPTIMUM)
#: The mix of chapter 11's zoos (test, training, validation), robot k of kind ZOO_KINDS[k mod 10]
#: (`zoo.generate`): industrial-size arms and legged bodies, hobby-servo arms, hands of many light
#: joints, and one long chain in ten.
ZOO_KINDS = ("arm", "legged", "servo", "hand", "arm", "legged", "chain", "hand", "servo", "arm")
#: The issue's goal for zero-shot: within this factor of DE's MAE on at least GOAL_SHARE of the test zoo.
GOAL_RATIO, GOAL_SHARE = 2.0, 0.9


def commissioned(robot, theta: Theta) -> dict:
    """`theta` through the stability check: {"theta": Theta or None, "backoff": c or None,
    "refused": the refusal's line or None}. Parameters that make no controller at all (NaN or
    infinite values, as Z-N gives when its experiment finds no oscillation period) are refused
    too, with the reason."""
    try:
        checked, c, why = checked_or_refused(robot, theta)
    except LfpidError as exc:
        return {"theta": None, "backoff": None, "refused": f"no controller for {robot.name}: {exc}"}
    return {"theta": checked, "backoff": c, "refused": why}


def controller_thetas(robot, predictions: dict[str, Theta], budget: Budget, seed: int,
                      baselines: bool = True) -> tuple[dict[str, Theta], Tuning | None]:
    """Every controller's parameters before the check: `predictions`, the baselines and DE, and
    what tuning them cost (`Tuning`); without `baselines`, the predictions and the default PID
    alone (the validation zoo's yardstick), at no cost (None)."""
    if not baselines:
        return {**predictions, "default PID": Theta.default(robot.n_dof)}, None
    from .labelling import label_variant  # scipy.optimize: only the baselines' DE label needs it
    zn = ziegler_nichols(robot, seed=seed)
    de = label_variant(robot.name, robot.urdf, budget, seed)
    with np.errstate(divide="ignore", invalid="ignore"):    # a zero or infinite Z-N gain: refused by the check
        zn_theta = Theta.of_pid(robot, zn.gains)
    thetas = {**predictions, "default PID": Theta.default(robot.n_dof),
              "manual fuzzy-PID": manual_fuzzy_theta(robot.n_dof), "Z-N": zn_theta,
              "DE": Theta.unpack(np.array(de["theta"]), robot.n_dof)}
    return thetas, Tuning(zn.rule, de["rmse"], de["rmse_unit"], de["evals"])


def robot_row(urdf: str, predictions: dict[str, list[float]], budget: Budget, seed: int, references: int,
              steps: int, baselines: bool = True) -> RobotRow:
    """Every controller on one robot (the `predictions`, flat thetas by name, then `BASELINES` and
    DE, or the default PID alone without `baselines`), on the same `references` fresh references
    of `steps` control periods.

    Returns
    -------
    RobotRow
        The robot (name, DOF, URDF, mass, `infeasible_because`, the largest friction and damping
        over its joints from the URDF, the joints without a URDF effort limit), the tuning's cost
        (`controller_thetas`), the row's wall seconds, and per controller a `ControllerRun`: the
        check's back-off, refusal and wall time, the runs, those that diverged after passing the
        check and why each failed, the MAE per reference (None where it failed) and its mean
        (None unless every run stayed stable).
    """
    t0 = time.perf_counter()
    robot = load_robot(urdf)
    given = {name: Theta.unpack(np.array(theta), robot.n_dof) for name, theta in predictions.items()}
    thetas, tuning = controller_thetas(robot, given, budget, seed, baselines)
    rng = seeds.transfer_reference(seed, robot.name)
    refs = [random_reference(robot, rng) for _ in range(references)]
    out = {}
    with bullet.client() as cid:
        plant = Plant(robot, cid)           # one simulator for every run of this robot
        for name, theta in thetas.items():
            t1 = time.perf_counter()
            c = commissioned(robot, theta)
            check_seconds = time.perf_counter() - t1
            traces = [] if c["theta"] is None else [rollout(robot, Controller.lfpid(robot, c["theta"]), ref, steps,
                                                            plant=plant) for ref in refs]
            maes = [float(tr.metrics().mae_deg) if tr.stable else None for tr in traces] or [None] * len(refs)
            failures = [tr.failure.text() for tr in traces if not tr.stable]
            ok = all(m is not None for m in maes)
            judged = None if c["theta"] is None else acceptance_figures(robot, c["theta"])
            out[name] = ControllerRun(c["backoff"], c["refused"], check_seconds, len(refs), len(failures), failures,
                                      maes, float(np.mean(maes)) if ok else None, judged)
    urdf_damping = [j.damping_urdf for j in robot.joints]
    return RobotRow(robot.name, robot.n_dof, robot.urdf, robot.features["m_total"], infeasible_because(robot),
                    float(np.max(robot.friction)), float(np.max(urdf_damping)),
                    sum(not j.effort_from_urdf for j in robot.joints), tuning, time.perf_counter() - t0, out)


def acceptance_figures(robot, theta: Theta) -> AcceptanceFigures:
    """The engineer's acceptance test (`acceptance.accept`, its default criteria) of a checked
    controller, in the figures a row keeps (`AcceptanceFigures`)."""
    test = accept(robot, Controller.lfpid(robot, theta))
    over = max(s.overshoot_pct for s in test.steps)
    return AcceptanceFigures(test.accepted, max(p.loop.spectral_radius for p in test.poses),
                             min(p.loop.damping for p in test.poses), min(p.loop.phase_margin_deg for p in test.poses),
                             over if np.isfinite(over) else None, float(np.max(test.hold.clamped)),
                             test.failures[0] if test.failures else None)


def infeasible_because(robot) -> str | None:
    """Why the robot's effort or velocity limits cannot do the paper's task (`stability.task_for`),
    or None: on such a robot no controller can track, and its row says so rather than rank them."""
    try:
        task_for(robot)
    except Infeasible as exc:
        return str(exc)
    return None


def row_key(urdf: str, predictions: dict[str, list[float]], budget: Budget, seed: int, references: int,
            steps: int, baselines: bool = True) -> str:
    """Content key of a robot's row: its URDF (a base-robot name or a path), the predictions, the
    sizes, the seed and the code."""
    return content_key(Path(resolve_urdf(urdf)[1]).read_bytes(), predictions,
                       (asdict(budget), seed, references, steps, baselines), code_key("transfer"))


def study(urdfs: list[str], predictors: dict, out: str | os.PathLike, budget: Budget, seed: int, references: int,
          steps: int, workers: int = 1, scheduler: str | None = None, progress: bool = True,
          baselines: bool = True) -> list[RobotRow]:
    """`robot_row` (with or without its `baselines`) for every URDF of `urdfs`, in parallel, each
    row written to out/rows/<robot>.json (`RobotRow.as_record`) as it finishes (atomically); a row
    stored whole, with the same key (`row_key`) and a row's fields (`RobotRow.from_record`), is
    not redone, so an interrupted study resumes. `predictors` maps a controller's name to a function
    from a `Robot` to its predicted Theta. Returns the rows in the order of `urdfs`, each read back
    as stored, whether computed now or before."""
    units = []
    for urdf in urdfs:
        robot = load_robot(urdf)
        predictions = {name: predict(robot).pack().tolist() for name, predict in predictors.items()}
        # the spec as given: a platform keeps its name ("kuka", not its URDF's "model")
        task = {"urdf": urdf, "predictions": predictions, "budget": budget, "seed": seed,
                "references": references, "steps": steps, "baselines": baselines}
        units.append(Unit(Path(out) / "rows" / f"{robot.name}.json", row_key(**task), task))
    return resume(units, _row_record, workers, scheduler, progress, desc="transfer", read=RobotRow.from_record)


def _row_record(**task) -> dict:
    """`robot_row` as the record `resume` stores (at module level: a worker receives it by name)."""
    return robot_row(**task).as_record()


# ---- what the rows say -------------------------------------------------------------------------
def failed(entry: ControllerRun) -> bool:
    """A controller failed on a robot: refused by the check, or a run diverged."""
    return entry.mae_deg_mean is None


def controller_names(rows: list[RobotRow]) -> list[str]:
    """The controllers of the rows, in their order (the predictions, `BASELINES`, DE)."""
    return list(rows[0].controllers) if rows else list(CONTROLLERS)


def stability_rates(rows: list[RobotRow]) -> dict[str, dict]:
    """Per controller: robots it was stable on (every run), refusals, diverged runs, and the share
    of runs that stayed stable (a refused controller's runs all count as failed)."""
    rates = {}
    for name in controller_names(rows):
        entries = [r.controllers[name] for r in rows]
        runs = sum(e.runs for e in entries)
        stable_runs = sum(sum(m is not None for m in e.mae_deg) for e in entries)
        rates[name] = {"robots": len(entries), "stable robots": sum(not failed(e) for e in entries),
                       "refused": sum(e.refused is not None for e in entries),
                       "diverged runs": sum(e.diverged for e in entries), "runs": runs,
                       "stable run share": stable_runs / runs if runs else math.nan}
    return rates


def ratio_to_optimum(row: RobotRow, name: str) -> float:
    """MAE of controller `name` over DE's on this robot: inf if `name` failed, nan if DE failed."""
    mine, best = row.controllers[name], row.controllers[OPTIMUM]
    if failed(best):
        return math.nan
    if failed(mine):
        return math.inf
    return mine.mae_deg_mean / best.mae_deg_mean


def ratio_to_default(row: RobotRow, name: str) -> float:
    """MAE of controller `name` over the default PID's on this robot: inf if `name` failed, 0 if
    only the default PID failed, nan if both did."""
    mine, pid = row.controllers[name], row.controllers["default PID"]
    if failed(mine):
        return math.nan if failed(pid) else math.inf
    return 0.0 if failed(pid) else mine.mae_deg_mean / pid.mae_deg_mean


class Choice(NamedTuple):
    """The model chosen on the validation zoo (`choose`), with every candidate's measurement."""

    model: str
    median_ratio: dict[str, float]      #: median MAE over the default PID's, per candidate
    failed: dict[str, int]              #: validation robots where the candidate failed
    why: str


def choose(rows: list[RobotRow], candidates: list[str]) -> Choice:
    """The candidate whose checked zero-shot controllers fail (refused or diverged) on the fewest
    validation robots, and among those, has the smallest median MAE over the default PID's (a
    failure counting as infinitely worse; the first candidate wins a tie). Only validation robots
    enter: the test zoo never steers the choice."""
    medians = {c: float(np.nanmedian([ratio_to_default(r, c) for r in rows])) for c in candidates}
    fails = {c: sum(failed(r.controllers[c]) for r in rows) for c in candidates}
    best = min(candidates, key=lambda c: (fails[c], medians[c], candidates.index(c)))
    why = (f"fewest failures, then smallest median MAE over the default PID's, on {len(rows)} validation-zoo robots: "
           + ", ".join(f"{c} {medians[c]:.3g} ({fails[c]} failed)" for c in candidates))
    return Choice(best, medians, fails, why)


def feasible(rows: list[RobotRow]) -> list[RobotRow]:
    """The rows of robots whose limits can do the task: the goals are judged on these alone."""
    return [r for r in rows if not r.infeasible]


def goals(rows: list[RobotRow], tuned: str = TUNED) -> dict:
    """The issue's three measures for the prediction `tuned`, on the feasible rows (`feasible`;
    the others are counted apart): robots on which a checked run diverged, robots where it is at
    least as good as the default PID (a failed default PID counts as beaten, a failed
    Meta-LF-PID as not), and the share of robots within `GOAL_RATIO` of DE (a failed
    Meta-LF-PID counts as outside, a robot where DE failed is left out and counted)."""
    infeasible = len(rows) - len(rows := feasible(rows))
    mine = [r.controllers[tuned] for r in rows]
    as_good = [as_good_as_default(r, tuned) for r in rows]
    ratios = np.array([ratio_to_optimum(r, tuned) for r in rows])
    judged = ratios[np.isfinite(ratios) | np.isinf(ratios)]
    within = float(np.mean(judged <= GOAL_RATIO)) if judged.size else math.nan
    return {"robots": len(rows), "infeasible robots": infeasible, "diverged robots": sum(t.diverged > 0 for t in mine),
            "refused robots": sum(t.refused is not None for t in mine),
            "as good as default PID": int(sum(as_good)), "within ratio share": within,
            "judged against DE": int(judged.size), "DE failed": int(np.isnan(ratios).sum()),
            "goal divergences met": all(t.diverged == 0 for t in mine),
            "goal default PID met": all(as_good), "goal ratio met": bool(within >= GOAL_SHARE)}


def frame(rows: list[RobotRow], kinds: dict[str, str] | None = None):
    """One line per robot: robot, kind (from `kinds`, default "platform"), DOF, feasible, mass, the largest
    friction and damping, then each controller's MAE (deg; NaN where it failed) and its MAE over DE's
    ("/DE", inf where it failed)."""
    import pandas as pd  # pandas: only the frame needs it
    lines = []
    for r in rows:
        line = {"robot": r.robot, "kind": (kinds or {}).get(r.robot, "platform"), "DOF": r.n_dof,
                "feasible": not r.infeasible,
                "mass (kg)": r.mass_kg, "friction max": r.friction_max, "damping max": r.damping_max}
        names = list(r.controllers)
        for name in names:
            m = r.controllers[name].mae_deg_mean
            line[name] = math.nan if m is None else m
        for name in names[:-1]:
            line[f"{name} /DE"] = ratio_to_optimum(r, name)
        lines.append(line)
    return pd.DataFrame(lines)


def quartiles(ratios) -> tuple[float, float, float]:
    """Quartiles of MAE ratios, a failure (inf) ranked worst and a robot without DE (nan) left out:
    order statistics (the inverted CDF), since interpolating towards a failure means nothing."""
    r = np.asarray(ratios, float)
    r = r[~np.isnan(r)]
    if not r.size:
        return (math.nan,) * 3
    return tuple(float(q) for q in np.quantile(r, (0.25, 0.5, 0.75), method="inverted_cdf"))


def as_good_as_default(row: RobotRow, name: str) -> bool:
    """`name` did not fail on this robot, and its MAE is at most the default PID's (or the default PID failed)."""
    mine, pid = row.controllers[name], row.controllers["default PID"]
    return not failed(mine) and (failed(pid) or mine.mae_deg_mean <= pid.mae_deg_mean)


def class_table(rows: list[RobotRow], kinds: dict[str, str], names: list[str]) -> list[dict]:
    """Per class of robot (`kinds` by robot name; the platforms as "platform"): the robots, those
    infeasible (counted apart), then over the feasible ones, per controller of `names`, the
    quartiles of its MAE over DE's and (but for the default PID itself) the share at least as good
    as the default PID."""
    out = []
    for kind in dict.fromkeys([kinds.get(r.robot, "platform") for r in rows]):
        mine = [r for r in rows if kinds.get(r.robot, "platform") == kind]
        ok = feasible(mine)
        line = {"class": kind, "robots": len(mine), "infeasible": len(mine) - len(ok)}
        for name in names:
            q = quartiles([ratio_to_optimum(r, name) for r in ok])
            line[f"{name} /DE q1, median, q3"] = ", ".join(f"{x:.2f}" for x in q)
            if name != "default PID":
                line[f"{name} >= default PID"] = float(np.mean([as_good_as_default(r, name) for r in ok])) if ok else math.nan
        out.append(line)
    return out


def acceptance_table(rows: list[RobotRow], names: list[str]) -> list[dict]:
    """Per controller of `names`, over the robots of `rows`: those the check passed, those of them
    the acceptance test accepts, the medians of their figures (`AcceptanceFigures`; a diverged
    step's overshoot counts as infinite), and the criterion that fails first most often."""
    out = []
    for name in names:
        judged = [r.controllers[name].acceptance for r in rows if r.controllers[name].acceptance is not None]
        causes = [f.failure.split(":")[0].split(" at ")[0] for f in judged if f.failure]
        line = {"controller": name, "passed the check": len(judged), "accepted": sum(f.accepted for f in judged)}
        for label, values in (("spectral radius", [f.spectral_radius for f in judged]),
                              ("least damping", [f.damping for f in judged]),
                              ("disk phase margin (deg)", [f.phase_margin_deg for f in judged]),
                              ("step overshoot (%)", [math.inf if f.overshoot_pct is None else f.overshoot_pct
                                                      for f in judged]),
                              ("hold at the effort limit", [f.clamp_share for f in judged])):
            line[f"{label}, median"] = float(np.median(values)) if values else math.nan
        line["first failure, most often"] = max(set(causes), key=causes.count) if causes else "-"
        out.append(line)
    return out


def goal_rows(g: dict, zoo: dict) -> list[dict]:
    """The three goals as table rows (goal, measured, met): the first two from `goals` over every
    robot (`g`), the ratio to DE from `goals` over the test zoo alone (`zoo`)."""
    n = f"{g['robots']} feasible" if g["infeasible robots"] else g["robots"]
    return [
        {"goal": "no checked run diverges", "measured": f"{g['diverged robots']} of {n} robots with a "
         f"diverged run ({g['refused robots']} refused)", "met": g["goal divergences met"]},
        {"goal": "at least as good as the default PID on every robot",
         "measured": f"{g['as good as default PID']} of {n} robots", "met": g["goal default PID met"]},
        {"goal": f"within {GOAL_RATIO:g}x of DE on at least {GOAL_SHARE:.0%} of the test zoo",
         "measured": f"{zoo['within ratio share']:.0%} of {zoo['judged against DE']} test-zoo robots "
                     f"(DE failed on {zoo['DE failed']})", "met": zoo["goal ratio met"]},
    ]


def zero_shot_failures(rows: list[RobotRow], features: dict[str, dict] | None = None, tuned: str = TUNED) -> list[dict]:
    """The robots where zero-shot Meta-LF-PID misses a goal, each with why: refused (the check's
    line), diverged (the first failure), worse than the default PID, or beyond `GOAL_RATIO` of DE;
    with the robot's features from `features` (by robot name) where given."""
    out = []
    for r in rows:
        t, p = r.controllers[tuned], r.controllers["default PID"]
        ratio = ratio_to_optimum(r, tuned)
        if t.refused:
            why = t.refused.split(": ", 1)[-1]
        elif t.diverged:
            why = f"{t.diverged} of {t.runs} runs diverged; first: {t.failures[0]}"
        elif not failed(p) and t.mae_deg_mean > p.mae_deg_mean:
            why = f"MAE {t.mae_deg_mean:.3g} deg against the default PID's {p.mae_deg_mean:.3g}"
        elif ratio > GOAL_RATIO:
            why = f"MAE {ratio:.2f} x DE's"
        else:
            continue
        out.append({"robot": r.robot, "n_dof": r.n_dof, "backoff": t.backoff, "ratio to DE": ratio,
                    "why": why, **(features or {}).get(r.robot, {})})
    return out
