# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: lfpid (.venv)
#     language: python
#     name: lfpid
# ---

# %% [markdown]
# # Robustness across seeds and disturbances
#
# This chapter repeats the robustness study of Sec 4.4.2. Meta-LF-PID, Meta-LF-PID+RL and two
# baselines run on Franka and Laikago under five disturbance scenarios, over many evaluation
# seeds. It gives Table 6 for a representative seed chosen by a rule fixed in advance, the same
# table over all seeds, the paired comparison of RL against no RL per scenario, and Fig 4. It then
# tests the optimisation-ceiling rule of Sec 6.2.3 on the platforms and their variants.

# %% tags=["parameters"]
profile = "default"
seed = 0
artifacts = "artifacts"

# %%
import json
import time

import numpy as np
import pandas as pd
from scipy.stats import spearmanr

from lfpid import plots
from lfpid.baselines import ziegler_nichols
from lfpid.book import Chapter
from lfpid.claims import paper_claims, rounded
from lfpid.controller import manual_fuzzy_theta
from lfpid.meta import MetaModel, checked_prediction
from lfpid.params import load_params
from lfpid.profiles import load_profile
from lfpid.robots import load_robot
from lfpid.scenarios import (FORCE_EVERY, FORCE_RANGE, FRICTION_SPREAD, MASS_INERTIA_SPREAD, PAYLOAD_RANGE,
                             SCENARIOS, ControllerSpec, pid_theta, sweep)
from lfpid.statistics import bootstrap_ci, coefficient_of_variation, median_seed, paired_comparison
from lfpid.synthesis import read_variants

ch = Chapter("07_robustness", profile, seed, artifacts)
ch.banner()
sz = ch.sizes
meta = MetaModel.load(ch.upstream("05_meta_training") / "meta.pt")
runs = ch.upstream("06_ppo_adaptation") / "runs"
platforms = [r for r in sz["robots"] if r in ch.synthesised_robots() and (runs / r / "best_model.zip").exists()]
bases = {r: load_robot(r) for r in platforms}
pd.DataFrame([
    {"scenario": "none", "what": "nominal robot"},
    {"scenario": "random_force", "what": f"every {FORCE_EVERY} steps a {FORCE_RANGE[0]:.0f}-{FORCE_RANGE[1]:.0f} N push "
                                         "for one control period, random direction, at the end-effector link's centre of mass"},
    {"scenario": "payload", "what": f"{PAYLOAD_RANGE[0]}-{PAYLOAD_RANGE[1]} kg point mass on the hand (quadruped: the trunk)"},
    {"scenario": "param_uncertainty", "what": f"each link's mass and inertia x U(1 +- {MASS_INERTIA_SPREAD}), each joint's "
                                              f"friction x U(1 +- {FRICTION_SPREAD}), simulated robot only"},
    {"scenario": "mixed", "what": "payload and parameter uncertainty"},
]).set_index("scenario").style.set_properties(**{"text-align": "left"})

# %% [markdown]
# Every disturbance is drawn afresh for each episode from that episode's seed, so nothing
# accumulates across episodes. The controllers keep their nominal parameters. Each seed's episodes
# have their own references, the same in every scenario, and every controller meets the same
# references and disturbances. Meta-LF-PID is the checked zero-shot prediction of
# {doc}`05_meta_training` that {doc}`06_ppo_adaptation` started PPO from. Meta-LF-PID+RL adds the
# policy selected there, which adapts the scales online. Z-N and the manual fuzzy-PID are the
# baselines.
#
# Laikago's base is fixed, so a payload on its trunk loads no joint (and PyBullet would free a
# fixed base that is given mass, so it is not applied). On Laikago the payload scenario therefore
# equals "none", and mixed equals parameter uncertainty.

# %%
def specs(robot, rl_policy):
    theta = load_params(ch.upstream("06_ppo_adaptation") / "params" / f"{robot.name}-meta.json", robot).pack()
    return [ControllerSpec("Meta-LF-PID", theta),
            ControllerSpec("Meta-LF-PID+RL", theta, policy=str(rl_policy)),
            ControllerSpec("Z-N", pid_theta(robot, ziegler_nichols(robot, seed=seed).gains).pack()),
            ControllerSpec("manual fuzzy-PID", manual_fuzzy_theta(robot.n_dof).pack())]


controllers = {r: specs(bases[r], runs / r / "best_model.zip") for r in platforms}
cells = [{"robot": r, "scenario": sc, "seed": s} for r in platforms for sc in SCENARIOS for s in range(sz["seeds"])]
t0 = time.perf_counter()
records = sweep(cells, controllers, ch.dir, sz["episodes"], sz["steps"], workers=sz["workers"], scheduler=ch.scheduler,
                progress=False)
sweep_wall = time.perf_counter() - t0
rows = [{"robot": rec["robot"], "scenario": rec["scenario"], "seed": rec["seed"], "controller": name, **{
         k: ep[k] for k in ("mae_deg", "rmse_deg", "max_deg", "std_deg", "stable")}}
        for rec in records for name, eps in rec["episodes"].items() for ep in eps]
episodes = pd.DataFrame(rows)
episodes.to_csv(ch.dir / "episodes.csv", index=False)
pd.DataFrame([{"cells": len(cells), "episodes": len(episodes), "steps per episode": sz["steps"],
               "unstable episodes": int((~episodes.stable).sum())}])

# %% [markdown]
# ## Across seeds
#
# Per platform, scenario and controller: the mean over seeds of each seed's mean MAE (degrees),
# the standard deviation across seeds, and a 95 % bootstrap interval of the mean. Unstable
# episodes are counted and left out of the means.

# %%
per_seed = (episodes[episodes.stable].groupby(["robot", "scenario", "controller", "seed"])["mae_deg"].mean()
            .unstack("seed"))
rng = np.random.default_rng(seed)
across = pd.DataFrame({"mean MAE (deg)": per_seed.mean(axis=1), "std across seeds": per_seed.std(axis=1),
                       "CI 2.5 %": [bootstrap_ci(v, rng)[0] for v in per_seed.to_numpy()],
                       "CI 97.5 %": [bootstrap_ci(v, rng)[1] for v in per_seed.to_numpy()]})
across["unstable episodes"] = (~episodes.set_index(["robot", "scenario", "controller"]).stable).groupby(level=[0, 1, 2]).sum()
across = across.reindex(pd.MultiIndex.from_product([platforms, SCENARIOS, [c.name for c in controllers[platforms[0]]]]))
across.style.format(precision=3, na_rep="-")

# %% [markdown]
# Meta-LF-PID+RL against Meta-LF-PID, paired by seed: the share of seeds where RL lowers the MAE,
# the mean relative improvement, and the Wilcoxon signed-rank p-value.

# %%
def improvement(r, sc):
    b, a = per_seed.loc[(r, sc, "Meta-LF-PID")], per_seed.loc[(r, sc, "Meta-LF-PID+RL")]
    return 100 * (b - a) / b


paired = pd.DataFrame({(r, sc): paired_comparison(per_seed.loc[(r, sc, "Meta-LF-PID")], per_seed.loc[(r, sc, "Meta-LF-PID+RL")])
                       for r in platforms for sc in SCENARIOS}).T
paired.index.names = ["robot", "scenario"]
paired.style.format({"seeds": "{:.0f}", "share_helps": "{:.0%}", "improvement_pct": "{:.2f}", "p_value": "{:.3g}"})

# %% [markdown]
# ## Table 6: the representative seed and all seeds
#
# The rule, fixed before looking: per platform, the representative seed is the median seed by
# the average improvement over the five scenarios (`median_seed`). The paper picks seed 51 of 100
# as "near-median".

# %%
imp = {r: pd.DataFrame({sc: improvement(r, sc) for sc in SCENARIOS}) for r in platforms}
rep_seed = {r: median_seed(imp[r].mean(axis=1).to_dict()) for r in platforms}


def table6(r, seeds):
    t = pd.DataFrame({c: per_seed.xs((r, c), level=("robot", "controller"))[seeds].mean(axis=1)
                      for c in ("Meta-LF-PID", "Meta-LF-PID+RL")}).reindex(SCENARIOS)
    t.loc["average"] = t.mean()
    t["improvement (%)"] = 100 * (t["Meta-LF-PID"] - t["Meta-LF-PID+RL"]) / t["Meta-LF-PID"]
    return t


tables = {(r, kind): table6(r, [rep_seed[r]] if kind == "representative seed" else list(per_seed.columns))
          for r in platforms for kind in ("representative seed", "all seeds")}
pd.concat(tables, names=["platform", "seeds"]).style.format(precision=3)

# %%
r0 = platforms[0]
rep_tab = tables[(r0, "representative seed")].drop(index="average")
ch.glue("fig-robustness", plots.robustness_panels(rep_tab, imp[r0], rep_seed[r0]))

# %% [markdown]
# ```{glue:figure} fig-robustness
# :name: fig-robustness
#
# Robustness on the first platform: (a) MAE by scenario of Meta-LF-PID and Meta-LF-PID+RL on
# the representative seed, (b) the improvement there, (c) the average improvement of every seed,
# with the representative seed marked, and (d) the improvement per scenario over all seeds.
# ```
#
# ## The optimisation ceiling (Sec 6.2.3)
#
# The paper's rule: RL gains much where the per-joint errors of the meta baseline are
# heterogeneous (coefficient of variation CV > 0.4) and little where they are uniform
# (CV < 0.2). It is tested here on each platform and on the first variants of each (from
# {doc}`02_synthesis`), with no disturbance. Each gets its own checked zero-shot prediction and
# its platform's policy. CV is taken over the revolute joints' MAE. "Large" means above the median
# gain of all the points and "minimal" below it, so the rule is judged by rank, not by a threshold
# of its own.

# %%
syn = ch.upstream("02_synthesis")
ceiling_robots = {}                                     # robot spec -> (Robot, its platform)
for r in platforms:
    ceiling_robots[r] = (bases[r], r)
    for v in read_variants(syn / r)[1:1 + sz["ceiling_variants"]]:
        ceiling_robots[v["urdf"]] = (load_robot(v["urdf"]), r)


def meta_specs(robot, platform):
    theta = checked_prediction(robot, meta.predict(robot))[0].pack()
    return [ControllerSpec("Meta-LF-PID", theta),
            ControllerSpec("Meta-LF-PID+RL", theta, policy=str(runs / platform / "best_model.zip"))]


ceiling_specs = {u: controllers[u][:2] if u in platforms else meta_specs(rb, p) for u, (rb, p) in ceiling_robots.items()}
ceiling_cells = [{"robot": u, "scenario": "none", "seed": s} for u in ceiling_specs for s in range(sz["ceiling_seeds"])]
ceiling_records = sweep(ceiling_cells, ceiling_specs, ch.dir / "ceiling", sz["episodes"], sz["steps"],
                        workers=sz["workers"], scheduler=ch.scheduler, progress=False)
points = []
for u, (rb, platform) in ceiling_robots.items():
    mine = [rec for rec in ceiling_records if rec["robot"] == rb.name]
    rev = rb.revolute
    pj = {c: np.mean([ep["per_joint_mae"] for rec in mine for ep in rec["episodes"][c] if ep["stable"]], axis=0)
          for c in ("Meta-LF-PID", "Meta-LF-PID+RL")}
    b, a = pj["Meta-LF-PID"][rev], pj["Meta-LF-PID+RL"][rev]
    points.append({"robot": rb.name, "platform": platform, "CV of per-joint MAE": coefficient_of_variation(b),
                   "mean per-joint MAE (deg)": float(b.mean()), "RL improvement (%)": float(100 * (b.mean() - a.mean()) / b.mean())})
ceiling = pd.DataFrame(points)
median_gain = ceiling["RL improvement (%)"].median()
ceiling["band"] = pd.cut(ceiling["CV of per-joint MAE"], [-np.inf, 0.2, 0.4, np.inf], labels=["< 0.2", "0.2-0.4", "> 0.4"])
rho = spearmanr(ceiling["CV of per-joint MAE"], ceiling["RL improvement (%)"])
ceiling.to_csv(ch.dir / "ceiling.csv", index=False)
ceiling.style.format(precision=3).hide(axis="index")

# %%
bands = ceiling.groupby("band", observed=False)["RL improvement (%)"].agg(["count", "mean"])
high, low = ceiling[ceiling.band == "> 0.4"], ceiling[ceiling.band == "< 0.2"]
rule = {"high_cv_points": len(high), "high_cv_large_share": float((high["RL improvement (%)"] > median_gain).mean()) if len(high) else None,
        "low_cv_points": len(low), "low_cv_minimal_share": float((low["RL improvement (%)"] <= median_gain).mean()) if len(low) else None,
        "spearman_rho": float(rho.statistic), "spearman_p": float(rho.pvalue)}
ch.glue("fig-ceiling-cv", plots.ceiling({p: ceiling[ceiling.platform == p]["CV of per-joint MAE"].to_numpy() for p in platforms},
                                        {p: ceiling[ceiling.platform == p]["RL improvement (%)"].to_numpy() for p in platforms}))
bands

# %% [markdown]
# ```{glue:figure} fig-ceiling-cv
# :name: fig-ceiling-cv
#
# Each platform and variant: the CV of its per-joint Meta-LF-PID errors (x axis here) against
# the improvement RL brought (y axis).
# ```
#
# The Spearman rank correlation between CV and RL gain is {glue:text}`ceiling-rho:.2f`
# (p = {glue:text}`ceiling-p:.2g`, {glue:text}`ceiling-n:d` points).

# %% [markdown]
# ## Cost of the sweep

# %%
steps_total = len(episodes) * sz["steps"]
cell_seconds = sum(rec["seconds"] for rec in records)     # each cell runs on one core
throughput = steps_total / cell_seconds
paper = load_profile("paper")["robustness"]
paper_steps = len(platforms) * len(SCENARIOS) * paper["seeds"] * paper["episodes"] * paper["steps"] * 4
cost = pd.DataFrame([{"simulated steps": steps_total, "core-seconds": cell_seconds, "wall (s), this execution": sweep_wall,
                      "steps / s / core": throughput, "paper profile steps": paper_steps,
                      "paper profile, projected hours on 2 cores": paper_steps / (throughput * 2) / 3600}])
cost.style.format(precision=1)

# %% [markdown]
# The throughput comes from the time each cell took on its core, as the cell recorded it, so a
# resumed sweep reports the same figure. The wall time counts only the cells that ran in this
# execution; cells finished earlier are read from disk.
#
# ## The paper's claims beside these measurements

# %%
claims = paper_claims()
own = {p: ceiling[ceiling.robot == p].iloc[0] for p in platforms}      # the platforms themselves
r_fr = "franka" if "franka" in platforms else r0
t6 = tables[(r_fr, "representative seed")]
avg_imp = imp[r_fr].mean(axis=1)
rank = float((avg_imp < avg_imp.loc[rep_seed[r_fr]]).mean())
measured = {
    "C32": {sc: [float(t6.loc[sc, "Meta-LF-PID"]), float(t6.loc[sc, "Meta-LF-PID+RL"]), float(t6.loc[sc, "improvement (%)"])]
            for sc in t6.index},
    "C33": {"percent": [float(avg_imp.mean()), float(avg_imp.std())]},
    "C34": {"representative_seed": int(rep_seed[r_fr]), "percentile": rank},
    "C35": {"every_scenario": bool(all(paired.loc[(r, sc), "improvement_pct"] > 0 for r in platforms for sc in SCENARIOS)),
            **{r: {sc: bool(paired.loc[(r, sc), "improvement_pct"] > 0) for sc in SCENARIOS} for r in platforms}},
    "C36": {**rule, "holds": (bool(rule["high_cv_large_share"] >= 0.5 and rule["low_cv_minimal_share"] >= 0.5)
                              if rule["high_cv_points"] and rule["low_cv_points"] else None)},
    "C37": {p: {"mean_per_joint_mae": float(own[p]["mean per-joint MAE (deg)"]), "rl_improvement": float(own[p]["RL improvement (%)"])}
            for p in platforms},
}
# the paper's reading: below 5 deg per joint, RL gains little (here: under 5 %)
measured["C37"]["holds"] = bool(all(v["rl_improvement"] < 5.0 for v in measured["C37"].values() if v["mean_per_joint_mae"] < 5.0))
robust_claims = pd.DataFrame([{"id": cid, "what": claims[cid]["what"], "paper": str(claims[cid]["paper"]),
                               "measured": str(rounded(val))} for cid, val in measured.items()]).set_index("id")
robust_claims.style.set_properties(**{"text-align": "left"})

# %%
ch.glue("ceiling-rho", rule["spearman_rho"])
ch.glue("ceiling-p", rule["spearman_p"])
ch.glue("ceiling-n", len(ceiling))
ch.glue("rob-seeds", sz["seeds"])
ch.glue("rob-rep-seed", int(rep_seed[r_fr]))
ch.glue("rob-avg-imp", float(avg_imp.mean()))
ch.glue("paper-avg-imp", claims["C33"]["paper"]["percent"][0])
ch.glue("paper-avg-imp-std", claims["C33"]["paper"]["percent"][1])
ch.glue("paper-mae-none", claims["C32"]["paper"]["none"][0])
ch.glue("paper-mae-mixed", claims["C32"]["paper"]["mixed"][0])
ch.glue("rob-avg-imp-std", float(avg_imp.std()))
ch.glue("rob-share-helps", float(paired["share_helps"].astype(float).mean()))
franka_meta = tables[(r_fr, "all seeds")].drop(index="average")["Meta-LF-PID"]
ch.glue("rob-min-mae", float(franka_meta.min()))
ch.glue("rob-max-mae", float(franka_meta.max()))
ch.glue("ceiling-low", rule["low_cv_points"])
ch.glue("ceiling-high", rule["high_cv_points"])
ch.glue("ceiling-high-large", rule["high_cv_large_share"] if rule["high_cv_large_share"] is not None else float("nan"))
_ = ch.summary({
    "table6": {f"{r}/{k}": t.to_dict() for (r, k), t in tables.items()},
    "paired": {f"{r}/{sc}": row.to_dict() for (r, sc), row in paired.iterrows()},
    "representative_seed": rep_seed,
    "ceiling": ceiling.drop(columns="band").to_dict(orient="records"),
    "sweep": {"cells": len(cells), "episodes": len(episodes), "steps": steps_total, "wall_seconds": sweep_wall,
              "core_seconds": cell_seconds,
              "steps_per_second_per_core": throughput, "paper_projected_hours_2_cores": float(cost.iloc[0, -1])},
    "measured": json.loads(json.dumps(measured, default=float)),
})

# %% [markdown]
# ## Findings
#
# Over {glue:text}`rob-seeds:d` seeds, RL changes Franka's MAE by {glue:text}`rob-avg-imp:.2f` %
# on average over the scenarios (standard deviation across seeds {glue:text}`rob-avg-imp-std:.2f` %;
# the paper: {glue:text}`paper-avg-imp:.2f` +- {glue:text}`paper-avg-imp-std:.2f` % over 100 seeds). Averaged over platforms and scenarios, RL lowers the
# MAE on {glue:text}`rob-share-helps:.0%` of the seeds. The representative seed by the median rule
# is {glue:text}`rob-rep-seed:d`. The paper's Table 6 errors grow from
# {glue:text}`paper-mae-none:.1f`° without disturbance to {glue:text}`paper-mae-mixed:.1f`° in the
# mixed scenario. Here Meta-LF-PID's MAE on Franka, averaged over the seeds, ranges
# from {glue:text}`rob-min-mae:.3f`° to {glue:text}`rob-max-mae:.3f`° across the five scenarios.
#
# The ceiling rule cannot be judged whole here: {glue:text}`ceiling-low:d` of the
# {glue:text}`ceiling-n:d` points have CV < 0.2 and {glue:text}`ceiling-high:d` have CV > 0.4. Of
# the latter, {glue:text}`ceiling-high-large:.0%` gain more than the median point does.
