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
# robot of their own. This chapter goes beyond the paper: it draws a test zoo of procedurally
# generated robots (serial arms and branched legged bodies, {mod}`lfpid.zoo`) from zoo seeds that
# no training ever used, and runs on every robot, and on the three platforms, the controllers of
# the book on the same fresh references:
#
# - **Meta-LF-PID**: the meta-network of {doc}`05_meta_training`, zero-shot, through the
#   stability check that `lfpid tune` applies (a refusal counts as a failure);
# - **default PID**, **manual fuzzy-PID** and **Z-N**: the baselines, brought up as a careful
#   engineer would on a new robot, through the same check and back-off;
# - **DE**: the labelling optimiser of {doc}`03_labelling`, tuned on that robot at the labelling
#   budget, the per-robot optimum the zero-shot prediction is measured against.
#
# A run that diverges counts as failed, and a controller's MAE on a robot exists only when all its
# runs stayed stable. Leave-one-platform-out stays in {doc}`05_meta_training`.

# %% tags=["parameters"]
profile = "default"
seed = 0
artifacts = "artifacts"

# %%
import numpy as np
import pandas as pd

from lfpid import plots, seeds, transfer
from lfpid.chapter import Chapter
from lfpid.meta import MetaModel
from lfpid.zoo import generate

ch = Chapter("11_beyond", profile, seed, artifacts)
ch.banner()
sz = ch.sizes
meta = MetaModel.load(ch.upstream("05_meta_training") / "meta.pt")
zoo = generate(sz.robots, seeds.test_zoo_seed(seed), ch.dir / "zoo")

# %% [markdown]
# ## The test zoo
#
# Every robot passed the validity checks of {doc}`02_synthesis`. Joint friction and damping are 0
# or a share of the gravity load a joint carries, so the large robots carry several N m, far
# beyond the 0.05-0.2 of the training variants; some effort limits are 0 or absent, and the
# controllers then saturate at the fallback of {mod}`lfpid.robots`.

# %%
robots = pd.DataFrame([{"robot": e["name"], "kind": e["kind"], "DOF": e["n_dof"], "prismatic": e["prismatic"],
                        "continuous": e["continuous"], "effort 0 / absent": e["efforts"]["zero"] + e["efforts"]["absent"],
                        "mass (kg)": e["features"]["m_total"], "reach (m)": e["features"]["L_reach"],
                        "friction max": e["friction"], "damping max": e["damping"]} for e in zoo])
robots.set_index("robot").style.format(precision=3)

# %%
urdfs = [str(ch.dir / "zoo" / e["file"]) for e in zoo] + list(ch.config.platforms.robots)
rows = transfer.study(urdfs, meta.predict, ch.dir, ch.config.labelling.budget, seed, sz.references, sz.steps,
                      workers=sz.workers, scheduler=ch.scheduler, progress=False)
kinds = {e["name"]: e["kind"] for e in zoo}
zoo_rows = [r for r in rows if r["robot"] in kinds]
df = transfer.frame(rows, kinds)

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
             "pid-stable": rates["default PID"]["stable robots"], "zn-stable": rates["Z-N"]["stable robots"]})

# %% [markdown]
# Of the {glue:text}`n-robots:d` robots ({glue:text}`n-zoo:d` from the test zoo and the
# platforms), the checked Meta-LF-PID was stable on all runs on {glue:text}`meta-stable:d`; the
# check refused {glue:text}`meta-refused:d`, and {glue:text}`meta-diverged:d` of its runs diverged
# after passing the check. The default PID was stable on {glue:text}`pid-stable:d` robots and Z-N
# on {glue:text}`zn-stable:d`.
#
# ## MAE against per-robot DE
#
# Each controller's MAE over DE's on the same robot and references, across the test zoo: a curve
# that reaches 1 to the left of the dashed line has every robot within the goal's factor of DE.

# %%
ratios = {c: df.loc[df.kind != "platform", f"{c} /DE"].to_numpy(float) for c in transfer.CONTROLLERS[:-1]}
ch.glue("fig-ratio", plots.ratio_ecdf(ratios, transfer.GOAL_RATIO))
medians = {c: float(np.nanmedian(r)) if np.isfinite(r).any() else np.inf for c, r in ratios.items()}
ch.glue_all({"meta-median-ratio": medians[transfer.TUNED], "pid-median-ratio": medians["default PID"]})

# %% [markdown]
# ```{glue:figure} fig-ratio
# :name: fig-beyond-ratio
#
# The MAE of each controller over DE's on each test-zoo robot, as the share of robots at or below
# a ratio (log axis). A robot where the controller failed keeps its curve below 1.
# ```
#
# The median ratio to DE is {glue:text}`meta-median-ratio:.2f` for the zero-shot Meta-LF-PID and
# {glue:text}`pid-median-ratio:.2f` for the default PID.
#
# ## By DOF count and by friction

# %%
ch.glue("fig-features", plots.ratio_by_feature(df[df.kind != "platform"], list(transfer.CONTROLLERS[:2])))
by_dof = df[df.kind != "platform"].groupby("DOF")[[f"{c} /DE" for c in transfer.CONTROLLERS[:4]]].median()
by_dof.style.format(precision=2)

# %% [markdown]
# ```{glue:figure} fig-features
# :name: fig-beyond-features
#
# Meta-LF-PID's and the default PID's MAE over DE's per test-zoo robot, against the number of
# joints (left) and the largest joint friction (right; both log scales where shown). Crosses at the
# top edge are robots where the controller failed.
# ```
#
# The table gives the median ratio per DOF count. Every robot, platforms included, with its MAE
# per controller (deg; blank where it failed):

# %%
df.set_index("robot")[["kind", "DOF", "friction max", "damping max", *transfer.CONTROLLERS]].style.format(
    precision=3, na_rep="failed")

# %% [markdown]
# ## Where zero-shot fails, and why
#
# Every robot where the zero-shot Meta-LF-PID misses one of the goals below: refused by the
# check (the check's line says which run, joint and criterion), diverged, worse than the default
# PID, or beyond the goal's factor of DE.

# %%
misses = pd.DataFrame(transfer.zero_shot_failures(rows, {e["name"]: {"kind": e["kind"], "friction max": e["friction"]}
                                                          for e in zoo}))
ch.glue("n-misses", len(misses))
misses.set_index("robot").style.format(precision=3) if len(misses) else "zero-shot misses no goal on any robot"

# %% [markdown]
# {glue:text}`n-misses:d` robots miss a goal.
#
# ## The goals

# %%
g_all, g_zoo = transfer.goals(rows), transfer.goals(zoo_rows)
goal_table = pd.DataFrame(transfer.goal_rows(g_all, g_zoo))
ch.glue("goals-met", int(goal_table.met.sum()))
goal_table.set_index("goal")

# %% [markdown]
# {glue:text}`goals-met:d` of the 3 goals are met at this profile.
#
# What `lfpid tune` spends on a robot beyond the network's prediction (53 µs) is the check: here
# it took {glue:text}`check-median:.2f` s in the median over these robots and
# {glue:text}`check-max:.2f` s at most (on a machine the other worker shares).

# %%
check_s = np.array([r["controllers"][transfer.TUNED]["check_seconds"] for r in rows])
ch.glue_all({"check-median": float(np.median(check_s)), "check-max": float(check_s.max())})

# %%
ch.summary({"check_seconds": {"median": float(np.median(check_s)), "max": float(check_s.max())},
            "rates": rates, "goals_all": g_all, "goals_zoo": g_zoo, "median_ratio": medians,
            "rows": [{k: v for k, v in r.items() if k != "urdf"} for r in rows]})
