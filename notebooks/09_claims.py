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
# # The claims ledger
#
# Every quantitative claim of the paper, with the value this book measured beside the value the
# paper printed, and a verdict. The paper's values are copied from the paper into
# `lfpid/paper_claims.yaml`. The measured values are read from the `summary.json` that each earlier
# chapter wrote, except the costs of C38 and C39, which this chapter computes from those chapters'
# timings. Nothing here is typed in. The ledger is also written as
# `artifacts/<profile>/seed-<seed>/claims/claims.json`.
#
# Verdicts, by the tolerances of `lfpid.claims` (stated per claim in the table's note):
#
# - **reproduced**: every compared number lies within 25 % of the paper's (or within an absolute
#   margin stated for that claim: 2 percentage points for improvements, 0.05 for KS statistics).
#   An interval claim is reproduced by a value inside the interval widened by 25 %, a cost claim
#   by a value at most 25 % above it, and a yes/no claim by the same answer.
# - **not reproduced**: a compared number falls outside its tolerance.
# - **not measurable here**: the profile sets the quantity (a count of variants or seeds), or
#   nothing in this code can measure it. The reason is given.
# - **inconsistent in the paper**: the paper prints two values that cannot both hold. The
#   measured value is still shown.

# %% tags=["parameters"]
profile = "default"
seed = 0
artifacts = "artifacts"

# %%
import pandas as pd
from IPython.display import display

from lfpid.artifacts import read_json, write_json
from lfpid.chapter import Chapter
from lfpid.claims import VERDICTS, claims_table, ledger
from lfpid.config import load_profile
from lfpid.costs import chapter_minutes, cores, paper_projection
from lfpid.measures import budget_claims

ch = Chapter("09_claims", profile, seed, artifacts)
ch.banner()
root = ch.dir.parent
stages = ["03_labelling", "04_filtering_stats", "05_meta_training", "06_ppo_adaptation", "07_robustness"]
summaries = {st: read_json(root / st / "summary.json") for st in stages}
measured = {cid: (value, st) for st in stages for cid, value in summaries[st].get("measured", {}).items()}

# %% [markdown]
# ## What it costs (C38, C39)
#
# The wall time of each chapter's last execution at this profile, as the book pipeline measured
# it (a stage whose units were finished earlier, such as labels or PPO runs, reads them from disk
# and takes less), and the paper profile projected onto this machine's cores from the throughputs
# measured here. The projection covers the stages that dominate the cost: labelling, PPO and the
# robustness sweep. C38 is judged at the paper's 1M PPO steps, C39 by the projection scaled to the
# paper's 8-core workstation, since every long stage splits into independent units.

# %%
timings = read_json(root / "timings.json") if (root / "timings.json").exists() else {}
minutes = chapter_minutes(timings, skip=ch.stage)
lab, rl = summaries["03_labelling"], summaries["06_ppo_adaptation"]
projection = pd.DataFrame(paper_projection(lab, rl, summaries["07_robustness"], load_profile("paper"), cores()))
projected = float(projection["hours"].sum())
display(pd.Series(minutes, name=f"{profile} measured (min)").to_frame().style.format(precision=1))
projection.style.format({"hours": "{:.1f}"}).hide(axis="index")

# %% [markdown]
# Projected in all: {glue:text}`projected-hours:.1f` hours on this machine's
# {glue:text}`cores:d` cores.

# %%
ch.glue_all({"projected-hours": projected, "cores": cores()})
costs = budget_claims(lab, {k: v for k, v in rl["runs"].items() if k.startswith("main/")},
                      minutes["total"] if timings else None, projected, cores())
measured.update({cid: (value, ch.stage) for cid, value in costs.items()})

# %% [markdown]
# The projection multiplies each stage's measured throughput by the paper profile's size of it,
# and divides by the cores, as if every core stayed busy: labels, PPO runs and sweep cells are
# independent units, so that is the best a machine of this size could do, not a promise.
#
# ## The ledger
#
# One row per claim of the paper, in the paper's order: what it claims, the value it printed, the
# value this book measured (rounded here; full precision in `claims.json`), the verdict by the
# claim's rule and the note that says how the rule decided. The last column names the chapter
# that measured it.

# %%
rows = ledger(measured, chapter=ch.stage)
write_json(root / "claims" / "claims.json", [{k: r[k] for k in ("id", "what", "paper", "measured", "verdict", "where")}
                                            | {"note": r["note"]} for r in rows])
table = claims_table({}, rows)
table.style.set_properties(**{"text-align": "left"})

# %%
counts = table["verdict"].value_counts().reindex(list(VERDICTS), fill_value=0)
for v, n in counts.items():
    ch.glue(f"n-{v.replace(' ', '-')}", int(n))
    ch.glue(f"ids-{v.replace(' ', '-')}", ", ".join(table.index[table.verdict == v]) or "none")
ch.glue("n-claims", len(table))
_ = ch.summary({"verdicts": counts.to_dict(), "claims": len(table)})
counts.to_frame("claims")

# %% [markdown]
# Of the {glue:text}`n-claims:d` claims, {glue:text}`n-reproduced:d` are reproduced
# ({glue:text}`ids-reproduced`), {glue:text}`n-not-reproduced:d` are not
# ({glue:text}`ids-not-reproduced`), {glue:text}`n-not-measurable-here:d` cannot be measured here
# ({glue:text}`ids-not-measurable-here`), and {glue:text}`n-inconsistent-in-the-paper:d` are
# inconsistent in the paper itself ({glue:text}`ids-inconsistent-in-the-paper`).
