"""What the meta-network is worth: the search from four starts, on robots no training saw.

The paper's thesis is that meta-learning gives a useful initialisation. The honest test is a
search's progress against the evaluations it spends (`tuning.search_curve`), from four starts:

- **zero-shot**: the prediction as it is, at 0 evaluations;
- **warm at the prediction**: the search of `lfpid tune --budget`, its population around it;
- **warm at the default PID**: the same search around the default PID, which needs no network;
- **DE from scratch**: the labeller's latin hypercube, which knows nothing of the robot.

All three searches optimise the same objective (`tuning.SearchObjective`) on the same references,
with the same stream. `curve_row` reads each one's best score at every evaluation, and its MAE on
`CURVE_REFERENCES` of chapter 11's fresh references (`seeds.transfer_reference`, which neither the
search nor the check sees) at a few checkpoints (`mae_checkpoints`); a run that diverges there
counts as failed. `saved` measures a warm start by the evaluations it needs to come within
`REACH` of DE's final score, against DE's own. No stability check runs here: these are
measurements of the search, not controllers handed out.
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import NamedTuple

import numpy as np

from . import bullet, seeds
from .cache import code_key, content_key
from .controller import Controller, Theta
from .parallel import Unit, resume
from .references import random_reference
from .robots import load_robot, resolve_urdf
from .simulation import Plant, rollout
from .tuning import STARTS, search_curve, search_scores

ZERO_SHOT, SCRATCH = "zero-shot", STARTS[2]
#: A warm start "reaches DE" when its best score is within this factor of DE's final one.
REACH = 1.2
#: Fresh references each checkpoint's controller is run on (the first of chapter 11's).
CURVE_REFERENCES = 3


def mae_checkpoints(evaluations: int, budgets: tuple[int, ...] = ()) -> list[int]:
    """Where the curves' MAE is measured: 8, 24 and 64 evaluations, the `budgets` (the paper's and
    the book's labelling budgets, say) and the last evaluation, those within `evaluations`."""
    return sorted({k for k in (8, 24, 64, *budgets, evaluations) if 1 <= k <= evaluations})


def curve_row(urdf: str, prediction: list[float], evaluations: int, budgets: tuple[int, ...], seed: int,
              references: int, steps: int) -> dict:
    """The four starts on one robot: the best score after every evaluation of each search, and
    the MAE (deg) of the zero-shot prediction and of each search's best at `mae_checkpoints` on
    `min(references, CURVE_REFERENCES)` fresh references of `steps` periods.

    Returns
    -------
    dict
        robot, n_dof, evaluations, checkpoints, "zero-shot" {score, mae_deg} and per start of
        `tuning.STARTS` {scores (one per evaluation), seconds (one per evaluation), spent,
        mae_deg (one per checkpoint, None where a run diverged)}.
    """
    robot = load_robot(urdf)
    theta = Theta.unpack(np.array(prediction), robot.n_dof)
    rng = seeds.transfer_reference(seed, robot.name)
    refs = [random_reference(robot, rng) for _ in range(references)][:CURVE_REFERENCES]
    marks = mae_checkpoints(evaluations, budgets)

    def mae(th: Theta, plant) -> float | None:
        traces = [rollout(robot, Controller.lfpid(robot, th), ref, steps, plant=plant) for ref in refs]
        return float(np.mean([tr.metrics().mae_deg for tr in traces])) if all(tr.stable for tr in traces) else None

    everywhere = list(range(1, evaluations + 1))
    curves = {s: search_curve(robot, s, theta, evaluations, everywhere, seed) for s in STARTS}
    with bullet.client() as cid:
        plant = Plant(robot, cid)
        out = {ZERO_SHOT: {"score": search_scores(robot, [theta])[0], "mae_deg": mae(theta, plant)}}
        for s, c in curves.items():
            out[s] = {"scores": list(c.scores), "seconds": list(c.seconds), "spent": c.spent,
                      "mae_deg": [mae(c.thetas[k - 1], plant) for k in marks]}
    return {"robot": robot.name, "n_dof": robot.n_dof, "evaluations": evaluations, "checkpoints": marks, **out}


def study(urdfs: list[str], predict, out: str | os.PathLike, evaluations: int, budgets: tuple[int, ...], seed: int,
          references: int, steps: int, workers: int = 1, scheduler: str | None = None,
          progress: bool = True) -> list[dict]:
    """`curve_row` for every URDF, in parallel, each row written to out/curves/<robot>.json as it
    finishes and not redone while its key (URDF, prediction, sizes, seed, code) holds."""
    units = []
    for urdf in urdfs:
        robot = load_robot(urdf)
        task = {"urdf": urdf, "prediction": predict(robot).pack().tolist(), "evaluations": evaluations,
                "budgets": tuple(budgets), "seed": seed, "references": references, "steps": steps}
        key = content_key(Path(resolve_urdf(urdf)[1]).read_bytes(), task["prediction"],
                          (evaluations, tuple(budgets), seed, references, steps), code_key("worth"))
        units.append(Unit(Path(out) / "curves" / f"{robot.name}.json", key, task))
    return resume(units, curve_row, workers, scheduler, progress, desc="curves")


def _reach(scores: list[float], target: float) -> int | None:
    return next((k + 1 for k, s in enumerate(scores) if s <= target), None)


def saved(row: dict, start: str) -> tuple[int, int | None]:
    """(DE from scratch's evaluations to come within `REACH` of its final score, `start`'s, or None
    when it never does) on one row."""
    target = REACH * row[SCRATCH]["scores"][-1]
    return _reach(row[SCRATCH]["scores"], target), _reach(row[start]["scores"], target)


def ratios(rows: list[dict], what: str = "scores") -> tuple[dict[str, np.ndarray], np.ndarray, list[int]]:
    """Per start, an array (robots, checkpoints) of `what` ("scores": at every evaluation, or
    "mae_deg": at the MAE checkpoints) over DE from scratch's final value on the same robot (inf
    where a run failed, nan where DE's failed), the zero-shot's ratio per robot, and the checkpoints."""
    marks = list(range(1, rows[0]["evaluations"] + 1)) if what == "scores" else rows[0]["checkpoints"]
    key = "score" if what == "scores" else "mae_deg"

    def ratio(v, ref):
        if ref is None or not math.isfinite(ref) or ref <= 0:
            return math.nan
        return math.inf if v is None else v / ref

    out = {}
    for s in STARTS:
        out[s] = np.array([[ratio(v, r[SCRATCH][what][-1]) for v in r[s][what]] for r in rows], float)
    zero = np.array([ratio(r[ZERO_SHOT][key], r[SCRATCH][what][-1]) for r in rows], float)
    return out, zero, marks


def summary(rows: list[dict]) -> dict:
    """The curves' figures: per warm start, the median evaluations saved against DE from scratch
    (a start that never comes within `REACH` counts as having spent the whole search), how many
    robots it reached on; the median seconds of each search at its last evaluation."""
    res = {}
    for s in STARTS[:2]:
        pairs = [saved(r, s) for r in rows]
        spent = [scratch - (warm if warm is not None else r["evaluations"]) for (scratch, warm), r in zip(pairs, rows)]
        res[s] = {"median saved": float(np.median(spent)), "reached": sum(w is not None for _, w in pairs),
                  "robots": len(rows)}
    res["seconds"] = {s: float(np.median([r[s]["seconds"][-1] for r in rows])) for s in STARTS}
    return res



class Band(NamedTuple):
    """A ratio over robots (NaN left out), per checkpoint or for one figure: the median and the
    interquartile range around it."""

    low: np.ndarray
    median: np.ndarray
    high: np.ndarray


def quartile_band(ratios) -> Band:
    """The `Band` of `ratios`, (robots, checkpoints) or (robots,), over its robots. The median is
    `np.nanmedian`'s, which reads a failure (inf) between the two middle robots as inf; linear
    interpolation would give NaN there."""
    r = np.asarray(ratios, float)
    return Band(np.nanquantile(r, 0.25, axis=0), np.nanmedian(r, axis=0), np.nanquantile(r, 0.75, axis=0))
