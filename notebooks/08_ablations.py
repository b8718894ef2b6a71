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

# %% tags=["hide-input"]
import pandas as pd

from lfpid.artifacts import read_json
from lfpid.book.chapter import Chapter
from lfpid.book.claims import paper
from lfpid.book.findings.ablations import ablation_findings
from lfpid.book.measured import component_analysis
from lfpid.ppo import subset_ablation

ch = Chapter("08_ablations", profile, seed, artifacts)
ch.banner()
meta = read_json(ch.upstream("05_meta_training") / "summary.json")
rl = read_json(ch.upstream("06_ppo_adaptation") / "summary.json")

# %% [markdown]
# ## Component analysis (Sec 5.4.3), on the ablations' platform
#
# Each row removes one component of the full method. The tracking figures are MAE in degrees on
# the held-out test references of {doc}`06_ppo_adaptation`, on the platform its ablations ran on
# (the paper: Franka). The augmentation row is a prediction error (validation NMAE, %), because
# without augmentation there is no dataset to tune from.

# %%
platform = rl["ablation_platform"]
scratch = {row["controller"]: row["MAE"] for row in rl["scratch"]}
nmae = meta["ablation_val_nmae_varying"]            # over the label columns that vary, as C15-C17 are judged
components = pd.DataFrame(component_analysis(rl["tables"][platform], scratch["PPO from scratch"], nmae, platform))
components.set_index("configuration").style.format({"measured": "{:.3f}"})

# %% [markdown]
# Read the table row by row against the first. A configuration that removes a component and
# scores *lower* than the full method says that the component does not earn its place at this
# profile's budget; one that scores higher says it does. The augmentation rows measure something
# else, the meta-network's prediction error, because a network trained on the three base robots
# alone has nothing else to be scored on. The paper's claim that PPO from scratch fails to
# converge (C30) is judged in the ledger on that run's own validation curve, not against
# Meta-LF-PID+RL: "converges" means that it ran stable and its best validation MAE moved by less
# than {glue:text}`converge-rel:.0%` over the last {glue:text}`plateau:.0%` of its steps; the
# verdict says at which PPO budget it was judged.
#
# ## What the meta-network predicts (App E.3)

# %%
pd.DataFrame({"varying columns": nmae, "paper's definition (all 330)": meta["ablation_val_nmae"]}).style.format(precision=2)

# %% [markdown]
# The paper reports {glue:text}`paper-ks:.1f` % for $[\bar K, s]$ only and
# {glue:text}`paper-lowrank:.1f` % for low-rank consequents. The validation NMAE is shown over
# the {glue:text}`varying-cols:d` label columns that vary (the one the ledger judges) and by the
# paper's definition over all 330 (see {doc}`05_meta_training`). The $[\bar K, s]$-only model
# learns only the gains and scales; the consequents it does not learn are set to the training
# mean, and are scored like every other column.
#
# Over the varying columns, predicting $[\bar K, s]$ alone scores {glue:text}`ks-nmae:.1f` %,
# {glue:text}`ks-vs-full` the full model's {glue:text}`full-nmae:.1f` %: {glue:text}`ks-direction`
# ({glue:text}`paper-ks:.1f` % against {glue:text}`paper-full:.2f` %, Table 5). Claims C16 and C17
# are judged on these figures in {doc}`10_claims`.
#
# ## Which parameters PPO adapts (Table D.1)
#
# Each subset was trained with the five seeds of Table D.1 on the same platform and budget, and
# each selected policy ran on the same held-out test references. A subset with more dimensions
# gives PPO more to adapt and more to get wrong. A run counts as diverged when more than a fifth
# of the episodes ending in the final tenth of its steps went unstable ({doc}`06_ppo_adaptation`
# gives why the paper's reward criterion cannot be used as printed, and reports it beside).

# %%
d1 = subset_ablation(rl["ablation"])
paper_d1 = {k.rsplit("_", 1)[0]: v for k, v in paper("C29").items()}      # "scales_27" -> "scales"
for k, col in enumerate(("paper MAE (deg)", "paper improvement (%)", "paper diverged of 5")):
    d1[col] = [paper_d1[sub][k] for sub in d1.subset]
d1.style.format(precision=3).hide(axis="index")

# %% tags=["hide-input"]
ch.glue_record(ablation_findings(nmae, meta["columns"]["varying"], d1))
_ = ch.summary({"components": components.astype({"paper": str}).to_dict(orient="records"),
                "subset_ablation": d1.to_dict(orient="records")})

# %% [markdown]
# Of the three subsets, {glue:text}`best-subset` gives the largest mean improvement on the test
# references here. {glue:text}`diverged-total:d` of the {glue:text}`runs-total:d` runs diverged.
