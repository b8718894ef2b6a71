"""Zero-shot transfer beyond the three platforms: every controller of the book on robots no
training saw, on the same fresh references.

For each robot (a test-zoo robot of `lfpid.zoo`, or a platform) five controllers run:

- **Meta-LF-PID**: the meta-network's zero-shot prediction, checked (`stability.checked_prediction`);
- **default PID**, **manual fuzzy-PID**, **Z-N** (`baselines.ziegler_nichols`): the baselines,
  commissioned as a careful engineer would bring them up on a new robot, by the same check and
  bandwidth back-off (on the three platforms they pass it unchanged);
- **DE**: the labelling optimiser (`labelling.label_variant`) tuned on that robot, checked too.

Each runs on `references` fresh references of Sec 3.4 from the robot's own stream
(`seeds.transfer_reference`), which neither the check nor any training uses. A controller the
check refuses counts as failed on every reference; a run that diverges counts as failed. A
controller's MAE on a robot is the mean over its references, and exists only when every run
stayed stable: a failure is never averaged away.
"""
from __future__ import annotations

import math
import os
import time
from pathlib import Path

import numpy as np

from . import seeds
from .cache import code_key, content_key, load_fresh, store
from .config import Budget
from .controller import Controller, Theta, manual_fuzzy_theta
from .references import random_reference
from .robots import load_robot

CONTROLLERS = ("Meta-LF-PID", "default PID", "manual fuzzy-PID", "Z-N", "DE")
#: The tuned controllers: what `lfpid tune` writes, and the per-robot optimum it is measured against.
TUNED, OPTIMUM = "Meta-LF-PID", "DE"
#: The issue's goal for zero-shot: within this factor of DE's MAE on at least GOAL_SHARE of the test zoo.
GOAL_RATIO, GOAL_SHARE = 2.0, 0.9


def commissioned(robot, theta: Theta) -> dict:
    """`theta` through the stability check: {"theta": Theta or None, "backoff": c or None,
    "refused": the refusal's line or None}."""
    from .stability import checked_or_refused
    checked, c, why = checked_or_refused(robot, theta)
    return {"theta": checked, "backoff": c, "refused": why}


def controller_thetas(robot, meta_theta: Theta, budget: Budget, seed: int) -> tuple[dict[str, Theta], dict]:
    """The five controllers' parameters before the check, and what tuning them cost
    ({"zn_rule", "de_rmse_deg", "de_evals"})."""
    from .baselines import ziegler_nichols
    from .labelling import label_variant
    zn = ziegler_nichols(robot, seed=seed)
    de = label_variant(robot.name, robot.urdf, budget, seed)
    thetas = {"Meta-LF-PID": meta_theta, "default PID": Theta.default(robot.n_dof),
              "manual fuzzy-PID": manual_fuzzy_theta(robot.n_dof), "Z-N": Theta.of_pid(robot, zn.gains),
              "DE": Theta.unpack(np.array(de["theta"]), robot.n_dof)}
    return thetas, {"zn_rule": zn.rule, "de_rmse_deg": de["rmse_deg"], "de_evals": de["evals"]}


def robot_row(urdf: str, meta_theta: list[float], budget: Budget, seed: int, references: int, steps: int) -> dict:
    """Every controller of `CONTROLLERS` on one robot, on the same `references` fresh references of
    `steps` control periods.

    Returns
    -------
    dict
        robot, n_dof, urdf, mass_kg, friction_max and damping_max (over joints, from the URDF),
        effort_fallback (joints without a URDF effort limit), tuning (`controller_thetas`),
        seconds, and per controller (under "controllers"): backoff, check_seconds (the check's wall time),
        refused (line or None), runs, diverged (runs that diverged after passing the check),
        failures (why each failed run failed), mae_deg (list per reference, None where it
        failed) and mae_deg_mean (None unless every run stayed stable).
    """
    from .simulation import rollout
    t0 = time.perf_counter()
    robot = load_robot(urdf)
    thetas, tuning = controller_thetas(robot, Theta.unpack(np.array(meta_theta), robot.n_dof), budget, seed)
    rng = seeds.transfer_reference(seed, robot.name)
    refs = [random_reference(robot, rng) for _ in range(references)]
    out = {}
    for name, theta in thetas.items():
        t1 = time.perf_counter()
        c = commissioned(robot, theta)
        check_seconds = time.perf_counter() - t1
        maes, failures, diverged = [], [], 0
        for ref in refs:
            if c["theta"] is None:
                maes.append(None)
                continue
            tr = rollout(robot, Controller.lfpid(robot, c["theta"]), ref, steps)
            if tr.stable:
                maes.append(float(tr.metrics().mae_deg))
            else:
                maes.append(None)
                diverged += 1
                failures.append(tr.failure.text())
        ok = all(m is not None for m in maes)
        out[name] = {"backoff": c["backoff"], "refused": c["refused"], "check_seconds": check_seconds,
                     "runs": len(refs), "diverged": diverged,
                     "failures": failures, "mae_deg": maes, "mae_deg_mean": float(np.mean(maes)) if ok else None}
    urdf_damping = [j.damping_urdf for j in robot.joints]
    return {"robot": robot.name, "n_dof": robot.n_dof, "urdf": robot.urdf, "mass_kg": robot.features["m_total"],
            "friction_max": float(np.max(robot.friction)), "damping_max": float(np.max(urdf_damping)),
            "effort_fallback": sum(not j.effort_from_urdf for j in robot.joints), "tuning": tuning,
            "controllers": out, "seconds": time.perf_counter() - t0}


def row_key(urdf: str, meta_theta: list[float], budget: Budget, seed: int, references: int, steps: int) -> str:
    """Content key of a robot's row: its URDF, the prediction, the sizes, the seed and the code."""
    from dataclasses import asdict
    return content_key(Path(urdf).read_bytes(), meta_theta, (asdict(budget), seed, references, steps),
                       code_key("transfer"))


def study(urdfs: list[str], predict, out: str | os.PathLike, budget: Budget, seed: int, references: int, steps: int,
          workers: int = 1, scheduler: str | None = None, progress: bool = True) -> list[dict]:
    """`robot_row` for every URDF of `urdfs`, in parallel, each row written to out/rows/<robot>.json
    as it finishes (atomically); a row that exists with the same key (`row_key`) is not redone,
    so an interrupted study resumes. `predict` maps a `Robot` to the meta-network's Theta.
    Returns the rows in the order of `urdfs`."""
    from .parallel import run_parallel
    out = Path(out)
    tasks, rows, names = [], {}, []
    for urdf in urdfs:
        robot = load_robot(urdf)
        names.append(robot.name)
        task = {"urdf": robot.urdf, "meta_theta": predict(robot).pack().tolist(), "budget": budget, "seed": seed,
                "references": references, "steps": steps}
        key = row_key(**task)
        path = out / "rows" / f"{robot.name}.json"
        if (done := load_fresh(path, key)) is not None:
            rows[robot.name] = done
        else:
            tasks.append((robot.name, path, key, task))
    pending = {task["urdf"]: (name, path, key) for name, path, key, task in tasks}
    for row in run_parallel(robot_row, [t for *_, t in tasks], workers, scheduler, progress, desc="transfer",
                            initial=len(rows)):
        name, path, key = pending[row["urdf"]]
        rows[name] = store(path, row, key)
    return [rows[name] for name in names]


# ---- what the rows say -------------------------------------------------------------------------
def failed(entry: dict) -> bool:
    """A controller failed on a robot: refused by the check, or a run diverged."""
    return entry["mae_deg_mean"] is None


def stability_rates(rows: list[dict]) -> dict[str, dict]:
    """Per controller: robots it was stable on (every run), refusals, diverged runs, and the share
    of runs that stayed stable (a refused controller's runs all count as failed)."""
    rates = {}
    for name in CONTROLLERS:
        entries = [r["controllers"][name] for r in rows]
        runs = sum(e["runs"] for e in entries)
        stable_runs = sum(sum(m is not None for m in e["mae_deg"]) for e in entries)
        rates[name] = {"robots": len(entries), "stable robots": sum(not failed(e) for e in entries),
                       "refused": sum(e["refused"] is not None for e in entries),
                       "diverged runs": sum(e["diverged"] for e in entries), "runs": runs,
                       "stable run share": stable_runs / runs if runs else math.nan}
    return rates


def ratio_to_optimum(row: dict, name: str) -> float:
    """MAE of controller `name` over DE's on this robot: inf if `name` failed, nan if DE failed."""
    mine, best = row["controllers"][name], row["controllers"][OPTIMUM]
    if failed(best):
        return math.nan
    if failed(mine):
        return math.inf
    return mine["mae_deg_mean"] / best["mae_deg_mean"]


def goals(rows: list[dict]) -> dict:
    """The issue's three measures on `rows`: robots on which a checked Meta-LF-PID run diverged,
    robots where it is at least as good as the default PID (a failed default PID counts as beaten,
    a failed Meta-LF-PID as not), and the share of robots within `GOAL_RATIO` of DE (a failed
    Meta-LF-PID counts as outside, a robot where DE failed is left out and counted)."""
    tuned = [r["controllers"][TUNED] for r in rows]
    pid = [r["controllers"]["default PID"] for r in rows]
    as_good = [not failed(t) and (failed(p) or t["mae_deg_mean"] <= p["mae_deg_mean"]) for t, p in zip(tuned, pid)]
    ratios = np.array([ratio_to_optimum(r, TUNED) for r in rows])
    judged = ratios[np.isfinite(ratios) | np.isinf(ratios)]
    within = float(np.mean(judged <= GOAL_RATIO)) if judged.size else math.nan
    return {"robots": len(rows), "diverged robots": sum(t["diverged"] > 0 for t in tuned),
            "refused robots": sum(t["refused"] is not None for t in tuned),
            "as good as default PID": int(sum(as_good)), "within ratio share": within,
            "judged against DE": int(judged.size), "DE failed": int(np.isnan(ratios).sum()),
            "goal divergences met": all(t["diverged"] == 0 for t in tuned),
            "goal default PID met": all(as_good), "goal ratio met": bool(within >= GOAL_SHARE)}


def frame(rows: list[dict], kinds: dict[str, str] | None = None):
    """One line per robot: robot, kind (from `kinds`, default "platform"), DOF, mass, the largest
    friction and damping, then each controller's MAE (deg; NaN where it failed) and its MAE over DE's
    ("/DE", inf where it failed)."""
    import pandas as pd
    lines = []
    for r in rows:
        line = {"robot": r["robot"], "kind": (kinds or {}).get(r["robot"], "platform"), "DOF": r["n_dof"],
                "mass (kg)": r["mass_kg"], "friction max": r["friction_max"], "damping max": r["damping_max"]}
        for name in CONTROLLERS:
            m = r["controllers"][name]["mae_deg_mean"]
            line[name] = math.nan if m is None else m
        for name in CONTROLLERS[:-1]:
            line[f"{name} /DE"] = ratio_to_optimum(r, name)
        lines.append(line)
    return pd.DataFrame(lines)


def goal_rows(g: dict, zoo: dict) -> list[dict]:
    """The three goals as table rows (goal, measured, met): the first two from `goals` over every
    robot (`g`), the ratio to DE from `goals` over the test zoo alone (`zoo`)."""
    n = g["robots"]
    return [
        {"goal": "no checked Meta-LF-PID run diverges", "measured": f"{g['diverged robots']} of {n} robots with a "
         f"diverged run ({g['refused robots']} refused)", "met": g["goal divergences met"]},
        {"goal": "Meta-LF-PID at least as good as the default PID on every robot",
         "measured": f"{g['as good as default PID']} of {n} robots", "met": g["goal default PID met"]},
        {"goal": f"within {GOAL_RATIO:g}x of DE on at least {GOAL_SHARE:.0%} of the test zoo",
         "measured": f"{zoo['within ratio share']:.0%} of {zoo['judged against DE']} test-zoo robots "
                     f"(DE failed on {zoo['DE failed']})", "met": zoo["goal ratio met"]},
    ]


def zero_shot_failures(rows: list[dict], features: dict[str, dict] | None = None) -> list[dict]:
    """The robots where zero-shot Meta-LF-PID misses a goal, each with why: refused (the check's
    line), diverged (the first failure), worse than the default PID, or beyond `GOAL_RATIO` of DE;
    with the robot's features from `features` (by robot name) where given."""
    out = []
    for r in rows:
        t, p = r["controllers"][TUNED], r["controllers"]["default PID"]
        ratio = ratio_to_optimum(r, TUNED)
        if t["refused"]:
            why = t["refused"].split(": ", 1)[-1]
        elif t["diverged"]:
            why = f"{t['diverged']} of {t['runs']} runs diverged; first: {t['failures'][0]}"
        elif not failed(p) and t["mae_deg_mean"] > p["mae_deg_mean"]:
            why = f"MAE {t['mae_deg_mean']:.3g} deg against the default PID's {p['mae_deg_mean']:.3g}"
        elif ratio > GOAL_RATIO:
            why = f"MAE {ratio:.2f} x DE's"
        else:
            continue
        out.append({"robot": r["robot"], "n_dof": r["n_dof"], "backoff": t["backoff"], "ratio to DE": ratio,
                    "why": why, **(features or {}).get(r["robot"], {})})
    return out
