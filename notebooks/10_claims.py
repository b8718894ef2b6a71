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
# `lfpid/book/paper_claims.yaml`. The measured values are read from the `summary.json` that each earlier
# chapter wrote, except the costs of C38 and C39, which this chapter computes from those chapters'
# timings. Nothing here is typed in. The ledger is also written as
# `artifacts/<profile>/seed-<seed>/claims/claims.json`.
#
# Where the paper prints Tables 2-3's Meta-LF-PID error again (Franka's 7.51° as the zero-shot
# error of C21, the real-world range of C40, Table 6's no-disturbance row of C32, and the per-joint
# means of C37), the ledger judges the one measurement of Tables 2-3 from {doc}`06_ppo_adaptation`
# (`measured.one_meta_mae`); each claim's own chapter figure stands beside it in its measured value.
#
# Each claim is judged by a rule of `lfpid.book.rules`, stated in the table's tolerance column in the
# claim's own units, and tested on values just inside and just outside it. A rule reads the
# measured value before it says anything. The verdict is one of eight classes (the table after
# the ledger gives an example of each):
#
# - **reproduced**: the measurement lies within the stated tolerance;
# - **not reproduced**: it lies outside;
# - **holds by construction**: the code sets the value (a profile's count, a sampler's moments,
#   a filter that removed nothing), so agreement shows nothing;
# - **below the paper's budget**: judged at a smaller budget than the paper's (PPO steps,
#   variants). The note names both budgets and what the measurement alone earns; the paper
#   profile judges it for real. Where a part that no budget changes (the error before RL) already
#   fails, the claim is not reproduced instead;
# - **inconsistent in the paper**: the paper's own printed numbers disagree. The arithmetic is
#   shown, and the measured side is still judged;
# - **implausible in the paper**: a printed value that a stated model of the paper's own method
#   rules out (C12: the natural-frequency spread Algorithm 1's ranges allow a rigid body), not two
#   printed numbers that disagree; the measured side is still judged;
# - **uninformative**: a measurement drawn at chance would pass the rule more often than not
#   (C26's count of joints within +-1 of the paper's, under a coin flip per joint), so agreement
#   shows little; the measured side is still judged;
# - **not measurable here**: nothing was measured at this profile, for the reason given.

# %% tags=["parameters"]
profile = "default"
seed = 0
artifacts = "artifacts"

# %% tags=["hide-input"]
import pandas as pd
from IPython.display import display

from lfpid.artifacts import read_json
from lfpid.book.chapter import Chapter
from lfpid.book.claims import claims_table, values_table
from lfpid.book.costs import GOAL_CORES, chapter_minutes, cores, paper_projection, throughput_goals
from lfpid.book.findings.claims import ledger_findings, projection_findings
from lfpid.book.ledger import count_table, finding_texts, ledger, measured_side_counts, verdict_counts, write_ledger
from lfpid.book.measured import PAPER_CORES, budget_claims, one_meta_mae
from lfpid.profile import load_profile

ch = Chapter("10_claims", profile, seed, artifacts)
ch.banner()
root = ch.dir.parent
stages = ["03_labelling", "04_filtering_stats", "05_meta_training", "06_ppo_adaptation", "07_robustness"]
summaries = {st: read_json(root / st / "summary.json") for st in stages}
measured = {cid: (value, st) for st in stages for cid, value in summaries[st].get("measured", {}).items()}
carried = one_meta_mae({cid: value for cid, (value, _) in measured.items()})      # Tables 2-3's Meta MAE, once
measured.update({cid: (value, "06_ppo_adaptation" if cid != "C32" else measured[cid][1]) for cid, value in carried.items()})

# %% [markdown]
# ## What it costs (C38, C39)
#
# The wall time of each chapter's last execution at this profile, as the book pipeline measured
# it (a stage whose units were finished earlier, such as labels or PPO runs, reads them from disk
# and takes less), and the paper profile projected onto this machine's cores from the throughputs
# measured here. The projection covers the stages that dominate the cost: labelling, PPO and the
# robustness sweep. C38 is judged at the paper's 1M PPO steps, C39 by the projection onto the
# paper's 8-core workstation.

# %%
timings = read_json(root / "timings.json") if (root / "timings.json").exists() else {}
minutes = chapter_minutes(timings, skip=ch.stage)
lab, rl = summaries["03_labelling"], summaries["06_ppo_adaptation"]
workers = ch.config.labelling.workers
on = tuple(dict.fromkeys((cores(), GOAL_CORES, PAPER_CORES)))    # this machine's, the goal's, the paper's
projection = pd.DataFrame(paper_projection(lab, rl, summaries["07_robustness"], load_profile("paper"), workers,
                                           on_cores=on))
projected = {n: float(projection[f"hours on {n} cores"].sum()) for n in on}
at_floor = float(projection[f"hours on {cores()} cores at the floor"].sum())
display(pd.Series(minutes, name=f"{profile} measured (min)").to_frame().style.format(precision=1))
projection.set_index("stage").T.style.format(precision=2, na_rep="not measured")

# %% [markdown]
# Projected in all: {glue:text}`projected-hours:.1f` hours on this machine's
# {glue:text}`cores:d` cores, {glue:text}`projected-paper:.1f` hours on the paper's
# {glue:text}`paper-cores:d`.
#
# How much of that is the simulator's own cost: the last rows give each simulating stage's
# speed as a share of the floor, the three PyBullet calls that any control loop makes every
# period (set the torques, step, read the joint states) with nothing between them, timed beside
# the sweep in {doc}`07_robustness`, and its hours had every period cost only those calls. PPO is
# left at its measured speed (its share is not measured), since its time goes to the network's
# training. At the floor the
# paper profile would take {glue:text}`floor-hours:.1f` hours on {glue:text}`cores:d` cores:
# {glue:text}`floor-verdict`.

# %% tags=["hide-input"]
ch.glue_record(projection_findings(projected, at_floor, cores(), PAPER_CORES, workers))
costs = budget_claims(lab, {k: v for k, v in rl["runs"].items() if k.startswith("main/")},
                      60 * summaries["05_meta_training"]["measured"]["C20"]["minutes"],
                      minutes["total"] if timings else None, projected)
measured.update({cid: (value, ch.stage) for cid, value in costs.items()})

# %% [markdown]
# The projection multiplies each stage's measured throughput (one unit on one core) by the paper
# profile's size of it, and divides by the speedup that stage reached here on
# {glue:text}`workers:d` workers: how many cores its units kept busy, their summed seconds over the
# time in which at least one of them ran (`costs.measured_speedup`; a stage resumed from disk
# reports the figure it was measured at). To other core counts the speedup is carried by
# Amdahl's law, with the serial share the measurement implies (`costs.amdahl`), which assumes
# nothing else about the larger machine: its per-core speed and memory bandwidth are this one's.
# A stage with too few units to fill the cores once has no measured speedup; it is projected as
# if it kept every core busy, and its row says "not measured".
#
# The project's own goals: throughputs as shares of the plain PID loop timed beside each stage in
# one process (chapters {doc}`03_labelling` and {doc}`07_robustness`), PPO's speed, and two wall
# times, the paper profile's projection onto 2 cores and, at the default profile, the book's own
# minutes (the sum of each chapter's last execution above, a from-scratch figure when every
# chapter ran from scratch):

# %%
build = minutes["total"] if timings and profile == "default" else None
pd.DataFrame(throughput_goals(lab, rl, summaries["07_robustness"], build, projected[GOAL_CORES])
             ).style.format(precision=2).hide(axis="index")

# %% [markdown]
# ## The ledger
#
# One row per claim of the paper, in the paper's order: what it claims, the verdict, the note that
# says how the rule decided, quoting the values it compared, and the tolerance of its rule. The
# "chapter" column gives the number of the chapter that measured it. The verdict is the book setting's; the
# claims on absolute errors and RL gains ({glue:text}`released-ids`) are judged in the authors'
# released regime too ({doc}`09_released`), in the column "released setting". The values in full
# follow at the end of the chapter, and in `claims.json`.

# %%
released_file = root / "09_released" / "summary.json"
findings = read_json(released_file) if released_file.exists() else None
rows = ledger(measured, chapter=ch.stage, released=findings["measured_released"] if findings else None)
table = claims_table({}, rows)
table.style.set_properties(**{"text-align": "left"})

# %% tags=["hide-input"]
ch.glue_record(ledger_findings(rows))
_ = ch.summary({"verdicts": verdict_counts(rows), "measured_sides": measured_side_counts(rows), "claims": len(rows)})

# %%
count_table(rows).style.set_properties(**{"text-align": "left"})

# %% [markdown]
# The {glue:text}`n-claims:d` claims per verdict: reproduced, {glue:text}`n-reproduced:d`
# ({glue:text}`ids-reproduced`); not reproduced, {glue:text}`n-not-reproduced:d`
# ({glue:text}`ids-not-reproduced`); holding by construction,
# {glue:text}`n-holds-by-construction:d` ({glue:text}`ids-holds-by-construction`); judged below
# the paper's budget, {glue:text}`n-below-the-papers-budget:d`
# ({glue:text}`ids-below-the-papers-budget`); inconsistent in the paper itself,
# {glue:text}`n-inconsistent-in-the-paper:d` ({glue:text}`ids-inconsistent-in-the-paper`);
# implausible under a stated model, {glue:text}`n-implausible-in-the-paper:d`
# ({glue:text}`ids-implausible-in-the-paper`); uninformative, {glue:text}`n-uninformative:d`
# ({glue:text}`ids-uninformative`); not measurable here, {glue:text}`n-not-measurable-here:d`
# ({glue:text}`ids-not-measurable-here`).
#
# A claim the paper contradicts is still measured. The measured sides of the
# {glue:text}`n-inconsistent-in-the-paper:d` inconsistent claims, per verdict: reproduced,
# {glue:text}`side-reproduced:d`; not reproduced, {glue:text}`side-not-reproduced:d`; below the
# paper's budget, {glue:text}`side-below-the-papers-budget:d` (second column above).
#
# ## The absolute claims in both settings
#
# The same rule judges each setting's figure (for C25 every joint, the fingers counted as the
# released code counts them; C22 and C23 on the MAE, the one figure the released code computes).
# Where the paper contradicts itself the verdict is "inconsistent in the paper" in both settings,
# and the measured side says what each measurement earns on its own. A claim whose verdict, or
# measured side, moves with the setting says how much of the gap the regime explains.

# %%
pd.DataFrame([{"id": r.id, "what": r.what, "book setting": r.earned, "released setting": r.released.earned,
               "released note": r.released.note} for r in rows if r.released],
             columns=["id", "what", "book setting", "released setting", "released note"]).set_index("id").style.set_properties(
    **{"text-align": "left"})

# %% [markdown]
# Of the {glue:text}`n-both:d` claims judged in both settings, {glue:text}`n-moved:d` move with the
# setting ({glue:text}`moved`).
#
# ## Why the verdicts differ
#
# Every claim whose verdict, or measured side, is "not reproduced", grouped by the finding of
# {doc}`09_released` that bears on it: a claim on absolute errors (or on the filters and labels
# they set) by the error scale of the regime, a claim on what RL gains by the RL headroom in each
# setting. The claims judged in the released setting too have their verdict there in the table above.

# %%
why = {r.id: r.why for r in rows if r.why}
write_ledger(root / "claims" / "claims.json", rows)
texts = finding_texts(findings) if findings else {}
pd.DataFrame([{"finding": f, "claims": ", ".join(c for c, w in why.items() if w == f),
               "what chapter 09 measured": texts.get(f, "chapter 09 was not built")}
              for f in dict.fromkeys(why.values())], columns=["finding", "claims", "what chapter 09 measured"]
             ).set_index("finding").style.set_properties(**{"text-align": "left"})

# %% [markdown]
# ## The paper against itself
#
# The arithmetic behind each "inconsistent in the paper", computed by `lfpid.book.consistency` from the
# paper's printed numbers alone, beside what the measurement earns on its own.

# %%
pd.DataFrame([{"id": r.id, "arithmetic": r.arithmetic, "measured side": r.measured_side}
              for r in rows if r.arithmetic]).set_index("id").style.set_properties(**{"text-align": "left"})

# %% [markdown]
# ## The values compared
#
# Each claim's value as the paper printed it and as this book measured it (rounded here; full
# precision in `claims.json`), with the budget, intervals and counts the rule read beside them.

# %%
values_table(rows).style.set_properties(**{"text-align": "left"})
