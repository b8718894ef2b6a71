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
# # Hybrid DE + Nelder-Mead labelling
#
# This chapter gives every variant of {doc}`02_synthesis` its label: the LF-PID parameters found by
# differential evolution followed by a Nelder-Mead polish (Algorithm 2, Sec 3.3.2). The objective is
# the joint-space RMSE over $T$ steps at 240 Hz on one seeded reference per variant. The chapter
# then checks that the labels are genuine optima and measures what labelling costs. It regenerates
# claims C11 and C13.

# %% tags=["parameters"]
profile = "default"
seed = 0
artifacts = "artifacts"

# %% tags=["hide-input"]
import time
from dataclasses import asdict

import numpy as np
import pandas as pd

from lfpid.bench import labelling_bench, labelling_speedup
from lfpid.book import plots
from lfpid.book.chapter import Chapter
from lfpid.book.claims import paper
from lfpid.book.costs import measured_speedup
from lfpid.book.findings.dataset import labelling_findings
from lfpid.labelling import SUBSPACE, audit_dataset, label_dataset, read_labels
from lfpid.labelstats import (audit_table, convergence_bands, error_summary, errors_by_robot, every_label, label_costs,
                              label_table, per_robot_errors)

ch = Chapter("03_labelling", profile, seed, artifacts)
ch.banner()
budget = ch.sizes.budget
workers = ch.sizes.workers

# %% [markdown]
# ## What is searched
#
# The paper's budget (population 8, 15 generations, 20 polish iterations) spread over the full
# $330n$-dimensional $\theta$ samples about 150 points of a 3000-dimensional box; no optimiser
# finds an optimum that way. DE and the polish search instead a 9-D subspace that *generates* the
# full $\theta$. It holds the shared normalised base gains (each joint's gain unit lets one value
# fit every joint), the shared fuzzy input scales, and the amplitude of the textbook rule table as
# the TS consequents of each gain. The stored label is always the full $330n$-vector. The first DE
# member is the default PID of {doc}`01_platforms`, so no label is worse than it. The bounds: the
# base gains and the input scales are searched as powers of ten, the rule-table amplitudes
# $a_p, a_i, a_d$ on a linear scale, where 0 is no rule table at all.

# %%
pd.DataFrame(SUBSPACE, columns=["z", "lower", "upper"]).set_index("z").T

# %% [markdown]
# The budget of this profile, per variant: DE's population and generations, the evaluations of
# the Nelder-Mead polish, and the control periods $T$ of each run of the objective. A variant costs
# at most population x (generations + 1) + polish evaluations, each of them one run of $T$ steps:

# %%
pd.DataFrame([{**asdict(budget), "evaluations": budget.evals, "workers": workers}])

# %% [markdown]
# ## Labelling every variant
#
# Variants are labelled in parallel through joblib (or a Dask cluster, with `lfpid label
# --scheduler`). Each label is written atomically as it arrives, and an interrupted run resumes
# without redoing finished variants. A label is reused only if the variant, the budget, the seed
# and the code that computes it are all unchanged.

# %%
robots = ch.synthesised_robots()
t0 = time.perf_counter()
for name in robots:
    label_dataset(ch.upstream("02_synthesis") / name, budget, seed=seed, workers=workers, scheduler=ch.scheduler,
                  out=ch.dir / name)
wall = time.perf_counter() - t0
labels = {name: read_labels(ch.dir / name) for name in robots}
table = label_table(labels)
table.to_csv(ch.dir / "labels.csv", index=False)
per_robot_errors(table).style.format(precision=3)

# %% [markdown]
# Label errors (RMSE in degrees over the revolute joints) per robot. The paper's labels average
# {glue:text}`paper-rmse-mean`° ± {glue:text}`paper-rmse-std`° (range
# {glue:text}`paper-rmse-lo`-{glue:text}`paper-rmse-hi`°). Here the mean is
# {glue:text}`rmse-mean:.3f`° (range {glue:text}`rmse-min:.3f`-{glue:text}`rmse-max:.3f`°): the
# paper's mean is {glue:text}`rmse-ratio:.3g` times this one. The gains here are normalised per
# joint by its gain unit ({doc}`01_platforms`), which bears on any comparison of the two; the
# claims ledger ({doc}`10_claims`) judges C11. {numref}`fig-label-errors` shows the distribution,
# {numref}`fig-convergence` how the search converges.

# %%
ch.glue("fig-label-errors", plots.per_robot_histogram(errors_by_robot(table, robots), "label RMSE (deg)", log=True))
ch.glue("fig-convergence", plots.convergence(convergence_bands(labels)))

# %% [markdown]
# ```{glue:figure} fig-label-errors
# :name: fig-label-errors
# :alt: Strip plot of the label error of every variant on a log axis, one column per robot
#
# Label error (RMSE over the labelling reference, degrees, log scale) of every variant, per robot.
# ```
#
# ```{glue:figure} fig-convergence
# :name: fig-convergence
# :alt: Best objective against evaluations, a median line and a shaded band for each robot
#
# Best objective so far against objective evaluations: median over the variants of each robot,
# with the 10-90 % band. The first evaluation is the default PID.
# ```
#
# ## Are the labels genuine optima?
#
# For the first variants of each robot ({glue:text}`n-audited:d` per robot), on the variant's own
# labelling reference: the label against the default PID and against Ziegler-Nichols tuned on that
# variant, and against {glue:text}`n-perturb:d` random perturbations of the *full* 330n-vector. Raw
# gains get $+\mathcal N(0, 0.1)$, scales $\times e^{\mathcal N(0, 0.1)}$, consequents $+\mathcal N(0, 0.1)$.
# Per audited variant, the table gives the RMSE of the label, of the default PID (`pid`) and of
# Z-N (`zn`, with the rule it used), the best and the median RMSE of the perturbations, the share
# of them that improve on the label, and whether the label beats each of the two baselines.

# %%
audit = audit_table(audit_dataset([ch.upstream("02_synthesis") / n for n in robots], [ch.dir / n for n in robots],
                                  ch.sizes.checks, seed, budget.steps, ch.sizes.perturbations, workers))
audit.to_csv(ch.dir / "audit.csv", index=False)
audit.style.format(precision=4, subset=["label", "pid", "zn", "perturbed_min", "perturbed_median", "improving_share"])

# %% [markdown]
# RMSE in degrees. The label beats the default PID on {glue:text}`beats-pid:d` and Z-N on
# {glue:text}`beats-zn:d` of the {glue:text}`n-audit-total:d` audited variants.
# {glue:text}`improving-share:.1%` of the random full-theta perturbations improve on their label,
# the best of them by {glue:text}`best-gain:.1%`. Where perturbations do improve, the label is the
# optimum of the 9-D subspace, not of all 330n dimensions: the subspace is a choice this book
# makes and says so.

# %% [markdown]
# ## What labelling costs
#
# Per variant, the simulated steps and seconds each worker measured, and the same scaled to the
# paper's budget of {glue:text}`paper-evals:d` evaluations (Table C.1: 30-60 s per variant). A DE
# trial's run stops as soon as it is certain to lose against the member it was bred for
# (`labelling.Objective`): the search, and so every label, is what it would have been, and
# {glue:text}`cut-short:.0%` of all runs were cut short that way. The 2-worker speedup is measured
# side by side: the same four KUKA variants labelled with one worker, then with two.

# %%
speed = labelling_speedup(seed=seed)
evaluation = labelling_bench(steps=budget.steps, seed=seed)
cost = label_costs(labels, paper("C13")["evals"])
cost.table().style.format(precision=2)

# %% [markdown]
# Two workers label {glue:text}`speedup:.2f`x faster than one (goal: 1.8x). By its own worker's
# clock, each variant takes {glue:text}`slowdown:.2f`x as long when two run at once as when one
# runs alone, which by itself caps the speedup at 2 / {glue:text}`slowdown:.2f` =
# {glue:text}`speedup-cap:.2f`x; the parallel layer (dispatch, start-up, uneven finishing) keeps
# {glue:text}`parallel-share:.0%` of that cap. Each worker runs the same single-threaded PyBullet,
# so a per-variant slowdown above 1 points at the two processes competing for the machine's
# shared caches and memory bandwidth. This chapter's labelling took
# {glue:text}`wall-minutes:.1f` min of wall time (0 when everything was resumed).
#
# One evaluation of the objective (the controller built from its theta, the run, its RMSE) runs at
# {glue:text}`eval-ratio:.2f` of the plain PID loop's steps per second, timed beside it in
# alternating pairs (`bench.labelling_bench`). Labelling as a whole, by each worker's clock, ran at
# {glue:text}`worker-ratio:.2f` of that loop: it adds DE's own work, runs that stop early (where
# start-up weighs more), and two workers sharing the machine.

# %% tags=["hide-input"]
found = labelling_findings(table["rmse"], audit, ch.sizes.checks, ch.sizes.perturbations, cost.overall, speed,
                           evaluation, wall)
ch.glue_record(found)
_ = ch.summary({
    "labelled": len(table), "labelled_per_robot": table.groupby("robot").size().to_dict(),
    "rmse": error_summary(table),
    **cost.overall,
    "speedup_2_workers": speed["labelling_speedup_2_workers"],
    "per_variant_slowdown_2_workers": speed["labelling_per_variant_slowdown_2_workers"],
    "audit": {"beats_pid": found.beats_pid, "beats_zn": found.beats_zn, "audited": found.n_audit_total,
              "improving_share": found.improving_share,
              "best_perturbation_gain": float(np.max(1 - audit["perturbed_min"] / audit["label"]))},
    "budget": asdict(budget), "wall_seconds": wall,
    "labelling_ratio": evaluation["labelling_ratio"],
    "pid_loop_steps_per_s": evaluation["labelling_pid_loop_steps_per_s"],
    "speedup": measured_speedup(every_label(labels), workers),
})
