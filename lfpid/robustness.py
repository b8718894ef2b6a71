"""The robustness sweep of Sec 4.4.2: every controller, scenario and evaluation seed, resumable.

A sweep is a list of cells {robot, scenario, seed}. A cell runs every controller of its robot on
the cell's episodes (`seeds.sweep_episode_seed`: the same references and disturbances for every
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
from .cache import code_key, content_key, load_fresh, store
from .controller import Theta
from .evaluation import run_episode
from .parallel import run_parallel
from .robots import load_robot
from .scenarios import Scenario

#: The figures kept per episode.
EPISODE_FIGURES = ("mae_deg", "rmse_deg", "max_deg", "std_deg", "stable")


@dataclass(frozen=True)
class ControllerSpec:
    """A controller of the sweep: an LF-PID theta (plain PID gains enter as the exact reduction,
    `Theta.of_pid`), adapted online by the SB3 policy at `policy` (a .zip) if given."""

    name: str
    theta: np.ndarray                     #: packed theta (330n,)
    policy: str | None = None


def book_controllers(robot, meta_theta: np.ndarray, policy: str, zn_gains: np.ndarray) -> list[ControllerSpec]:
    """The four controllers of the book's sweep on `robot`: Meta-LF-PID (`meta_theta`, packed),
    Meta-LF-PID+RL (the same, adapted by the SB3 policy file `policy`), Z-N (its physical gains
    as the exact PID reduction) and the manual fuzzy-PID."""
    from .controller import manual_fuzzy_theta
    return [ControllerSpec("Meta-LF-PID", meta_theta), ControllerSpec("Meta-LF-PID+RL", meta_theta, policy=str(policy)),
            ControllerSpec("Z-N", Theta.of_pid(robot, zn_gains).pack()),
            ControllerSpec("manual fuzzy-PID", manual_fuzzy_theta(robot.n_dof).pack())]


def sweep_cell(robot: str, controllers: list[ControllerSpec], scenario: str, seed: int, episodes: int,
               steps: int) -> dict:
    """Every controller on the `episodes` episodes of (`scenario`, `seed`): per episode the Sec 3.4
    metrics and the per-joint MAE, and the cell's own wall `seconds` on its core (so that a resumed
    sweep still knows its throughput). Returns a JSON-ready record."""
    from stable_baselines3 import PPO
    t0 = time.perf_counter()
    r = load_robot(robot)
    out = {"robot": r.name, "urdf": r.urdf, "scenario": scenario, "seed": seed, "episodes": {}}
    episode_seeds = [seeds.sweep_episode_seed(seed, e) for e in range(episodes)]
    # one environment (one URDF load) for every controller: each episode starts from theta0
    env = AdaptEnv(r, params=Theta.unpack(controllers[0].theta, r.n_dof), episode_steps=steps,
                   scenario=Scenario(scenario))
    try:
        for spec in controllers:
            env.theta0 = Theta.unpack(spec.theta, r.n_dof)
            policy = PPO.load(spec.policy, device="cpu") if spec.policy else None
            out["episodes"][spec.name] = [{"seed": e.seed, **{k: getattr(e.metrics, k) for k in EPISODE_FIGURES},
                                           "per_joint_mae": [pj["mae"] for pj in e.metrics.per_joint]}
                                          for e in (run_episode(env, s, policy) for s in episode_seeds)]
    finally:
        env.close()
    out["seconds"] = time.perf_counter() - t0
    return jsonable(out)


def cell_key(cell: dict, controllers: list[ControllerSpec], episodes: int, steps: int) -> str:
    """Content key of one cell: robot, scenario, seed, sizes, every controller (theta and policy
    file) and the code (`lfpid.cache`)."""
    parts = [(cell["robot"], cell["scenario"], cell["seed"], episodes, steps)]
    for spec in controllers:
        parts += [spec.name, np.ascontiguousarray(spec.theta).tobytes(),
                  Path(spec.policy).read_bytes() if spec.policy else b""]
    return content_key(*parts, code_key("robustness"))


def cell_path(out: str | Path, cell: dict) -> Path:
    return Path(out) / "cells" / f"{Path(cell['robot']).stem}-{cell['scenario']}-{cell['seed']}.json"


def sweep(cells: list[dict], controllers: dict[str, list[ControllerSpec]], out, episodes: int, steps: int,
          workers: int = 1, scheduler: str | None = None, progress: bool = True) -> list[dict]:
    """Run `sweep_cell` for every cell {robot, scenario, seed} (controllers by robot) through the
    parallel layer.

    Parameters
    ----------
    cells
        {robot, scenario, seed} dicts; robot is a name or URDF, a key of `controllers`.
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
    keys = [cell_key(c, controllers[c["robot"]], episodes, steps) for c in cells]
    done = {i: rec for i, c in enumerate(cells) if (rec := load_fresh(cell_path(out, c), keys[i])) is not None}
    tasks = [{"index": i, "robot": cells[i]["robot"], "controllers": controllers[cells[i]["robot"]],
              "scenario": cells[i]["scenario"], "seed": cells[i]["seed"], "episodes": episodes, "steps": steps}
             for i in range(len(cells)) if i not in done]
    for i, rec in run_parallel(_indexed_cell, tasks, workers, scheduler, progress, desc="sweep",
                               total=len(cells), initial=len(done)):
        done[i] = store(cell_path(out, cells[i]), rec, keys[i])
    return [done[i] for i in range(len(cells))]


def _indexed_cell(index: int, **task) -> tuple[int, dict]:
    return index, sweep_cell(**task)


# ---- the sweep's tables -----------------------------------------------------------------------
def episode_frame(records: list[dict]):
    """One row per (cell, controller, episode): robot, scenario, seed, controller and the
    `EPISODE_FIGURES`. A pandas DataFrame."""
    import pandas as pd
    return pd.DataFrame([{"robot": rec["robot"], "scenario": rec["scenario"], "seed": rec["seed"], "controller": name,
                          **{k: ep[k] for k in EPISODE_FIGURES}}
                         for rec in records for name, eps in rec["episodes"].items() for ep in eps])


def per_seed_mae(episodes):
    """Each seed's mean MAE (deg) over its stable episodes: rows (robot, scenario, controller),
    columns seeds."""
    stable = episodes[episodes.stable]
    return stable.groupby(["robot", "scenario", "controller", "seed"])["mae_deg"].mean().unstack("seed")


def across_seeds(episodes, per_seed, rng: np.random.Generator, order: list[tuple]):
    """Per (robot, scenario, controller) in `order`: the mean over seeds of the per-seed MAE, its
    standard deviation across seeds, a 95 % bootstrap interval of the mean, and the unstable
    episodes."""
    import pandas as pd

    from .statistics import bootstrap_ci
    ci = [bootstrap_ci(v, rng) for v in per_seed.to_numpy()]
    out = pd.DataFrame({"mean MAE (deg)": per_seed.mean(axis=1), "std across seeds": per_seed.std(axis=1),
                        "CI 2.5 %": [c[0] for c in ci], "CI 97.5 %": [c[1] for c in ci]})
    out["unstable episodes"] = (~episodes.set_index(["robot", "scenario", "controller"]).stable).groupby(level=[0, 1, 2]).sum()
    return out.reindex(pd.MultiIndex.from_tuples(order))


def paired_by_scenario(per_seed, platforms: list[str], scenarios: tuple[str, ...], before: str = "Meta-LF-PID",
                       after: str = "Meta-LF-PID+RL"):
    """`statistics.paired_comparison` of `after` against `before` per (robot, scenario), paired by seed."""
    import pandas as pd

    from .statistics import paired_comparison
    out = pd.DataFrame({(r, sc): paired_comparison(per_seed.loc[(r, sc, before)], per_seed.loc[(r, sc, after)])
                        for r in platforms for sc in scenarios}).T
    out.index.names = ["robot", "scenario"]
    return out


def improvement_by_seed(per_seed, robot: str, scenarios: tuple[str, ...], before: str = "Meta-LF-PID",
                        after: str = "Meta-LF-PID+RL"):
    """RL's relative improvement (%) per seed (rows) and scenario (columns) on `robot`."""
    import pandas as pd
    return pd.DataFrame({sc: 100 * (per_seed.loc[(robot, sc, before)] - per_seed.loc[(robot, sc, after)])
                         / per_seed.loc[(robot, sc, before)] for sc in scenarios})


def table6(per_seed, robot: str, seeds_: list[int], scenarios: tuple[str, ...]):
    """Table 6 of `robot` over `seeds_`: per scenario and on average, the mean MAE of Meta-LF-PID
    and Meta-LF-PID+RL and the improvement (%) of the averaged MAEs."""
    import pandas as pd
    t = pd.DataFrame({c: per_seed.xs((robot, c), level=("robot", "controller"))[seeds_].mean(axis=1)
                      for c in ("Meta-LF-PID", "Meta-LF-PID+RL")}).reindex(list(scenarios))
    t.loc["average"] = t.mean()
    t["improvement (%)"] = 100 * (t["Meta-LF-PID"] - t["Meta-LF-PID+RL"]) / t["Meta-LF-PID"]
    return t


def ceiling_point(records: list[dict], robot) -> dict:
    """One point of the ceiling analysis: the CV of `robot`'s per-joint Meta-LF-PID MAE over its
    revolute joints (stable episodes of `records` of that robot), its mean per-joint MAE (deg) and
    RL's improvement of that mean (%)."""
    from .statistics import coefficient_of_variation
    mine = [rec for rec in records if rec["robot"] == robot.name]
    pj = {c: np.mean([ep["per_joint_mae"] for rec in mine for ep in rec["episodes"][c] if ep["stable"]], axis=0)
          for c in ("Meta-LF-PID", "Meta-LF-PID+RL")}
    b, a = pj["Meta-LF-PID"][robot.revolute], pj["Meta-LF-PID+RL"][robot.revolute]
    return {"CV of per-joint MAE": coefficient_of_variation(b), "mean per-joint MAE (deg)": float(b.mean()),
            "RL improvement (%)": float(100 * (b.mean() - a.mean()) / b.mean())}
