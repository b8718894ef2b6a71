"""The optimisation-ceiling test of Sec 6.2.3: RL's gain against the spread of the per-joint errors.

Each platform and the first of its variants (chapter 02's) run Meta-LF-PID and Meta-LF-PID+RL
without disturbance: a platform its pair of the main sweep, a variant its own zero-shot prediction,
checked against divergence, with its platform's policy. Each robot is one point: the CV of its
per-joint Meta-LF-PID MAE against RL's improvement (`robustness.ceiling_point`), and the rule is
judged on the points by rank (`statistics.ceiling_rule`).
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from .robots import Robot, load_robot
from .robustness import ControllerSpec, ceiling_point, meta_controllers, sweep
from .stability import divergence_checked
from .statistics import CV_BANDS, ceiling_rule, cv_band
from .synthesis import read_variants

if TYPE_CHECKING:
    from .meta import MetaModel
    from .profile import Robustness

#: A point's two coordinates: the CV of its per-joint Meta-LF-PID MAE, and RL's improvement.
CV, GAIN = "CV of per-joint MAE", "RL improvement (%)"


def ceiling_robots(bases: dict[str, Robot], synthesis: str | Path, variants: int) -> dict[str, tuple[Robot, str]]:
    """The ceiling's robots, spec -> (Robot, its platform): each platform of `bases` (spec ->
    Robot), then the first `variants` of its variants in chapter 02's folder `synthesis` (after
    entry 0, the platform itself), by URDF path."""
    robots = {}
    for r, base in bases.items():
        robots[r] = (base, r)
        for v in read_variants(Path(synthesis) / r)[1:1 + variants]:
            robots[v["urdf"]] = (load_robot(v["urdf"]), r)
    return robots


def ceiling_controllers(robots: dict[str, tuple[Robot, str]], controllers: dict[str, list[ControllerSpec]],
                        meta: MetaModel, runs: str | Path) -> dict[str, list[ControllerSpec]]:
    """The pair each of `robots` (`ceiling_robots`) runs: a platform, a key of `controllers` (the
    main sweep's), its first two, Meta-LF-PID and Meta-LF-PID+RL; a variant the `meta` prediction
    that `stability.divergence_checked` hands out, adapted by its platform's policy
    runs/<platform>/best_model.zip (`robustness.meta_controllers`)."""
    return {u: controllers[u][:2] if u in controllers else
            meta_controllers(divergence_checked(rb, meta.predict(rb))[0].pack(), Path(runs) / p / "best_model.zip")
            for u, (rb, p) in robots.items()}


def ceiling_points(records: list[dict], robots: dict[str, tuple[Robot, str]]) -> pd.DataFrame:
    """One row per robot of `robots`, in their order: its name, its platform, `robustness.ceiling_point`'s
    figures from the sweep's `records`, and the rule's band of its CV (`statistics.cv_band`;
    missing for a point without figures)."""
    points = pd.DataFrame([{"robot": rb.name, "platform": p, **ceiling_point(records, rb)} for rb, p in robots.values()])
    points["band"] = pd.Categorical(points[CV].map(cv_band), categories=CV_BANDS)
    return points


def ceiling_study(bases: dict[str, Robot], controllers: dict[str, list[ControllerSpec]], meta: MetaModel,
                  synthesis: str | Path, runs: str | Path, out: str | Path, sizes: Robustness, pipeline: int,
                  scheduler: str | None = None) -> pd.DataFrame:
    """The ceiling's points (`ceiling_points`): the robots of `ceiling_robots` (`sizes.ceiling_variants`
    per platform) with their `ceiling_controllers`, each on `sizes.ceiling_seeds` evaluation seeds
    of `sizes.episodes` episodes of `sizes.steps` without disturbance, swept (`robustness.sweep`,
    resumable in `out`) on `sizes.workers` local processes or the Dask `scheduler`."""
    robots = ceiling_robots(bases, synthesis, sizes.ceiling_variants)
    specs = ceiling_controllers(robots, controllers, meta, runs)
    cells = [{"robot": u, "scenario": "none", "seed": s, "pipeline": pipeline}
             for u in specs for s in range(sizes.ceiling_seeds)]
    records = sweep(cells, specs, out, sizes.episodes, sizes.steps, workers=sizes.workers, scheduler=scheduler,
                    progress=False)
    return ceiling_points(records, robots)


def ceiling_test(points: pd.DataFrame, rng: np.random.Generator) -> dict:
    """`statistics.ceiling_rule` over the `points` with figures (a point no episode paired is left
    out; the rule's "points" counts those kept), Spearman's interval drawn from `rng`."""
    fit = points.dropna(subset=[CV, GAIN])
    return ceiling_rule(fit[CV], fit[GAIN], rng)


def per_platform(points: pd.DataFrame, column: str) -> dict[str, np.ndarray]:
    """`column` of the `points`, split by platform in the order they first appear."""
    return {p: points.loc[points.platform == p, column].to_numpy() for p in dict.fromkeys(points.platform)}
