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
# # Beyond the three platforms: zero-shot tuning on robots no training saw
#
# The paper's title promises *cross-platform* tuning, and a practitioner runs `lfpid tune` on a
# robot of their own. This chapter goes beyond the paper. It draws a test zoo of procedurally
# generated robots (serial arms and branched legged bodies, `lfpid.zoo`) from zoo seeds that
# no training ever used, and runs on every robot, and on the three platforms, the controllers of
# the book on the same fresh references:
#
# - **Meta-LF-PID**: the meta-network of {doc}`05_meta_training`, zero-shot, through the
#   stability check that `lfpid tune` applies (a refusal counts as a failure);
# - **Meta-LF-PID (widened)**: the same network trained on a set widened towards real robots
#   (below), checked alike;
# - **default PID**, **manual fuzzy-PID** and **Z-N**: the baselines, brought up as a careful
#   engineer would on a new robot, through the same check and back-off;
# - **DE**: the labelling optimiser of {doc}`03_labelling`, tuned on that robot at the labelling
#   budget, the per-robot optimum the zero-shot predictions are measured against.
#
# A run that diverges counts as failed, and a controller's MAE on a robot exists only when all its
# runs stayed stable. Leave-one-platform-out stays in {doc}`05_meta_training`.

# %% tags=["parameters"]
profile = "default"
seed = 0
artifacts = "artifacts"

# %%
from dataclasses import replace

import numpy as np
import pandas as pd

from lfpid import plots, seeds, transfer
from lfpid.artifacts import read_json
from lfpid.chapter import Chapter
from lfpid.dataset import load_dataset
from lfpid.meta import MetaModel, TrainConfig, train
from lfpid.robots import EFFORT_MARGIN
from lfpid.stability import BACKOFF, MAX_BACKOFFS
from lfpid.synthesis import RANGES, WIDE_RANGES, read_variants
from lfpid.zoo import generate

ch = Chapter("11_beyond", profile, seed, artifacts)
ch.banner()
sz, cfg = ch.sizes, ch.config
meta = MetaModel.load(ch.upstream("05_meta_training") / "meta.pt")
zoo = generate(sz.robots, seeds.test_zoo_seed(seed), ch.dir / "zoo")

# %% [markdown]
# ## The test zoo
#
# Every robot passed the validity checks of {doc}`02_synthesis`. Joint friction and damping are 0
# or a share of the gravity load a joint carries; the largest friction in this zoo is
# {glue:text}`zoo-friction:.2f` N m and the largest damping {glue:text}`zoo-damping:.2f` N m s/rad,
# against at most {glue:text}`paper-friction:.2f` N m and {glue:text}`paper-damping:.2f` N m s/rad in
# the paper's variants. Effort limits are sized from the task (the gravity
# load plus the torque of the fastest reference), or 0 or absent: {glue:text}`zoo-fallback:d` of the
# {glue:text}`zoo-size:d` robots have a joint whose limit is the fallback of `lfpid.robots`
# ({glue:text}`effort-margin:.1f` times the torque the fastest reference asks of it).

# %%
robots = pd.DataFrame([{"robot": e["name"], "kind": e["kind"], "DOF": e["n_dof"], "prismatic": e["prismatic"],
                        "continuous": e["continuous"],
                        "effort 0 / absent": e["efforts"]["zero"] + e["efforts"]["absent"],
                        "mass (kg)": e["features"]["m_total"], "reach (m)": e["features"]["L_reach"],
                        "friction max": e["friction"], "damping max": e["damping"]} for e in zoo])
ch.glue_all({"zoo-friction": robots["friction max"].max(), "zoo-damping": robots["damping max"].max(),
             "zoo-fallback": int((robots["effort 0 / absent"] > 0).sum()), "zoo-size": len(robots),
             "effort-margin": EFFORT_MARGIN,
             "paper-friction": RANGES["friction"][1], "paper-damping": RANGES["damping"][1],
             "wide-friction": WIDE_RANGES["friction"][1], "wide-damping": WIDE_RANGES["damping"][1]})
robots.set_index("robot").style.format(precision=3)

# %% [markdown]
# ## Training that covers real robots
#
# The paper's variants draw joint friction and damping from narrow ranges (`synthesis.RANGES`),
# which real URDFs leave far behind. The widened training set adds, to the controllable variants
# that {doc}`05_meta_training` trained on, platform variants whose friction reaches
# {glue:text}`wide-friction:.1f` N m and damping {glue:text}`wide-damping:.1f` N m s/rad
# (`synthesis.WIDE_RANGES`, the other factors as in the paper), and robots of a training zoo
# drawn from zoo seeds apart from every test zoo. Both are labelled by the same optimiser and
# budget, and filtered by the controllability rule of {doc}`04_filtering_stats`. The widened
# network is trained exactly as the book's, with the same epochs, patience and split.

# %%
syn, lab = ch.upstream("02_synthesis"), ch.upstream("03_labelling")
kept = set(read_json(ch.upstream("04_filtering_stats") / "summary.json")["kept_ids"])
book_samples = load_dataset([lab / r for r in ch.synthesised_robots()], [syn / r for r in ch.synthesised_robots()],
                            ids=kept)
folders = transfer.widened_training_set(ch.dir / "training", list(cfg.synthesis.robots), sz.wide_variants,
                                        sz.train_robots, cfg.labelling.budget, seed, sz.workers, ch.scheduler)
controllable = transfer.controllable(folders, cfg.filtering_stats.threshold_deg)
new_samples = load_dataset(folders, ids=controllable)
config = TrainConfig(epochs=cfg.meta_training.epochs, patience=cfg.meta_training.patience, seed=seed)
widened = train(book_samples + new_samples, replace(config, head="joint"))
widened.save(ch.dir / "meta_widened.pt")
ids = {f"{f.parent.name}/{f.name}": {v["id"] for v in read_variants(f)} for f in folders}
pd.DataFrame([{"set": "the book's kept variants (chapter 05)", "labelled": len(kept), "kept": len(book_samples)},
              *[{"set": name, "labelled": len(i), "kept": len(i & controllable)} for name, i in ids.items()]])

# %%
urdfs = [str(ch.dir / "zoo" / e["file"]) for e in zoo] + list(cfg.platforms.robots)
WIDE = "Meta-LF-PID (widened)"
rows = transfer.study(urdfs, {transfer.TUNED: meta.predict, WIDE: widened.predict}, ch.dir, cfg.labelling.budget,
                      seed, sz.references, sz.steps, workers=sz.workers, scheduler=ch.scheduler)
kinds = {e["name"]: e["kind"] for e in zoo}
zoo_rows = [r for r in rows if r["robot"] in kinds]
df = transfer.frame(rows, kinds)
names = transfer.controller_names(rows)

# %% [markdown]
# ## Stability per controller
#
# A robot counts as stable for a controller when the check passed it and every one of its runs
# stayed stable. The check's refusals and the runs that diverged after it are counted apart.

# %%
rates = transfer.stability_rates(rows)
pd.DataFrame(rates).T.style.format({"stable run share": "{:.0%}"}, precision=0)

# %%
tuned = rates[transfer.TUNED]
ch.glue_all({"n-robots": len(rows), "n-zoo": len(zoo_rows), "meta-stable": tuned["stable robots"],
             "meta-refused": tuned["refused"], "meta-diverged": tuned["diverged runs"],
             "wide-stable": rates[WIDE]["stable robots"], "pid-stable": rates["default PID"]["stable robots"],
             "fuzzy-stable": rates["manual fuzzy-PID"]["stable robots"], "zn-stable": rates["Z-N"]["stable robots"],
             "de-stable": rates["DE"]["stable robots"], "backoff": BACKOFF, "max-backoffs": MAX_BACKOFFS})

# %% [markdown]
# Of the {glue:text}`n-robots:d` robots ({glue:text}`n-zoo:d` from the test zoo, and the
# platforms), the checked Meta-LF-PID was stable on every run on {glue:text}`meta-stable:d`; the
# check refused it on {glue:text}`meta-refused:d`, and {glue:text}`meta-diverged:d` of its runs
# diverged after passing the check. The widened network was stable on {glue:text}`wide-stable:d`,
# the default PID on {glue:text}`pid-stable:d`, the manual fuzzy-PID on {glue:text}`fuzzy-stable:d`,
# Z-N on {glue:text}`zn-stable:d` and DE on {glue:text}`de-stable:d`. A refusal says that no
# back-off of that controller's loop (its bandwidth scaled by {glue:text}`backoff:.1f` up to
# {glue:text}`max-backoffs:d` times) held the robot
# through the check; the table of misses below gives, for the zero-shot network, the run, joint
# and criterion that failed.
#
# ## MAE against per-robot DE
#
# Each controller's MAE over DE's on the same robot and references, across the test zoo: a curve
# that reaches 1 to the left of the dashed line has every robot within the goal's factor of DE.

# %%
on_zoo = df[df.kind != "platform"]
ratios = {c: on_zoo[f"{c} /DE"].to_numpy(float) for c in names[:-1]}
ch.glue("fig-ratio", plots.ratio_ecdf(ratios, transfer.GOAL_RATIO))
medians = {c: float(np.nanmedian(r)) if np.isfinite(r).any() else np.inf for c, r in ratios.items()}
ch.glue_all({"meta-median-ratio": medians[transfer.TUNED], "wide-median-ratio": medians[WIDE],
             "pid-median-ratio": medians["default PID"]})

# %% [markdown]
# ```{glue:figure} fig-ratio
# :name: fig-beyond-ratio
# :alt: Cumulative distribution curves of each controller's MAE ratio to DE on a log axis
#
# The MAE of each controller over DE's on each test-zoo robot, as the share of robots at or below
# a ratio (log axis). A robot where the controller failed keeps its curve below 1.
# ```
#
# The median ratio to DE is {glue:text}`meta-median-ratio:.2f` for the zero-shot Meta-LF-PID,
# {glue:text}`wide-median-ratio:.2f` for the widened one and {glue:text}`pid-median-ratio:.2f` for
# the default PID.
#
# ## By DOF count and by friction

# %%
ch.glue("fig-features", plots.ratio_by_feature(on_zoo, [transfer.TUNED, WIDE, "default PID"]))
on_zoo.groupby("DOF")[[f"{c} /DE" for c in names[:-1]]].median().style.format(precision=2)

# %% [markdown]
# ```{glue:figure} fig-features
# :name: fig-beyond-features
# :alt: Two scatter plots of the MAE ratio to DE against the number of joints and the largest friction
#
# The two Meta-LF-PIDs' and the default PID's MAE over DE's per test-zoo robot, against the number
# of joints (left) and the largest joint friction (right). Crosses at the top edge are robots
# where the controller failed.
# ```
#
# The table gives the median ratio per DOF count. Every robot, platforms included, with its MAE
# per controller (deg; "failed" where it failed):

# %%
df.set_index("robot")[["kind", "DOF", "friction max", "damping max", *names]].style.format(
    precision=3, na_rep="failed")

# %% [markdown]
# ## Where zero-shot fails, and why
#
# Every robot where the zero-shot Meta-LF-PID misses one of the goals below: refused by the
# check (the check's line says which run, joint and criterion), diverged, worse than the default
# PID, or beyond the goal's factor of DE.

# %%
features = {e["name"]: {"kind": e["kind"], "friction max": e["friction"]} for e in zoo}
misses = pd.DataFrame(transfer.zero_shot_failures(rows, features))
ch.glue("n-misses", len(misses))
misses.set_index("robot").style.format(precision=3) if len(misses) else "zero-shot misses no goal on any robot"

# %% [markdown]
# {glue:text}`n-misses:d` robots miss a goal.
#
# ## The goals, and what the widened training changes
#
# The goals are judged for both networks: no divergence of a checked controller on any robot,
# at least the default PID's MAE on every robot, and within the goal's factor of DE on at least
# the goal's share of the test zoo.

# %%
g = {c: (transfer.goals(rows, c), transfer.goals(zoo_rows, c)) for c in (transfer.TUNED, WIDE)}
goal_table = pd.concat({c: pd.DataFrame(transfer.goal_rows(*g[c])).set_index("goal") for c in g}, axis=1)
ch.glue_all({"goals-met": int(goal_table[(transfer.TUNED, "met")].sum()),
             "wide-goals-met": int(goal_table[(WIDE, "met")].sum())})
goal_table

# %% [markdown]
# The book's network meets {glue:text}`goals-met:d` of the 3 goals at this profile, the widened
# one {glue:text}`wide-goals-met:d`. On the three platforms the two networks compare as follows
# (MAE in degrees on the same fresh references):

# %%
df[df.kind == "platform"].set_index("robot")[[transfer.TUNED, WIDE, "default PID", "DE"]].style.format(
    precision=3, na_rep="failed")

# %% [markdown]
# What `lfpid tune` spends on a robot beyond the network's prediction is the check: here it took
# {glue:text}`check-median:.2f` s in the median over these robots and {glue:text}`check-max:.2f` s
# at most (on a machine the other worker shares).

# %%
check_s = np.array([r["controllers"][transfer.TUNED]["check_seconds"] for r in rows])
ch.glue_all({"check-median": float(np.median(check_s)), "check-max": float(check_s.max())})
_ = ch.summary({"check_seconds": {"median": float(np.median(check_s)), "max": float(check_s.max())},
            "rates": rates, "goals": {c: {"all": a, "zoo": z} for c, (a, z) in g.items()}, "median_ratio": medians,
            "training": {"book_samples": len(book_samples), "new_samples": len(new_samples)},
            "rows": [{k: v for k, v in r.items() if k != "urdf"} for r in rows]})
