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

# %%
from dataclasses import replace

import numpy as np
import pandas as pd

from lfpid import plots, seeds
from lfpid.artifacts import read_json
from lfpid.baselines import ziegler_nichols
from lfpid.chapter import Chapter
from lfpid.claims import claims_table
from lfpid.controller import Controller, manual_fuzzy_theta
from lfpid.costs import method_costs
from lfpid.dataset import load_dataset
from lfpid.labelling import read_labels
from lfpid.measures import meta_claims
from lfpid.meta import TrainConfig, ablations, leave_one_platform_out, nmae_by_robot, train
from lfpid.params import load_params
from lfpid.robots import load_robot
from lfpid.simulation import random_reference
from lfpid.stability import checked_prediction
from lfpid.tracking import tracking_runs, tracking_table

ch = Chapter("05_meta_training", profile, seed, artifacts)
ch.banner()
syn, lab = ch.upstream("02_synthesis"), ch.upstream("03_labelling")
robots = ch.synthesised_robots()
kept = set(read_json(ch.upstream("04_filtering_stats") / "summary.json")["kept_ids"])
samples = load_dataset([lab / r for r in robots], [syn / r for r in robots], ids=kept)
config = TrainConfig(epochs=ch.sizes.epochs, patience=ch.sizes.patience, seed=seed)
pd.DataFrame([{"samples": len(samples), **{f"{r} samples": sum(s.base == r for s in samples) for r in robots},
               "epochs (max)": config.epochs, "patience": config.patience, "validation": config.val_fraction,
               "split seed": config.split_seed}])

# %% [markdown]
# ## Training both heads on the paper's random split
#
# Adam (learning rate $10^{-3}$, weight decay $10^{-5}$), batch 32, weighted MSE with
# $w_v \propto 1/\text{label error}$, early stopping 50 epochs after the best validation loss on
# a 20 % random split (seed 42), with the best epoch's weights restored
# ({numref}`fig-meta-curves`). Batches never mix DOF counts, because the per-DOF head has one
# output layer per count.

# %%
models = {head: train(samples, replace(config, head=head)) for head in ("joint", "dof")}
models["joint"].save(ch.dir / "meta.pt")        # the Meta-LF-PID initialisation of chapter 06
ch.glue("fig-meta-curves", plots.training_curves({h: m.history for h, m in models.items()}))
nmae = {head: nmae_by_robot(m, samples) for head, m in models.items()}
pd.Series({(h, r, split): v for h, d in nmae.items() for (r, split), v in d.items()}).unstack() \
    .rename_axis(["head", "robot"]).style.format(precision=2, na_rep="-")

# %% [markdown]
# ```{glue:figure} fig-meta-curves
# :name: fig-meta-curves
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
cost = pd.DataFrame({head: {"trainable parameters": m.trainable_parameters, "epochs run": m.history["epochs"],
                            "best epoch": m.history["best_epoch"], "training seconds": m.history["seconds"],
                            **{f"latency {r} (us)": m.latency_us(bases[r]) for r in robots}}
                     for head, m in models.items()})
cost.style.format(precision=1)

# %% [markdown]
# {numref}`fig-meta-scatter` sets the per-joint head's predictions for the validation robots
# against their labels.

# %%
joint = models["joint"]
by_id = {s.id: s for s in samples}
val = [by_id[i] for i in joint.history["val_ids"]]
pred = (np.concatenate([joint.norm.encode(joint.predict_blocks(s.features, s.joints)).ravel() for s in val])
        if val else np.zeros(1))
true = np.concatenate([joint.norm.encode(s.blocks).ravel() for s in val]) if val else np.zeros(1)
groups = np.concatenate([[s.base] * s.blocks.size for s in val]) if val else np.array(["-"])
pick = np.random.default_rng(seed).choice(pred.size, size=min(4000, pred.size), replace=False)
ch.glue("fig-meta-scatter", plots.prediction_vs_label(pred[pick], true[pick], list(groups[pick])))

# %% [markdown]
# ```{glue:figure} fig-meta-scatter
# :name: fig-meta-scatter
#
# Predicted against labelled parameters of the validation robots, normalised, a random subset of
# the values.
# ```
#
# ## Leave one platform out
#
# The random split puts variants of every base robot on both sides, so the validation robots are
# near-copies of training robots. The paper's cross-platform claim needs more: train without *any*
# variant of one platform, then tune that platform zero-shot.

# %%
lopo = leave_one_platform_out(samples, replace(config, head="joint"))
yardstick = models["joint"].norm      # one normalisation for every model, so that their NMAE compare
mine = {r: [s for s in samples if s.base == r] for r in robots}
lopo_table = pd.DataFrame({r: {"NMAE on the left-out platform (%)": lopo[r].nmae(mine[r], yardstick),
                               "NMAE with it in training (%)": models["joint"].nmae(mine[r])} for r in robots}).T
lopo_table.style.format(precision=2)

# %% [markdown]
# Each left-out model is trained on the other platforms' variants only, with its own random split
# of them for early stopping. All the NMAE figures of this table are measured in the normalisation
# of the random-split model, so that models trained on different data are compared on one scale:
# a model's own normalisation would make its errors look smaller on exactly the targets it never
# saw, whose range it does not cover.
#
# ## Zero-shot Meta-LF-PID against the baselines
#
# On each base platform, the same held-out test references (drawn from a stream no labelling or
# training run used) for every controller. Z-N is tuned on the platform. The manual fuzzy-PID is
# the textbook table. DE is the platform's own label: DE + Nelder-Mead on the platform itself at
# this profile's budget. Meta-LF-PID is the per-joint model's zero-shot prediction, from the
# random-split model (the platform's variants were in training) and from the leave-one-out model
# (they were not), each as predicted and after the stability check that `lfpid tune` applies
# (`checked_prediction`: two runs on references of their own; while one diverges, the loop's
# bandwidth is scaled down by 0.7 at a time). MAE in degrees over revolute joints, mean over
# references.

# %%
test_rng = {r: seeds.platform_test(seed, k) for k, r in enumerate(robots)}
refs = {r: [random_reference(bases[r], test_rng[r]) for _ in range(ch.sizes.references)] for r in robots}
base_labels = {r: read_labels(lab / r)[f"{r}-base"] for r in robots}


def controllers(r):
    robot = bases[r]
    zn[r] = ziegler_nichols(robot, seed=seed)
    return {
        "Z-N": zn[r].controller(robot),
        "manual fuzzy-PID": Controller.lfpid(robot, manual_fuzzy_theta(robot.n_dof)),
        "DE on the platform": Controller.lfpid(robot, load_params(lab / r / base_labels[r]["params"], robot)),
        "Meta-LF-PID (random split)": Controller.lfpid(robot, models["joint"].predict(robot)),
        "Meta-LF-PID (random split, checked)": Controller.lfpid(robot, checked[(r, "random split")][0]),
        "Meta-LF-PID (platform left out)": Controller.lfpid(robot, lopo[r].predict(robot)),
        "Meta-LF-PID (platform left out, checked)": Controller.lfpid(robot, checked[(r, "platform left out")][0]),
    }


checked = {(r, split): checked_prediction(bases[r], m.predict(bases[r]))
           for r in robots for split, m in (("random split", models["joint"]), ("platform left out", lopo[r]))}


rows, zn = [], {}
for r in robots:
    rows += tracking_runs(bases[r], controllers(r), refs[r], ch.sizes.steps)[0]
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
# The bandwidth factor each prediction needed to pass the check (1: used as predicted):

# %%
pd.DataFrame({split: {r: checked[(r, split)][1] for r in robots} for split in ("random split", "platform left out")})

# %% [markdown]
# ## Ablations
#
# Table 5 and App E.3 on the same validation robots as the per-joint model above: training on the
# base robots alone (no augmentation); learning only $[\bar K, s]$ (consequents set to the
# training mean); and low-rank consequents (each joint's $12R$ consequents as 4 coefficients on a
# basis learned across all joints). Every NMAE here, and in the leave-one-out table, is measured
# in the normalisation of the augmented per-joint model, so that models trained on different data
# compare on one scale.

# %%
val_set = [by_id[i] for i in models["joint"].history["val_ids"]]
ablation_models = ablations(samples, models["joint"], config)
ablation_table = pd.DataFrame({name: {"training samples": len(m.history["train_ids"]),
                                      "validation NMAE (%)": m.nmae(val_set, yardstick) if val_set else np.nan,
                                      "trainable parameters": m.trainable_parameters}
                               for name, m in ablation_models.items()}).T
ablation_table.style.format(precision=2)

# %% [markdown]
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
# The values chapter 09's ledger judges: prediction errors with and without augmentation (C15),
# per robot type (C16) and for the two reduced targets (C17); the network's size, latency and
# training time (C18-C20); and the zero-shot tracking error (C21, measured with the platform left
# out of training, and C40, with it in). Verdicts are left to the ledger.

# %%
ablation_nmae = ablation_table["validation NMAE (%)"].astype(float).to_dict()
measured = meta_claims(nmae["joint"], ablation_nmae, {h: m.trainable_parameters for h, m in models.items()}, latency,
                       models["joint"].history["seconds"],
                       {split: {r: float(mae[(r, f"Meta-LF-PID ({split})")]) for r in robots}
                        for split in ("platform left out", "random split")})
table_claims = claims_table(measured)
table_claims.to_csv(ch.dir / "meta_claims.csv")
table_claims.style.set_properties(**{"text-align": "left"})

# %%
meta_rows = baselines[baselines.controller.str.startswith("Meta")]
raw = meta_rows[~meta_rows.controller.str.contains("checked")]
safe = meta_rows[meta_rows.controller.str.contains("checked")]
h = models["joint"].history
ch.glue_all({"meta-diverged": int((~raw.stable).sum()), "meta-runs": len(raw), "checked-runs": len(safe),
             "meta-diverged-robots": ", ".join(sorted(set(raw.robot[~raw.stable]))) or "none",
             "checked-diverged": int((~safe.stable).sum()), "backoffs": sum(c < 1 for _, c in checked.values()),
             "predictions": len(checked), "best-epoch": h["best_epoch"] + 1, "epochs-run": h["epochs"],
             "train-loss-ratio": h["train_loss"][-1] / h["train_loss"][0]})
for r in robots:
    ch.glue_all({f"mae-{r}-lopo": mae[(r, "Meta-LF-PID (platform left out)")], f"mae-{r}-de": mae[(r, "DE on the platform")],
                 f"lopo-vs-de-{r}": mae[(r, "Meta-LF-PID (platform left out)")] / mae[(r, "DE on the platform")],
                 f"nmae-{r}-lopo": lopo_table.loc[r, "NMAE on the left-out platform (%)"]})
_ = ch.summary({
    "samples": len(samples),
    "nmae": {f"{h}/{rb}/{sp}": float(v) for h, d in nmae.items() for (rb, sp), v in d.items()},
    "trainable_parameters": {h: m.trainable_parameters for h, m in models.items()},
    "training_seconds": {h: m.history["seconds"] for h, m in models.items()},
    "latency_us": {h: {r: float(cost.loc[f"latency {r} (us)", h]) for r in robots} for h in models},
    "lopo_nmae": lopo_table["NMAE on the left-out platform (%)"].to_dict(),
    "baseline_mae_deg": {f"{rb}/{c}": float(v) for (rb, c), v in mae.items()},
    "ablation_val_nmae": ablation_nmae,
    "budget": budget.reset_index().to_dict(orient="records"),
    "measured": measured,
})

# %% [markdown]
# Left out of training, Franka is tuned zero-shot to an MAE of {glue:text}`mae-franka-lopo:.3f`°
# (DE on Franka itself: {glue:text}`mae-franka-de:.3f`°), KUKA to {glue:text}`mae-kuka-lopo:.3f`°
# (DE: {glue:text}`mae-kuka-de:.3f`°) and Laikago to {glue:text}`mae-laikago-lopo:.3f`°
# (DE: {glue:text}`mae-laikago-de:.3f`°). The parameter error on a left-out platform (NMAE
# {glue:text}`nmae-franka-lopo:.1f`, {glue:text}`nmae-kuka-lopo:.1f` and
# {glue:text}`nmae-laikago-lopo:.1f` %) is what the paper's random split hides.
#
# {glue:text}`meta-diverged:d` of the {glue:text}`meta-runs:d` raw zero-shot runs diverged
# (platforms: {glue:text}`meta-diverged-robots`). The labels sit next to the stability boundary:
# DE pushes the gains up to the largest that stay stable, because they track best. A regression
# of such labels lands on either side of the boundary, and a light, heavily damped joint such as
# KUKA's wrist leaves little margin. The stability check backed off
# {glue:text}`backoffs:d` of the {glue:text}`predictions:d` predictions, and
# {glue:text}`checked-diverged:d` of the {glue:text}`checked-runs:d` checked runs diverged. The
# check is an addition to the paper's method. It costs a few seconds of simulation per robot.
#
# The training curves say why the predictions are imprecise. The validation loss is lowest at
# epoch {glue:text}`best-epoch:d`. By epoch {glue:text}`epochs-run:d` the training loss has fallen to
# {glue:text}`train-loss-ratio:.1e` of its start while the validation loss rises. The labels of
# near-identical variants differ more than their features explain: DE at this budget lands on
# different points of flat optima, and the network can only learn their mean.
#
# The paper reports a zero-shot MAE of 7.51° on Franka and 5.91° on Laikago (C21). Here, with
# Franka left out of training, its zero-shot MAE is {glue:text}`lopo-vs-de-franka:.1f` times
# DE's on the platform itself. Zero-shot prediction is cheaper than DE, not as good as it.
