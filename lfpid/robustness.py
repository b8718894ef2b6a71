"""The robustness sweep of Sec 4.4.2: every controller, scenario and evaluation seed, resumable.

A sweep is a list of cells {robot, scenario, seed, pipeline}. A cell runs every controller of its robot on
the cell's episodes (`seeds.sweep_episode_seeds`: the same references and disturbances for every
controller and, references, for every scenario) in one environment. Cells run through the
parallel layer; each finished cell is stored atomically with its key (controllers, sizes, code)
and is not redone.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import seeds
from .adapt_env import AdaptEnv
from .artifacts import jsonable
from .cache import code_key, content_key, per_file
from .controller import Theta, manual_fuzzy_theta
from .evaluation import run_episode
from .parallel import Unit, resume
from .policy import load_policy
from .robots import Robot, load_robot, resolve_urdf
from .scenarios import Scenario

#: The figures kept per episode: the book's over revolute joints, the MAE as the paper prints it
#: over every joint (`metrics.printed_mae`), and whether the episode ran stable.
EPISODE_FIGURES = ("mae_deg", "mae_printed", "rmse_deg", "max_deg", "std_deg", "stable")


@dataclass(frozen=True)
class ControllerSpec:
    """A controller of the sweep: an LF-PID theta (plain PID gains enter as the exact reduction,
    `Theta.of_pid`), adapted online by the SB3 policy at `policy` (a .zip) if given."""

    name: str
    theta: np.ndarray                     #: packed theta (330n,)
    policy: str | None = None


def meta_controllers(meta_theta: np.ndarray, policy: str) -> list[ControllerSpec]:
    """Meta-LF-PID (`meta_theta`, packed) and Meta-LF-PID+RL (the same, adapted by the SB3 policy
    file `policy`): the pair the sweep and the ceiling run."""
    return [ControllerSpec("Meta-LF-PID", meta_theta), ControllerSpec("Meta-LF-PID+RL", meta_theta, policy=str(policy))]


def book_controllers(robot, meta_theta: np.ndarray, policy: str, zn_gains: np.ndarray) -> list[ControllerSpec]:
    """The four controllers of the book's sweep on `robot`: `meta_controllers`, Z-N (its physical
    gains as the exact PID reduction) and the manual fuzzy-PID."""
    return [*meta_controllers(meta_theta, policy), ControllerSpec("Z-N", Theta.of_pid(robot, zn_gains).pack()),
            ControllerSpec("manual fuzzy-PID", manual_fuzzy_theta(robot.n_dof).pack())]


@per_file(lambda spec: resolve_urdf(spec)[1])
def cell_robot(spec: str) -> Robot:
    """`load_robot(spec)`, loaded once per worker: a worker runs many cells of one robot, and a URDF
    load with its features costs more than a small cell's episodes (`cache.per_file`)."""
    return load_robot(spec)


def sweep_cell(spec: str, controllers: list[ControllerSpec], scenario: str, seed: int, episodes: int,
               steps: int, pipeline: int) -> dict:
    """Every controller on the `episodes` episodes of (`scenario`, evaluation seed `seed`) of pipeline
    seed `pipeline` (`seeds.sweep_episode_seeds`): per episode the Sec 3.4
    metrics and the per-joint MAE, the cell's own wall `seconds` on its core (so that a resumed
    sweep still knows its throughput) and the time.time() it `finished` at. Returns a JSON-ready record."""
    t0 = time.perf_counter()
    robot = cell_robot(spec)
    out = {"robot": robot.name, "urdf": robot.urdf, "scenario": scenario, "seed": seed, "pipeline": pipeline,
           "episodes": {}}
    episode_seeds = seeds.sweep_episode_seeds(pipeline, seed, episodes)
    # one environment (one URDF load) for every controller: each episode starts from theta0
    env = AdaptEnv(robot, params=Theta.unpack(controllers[0].theta, robot.n_dof), episode_steps=steps,
                   scenario=Scenario(scenario))
    try:
        for ctl in controllers:
            env.theta0 = Theta.unpack(ctl.theta, robot.n_dof)
            policy = load_policy(ctl.policy) if ctl.policy else None
            out["episodes"][ctl.name] = [{"seed": e.seed, **{k: getattr(e.metrics, k) for k in EPISODE_FIGURES},
                                           "per_joint_mae": [pj["mae"] for pj in e.metrics.per_joint]}
                                          for e in (run_episode(env, s, policy) for s in episode_seeds)]
    finally:
        env.close()
    out["seconds"], out["finished"] = time.perf_counter() - t0, time.time()
    return jsonable(out)


def cell_key(cell: dict, controllers: list[ControllerSpec], episodes: int, steps: int) -> str:
    """Content key of one cell: robot, scenario, seed, sizes, every controller (theta and policy
    file) and the code (`lfpid.cache`)."""
    parts = [(cell["robot"], cell["scenario"], cell["seed"], cell["pipeline"], episodes, steps)]
    for spec in controllers:
        parts += [spec.name, np.ascontiguousarray(spec.theta).tobytes(),
                  Path(spec.policy).read_bytes() if spec.policy else b""]
    return content_key(*parts, code_key("robustness"))


def cell_path(out: str | Path, cell: dict) -> Path:
    return Path(out) / "cells" / f"{Path(cell['robot']).stem}-{cell['scenario']}-{cell['seed']}.json"


def sweep(cells: list[dict], controllers: dict[str, list[ControllerSpec]], out, episodes: int, steps: int,
          workers: int = 1, scheduler: str | None = None, progress: bool = True) -> list[dict]:
    """Run `sweep_cell` for every cell {robot, scenario, seed, pipeline} (controllers by robot) through the
    parallel layer.

    Parameters
    ----------
    cells
        {robot, scenario, seed, pipeline} dicts: robot a name or URDF, a key of `controllers`; seed
        the evaluation seed; pipeline the pipeline seed.
    controllers
        The controllers of each robot.
    out
        Folder of the stored cells (out/cells/).
    episodes, steps
        Episodes per cell and control periods per episode.
    workers, scheduler
        Local processes, or a Dask scheduler address.

    Returns
    -------
    list of dict
        Every cell's record, in the order of `cells`, with its `key`.
    """
    units = [Unit(cell_path(out, c), cell_key(c, controllers[c["robot"]], episodes, steps),
                  {"spec": c["robot"], "controllers": controllers[c["robot"]], "scenario": c["scenario"],
                   "seed": c["seed"], "pipeline": c["pipeline"], "episodes": episodes, "steps": steps})
             for c in cells]
    return resume(units, sweep_cell, workers, scheduler, progress, desc="sweep")


# ---- the sweep's tables -----------------------------------------------------------------------
# Failures are counted, never dropped unseen: every mean below says how many episodes it is over and
# beside it how many diverged. The two controllers RL is judged by, `PAIR`, are averaged over the
# same episodes, those where both ran stable, so that a divergence of one cannot move the other's
# mean. A seed with no such episode has no per-seed figure (NaN) and is counted as failed.

#: The controllers the paired tables compare: (before, after).
PAIR = ("Meta-LF-PID", "Meta-LF-PID+RL")
#: What pairs two controllers' episodes: the same reference and disturbance.
EPISODE_KEY = ["robot", "scenario", "seed", "episode"]
ROWS = ["robot", "scenario", "controller"]


def episode_frame(records: list[dict]):
    """One row per (cell, controller, episode): robot, scenario, seed, episode (its index in the
    cell), controller and the `EPISODE_FIGURES`. A pandas DataFrame."""
    import pandas as pd  # pandas: a sweep cell's worker needs none
    return pd.DataFrame([{"robot": rec["robot"], "scenario": rec["scenario"], "seed": rec["seed"], "episode": k,
                          "controller": name, **{f: ep[f] for f in EPISODE_FIGURES}}
                         for rec in records for name, eps in rec["episodes"].items() for k, ep in enumerate(eps)])


def in_mean(episodes, pair: tuple[str, str] = PAIR):
    """Which rows of `episode_frame` enter the means (a bool Series on its index): for a controller
    of `pair`, on a robot that ran both, the episodes where both ran stable (same `EPISODE_KEY`);
    for any other controller, its stable episodes."""
    import pandas as pd  # pandas: a sweep cell's worker needs none
    stable = episodes.stable.astype(bool)
    has_pair = episodes.groupby("robot").controller.agg(lambda c: set(pair) <= set(c))
    paired_rows = (episodes.controller.isin(pair) & episodes.robot.map(has_pair)).to_numpy()
    if not paired_rows.any():
        return stable
    by_key = episodes.assign(stable=stable).set_index([*EPISODE_KEY, "controller"]).stable.unstack("controller")
    both = by_key[list(pair)].eq(True).all(axis=1)          # an episode one side lacks is not paired
    joint = both.reindex(pd.MultiIndex.from_frame(episodes[EPISODE_KEY])).to_numpy()
    return pd.Series(np.where(paired_rows, joint, stable), index=episodes.index, dtype=bool)


def episode_counts(episodes, pair: tuple[str, str] = PAIR, by: list[str] = ROWS):
    """Per group of `by`: "episodes", the "unstable episodes", their share ("divergence rate") and
    the "paired episodes" that enter the means (`in_mean`). A DataFrame indexed by `by`."""
    import pandas as pd  # pandas: a sweep cell's worker needs none
    f = episodes.assign(unstable=~episodes.stable.astype(bool), kept=in_mean(episodes, pair))
    g = f.groupby(list(by))
    out = pd.DataFrame({"episodes": g.size(), "unstable episodes": g.unstable.sum(), "paired episodes": g.kept.sum()})
    out["divergence rate"] = out["unstable episodes"] / out["episodes"]
    return out


def per_seed_mae(episodes, pair: tuple[str, str] = PAIR, figure: str = "mae_deg"):
    """Each seed's mean MAE (deg) over the episodes `in_mean` keeps: rows (robot, scenario,
    controller), columns seeds; NaN where it keeps none (a failed seed). `figure`: "mae_deg" (the
    book's, revolute joints) or "mae_printed" (every joint, as the paper prints it)."""
    kept = episodes[in_mean(episodes, pair)]
    means = kept.groupby([*ROWS, "seed"])[figure].mean().unstack("seed")
    full = episodes.groupby([*ROWS, "seed"]).size().unstack("seed")      # every row and seed, failed or not
    return means.reindex(index=full.index, columns=full.columns)


def across_seeds(episodes, per_seed, rng: np.random.Generator, order: list[tuple], pair: tuple[str, str] = PAIR):
    """Per (robot, scenario, controller) in `order`, over the seeds with a figure in `per_seed`
    (`per_seed_mae` of `episodes` with the same `pair`): the mean MAE (deg), its standard deviation
    across seeds and 95 % bootstrap interval; the IQM (`statistics.iqm`) and its 95 % bootstrap
    interval; and the failures beside them: failed seeds, unstable episodes, divergence rate and
    the paired episodes the figures are over."""
    import pandas as pd  # pandas: a sweep cell's worker needs none

    from .statistics import bootstrap_ci, iqm, iqm_ci  # scipy.stats: a sweep cell's worker needs none
    values = per_seed.to_numpy()
    ci = np.array([bootstrap_ci(v, rng) for v in values]).reshape(-1, 2)
    qi = np.array([iqm_ci(v, rng) for v in values]).reshape(-1, 2)
    out = pd.DataFrame({"mean MAE (deg)": per_seed.mean(axis=1), "std across seeds": per_seed.std(axis=1),
                        "CI 2.5 %": ci[:, 0], "CI 97.5 %": ci[:, 1], "IQM (deg)": [iqm(v) for v in values],
                        "IQM CI 2.5 %": qi[:, 0], "IQM CI 97.5 %": qi[:, 1],
                        "failed seeds": per_seed.isna().sum(axis=1)}, index=per_seed.index)
    counts = episode_counts(episodes, pair)
    out = out.join(counts[["unstable episodes", "divergence rate", "paired episodes"]])
    return out.reindex(pd.MultiIndex.from_tuples(order))


def _sides(episodes, per_seed, robot: str, scenario: str, before: str, after: str) -> list:
    """Per-seed MAEs of `before` and `after` for `statistics.paired_effect`: the paired means where
    the seed has a paired episode; elsewhere NaN for a side that diverged on one of the seed's
    episodes, and for a side that did not (the other failed them all) its own mean."""
    cell = episodes[(episodes.robot == robot) & (episodes.scenario == scenario)]
    out = []
    for c in (before, after):
        mine = cell[cell.controller == c]
        paired = per_seed.loc[(robot, scenario, c)]
        own = mine[mine.stable.astype(bool)].groupby("seed").mae_deg.mean().reindex(paired.index)
        failed = (~mine.stable.astype(bool)).groupby(mine.seed).any().reindex(paired.index, fill_value=False)
        out.append(paired.fillna(own.where(~failed.astype(bool))))
    return out


def paired_by_scenario(per_seed, platforms: list[str], scenarios: tuple[str, ...], before: str = PAIR[0],
                       after: str = PAIR[1], *, rng: np.random.Generator | None = None, episodes=None):
    """`statistics.paired_effect` of `after` against `before` per (robot, scenario), paired by seed,
    with the share of the paired seeds where `after` is lower ("share_helps").

    Given `episodes` (the frame `per_seed` was made from), a seed without a paired episode counts
    as diverged on the side(s) that diverged there (`_sides`), and each row adds its paired
    episodes and each side's divergence rate; without, such a seed counts on both sides. `rng`
    draws the bootstrap intervals (None: none). A DataFrame indexed by (robot, scenario).
    """
    import pandas as pd  # pandas: a sweep cell's worker needs none

    from .statistics import paired_effect  # scipy.stats: a sweep cell's worker needs none
    counts = episode_counts(episodes, (before, after)) if episodes is not None else None
    rows = {}
    for r in platforms:
        for sc in scenarios:
            b, a = (_sides(episodes, per_seed, r, sc, before, after) if episodes is not None
                    else (per_seed.loc[(r, sc, before)], per_seed.loc[(r, sc, after)]))
            row = paired_effect(b, a, rng)
            ok = b.notna() & a.notna()
            row["share_helps"] = float(np.mean(a[ok] < b[ok])) if ok.any() else np.nan
            if counts is not None:
                row["paired episodes"] = int(counts.loc[(r, sc, before), "paired episodes"])
                for c in (before, after):
                    row[f"{c} divergence rate"] = float(counts.loc[(r, sc, c), "divergence rate"])
            rows[(r, sc)] = row
    out = pd.DataFrame.from_dict(rows, orient="index")
    out.index = pd.MultiIndex.from_tuples(out.index, names=["robot", "scenario"])
    return out


def improvement_by_seed(per_seed, robot: str, scenarios: tuple[str, ...], before: str = PAIR[0],
                        after: str = PAIR[1]):
    """RL's relative improvement (%) per seed (rows) and scenario (columns) on `robot`, of the paired
    per-seed means; NaN where the seed failed."""
    import pandas as pd  # pandas: a sweep cell's worker needs none
    return pd.DataFrame({sc: 100 * (per_seed.loc[(robot, sc, before)] - per_seed.loc[(robot, sc, after)])
                         / per_seed.loc[(robot, sc, before)] for sc in scenarios})


def improvement_iqm(imp, rng: np.random.Generator) -> dict:
    """RL's improvement over every (scenario, seed) of one platform, `improvement_by_seed`'s table:
    the mean, the IQM and its 95 % stratified bootstrap interval (strata: the scenarios, so each
    keeps its seeds), and the cells counted out because the seed failed there."""
    from .statistics import iqm, iqm_ci  # scipy.stats: a sweep cell's worker needs none
    values = imp.to_numpy()
    strata = np.broadcast_to(np.arange(values.shape[1]), values.shape)
    return {"mean (%)": float(np.nanmean(values)) if np.isfinite(values).any() else np.nan,
            "IQM (%)": iqm(values), "IQM CI": list(iqm_ci(values, rng, strata)),
            "runs": int(np.isfinite(values).sum()), "failed runs": int((~np.isfinite(values)).sum())}


def scenario_table(per_seed, robot: str, over_seeds: list[int], scenarios: tuple[str, ...], episodes=None):
    """Table 6 of `robot` over `over_seeds`: per scenario and on average, the mean over seeds of the
    paired per-seed MAE of each of `PAIR` and the improvement (%) of those means; failed seeds are
    counted ("failed seeds") and, given `episodes` (`per_seed`'s frame), each side's divergence
    rate and the paired episodes. The "average" row averages the scenarios' MAEs (NaN when a
    scenario has none)."""
    import pandas as pd  # pandas: a sweep cell's worker needs none
    t = pd.DataFrame({c: per_seed.xs((robot, c), level=("robot", "controller"))[over_seeds].mean(axis=1)
                      for c in PAIR}).reindex(list(scenarios))
    t.loc["average"] = t.mean(skipna=False)
    t["improvement (%)"] = 100 * (t[PAIR[0]] - t[PAIR[1]]) / t[PAIR[0]]
    failed = per_seed.xs((robot, PAIR[0]), level=("robot", "controller"))[over_seeds].isna().sum(axis=1)
    t["failed seeds"] = failed.reindex(list(scenarios))
    t.loc["average", "failed seeds"] = failed.reindex(list(scenarios)).sum()
    if episodes is not None:
        mine = episodes[(episodes.robot == robot) & episodes.seed.isin(over_seeds) & episodes.scenario.isin(scenarios)]
        counts = episode_counts(mine, PAIR, ["controller", "scenario"])
        for c in PAIR:
            n = counts.loc[c].reindex(list(scenarios))
            t[f"{c} divergence rate"] = n["divergence rate"]
            t.loc["average", f"{c} divergence rate"] = n["unstable episodes"].sum() / n["episodes"].sum()
        paired = counts.loc[PAIR[0]]["paired episodes"].reindex(list(scenarios))
        t["paired episodes"] = paired
        t.loc["average", "paired episodes"] = paired.sum()
    return t


def ceiling_point(records: list[dict], robot) -> dict:
    """One point of the ceiling analysis from `robot`'s cells of `records`, over the episodes where
    both of `PAIR` ran stable (episode k of a cell against episode k): the CV of the per-joint
    Meta-LF-PID MAE over the revolute joints, its mean per-joint MAE (deg), RL's improvement of
    that mean (%), the paired episodes and each side's divergence rate. NaN figures when no
    episode pairs."""
    from .statistics import coefficient_of_variation  # scipy.stats: a sweep cell's worker needs none
    mine = [rec for rec in records if rec["robot"] == robot.name]
    pairs = [(eb["per_joint_mae"], ea["per_joint_mae"]) for rec in mine
             for eb, ea in zip(rec["episodes"][PAIR[0]], rec["episodes"][PAIR[1]]) if eb["stable"] and ea["stable"]]
    rates = {f"{c} divergence rate": np.mean([not ep["stable"] for rec in mine for ep in rec["episodes"][c]])
             for c in PAIR}
    if not pairs:
        return {"CV of per-joint MAE": np.nan, "mean per-joint MAE (deg)": np.nan, "RL improvement (%)": np.nan,
                "paired episodes": 0, **rates}
    b, a = (np.mean(np.asarray(side, float), axis=0)[robot.revolute] for side in zip(*pairs))
    return {"CV of per-joint MAE": coefficient_of_variation(b), "mean per-joint MAE (deg)": float(b.mean()),
            "RL improvement (%)": float(100 * (b.mean() - a.mean()) / b.mean()), "paired episodes": len(pairs),
            **{k: float(v) for k, v in rates.items()}}


# ---- the chapter's conclusions, worded from the numbers they rest on -------------------------
def ceiling_reading(rule: dict) -> str:
    """What Spearman's interval of `statistics.ceiling_rule` says of the ceiling rule (C36's test)."""
    lo, hi = rule["spearman_ci"]
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return "cannot be judged here: too few points for an interval of the rank correlation"
    if lo > 0:
        return "is supported here: the rank correlation's interval lies above 0"
    if hi < 0:
        return "is contradicted here: the rank correlation's interval lies below 0"
    return "is not supported here: the rank correlation's interval includes 0"


def band_shares_text(rule: dict) -> str:
    """The ceiling rule's band shares in a sentence, or that both bands are empty."""
    parts = [f"of the high-CV points, {rule['high_cv_large_share']:.0%} gain more than the median point"
             if rule["high_cv_points"] else "",
             f"of the low-CV points, {rule['low_cv_minimal_share']:.0%} gain at most the median"
             if rule["low_cv_points"] else ""]
    text = "; ".join(x for x in parts if x)
    return text[:1].upper() + text[1:] if text else "No point falls in either band"


def scenarios_with(effects: dict[str, dict], test) -> str:
    """"k of the n scenarios (a, b)" whose `statistics.paired_effect` interval passes `test(ci)`."""
    names = [sc for sc, e in effects.items() if test(e["ci"])]
    return f"{len(names)} of the {len(effects)} scenarios" + (f" ({', '.join(names)})" if names else "")


def divergence_summary(episodes, robot: str, pair: tuple[str, str] = PAIR) -> dict:
    """On `robot`, each controller of `pair`'s divergence rate over the sweep's episodes, the
    episodes both ran stable ("paired_episodes") and all of them ("episodes")."""
    counts = episode_counts(episodes[episodes.robot == robot], pair=pair, by=["controller"])
    return {**{c: float(counts.loc[c, "divergence rate"]) for c in pair},
            "paired_episodes": int(counts.loc[pair[0], "paired episodes"]), "episodes": int(counts.loc[pair[0], "episodes"])}
