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
# # Where the paper's numbers come from
#
# The book measures the zero-shot Meta-LF-PID in hundredths to tenths of a degree
# ({doc}`05_meta_training`, {doc}`06_ppo_adaptation`); the paper prints several degrees (Tables
# 2-4). This chapter runs the regime of the authors' released code as a named setting of the same
# simulator (`lfpid.settings.SETTINGS["released"]`) and measures it:
#
# - **Control.** PyBullet's POSITION_CONTROL with one positionGain $K_p$ and one velocityGain $K_d$
#   shared by every movable joint, force 100 on every joint (the URDF's effort overridden), no
#   integral term, no fuzzy system.
# - **Reference.** $0.3 \sin(2\pi \cdot 0.5\, t + 0.5\, i)$ rad (m on a prismatic joint) on joint
#   $i$, from rest at $q = 0$, the same in every episode and not fitted to the joint limits.
# - **Metric.** The mean over every movable joint of its time-mean $|e|$ times $180/\pi$, Franka's
#   fingers' metres included as "degrees".
# - **Labelling.** DE over the shared $(K_p, K_d)$, then an L-BFGS-B polish, on the mean
#   $\|e\|_2$ of a 720-step run (`lfpid.released.tune_shared_gains`).
#
# It then takes the gap apart, turning on one factor of the released regime at a time from the
# book's setting (`lfpid.released.decomposition`), and runs the paper's PPO in the released
# setting, paired with the book setting's runs of {doc}`06_ppo_adaptation`, to see whether the
# paper's RL headroom exists there.

# %% tags=["parameters"]
profile = "default"
seed = 0
artifacts = "artifacts"

# %% tags=["hide-input"]

import numpy as np
import pandas as pd

from lfpid import seeds
from lfpid.artifacts import read_json
from lfpid.book import plots
from lfpid.book.chapter import Chapter, styled
from lfpid.book.claims import paper
from lfpid.book.measured import released_claims
from lfpid.book.findings.released import released_findings, released_platform
from lfpid.paramfile import load_params
from lfpid.ppo import profile_config, train_ppo, train_runs
from lfpid.rate import DT
from lfpid.references import released_reference
from lfpid.released import (adaptation_jobs, adaptation_rows, decomposition,
                            joint_rows, largest_step, rl_comparison, tune_shared_gains)
from lfpid.robots import load_robot
from lfpid.simulation import released_rollout

ch = Chapter("09_released", profile, seed, artifacts)
ch.banner()
sz = ch.sizes
book = read_json(ch.upstream("06_ppo_adaptation") / "summary.json")
platforms = [r for r in sz.robots if r in book["tables"]]
robots = {r: load_robot(r) for r in platforms}

# %% [markdown]
# ## The released labelling and its MAE
#
# DE searches $\log_{10} K_p$ and $\log_{10} K_d$ over [{glue:text}`bound-lo:.1f`,
# {glue:text}`bound-hi:.0f`], the gain bounds of the paper's Table A.3, with the profile's
# population and generations; the polish refines DE's best. Each platform's tuned gains then run
# the released 2000-step episode, measured as the released code measures it.

# %%
tuned, runs, rows = {}, {}, {}
for r in platforms:
    tuned[r] = tune_shared_gains(robots[r], seed=seed, population=sz.members, generations=sz.generations,
                                 polish_evals=sz.polish_evals, steps=sz.objective_steps)
    runs[r] = released_rollout(robots[r], tuned[r]["kp"], tuned[r]["kd"], steps=sz.steps)
    rows[r] = decomposition(robots[r], tuned[r]["kp"], tuned[r]["kd"], steps=sz.steps, seed=seed)
c21 = paper("C21")
gains = pd.DataFrame([{"platform": r, "Kp": tuned[r]["kp"], "Kd": tuned[r]["kd"], "objective (deg)": tuned[r]["objective"],
                       "evaluations": tuned[r]["evaluations"], "seconds": tuned[r]["seconds"],
                       "released MAE (deg)": runs[r].mae_deg, "paper (deg)": c21[r],
                       "book: Meta-LF-PID (deg)": book["tables"][r]["Meta-LF-PID"]["MAE"]} for r in platforms])
styled(gains.set_index("platform"), {"evaluations": "{:.0f}", "seconds": "{:.1f}"})

# %% [markdown]
# On Franka the released labelling finds $K_p$ = {glue:text}`franka-kp:.3g`, $K_d$ =
# {glue:text}`franka-kd:.3g`, and the released episode measures {glue:text}`franka-mae:.2f`°,
# {glue:text}`franka-vs-paper` {glue:text}`franka-paper:.2f`° and
# {glue:text}`franka-vs-book:.0f` times the book's zero-shot Meta-LF-PID
# ({glue:text}`franka-book:.3f`°). On Laikago: $K_p$ = {glue:text}`laikago-kp:.3g`, $K_d$ =
# {glue:text}`laikago-kd:.3g`, {glue:text}`laikago-mae:.2f`°, {glue:text}`laikago-vs-paper`
# {glue:text}`laikago-paper:.2f`°, {glue:text}`laikago-vs-book:.0f` times the book's
# {glue:text}`laikago-book:.3f`°.
#
# ## Per joint, beside Table 4
#
# The released figure per joint (deg, or a finger's m × 180/π), the paper's Meta-LF-PID column of
# Table 4, and the book setting's zero-shot Meta-LF-PID from {doc}`06_ppo_adaptation` (deg, or mm
# on a finger: the book keeps the units apart).

# %%
c25 = paper("C25")
per_joint = {r: joint_rows(robots[r], runs[r], c25[r], [j for j in book["per_joint"] if j["platform"] == r])
             for r in platforms}
# the released MAE of a joint that never moves: the time-mean of |q_ref| (deg), per joint
still = {r: np.degrees(np.abs(released_reference(robots[r]).at(np.arange(sz.steps) * DT)[0])).mean(axis=0)
         for r in platforms}
table = pd.concat({r: pd.DataFrame(per_joint[r]).set_index("joint") for r in platforms}, names=["platform"])
styled(table)

# %% [markdown]
# Within {glue:text}`match-deg:.1f`° of Table 4: {glue:text}`franka-near-n:d` of Franka's
# {glue:text}`franka-joints:d` joints ({glue:text}`franka-near`) and
# {glue:text}`laikago-near-n:d` of Laikago's {glue:text}`laikago-joints:d`
# ({glue:text}`laikago-near`). The released reference leaves the limits of
# {glue:text}`franka-outside` of Franka and of {glue:text}`laikago-outside` of Laikago; of these,
# {glue:text}`franka-outside-near` (Franka) and {glue:text}`laikago-outside-near` (Laikago) match. Such a
# joint sits against a stop for part of every period, so its error is set by the reference and
# the limit rather than by the gains, and any controller that holds the others reproduces the
# paper's figure.
#
# A joint that never moves reads about {glue:text}`still-mean:.1f`° in the released metric (the
# time-mean of $|q_{ref}|$). The paper's Table 4 lies within {glue:text}`still-deg:.0f`° of that on
# Franka's {glue:text}`franka-held` and Laikago's {glue:text}`laikago-held`: in the paper's runs
# those joints barely moved. Of these, Franka's {glue:text}`franka-held-free` and Laikago's
# {glue:text}`laikago-held-free` lie inside their limits in the book's models
# ({glue:text}`franka-urdf` and {glue:text}`laikago-urdf`, fixed base), where the released
# setting lets them track; which body, limits or contact held them in the authors' runs is not
# settled here.
#
# ## The gap, one factor at a time
#
# Each row turns one more factor of the released regime on, from the book's setting (first row)
# to the released one (last row). The rows in book units run the book's hand-set PID
# (`lfpid.controller.DEFAULT_GAINS`, the "PID" of {doc}`01_platforms`), the rows from "shared raw
# gains" on the released PD with the tuned gains. Position actuation comes before the shared raw
# gains, because PyBullet's motor gains mean nothing to a torque loop. The MAE is the row's own
# metric: the book's (revolute joints) until "fingers counted as degrees", the released one after.
# A run the book's divergence test stops shows no MAE; the next row then turns the test off, as
# the released loop has none.

# %%
steps = pd.concat({r: pd.DataFrame([{"step": x.step, "changed": ", ".join(f"{k}={v}" for k, v in x.changed.items()),
                                     "MAE (deg)": x.mae_deg, "stable": x.stable} for x in rows[r]])
                   for r in platforms}, names=["platform", "row"])
styled(steps).set_properties(subset=["changed"], **{"text-align": "left"})

# %%
ch.glue("fig-released-steps", plots.decomposition(rows, {r: c21[r] for r in platforms}))
big = {r: largest_step(rows[r]) for r in platforms}

# %% [markdown]
# ```{glue:figure} fig-released-steps
# :name: fig-released-steps
# :alt: Bar charts, one per platform, of the MAE after each factor of the released regime on a log axis
#
# The MAE after each factor of the released regime (log scale), in the book's metric (blue) and
# the released one (orange); x marks a run the book's divergence test stopped, the dashed line the
# paper's value.
# ```
#
# From the book's {glue:text}`franka-first:.2f`° on Franka, the factor that moves the MAE most is
# "{glue:text}`franka-big-step`" (× {glue:text}`franka-big-ratio:.2f`); on Laikago, from
# {glue:text}`laikago-first:.2f`°, it is "{glue:text}`laikago-big-step`"
# (× {glue:text}`laikago-big-ratio:.2f`). A factor can move the MAE either way. On Franka
# {glue:text}`franka-force`; on Laikago {glue:text}`laikago-force`. The factors that change
# nothing, and why: on Franka {glue:text}`franka-idle`; on Laikago {glue:text}`laikago-idle`.

# %% [markdown]
# ## RL in the released setting
#
# The paper's RL gains (+{glue:text}`franka-paper-imp:.1f` % on Franka, +{glue:text}`laikago-paper-imp:.1f` %
# on Laikago, Tables 2-3) are measured from a zero-shot MAE of {glue:text}`franka-paper-before:.2f`° and
# {glue:text}`laikago-paper-before:.2f`°; the book setting's PPO starts from
# {glue:text}`franka-book-before:.3f`° and {glue:text}`laikago-book-before:.3f`°. Here PPO runs from the released
# labels, in the released setting, with the configuration and seeds of the book setting's main
# runs in {doc}`06_ppo_adaptation` ({glue:text}`rl-steps:,d` steps each, App A.2's
# hyperparameters), on two parameter sets:
#
# - **gains**, the released code's RL: the action $[\Delta K_p, \Delta K_d]$ scales the shared
#   gains, $K_p = \bar K_p (1 + a_0)$, $K_d = \bar K_d (1 + a_1)$, anew at every step (it does not
#   accumulate); the observation is $[q, \dot q, e, t/T]$;
# - **scales**, the paper's: the book's checked Meta-LF-PID (its fuzzy scales and rules) scheduling
#   the released labels as base gains, its $3n$ scales adapted as in the book setting.
#
# The reward is that of Sec 3.2.2 in both. The released episode has one reference and one start,
# and the selected policy acts deterministically, so one episode is the whole test. Each run is
# compared with its own start held fixed.

# %%
pz = ch.config.ppo_adaptation
config = profile_config(pz, seed)
book_theta = {r: load_params(ch.upstream("06_ppo_adaptation") / "params" / f"{r}-meta.json", robots[r])
              for r in platforms}
jobs = {r: adaptation_jobs(robots[r], tuned[r], book_theta[r], config, ch.dir / "ppo" / r) for r in platforms}
train_runs([j for r in platforms for j in jobs[r].values()], workers=pz.workers, scheduler=ch.scheduler, progress=False)
policies = {r: {sub: train_ppo(**job).policy for sub, job in jobs[r].items()} for r in platforms}   # loads them
rl = {r: adaptation_rows(jobs[r], policies[r], seeds.test_seeds(seed, 1)[0]) for r in platforms}
paper_rl = {"franka": paper("C22")["MAE"], "laikago": paper("C23")["MAE"]}
compared = rl_comparison(rl, book["tables"], paper_rl)
styled(pd.DataFrame(compared).set_index(["platform", "setting", "adapted"]))

# %%
ch.glue("fig-released-rl", plots.rl_settings(compared))

# %% [markdown]
# ```{glue:figure} fig-released-rl
# :name: fig-released-rl
# :alt: Bar charts, one per platform, of the RL improvement in the paper, the book and the released setting
#
# The RL improvement of the MAE per platform: the paper's (grey), the book setting's PPO on the
# scales (blue), and the released setting's PPO on the shared gains and on the scales (orange).
# ```
#
# In the released setting PPO on the shared gains moves Franka's MAE from
# {glue:text}`franka-rel-start:.3f`° to {glue:text}`franka-rel-after:.3f`°
# ({glue:text}`franka-rel-imp-gains:.2f` %) and Laikago's from {glue:text}`laikago-rel-start:.3f`° to
# {glue:text}`laikago-rel-after:.3f`° ({glue:text}`laikago-rel-imp-gains:.2f` %); on the scales,
# {glue:text}`franka-rel-imp-scales:.2f` % and {glue:text}`laikago-rel-imp-scales:.2f` %. The book
# setting gains {glue:text}`franka-book-imp:.2f` % and {glue:text}`laikago-book-imp:.2f` %, the paper
# {glue:text}`franka-paper-imp:.1f` % and {glue:text}`laikago-paper-imp:.1f` %. The released code's
# RL gain is {glue:text}`franka-headroom` on Franka and {glue:text}`laikago-headroom` on Laikago,
# at {glue:text}`rl-steps:,d` of the paper's 1,000,000 steps. A tolerance in percentage points
# cannot tell a gain of the paper's size from none where the paper's gain is itself that small.

# %% tags=["hide-input"]
found = released_findings({r: released_platform(r, robots[r], tuned[r], runs[r].mae_deg,
                                                book["tables"][r]["Meta-LF-PID"]["MAE"], per_joint[r], still[r], rows[r],
                                                [x for x in compared if x["platform"] == r], rl[r]) for r in platforms},
                          still[platforms[0]], config.total_steps)
ch.glue_record(found)
# the claims' values in the released setting, in the ledger's shapes (chapter 10)
measured_released = released_claims({r: runs[r].mae_deg for r in platforms}, per_joint,
                                    {r: rl[r]["gains"] for r in platforms}, {r: robots[r].n_dof for r in platforms},
                                    config.total_steps)
_ = ch.summary({"released": {r: {"gains": tuned[r], "mae_deg": runs[r].mae_deg, "overall_deg": runs[r].overall_deg,
                                 "stable": runs[r].trace.stable, "per_joint": per_joint[r], "decomposition": rows[r],
                                 "rl": rl[r]}
                             for r in platforms},
                "rl_comparison": compared,
                "largest_step": big,
                "paper": {r: c21[r] for r in platforms},
                "measured_released": measured_released})
