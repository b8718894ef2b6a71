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
# # Meta-learning: from robot features to LF-PID parameters
#
# This chapter trains the meta-network of Sec 3.2.1 on the filtered dataset of
# {doc}`04_filtering_stats`, as App A.1 prescribes, and asks what it is worth. It compares the
# per-joint head, which can tune any DOF count, with the paper's per-DOF head. It tests
# cross-platform transfer honestly by leaving a whole platform out. It sets zero-shot Meta-LF-PID
# beside Z-N, the manual fuzzy-PID and DE run on the platform itself.

# %% tags=["parameters"]
profile = "default"
seed = 0
artifacts = "artifacts"

# %% tags=["hide-input"]
from dataclasses import replace

import numpy as np
import pandas as pd

from lfpid import seeds
from lfpid.artifacts import read_json
from lfpid.baselines import ziegler_nichols
from lfpid.book import plots
from lfpid.book.chapter import Chapter
from lfpid.book.claims import claims_table
from lfpid.book.costs import method_costs
from lfpid.book.findings.meta import meta_findings
from lfpid.book.measured import meta_claims
from lfpid.dataset import PER_JOINT, load_dataset
from lfpid.labelling import read_labels
from lfpid.meta import TrainConfig, ablations, leave_one_platform_out, train
from lfpid.metaeval import (SPLITS, ablation_table, check_predictions, definitions, flat_nmae, lopo_table,
                            model_costs, nmae_by_definition, nmae_table, validation_pairs, validation_set,
                            zero_shot_controllers, zero_shot_figures)
from lfpid.paramfile import load_params
from lfpid.references import random_reference
from lfpid.robots import load_robot
from lfpid.tracking import PRINTED, tracking_runs, tracking_table

ch = Chapter("05_meta_training", profile, seed, artifacts)
ch.banner()
syn, lab = ch.upstream("02_synthesis"), ch.upstream("03_labelling")
robots = ch.synthesised_robots()
kept = set(read_json(ch.upstream("04_filtering_stats") / "summary.json")["kept_ids"])
samples = load_dataset([lab / r for r in robots], [syn / r for r in robots], ids=kept)
config = TrainConfig(epochs=ch.sizes.epochs, patience=ch.sizes.patience, seed=seed)
pd.DataFrame([{"samples": len(samples), **{f"{r} samples": sum(s.base == r for s in samples) for r in robots},
               "epochs (max)": config.epochs, "patience": config.patience, "validation": config.val_fraction}])

# %% [markdown]
# ## Training both heads on the paper's random split
#
# Adam (learning rate $10^{-3}$, weight decay $10^{-5}$), batch 32, weighted MSE with
# $w_v \propto 1/\text{label error}$, early stopping 50 epochs after the best validation loss on
# a 20 % random split (the paper's seed 42; here the pipeline seed's split stream,
# `seeds.meta_split`, so that every pipeline seed splits afresh), with the best epoch's weights restored
# ({numref}`fig-meta-curves`). Batches never mix DOF counts, because the per-DOF head has one
# output layer per count.

# %%
models = {head: train(samples, replace(config, head=head)) for head in ("joint", "dof")}
models["joint"].save(ch.dir / "meta.pt")        # the Meta-LF-PID initialisation of chapter 06
ch.glue("fig-meta-curves", plots.training_curves({h: m.history for h, m in models.items()}))
defs = definitions(models["joint"], samples)      # both heads train on one split: one set of varying columns
nmae = nmae_by_definition(models, samples, defs)
nmae_table(nmae, defs).style.format(precision=2, na_rep="-")

# %% [markdown]
# ```{glue:figure} fig-meta-curves
# :name: fig-meta-curves
# :alt: Training and validation loss curves against epoch for the two network heads
#
# Training (solid) and validation (dashed) loss of the per-joint and the per-DOF head; the dotted
# line marks the epoch whose weights were restored.
# ```
#
# NMAE is the mean absolute error in the normalised $[0, 1]$ target space, in percent, per robot
# type (Table E.1; the paper gives 2.9-3.6 %). Each target column is normalised by the range of the
# training labels (widened by 10 %), so an NMAE of a few percent means a prediction within a few
# percent of that range, whatever the parameter's unit. A robot type missing from a split shows a
# dash: the random split need not put every base robot on both sides.
#
# The table gives NMAE twice. A label here is 9 numbers (shared gains, scales and rule-table
# amplitudes, {doc}`03_labelling`) expanded into the 330 values of every joint. In the training
# labels of this model (both heads train on the same split), {glue:text}`varying-columns:d` of the
# 330 columns vary: the 3 base gains, the 3 scales and {glue:text}`varying-consequents:d` rule
# consequents. The other {glue:text}`constant-columns:d` hold one value in every label. A constant
# column normalises to exactly 0.5, which a sigmoid head outputs at zero logits: a network learns
# it without reading anything from the features. The paper's definition averages over all 330
# columns. Were the constant ones predicted exactly, it would be the varying-column NMAE times
# {glue:text}`dilution:.3f`, whatever the network learned; a network that has not yet learned
# them is charged for them instead. The "varying columns" NMAE is the error on the values that
# carry information. The book reports both and judges C15-C17 on the varying columns
# ({doc}`../deviations`).
#
# The two heads differ in what they can be asked. The per-DOF head has one output layer per DOF
# count seen in training and refuses any other count; the per-joint head decodes each joint from
# the robot's features and the joint's own descriptors (inertia, effort, damping, friction, range,
# place in the chain), so it tunes a robot of any size. That is why `lfpid tune` and the rest of
# the book use the per-joint head.
#
# Sizes, training time and inference latency per robot (paper: 104,789 parameters, 5-8 min,
# 0.8 ms). Latency is the fastest of seven timed blocks of the numpy forward pass, features in,
# parameters out; a slower block measures the other processes on a shared machine, not this code.

# %%
bases = {r: load_robot(r) for r in robots}
cost = model_costs(models, bases)
cost.style.format(precision=1)

# %% [markdown]
# {numref}`fig-meta-scatter` sets the per-joint head's predictions for the validation robots
# against their labels, on the varying columns (the constant ones would pile up at 0.5).

# %%
val = validation_set(models["joint"], samples)
pairs = validation_pairs(models["joint"], val, defs.columns, seed)
ch.glue("fig-meta-scatter", plots.prediction_vs_label(pairs.predicted, pairs.labelled, pairs.robots))

# %% [markdown]
# ```{glue:figure} fig-meta-scatter
# :name: fig-meta-scatter
# :alt: Scatter of predicted against labelled normalised parameters with the identity line
#
# Predicted against labelled parameters of the validation robots, normalised, a random subset of
# the values of the varying columns.
# ```
#
# ## Leave one platform out
#
# The random split puts variants of the same base robots on both sides, so a validation robot is a
# perturbed copy of a robot whose other variants were trained on. The paper's cross-platform
# claim needs more: train without *any* variant of one platform, then tune that platform zero-shot.

# %%
lopo = leave_one_platform_out(samples, replace(config, head="joint"))
lopo_nmae = lopo_table(lopo, models["joint"], samples, robots, defs)     # in the random-split model's normalisation
lopo_nmae.style.format(precision=2)

# %% [markdown]
# Each left-out model is trained on the other platforms' variants only, with its own random split
# of them for early stopping. All the NMAE figures of this table are measured in the normalisation
# of the random-split model, and the varying columns are its own, so that models trained on
# different data are compared on one scale: a model's own normalisation would make its errors look
# smaller on exactly the targets it never saw, whose range it does not cover.
#
# ## Zero-shot Meta-LF-PID against the baselines
#
# On each base platform, the same held-out test references (drawn from a stream no labelling or
# training run used) for every controller. Z-N is tuned on the platform. The manual fuzzy-PID is
# the textbook table. DE is the platform's own label: DE + Nelder-Mead on the platform itself at
# this profile's budget. Meta-LF-PID is the per-joint model's zero-shot prediction, from the
# random-split model (the platform's variants were in training) and from the leave-one-out model
# (they were not), each as predicted and after the stability check that `lfpid tune` applies
# (`checked_prediction`: runs on references of its own on which every joint visits the four
# corners of the reference distribution, and {glue:text}`check-extra:d` random ones, each also with
# every gain x{glue:text}`check-margin:g`, and holds of the nominal pose, from it and from
# {glue:text}`check-kicks:d` kicked starts; at gains x1 every joint must track, its mean error below
# {glue:text}`check-track:g` times the reference's mean swing; while a run diverges, the loop's
# bandwidth is scaled down by {glue:text}`check-backoff:g` at a time). MAE in degrees over revolute
# joints, mean over references.

# %%
test_rng = {r: seeds.platform_test(seed, k) for k, r in enumerate(robots)}
refs = {r: [random_reference(bases[r], test_rng[r]) for _ in range(ch.sizes.references)] for r in robots}
base_labels = {r: read_labels(lab / r)[f"{r}-base"] for r in robots}
checks = check_predictions(bases, models["joint"], lopo)
zn = {r: ziegler_nichols(bases[r], seed=seed) for r in robots}
# DE's label was written for the base variant's URDF, the platform's own copy (factors 1): another
# file, the same robot, so it is read without the params file's URDF check
controllers = {r: zero_shot_controllers(bases[r], zn[r], load_params(lab / r / base_labels[r].params), models["joint"],
                                        lopo[r], checks) for r in robots}
rows = [row for r in robots for row in tracking_runs(bases[r], controllers[r], refs[r], ch.sizes.steps)[0]]
baselines = pd.DataFrame(rows)
baselines.to_csv(ch.dir / "baselines.csv", index=False)
table = tracking_table(rows)
mae = table["MAE (deg)"]
table.style.format(precision=3, na_rep="-")

# %% [markdown]
# Every controller meets every reference for the same number of control periods, and a run that
# diverges (an error beyond $\pi$ or a speed beyond 50 rad/s) counts as unstable: "stable runs"
# says how many of them stayed bounded, and the error figures are means over those alone, so a
# row's errors must be read together with its count of stable runs.
#
# The bandwidth factor each prediction needed to pass the check (1: used as predicted), or the
# check's refusal where no back-off passed (its runs above count as failures, "refused"):

# %%
checks.table().style.set_properties(**{"text-align": "left"})

# %% [markdown]
# ## Ablations
#
# Table 5 and App E.3 on the same validation robots as the per-joint model above: training on the
# base robots alone (no augmentation); learning only $[\bar K, s]$ (consequents set to the
# training mean); and low-rank consequents (each joint's $12R$ consequents as 4 coefficients on a
# basis learned across all joints). Every NMAE here, and in the leave-one-out table, is measured
# in the normalisation of the augmented per-joint model, and "varying columns" are its varying
# columns (those of Table E.1), so that models trained on different data compare on one scale.
# The last row is no model: it predicts every value at its training mean, the reference any
# regression has to beat.

# %%
ablation = ablation_table(ablations(samples, models["joint"], config), models["joint"], val, defs)
ablation.table.style.format(precision=2).format("{:,.0f}", subset=["training samples", "trainable parameters"])

# %% [markdown]
# Over the varying columns, the augmented per-joint model's validation NMAE is
# {glue:text}`nmae-aug-varying:.1f` %, {glue:text}`aug-vs-mean` the
# {glue:text}`nmae-mean-varying:.1f` % of predicting the training mean. The $[\bar K, s]$-only
# model learns 6 of the {glue:text}`varying-columns:d` varying columns and sets the other
# {glue:text}`varying-consequents:d`, the rule consequents, to their training mean, exactly as the
# last row does. Its varying-column NMAE ({glue:text}`nmae-ks-varying:.1f` %, {glue:text}`ks-vs-aug`
# the augmented model's) is therefore mostly the spread of the labels' rule-table amplitudes about
# their mean: it measures how far the consequents stray from the mean, not what a network learned
# about them. The training mean predicts every constant column exactly, so its NMAE over all 330
# columns is its varying-column NMAE times {glue:text}`dilution:.3f`, with nothing learned.
#
# ## What each method costs
#
# The comparison the paper's App C makes is between paying once and paying every time. The table
# below puts both kinds of cost in the same units, so that the number of new platforms at which
# Meta-LF-PID's offline cost is repaid can be read off it.
#
# The budget table of App C, measured here: simulated control periods, objective evaluations,
# cores and wall time. Meta-LF-PID pays offline once (labelling the dataset, then training) and
# then one inference per new platform. DE and Z-N pay on every platform. CPU-seconds are summed
# over the workers; the wall time of a parallel stage is its CPU time over its workers.

# %%
latency = {r: cost.loc[f"latency {r} (us)", "joint"] for r in robots}
budget = pd.DataFrame(method_costs([rec for r in robots for rec in read_labels(lab / r).values()],
                                   ch.config.labelling.workers, models["joint"].history["seconds"],
                                   float(np.mean(list(latency.values()))), base_labels,
                                   {r: zn[r].sim_steps for r in robots})).set_index("method")
budget.to_csv(ch.dir / "budget.csv")
budget.style.format({"simulated steps": "{:,.0f}", "evaluations": "{:,.0f}", "wall seconds": "{:.4g}"}, na_rep="-")

# %% [markdown]
# ## The meta-learning claims, paper and measured
#
# The values chapter 10's ledger judges: prediction errors with and without augmentation (C15),
# per robot type (C16) and for the two reduced targets (C17); the network's size, latency and
# training time (C18-C20); and the zero-shot tracking error (C21 and C40). C21 and C40 compare
# the paper's own quantity: the network of the random split, whose training set holds the
# platforms' variants as the paper's does, and the MAE over every joint as the paper prints it (a
# finger's metres x 180/pi, the "MAE every joint" column above). The book's revolute-only and
# platform-left-out figures ride beside them in the ledger, not judged. The prediction errors are
# passed in both definitions, with the number of varying columns; C15-C17 are judged on the
# varying columns. Verdicts are left to the ledger.

# %%
zero_shot = zero_shot_figures(table, robots, "MAE (deg)")
measured = meta_claims(nmae={d: nmae[d]["joint"] for d in nmae}, ablation_nmae=ablation.nmae, columns=defs.counts,
                       parameters={h: m.trainable_parameters for h, m in models.items()}, latency_us=latency,
                       training_seconds=models["joint"].history["seconds"],
                       zero_shot_mae=zero_shot,
                       zero_shot_printed=zero_shot_figures(table, robots, PRINTED),
                       training_samples=len(samples))       # train + validation: both shaped the model
table_claims = claims_table(measured)
table_claims.to_csv(ch.dir / "meta_claims.csv")
table_claims.style.set_properties(**{"text-align": "left"})

# %% tags=["hide-input"]
varying = lopo_nmae[defs.names["varying"]]
found = meta_findings(defs.varying, PER_JOINT, ablation.nmae["varying"], ablation.at_mean["varying"], baselines,
                      checks.backoffs, checks.refusals, checks.seconds, models["joint"].history,
                      varying["NMAE left out (%)"].to_dict(), varying["NMAE in training (%)"].to_dict(),
                      zero_shot[SPLITS[1]], {r: mae[(r, "DE on the platform")] for r in robots})
ch.glue_record(found)
_ = ch.summary({
    "samples": len(samples),
    "columns": defs.counts,
    "nmae": flat_nmae(nmae),
    "trainable_parameters": {h: m.trainable_parameters for h, m in models.items()},
    "training_seconds": {h: m.history["seconds"] for h, m in models.items()},
    "latency_us": {h: {r: float(cost.loc[f"latency {r} (us)", h]) for r in robots} for h in models},
    "lopo_nmae": {d: lopo_nmae[(name, "NMAE left out (%)")].to_dict() for d, name in defs.names.items()},
    "baseline_mae_deg": {f"{rb}/{c}": float(v) for (rb, c), v in mae.items()},
    "ablation_val_nmae": ablation.nmae["all"],           # the paper's definition, as chapter 08 reads it
    "ablation_val_nmae_varying": ablation.nmae["varying"],
    "check_seconds": checks.seconds,
    "budget": budget.reset_index().to_dict(orient="records"),
    "measured": measured,
})

# %% [markdown]
# Left out of training, Franka is tuned zero-shot to an MAE of {glue:text}`mae-lopo-franka:.3f`°
# (DE on Franka itself: {glue:text}`mae-de-franka:.3f`°), KUKA to {glue:text}`mae-lopo-kuka:.3f`°
# (DE: {glue:text}`mae-de-kuka:.3f`°) and Laikago to {glue:text}`mae-lopo-laikago:.3f`°
# (DE: {glue:text}`mae-de-laikago:.3f`°). The parameter error on a left-out platform, over the
# varying columns, is {glue:text}`nmae-lopo-franka:.1f`, {glue:text}`nmae-lopo-kuka:.1f` and
# {glue:text}`nmae-lopo-laikago:.1f` %. It is higher than with the platform in training on
# {glue:text}`lopo-higher:d` of the {glue:text}`platforms:d` platforms, a difference that the
# paper's random split cannot show.
#
# {glue:text}`meta-diverged:d` of the {glue:text}`meta-runs:d` raw zero-shot runs diverged
# (platforms: {glue:text}`meta-diverged-robots`). A raw prediction can diverge because DE pushes
# the gains towards the largest that stay stable, which track best, so the labels lie near the
# stability boundary and a regression of them can land on either side of it; a light, heavily
# damped joint such as KUKA's wrist leaves little margin. The stability check backed off
# {glue:text}`backoffs:d` of the {glue:text}`predictions:d` predictions and refused
# {glue:text}`refused:d`, whose runs count as failures; {glue:text}`checked-diverged:d` of the
# {glue:text}`checked-runs:d` checked runs diverged. The
# check is an addition to the paper's method. It took {glue:text}`check-seconds:.1f` s of wall time
# per prediction here, simulation included.
#
# The training curves show how much of the labels the network can learn. The validation loss is
# lowest at epoch {glue:text}`best-epoch:d`. By epoch {glue:text}`epochs-run:d` the training loss
# has fallen to {glue:text}`train-loss-ratio:.1e` of its start, and the validation loss ends at
# {glue:text}`val-loss-rise:.2f` times its minimum. Where the validation loss rises while the
# training loss falls, the network is fitting differences between the labels of near-identical
# variants that their features do not explain: DE at this budget can land on different points of
# flat optima, and from such labels a network can learn no more than their mean.
#
# The paper reports a zero-shot MAE of 7.51° on Franka and 5.91° on Laikago (C21), over every
# joint with the platforms' variants in training. With Franka left out of training, a figure of
# the book's only, its zero-shot MAE is {glue:text}`lopo-vs-de-franka:.1f` times
# DE's on the platform itself. Zero-shot prediction replaces the search on a new platform by one
# inference and the stability check; with the platform left out of training it is
# {glue:text}`zero-shot-vs-de`.
