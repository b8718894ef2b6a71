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
import numpy as np
import pandas as pd

from lfpid.artifacts import read_json, write_json
from lfpid.book import Chapter
from lfpid.claims import VERDICTS, ledger, paper_claims, rounded
from lfpid.errors import LfpidError
from lfpid.profiles import load_profile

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
# and takes less), and the paper profile projected onto this 2-core machine from the throughputs
# measured here. The projection covers the stages that dominate the cost: labelling, PPO and the
# robustness sweep. C38 is judged at the paper's 1M PPO steps, C39 by the projection scaled to the
# paper's 8-core workstation, since every long stage splits into independent units.

# %%
timings = read_json(root / "timings.json") if (root / "timings.json").exists() else {}
lab, rl, rob = summaries["03_labelling"], summaries["06_ppo_adaptation"], summaries["07_robustness"]
paper_sizes = load_profile("paper")
cores = 2
pl = paper_sizes["labelling"]["budget"]
paper_evals = pl["population"] * (pl["generations"] + 1) + pl["polish_evals"]
paper_variants = len(paper_sizes["synthesis"]["robots"]) * (paper_sizes["synthesis"]["count"] + 1)
label_hours = paper_variants * paper_evals * pl["steps"] / lab["steps_per_s_per_worker"] / cores / 3600
pa = paper_sizes["ppo_adaptation"]
fps = np.mean([v["fps"] for k, v in rl["runs"].items() if k.startswith("main/")])
ppo_steps = (len(pa["robots"]) * pa["total_steps"] + pa["scratch_steps"] + 3 * len(pa["ablation_seeds"]) * pa["ablation_steps"])
ppo_hours = ppo_steps / (fps * cores) / 3600            # runs go two at a time, each at the measured rate
sweep_hours = rob["sweep"]["paper_projected_hours_2_cores"]
col = f"{profile} measured (min)"
done = [st for st in sorted(timings) if st != ch.stage]
budget = pd.DataFrame({"stage": pd.Series(done, dtype=str), col: pd.Series([timings[st] / 60 for st in done], dtype=float)})
budget.loc[len(budget)] = {"stage": "total", col: budget[col].sum()}
projection = pd.DataFrame([
    {"stage": "labelling", "paper profile": f"{paper_variants} variants x {paper_evals} evaluations x {pl['steps']} steps",
     "measured throughput": f"{lab['steps_per_s_per_worker']:.0f} steps/s per worker", "projected hours (2 cores)": label_hours},
    {"stage": "PPO", "paper profile": f"{ppo_steps:,} environment steps",
     "measured throughput": f"{fps:.0f} steps/s per run", "projected hours (2 cores)": ppo_hours},
    {"stage": "robustness sweep", "paper profile": "100 seeds x 5 scenarios x 20 episodes x 10,000 steps x 4 controllers",
     "measured throughput": f"{rob['sweep']['steps_per_second_per_core']:.0f} steps/s per core",
     "projected hours (2 cores)": sweep_hours},
]).set_index("stage")
projection.loc["total"] = ["", "", projection["projected hours (2 cores)"].sum()]
display(budget.set_index("stage").style.format(precision=1))
projection.style.format({"projected hours (2 cores)": "{:.1f}"})

# %%
ppo_minutes = np.mean([v["seconds"] for k, v in rl["runs"].items() if k.startswith("main/")]) / 60
measured["C38"] = ({"meta_rl_minutes": float(ppo_minutes), "meta_rl_minutes_at_1M_steps": float(1e6 / fps / 60),
                    "de_minutes": float(lab["seconds_per_variant"] / 60)}, ch.stage)
projected = float(projection.loc["total", "projected hours (2 cores)"])
measured["C39"] = ({"hours": float(budget[col].iloc[-1] / 60) if timings else None,
                    "paper_profile_projected_hours_2_cores": projected,
                    # the paper's workstation has 8 cores; every long stage splits into independent units
                    "paper_profile_projected_hours_8_cores": projected * cores / 8}, ch.stage)

# %% [markdown]
# ## The ledger

# %%
rows = ledger(measured)
missing = set(paper_claims()) - {r["id"] for r in rows}
if missing:
    raise LfpidError(f"the ledger misses claims {sorted(missing)}")
for r in rows:
    r["where"]["book"] = r["where"]["book"] or ch.stage
write_json(root / "claims" / "claims.json", [{k: r[k] for k in ("id", "what", "paper", "measured", "verdict", "where")}
                                            | {"note": r["note"]} for r in rows])
table = pd.DataFrame([{"id": r["id"], "what": r["what"], "paper": str(r["paper"]), "measured": str(rounded(r["measured"])),
                       "verdict": r["verdict"], "note": r["note"], "chapter": r["where"]["book"]} for r in rows]).set_index("id")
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
