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

# %% tags=["hide-input"]
import time

import numpy as np
import pandas as pd

from lfpid import scenarios
from lfpid.artifacts import read_json
from lfpid.baselines import ziegler_nichols
from lfpid.bench import sweep_bench
from lfpid.book import plots
from lfpid.book.chapter import Chapter, interval_cell, styled
from lfpid.book.claims import claims_table
from lfpid.book.costs import loop_speeds, sweep_cost
from lfpid.book.findings.robustness import robustness_claims_of, robustness_findings
from lfpid.ceiling import CV, GAIN, ceiling_study, ceiling_test, per_platform
from lfpid.meta import MetaModel
from lfpid.paramfile import load_params
from lfpid.representative import scenario_tables
from lfpid.robots import load_robot
from lfpid.robustness import (across_seeds, book_controllers, episode_frame, improvement_by_seed, improvement_iqm,
                              paired_by_scenario, per_seed_mae, sweep)
from lfpid.scenarios import SCENARIOS

ch = Chapter("07_robustness", profile, seed, artifacts)
ch.banner()
sz = ch.sizes
meta = MetaModel.load(ch.upstream("05_meta_training") / "meta.pt")
runs = ch.upstream("06_ppo_adaptation") / "runs"
platforms = [r for r in sz.robots if r in ch.synthesised_robots() and (runs / r / "best_model.zip").exists()]
bases = {r: load_robot(r) for r in platforms}
pd.Series(scenarios.describe(), name="what").to_frame().style.set_properties(**{"text-align": "left"})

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
params = ch.upstream("06_ppo_adaptation") / "params"
controllers = {r: book_controllers(b, load_params(params / f"{r}-meta.json", b).pack(), runs / r / "best_model.zip",
                                   ziegler_nichols(b, seed=seed).gains) for r, b in bases.items()}
cells = [{"robot": r, "scenario": sc, "seed": s, "pipeline": seed}
         for r in platforms for sc in SCENARIOS for s in range(sz.seeds)]
t0 = time.perf_counter()
records = sweep(cells, controllers, ch.dir, sz.episodes, sz.steps, workers=sz.workers, scheduler=ch.scheduler,
                progress=False)
sweep_wall = time.perf_counter() - t0
episodes = episode_frame(records)
episodes.to_csv(ch.dir / "episodes.csv", index=False)
pd.DataFrame([{"cells": len(cells), "episodes": len(episodes), "steps per episode": sz.steps,
               "unstable episodes": int((~episodes.stable).sum())}])

# %% [markdown]
# ## Across seeds
#
# Per platform, scenario and controller: the mean over seeds of each seed's mean MAE (degrees),
# the standard deviation across seeds, a 95 % bootstrap interval of the mean, and the
# interquartile mean (IQM, the mean of the middle half of the seeds, as rliable reports) with its
# own bootstrap interval. A diverged episode is a failure, counted beside the means in the
# divergence rate. Meta-LF-PID and Meta-LF-PID+RL, which RL is judged by, are both averaged over
# the same "paired episodes", those where both ran stable; a seed with no such episode has no
# figure and is counted under "failed seeds". The baselines' figures are over their own stable
# episodes.

# %%
rng = np.random.default_rng(seed)                 # every bootstrap of this chapter, in cell order
per_seed = per_seed_mae(episodes)
order = [(r, sc, c.name) for r in platforms for sc in SCENARIOS for c in controllers[r]]
styled(across_seeds(episodes, per_seed, rng, order))

# %% [markdown]
# A seed's figure is the mean over its episodes, so the spread across seeds is the spread of what
# one evaluation of this size would report; the bootstrap interval is the uncertainty of the mean
# over seeds, which shrinks as seeds are added while the spread does not.
#
# Meta-LF-PID+RL against Meta-LF-PID, paired by seed: the seeds with a figure on both sides
# ("pairs") and those where a side diverged, the mean relative improvement with its 95 % bootstrap
# interval, the Wilcoxon signed-rank p-value, the share of the pairs where RL lowers the MAE, and
# the paired episodes and each side's divergence rate.

# %%
paired = paired_by_scenario(per_seed, platforms, SCENARIOS, rng=rng, episodes=episodes)
styled(paired, {"share_helps": "{:.0%}", "improvement_pct": "{:.2f}", "p_value": "{:.3g}", "ci": interval_cell})

# %% [markdown]
# Pairing matters here: both controllers of a seed meet the same references and the same
# disturbances, so the per-seed difference removes what the seed itself contributes. The Wilcoxon
# signed-rank test asks whether those differences are centred on zero; with
# {glue:text}`rob-seeds:d` seeds its two-sided p-value cannot fall below
# {glue:text}`rob-min-p:.2g`, whatever the effect.
#
# Over all scenarios at once, per platform: RL's per-seed improvement (%) pooled over every
# (scenario, seed), its mean and its IQM, with a stratified bootstrap interval of the IQM that
# resamples the seeds within each scenario, so that every scenario keeps its weight. A
# (scenario, seed) without a paired episode is a failed run, counted.

# %%
imp = {r: improvement_by_seed(per_seed, r, SCENARIOS) for r in platforms}
overall = pd.DataFrame({r: improvement_iqm(imp[r], rng) for r in platforms}).T
styled(overall, {"mean (%)": "{:.2f}", "IQM (%)": "{:.2f}", "IQM CI": interval_cell, "runs": "{:.0f}",
                 "failed runs": "{:.0f}"})

# %% [markdown]
# ## Table 6: the representative seed and all seeds
#
# The rule, fixed before looking: per platform, the representative seed is the median seed by
# the average improvement over the five scenarios (`median_seed`). A seed that failed in a
# scenario has no average and cannot be chosen. The paper picks seed 51 of 100 as "near-median".
#
# A single seed's table is what the paper prints, and it is a sample of one: the "all seeds" rows
# below it are the same table averaged over every seed, which is the figure a second run of this
# study would come close to. The "average" row here averages the scenarios' MAEs first and then
# takes the improvement of those averages; it is not the mean of the scenarios' improvements,
# which would weight a scenario with small errors as much as one with large errors. The MAEs are
# over the paired episodes, with the failed seeds and each side's divergence rate beside them.

# %%
seed_tables = scenario_tables(per_seed, imp, SCENARIOS, episodes)
styled(pd.concat(seed_tables.tables, names=["platform", "seeds"]))

# %%
r0 = platforms[0]
ch.glue("fig-robustness", plots.robustness_panels(seed_tables.representative(r0).drop(index="average"), imp[r0],
                                                  seed_tables.average[r0], seed_tables.seed[r0]))

# %% [markdown]
# ```{glue:figure} fig-robustness
# :name: fig-robustness
# :alt: Four panels of the robustness sweep: MAE by scenario, the improvement, its spread over seeds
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
# of its own. A point's figures are over its episodes where both controllers ran stable, with
# each side's divergence rate beside them; a point without such an episode has no figures and is
# counted out of the rule.

# %%
ceiling = ceiling_study(bases, controllers, meta, ch.upstream("02_synthesis"), runs, ch.dir / "ceiling", sz,
                        pipeline=seed, scheduler=ch.scheduler)
ceiling.to_csv(ch.dir / "ceiling.csv", index=False)
styled(ceiling).hide(axis="index")

# %%
rule = ceiling_test(ceiling, rng)               # over the points with figures
ch.glue("fig-ceiling-cv", plots.ceiling(per_platform(ceiling, CV), per_platform(ceiling, GAIN), x_label=CV))
ceiling.groupby("band", observed=False)[GAIN].agg(["count", "mean"])

# %% [markdown]
# ```{glue:figure} fig-ceiling-cv
# :name: fig-ceiling-cv
# :alt: Scatter of the per-joint error CV of each robot against the improvement RL brought
#
# Each platform and variant: the CV of its per-joint Meta-LF-PID errors (x axis here) against
# the improvement RL brought (y axis).
# ```
#
# The Spearman rank correlation between CV and RL gain is {glue:text}`ceiling-rho:.2f`
# ({glue:text}`ceiling-rho-ci` by resampling the points; p = {glue:text}`ceiling-p:.2g`,
# {glue:text}`ceiling-n:d` points).

# %% [markdown]
# ## Cost of the sweep
#
# The sweep is the book's longest stage at the paper's sizes: every controller, scenario, seed and
# episode is a full closed-loop run. Its throughput here sets the projection of the paper profile
# in {doc}`10_claims`.

# %%
cost = sweep_cost(records, len(episodes) * sz.steps, sweep_wall, len(platforms), len(SCENARIOS),
                  len(controllers[platforms[0]]), sz.workers)
cost.table().style.format(precision=1, na_rep="not measured")

# %% [markdown]
# The throughput comes from the time each cell took on its core, as the cell recorded it, so a
# resumed sweep reports the same figure. The wall time counts only the cells that ran in this
# execution; cells finished earlier are read from disk. The speedup is the cells' summed seconds
# over the time in which at least one of them ran (`costs.measured_speedup`): how many of the
# cores the sweep kept busy, the same whether the cells ran now or were read back. The projection
# divides by it; it is not measured when too few cells ran to fill the cores once, and the
# projection then assumes every core busy.
#
# Beside the plain PID loop, timed in alternating pairs in one process (`bench.sweep_bench`, on
# {glue:text}`bench-robot` with this profile's episode length), a sweep cell runs at
# {glue:text}`sweep-ratio:.2f` of the loop's steps per second, and the loop at
# {glue:text}`pid-to-raw:.2f` of the bare simulation step's. The floor of any loop that senses and
# acts every period through PyBullet is its three calls alone (set the torques, step, read the
# joint states; `bench.floor_loop`): the PID loop runs at {glue:text}`pid-to-floor:.2f` of it, a
# sweep cell at {glue:text}`sweep-to-floor:.2f`. Of a cell's time, the simulation
# takes {glue:text}`share-simulation:.0%`, the state read {glue:text}`share-state:.0%`, the
# controllers {glue:text}`share-controller:.0%`, the RL policy {glue:text}`share-policy:.0%`, the
# disturbances {glue:text}`share-disturbance:.0%` and the rest (the episode's bookkeeping, the
# cell's setup) {glue:text}`share-rest:.0%` (cProfile's own time per function, by `bench.PARTS`).

# %%
bench = sweep_bench(spec=platforms[0], steps=sz.steps, rounds=5, seed=seed)
ch.glue_record(loop_speeds(bench))

# %% [markdown]
# ## The paper's claims beside these measurements
#
# The measured values the ledger of {doc}`10_claims` judges: Table 6 at the representative seed
# (C32), its MAE over every joint as the paper prints it (a finger's metres read as degrees,
# `metrics.printed_mae`), with the revolute-joint table above riding beside it; the average
# improvement over the seeds (C33), where the representative seed falls among them (C34),
# whether RL helps in every scenario on every platform (C35), and the two ceiling claims (C36,
# C37). Verdicts are left to the ledger.

# %%
r_fr = "franka" if "franka" in platforms else platforms[0]       # Table 6 is the paper's Franka table
ppo_steps = read_json(runs.parent / "summary.json")["runs"][f"main/{r_fr}"]["timesteps"]    # the policy's budget
measured = robustness_claims_of(episodes, seed_tables, paired, rule, ceiling, r_fr, ppo_steps)
claims_table(measured).style.set_properties(**{"text-align": "left"})

# %% tags=["hide-input"]
found = robustness_findings(measured, r_fr, bases[r_fr].name, len(ceiling), overall.loc[r_fr], paired["share_helps"],
                            seed_tables.all_seeds(r_fr).drop(index="average")["Meta-LF-PID"], sz.seeds)
ch.glue_record(found)
_ = ch.summary({
    "scenario_table": {f"{r}/{k}": t.to_dict() for (r, k), t in seed_tables.tables.items()},
    "paired": {f"{r}/{sc}": row.to_dict() for (r, sc), row in paired.iterrows()},
    "overall": overall.to_dict(orient="index"),
    "divergence": measured["C33"]["divergence"],
    "representative_seed": seed_tables.seed,
    "ceiling": ceiling.drop(columns="band").to_dict(orient="records"),
    "sweep": {"cells": len(cells), "episodes": len(episodes), **cost.summary(bench)},
    "measured": measured,
})

# %% [markdown]
# ## Findings
#
# Over {glue:text}`rob-seeds:d` seeds, RL changes {glue:text}`rob-platform`'s MAE by
# {glue:text}`rob-avg-imp:.2f` % on average over the scenarios (standard deviation across seeds
# {glue:text}`rob-avg-imp-std:.2f` %; the paper: {glue:text}`paper-avg-imp:.2f` +-
# {glue:text}`paper-avg-imp-std:.2f` % over 100 seeds). {glue:text}`rob-failed-seeds:d` seeds
# failed in some scenario, with no episode there that both controllers ran stable, and are
# counted out of that average. Pooled over every scenario and seed, the IQM of the improvement is
# {glue:text}`rob-iqm:.2f` % ({glue:text}`rob-iqm-ci`). Over the whole sweep on
# {glue:text}`rob-platform`, Meta-LF-PID diverged on {glue:text}`rob-div-meta:.1%` and
# Meta-LF-PID+RL on {glue:text}`rob-div-rl:.1%` of the {glue:text}`rob-episodes:d` episodes, and
# {glue:text}`rob-paired:d` of them, stable on both sides, carry the paired figures.
#
# RL's 95 % interval of the mean per-seed improvement lies above zero in {glue:text}`rob-helps`
# and below zero in {glue:text}`rob-hurts`; elsewhere it spans zero. Averaged over platforms and
# scenarios, RL lowers the MAE on {glue:text}`rob-share-helps:.0%` of the paired seeds. The
# representative seed by the median rule is {glue:text}`rob-rep-seed:d`. The paper's Table 6
# errors grow from {glue:text}`paper-mae-none:.1f`° without disturbance to
# {glue:text}`paper-mae-mixed:.1f`° in the mixed scenario. Here Meta-LF-PID's MAE on
# {glue:text}`rob-platform`, averaged over the seeds, ranges from {glue:text}`rob-min-mae:.3f`° to
# {glue:text}`rob-max-mae:.3f`° across the five scenarios.
#
# The ceiling rule {glue:text}`ceiling-verdict`: {glue:text}`ceiling-low:d` of the
# {glue:text}`ceiling-n:d` points have CV < 0.2 and {glue:text}`ceiling-high:d` have CV > 0.4
# ({glue:text}`ceiling-out:d` more had no episode stable on both sides and are counted out).
# {glue:text}`ceiling-shares`.
