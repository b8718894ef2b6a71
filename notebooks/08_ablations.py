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
# # Ablations: what each component contributes
#
# This chapter gathers the ablations of the paper (Sec 5.4, Table 5, App D and E.3). Each one was
# measured in the chapter that trains the component: the data augmentation and the meta-network's
# targets in {doc}`05_meta_training`, and the RL adaptation, its parameter subset and the meta
# initialisation in {doc}`06_ppo_adaptation`. Nothing is recomputed here: the tables are read from
# those chapters' artifacts and set beside the paper's values.

# %% tags=["parameters"]
profile = "default"
seed = 0
artifacts = "artifacts"

# %%
import numpy as np
import pandas as pd

from lfpid.artifacts import read_json
from lfpid.book import Chapter
from lfpid.claims import paper

ch = Chapter("08_ablations", profile, seed, artifacts)
ch.banner()
meta = read_json(ch.upstream("05_meta_training") / "summary.json")
rl = read_json(ch.upstream("06_ppo_adaptation") / "summary.json")

# %% [markdown]
# ## Component analysis (Sec 5.4.3), Franka
#
# Each row removes one component of the full method. The tracking figures are MAE in degrees on
# the held-out test references of {doc}`06_ppo_adaptation`. The augmentation row is a prediction
# error (validation NMAE, %), because without augmentation there is no dataset to tune from.

# %%
franka = rl["tables"].get("franka", {})
scratch = {row["controller"]: row for row in rl["scratch"]}
nmae = meta["ablation_val_nmae"]
components = pd.DataFrame([
    {"configuration": "full method (Meta-LF-PID+RL)", "measure": "test MAE (deg)",
     "measured": franka.get("MAE", {}).get("Meta-LF-PID+RL", np.nan), "paper": 6.26},
    {"configuration": "w/o RL adaptation (Meta-LF-PID)", "measure": "test MAE (deg)",
     "measured": franka.get("MAE", {}).get("Meta-LF-PID", np.nan), "paper": paper("C21")["franka"]},
    {"configuration": "w/o meta-learning (PPO from the manual fuzzy-PID)", "measure": "test MAE (deg)",
     "measured": scratch.get("PPO from scratch", {}).get("MAE", np.nan), "paper": "fails to converge"},
    {"configuration": "w/o data augmentation (base robots only)", "measure": "validation NMAE (%)",
     "measured": nmae.get("base robots only", np.nan), "paper": paper("C15")["base_only"]},
    {"configuration": "with data augmentation", "measure": "validation NMAE (%)",
     "measured": nmae.get("augmented (all variants)", np.nan), "paper": paper("C15")["augmented"]},
]).set_index("configuration")
components.style.format({"measured": "{:.3f}"})

# %% [markdown]
# ## What the meta-network predicts (App E.3)

# %%
ch.glue("paper-ks", paper("C17")["K_s_only"])
ch.glue("paper-lowrank", paper("C17")["low_rank"])
pd.DataFrame({"validation NMAE (%)": nmae}).style.format(precision=2)

# %% [markdown]
# The paper reports {glue:text}`paper-ks:.1f` % for $[\bar K, s]$ only and
# {glue:text}`paper-lowrank:.1f` % for low-rank consequents. The
# NMAE compares different targets here: the $[\bar K, s]$-only model is scored on all 330 values
# per joint, with the consequents it does not learn set to the training mean.
#
# ## Which parameters PPO adapts (Table D.1)

# %%
ablation = pd.DataFrame(rl["ablation"])
if len(ablation):
    d1 = ablation.groupby(["subset", "dim"], sort=False).agg(
        **{"test MAE (deg)": ("test MAE (deg)", "mean"), "improvement (%)": ("improvement (%)", "mean"),
           "std of improvement": ("improvement (%)", "std"), "diverged runs": ("diverged (paper's criterion)", "sum"),
           "runs": ("seed", "count")}).reset_index()
    paper_d1 = paper("C29")
    d1["paper MAE (deg)"] = [paper_d1[f"{s}_{d}"][0] for s, d in zip(d1.subset, d1.dim)]
    d1["paper improvement (%)"] = [paper_d1[f"{s}_{d}"][1] for s, d in zip(d1.subset, d1.dim)]
    d1["paper diverged of 5"] = [paper_d1[f"{s}_{d}"][2] for s, d in zip(d1.subset, d1.dim)]
else:
    d1 = pd.DataFrame()
d1.style.format(precision=3).hide(axis="index")

# %%
best = d1.loc[d1["improvement (%)"].idxmax(), "subset"] if len(d1) else "-"
ch.glue("best-subset", best)
ch.glue("diverged-total", int(d1["diverged runs"].sum()) if len(d1) else 0)
ch.glue("runs-total", int(d1["runs"].sum()) if len(d1) else 0)
_ = ch.summary({"components": components.reset_index().astype({"paper": str}).to_dict(orient="records"),
                "subset_ablation": d1.to_dict(orient="records")})

# %% [markdown]
# Of the three subsets, {glue:text}`best-subset` gives the largest mean improvement on the test
# references here. {glue:text}`diverged-total:d` of the {glue:text}`runs-total:d` runs meet the
# paper's divergence criterion, which {doc}`06_ppo_adaptation` applies scaled to this budget.
