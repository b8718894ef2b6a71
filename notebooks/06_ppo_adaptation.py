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
# # RL adaptation: PPO on the scales of the meta-initialised LF-PID
#
# This chapter runs Stage 2 of the method (Sec 3.2.2). PPO adapts the fuzzy input scales of the
# zero-shot Meta-LF-PID of {doc}`05_meta_training` online, on Franka and Laikago. The zero-shot
# parameters are the random-split model's prediction after the stability check without its
# tracking bound (`divergence_checked`: the paper's pipeline needs a start on every platform, and how
# well it tracks is what this chapter measures; a back-off of 1 means the prediction was used
# unchanged). It shows the
# training dashboard of Fig 5, compares Meta-LF-PID with Meta-LF-PID+RL on held-out test
# references (Tables 2-4), checks that comparison with one run per platform at the paper's budget
# where the profile's is smaller, repeats the adaptation-subset ablation of Table D.1 over five
# seeds, and trains PPO without the meta initialisation (Sec 5.4.3).

# %% tags=["parameters"]
profile = "default"
seed = 0
artifacts = "artifacts"

# %% tags=["hide-input"]
import time
from dataclasses import asdict

import pandas as pd

from lfpid import adaptation, seeds
from lfpid.book import plots
from lfpid.book.chapter import Chapter, styled
from lfpid.book.claims import claims_table
from lfpid.book.costs import cores, measured_speedup
from lfpid.book.measured import rl_study_claims
from lfpid.book.findings.rl import rl_findings
from lfpid.controller import Controller, step_latency_us
from lfpid.evaluation import revolute_errors_deg
from lfpid.meta import MetaModel
from lfpid.paramfile import save_params
from lfpid.ppo import policy_latency_ms, profile_config, train_runs
from lfpid.rate import DT
from lfpid.robots import load_robot

ch = Chapter("06_ppo_adaptation", profile, seed, artifacts)
ch.banner()
sz = ch.sizes
meta = MetaModel.load(ch.upstream("05_meta_training") / "meta.pt")
platforms = [r for r in sz.robots if r in ch.synthesised_robots()]
bases = {r: load_robot(r) for r in platforms}
starts = adaptation.zero_shot_starts(meta, bases)
init = {r: start.theta for r, start in starts.items()}
for r in platforms:                    # the initial theta, for chapter 07
    save_params(ch.dir / "params" / f"{r}-meta.json", bases[r], init[r], source="checked zero-shot prediction")
config = profile_config(sz, seed)
adaptation.platform_table(bases, starts)

# %% [markdown]
# One environment step is one 240 Hz control period. The observation is
# $s_t = [q_t, \dot q_t, e_t, \theta_t, q_{ref,t}, \dot q_{ref,t}]$ with $\theta_t$ the adapted
# parameters. The action $a_t \in [-0.2, 0.2]^{3n}$ rescales them,
# $s^{t+1} = \operatorname{clip}(s^t (1 + a_t), 0.1, 10)$, and the reward is
#
# $$r_t = -10 \frac{\|e_t\|}{\sqrt n} - 0.1 \frac{\|\dot q_t\|}{\sqrt n} - 0.1 \|a_t\|,$$
#
# clipped to $[-100, 10]$. PPO runs with the hyperparameters of App A.2: learning rate
# $10^{-4}$, $\gamma = 0.99$, $\lambda = 0.95$, entropy coefficient 0.02, 8 environments of
# `n_steps` steps per update, batch 256, 10 epochs, clip 0.2, value coefficient 0.5, gradient
# norm 0.5, and [256, 256] policy and value networks. Episodes, training steps and
# `n_steps` come from the profile:

# %%
pd.DataFrame([asdict(config)]).T.rename(columns={0: "value"})

# %% [markdown]
# Model selection uses validation references only. Before every update and at the end, the
# deterministic policy runs on the validation seeds, and the policy with the lowest validation
# MAE is kept. The test references below come from other seeds and are used only for the numbers
# reported.
#
# ## Training
#
# All runs of this chapter go through the parallel layer, one torch thread each: the two
# platforms, the spot check where the profile has one, PPO from scratch, and the ablation's
# subsets and seeds. A finished run is stored with its key and is not redone.
# `lfpid.adaptation.ppo_jobs` plans them all at once, one set of `train_ppo` keywords per run;
# each later section loads the finished runs it needs from that plan and runs their policies on
# the test references. The table gives the main runs' records, one row per platform.

# %%
r0 = platforms[0]                      # the ablations' platform: the profile's first (the paper: Franka)
jobs = adaptation.ppo_jobs(bases, init, config, sz, seed, ch.dir / "runs")
t0 = time.perf_counter()
records = dict(zip(jobs, train_runs(list(jobs.values()), workers=sz.workers, scheduler=ch.scheduler,
                                    progress=False)))
train_wall = time.perf_counter() - t0
adapted = adaptation.finished(jobs, "main")      # loads the finished runs
adaptation.run_table(records).style.format(precision=3)

# %% [markdown]
# {numref}`fig-ppo-dashboard` is the dashboard of Fig 5, drawn from the runs' own logs
# (`progress.csv`, written beside TensorBoard event files in the run folders).

# %%
logs = {r: pd.read_csv(jobs[("main", r)]["out"] / "progress.csv") for r in platforms}
ch.glue("fig-ppo-dashboard", plots.ppo_dashboard(logs))

# %% [markdown]
# ```{glue:figure} fig-ppo-dashboard
# :name: fig-ppo-dashboard
# :alt: Eight panels of PPO training curves against steps, one line per platform
#
# PPO training of the scales on each platform: (a) mean episode reward, (b) value loss, (c) policy
# loss, (d) entropy, (e) explained variance, (f) clip fraction, (g) learning rate, (h) gradient
# norm before clipping, one point per update.
# ```
#
# ## Meta-LF-PID against Meta-LF-PID+RL
#
# Both run on the same held-out test references. Meta-LF-PID keeps the predicted theta. For
# Meta-LF-PID+RL the selected policy adapts the scales online, deterministically, at every step.
# MAE, RMSE, Max and Std as in Sec 3.4, in degrees over the revolute joints, mean over the paired
# test episodes, those stable both with and without RL; improvement in percent of the Meta-LF-PID
# figure. Beside them, each row's diverged episodes and their share of the test episodes.

# %%
test = seeds.test_seeds(seed, sz.test_episodes)
main = adaptation.on_test(adapted, bases, init, test, config.episode_steps)
before, after, tables, joint_rows = main
styled(pd.concat({r: pd.DataFrame(t).T for r, t in tables.items()}, names=["platform"]))

# %% [markdown]
# Both rows of each platform come from the same episodes' references, so their difference is the
# effect of the online adaptation alone. A diverged episode is a failure: it is counted in its
# row's "diverged" and "divergence rate", and it leaves the means of both rows, so that the two
# means are over the same "paired episodes" and a divergence of one side cannot flatter either.
# An improvement is in percent of the Meta-LF-PID figure, positive when RL lowers the error.
#
# Table 4 of the paper, per joint, for every joint of both platforms, over the same paired
# episodes. Franka's two finger joints are prismatic and are given in mm.

# %%
per_joint = pd.DataFrame(joint_rows)
per_joint.to_csv(ch.dir / "per_joint.csv", index=False)
per_joint.style.format(precision=3).format("{:.0f}", subset=["paired episodes"]).hide(axis="index")

# %% tags=["hide-input"]
ch.glue("fig-rl-tracking", plots.adaptation_panels(revolute_errors_deg(before[r0], bases[r0], [after[r0]]),
                                                   revolute_errors_deg(after[r0], bases[r0], [before[r0]]),
                                                   [row for row in joint_rows if row["platform"] == bases[r0].name
                                                    and row["unit"] == "deg"], DT))

# %% [markdown]
# ```{glue:figure} fig-rl-tracking
# :name: fig-rl-tracking
# :alt: Four panels comparing Meta-LF-PID with and without RL on the paired test episodes
#
# Meta-LF-PID and Meta-LF-PID+RL on the first platform's paired test episodes (revolute joints):
# (a) error norm over the first of them, (b) error distribution, (c) per-joint MAE with the
# improvement on the right axis, (d) error CDF.
# ```
#
# ## At the paper's budget
#
# The runs above train for the profile's {glue:text}`rl-steps:,d` steps.
# {glue:text}`spot-what:s`. Where such a run exists, it is the one the ledger judges Tables 2-4 and
# the improvement counts on (C22-C27), with the main runs' figures beside it; the robustness sweep
# of {doc}`07_robustness` keeps the main runs' policies.

# %%
spot = adaptation.on_test(adaptation.finished(jobs, "spot"), bases, init, test, config.episode_steps, before)
styled(pd.concat({r: pd.DataFrame(t).T for r, t in spot.tables.items()}, names=["platform"])) if spot.tables else None

# %% [markdown]
# The optimisation-ceiling view of Sec 6.2.3 ({numref}`fig-rl-ceiling`) sets each joint's
# Meta-LF-PID error against what RL gained on it.

# %%
rj = per_joint[per_joint.unit == "deg"]
ch.glue("fig-rl-ceiling", plots.ceiling({r: rj[rj.platform == r]["Meta-LF-PID"].to_numpy() for r in platforms},
                                        {r: rj[rj.platform == r]["improvement (%)"].to_numpy() for r in platforms}))

# %% [markdown]
# ```{glue:figure} fig-rl-ceiling
# :name: fig-rl-ceiling
# :alt: Scatter of each joint's Meta-LF-PID MAE against the improvement RL brought
#
# Per revolute joint: Meta-LF-PID MAE on the test references against the improvement RL brought.
# ```
#
# ## What the reward rewards
#
# PPO sees the task only through the reward. The mean size of the three reward penalties over the
# test episodes, per step, shows which of them dominates the signal: the tracking term, which the
# scales can change; the joint-speed term, which the reference itself sets; and the action term,
# which only asks the policy to move the scales gently.

# %%
terms = adaptation.penalty_table(before, after)
terms.style.format(precision=4).hide(axis="index")

# %% [markdown]
# ## Which parameters to adapt (Table D.1)
#
# PPO on Franka adapting the scales (3n = 27), App D's consequent biases (rules 1, 5 and 27 of
# every gain and joint, 9n = 81) or both (108), with the seeds of Table D.1. Each selected policy
# runs on the same test references. The paper calls a run diverged when the episode reward is
# below {glue:text}`paper-episode-reward:d` for more than 20 % of the final 100k of 1M steps. The book's reward is not the
# paper's, so a run here diverged when more than 20 % of the episodes ending in the final 10 % of
# its steps went unstable (the closed loop blew up). The paper's reward criterion is reported
# beside it, with {glue:text}`paper-episode-reward:d` per {glue:text}`paper-episode-steps:d`-step
# episode read as a mean reward of {glue:text}`rl-reward-floor:g` per step. Each
# run's test MAE and improvement are over the test episodes stable both for it and for
# Meta-LF-PID; its test episodes that diverged are in `ablation.csv`.

# %%
table_d1 = adaptation.subset_ablation_runs(jobs, bases[r0], test, before[r0], config.episode_steps)
ablation, ablation_table = table_d1
ablation.to_csv(ch.dir / "ablation.csv", index=False)
ablation_table.style.format(precision=3).hide(axis="index")

# %% [markdown]
# ## PPO without the meta initialisation (Sec 5.4.3)
#
# The same PPO on the ablations' platform's scales, started from the manual fuzzy-PID table (the
# environment's documented default) instead of the meta prediction. The table sets both starting
# points beside what PPO made of each, on the same test references, the figures over the test
# episodes all four ran stable; Sec 5.4.3's claim is that only the meta-initialised run gets
# anywhere within the budget (C30, judged in the ledger).

# %%
scratch = adaptation.from_scratch(jobs[("scratch", r0)], bases[r0], test, config.episode_steps, before[r0], after[r0])
styled(scratch.table).hide(axis="index")

# %% [markdown]
# ## Cost at deployment
#
# Meta-LF-PID+RL runs the policy network at every control step; the fixed LF-PID does not. The
# policy's inference time per step (Table C.1 gives 4 ms), as this book's evaluation runs it (the
# actor's forward pass in numpy, `lfpid.policy`), and the LF-PID controller's own step, which is
# all a DE-optimised controller runs (Table C.1 gives 0.1 ms):

# %%
policy_ms = policy_latency_ms(adapted[r0].policy, bases[r0], init[r0], test[0], config.episode_steps)
controller_ms = step_latency_us(Controller.lfpid(bases[r0], init[r0])) / 1e3
pd.DataFrame([{"policy inference per step (ms)": policy_ms, "LF-PID step (ms)": controller_ms}])

# %% [markdown]
# ## The paper's claims beside these measurements
#
# The values chapter 10's ledger judges: Tables 2 and 3 (C22, C23), Franka's joint 2 and all
# per-joint errors of Table 4 (C24, C25), how many of Laikago's joints improve (C26), the
# DOF-weighted improvement (C27), PPO's budget and speed (C28), Table D.1 (C29), PPO from scratch
# (C30) and the policy's latency (C31). Verdicts are left to the ledger.

# %%
measured = rl_study_claims(main, spot, {r: b.n_dof for r, b in bases.items()}, records, config, table_d1, scratch,
                           policy_ms, controller_ms, sz.spot_steps, sz.ablation_steps)
rl_table = claims_table(measured)
rl_table.to_csv(ch.dir / "rl_claims.csv")
rl_table.style.set_properties(**{"text-align": "left"})

# %% tags=["hide-input"]
found = rl_findings(tables, spot.tables, terms, [records[("main", r)] for r in platforms], ablation, scratch.table,
                    r0, bases[r0].name, config.total_steps, sz.spot_steps, adaptation.unstable_episodes(jobs),
                    sz.workers, cores(), measured)
ch.glue_record(found)
_ = ch.summary({
    "tables": tables,
    "ablation_platform": r0,
    "per_joint": per_joint.to_dict(orient="records"),
    "ablation": ablation.to_dict(orient="records"),
    "scratch": scratch.table.to_dict(orient="records"),
    "runs": {"/".join(map(str, k)): {x: rec[x] for x in ("timesteps", "seconds", "fps", "best")}
             for k, rec in records.items()},
    "train_wall_seconds": train_wall,
    "speedup": measured_speedup(list(records.values()), sz.workers),
    "policy_ms": policy_ms,
    "measured": measured,
})

# %% [markdown]
# ## Findings
#
# With {glue:text}`rl-steps:d` PPO steps per platform (the paper: {glue:text}`paper-steps:,d`), RL changes the test MAE on
# Franka from {glue:text}`rl-mae-meta-franka:.3f`° to {glue:text}`rl-mae-rl-franka:.3f`°
# ({glue:text}`rl-imp-franka:.1f` %) and on Laikago from {glue:text}`rl-mae-meta-laikago:.4f`° to
# {glue:text}`rl-mae-rl-laikago:.4f`° ({glue:text}`rl-imp-laikago:.1f` %). The paper reports
# {glue:text}`paper-imp-franka:.1f` % and {glue:text}`paper-imp-laikago:.1f` %, from a zero-shot MAE
# of {glue:text}`paper-mae-franka:.2f`° and {glue:text}`paper-mae-laikago:.2f`°. These figures are
# over the test episodes stable with and without RL: {glue:text}`rl-paired-franka:d` of
# {glue:text}`rl-episodes-franka:d` on Franka and {glue:text}`rl-paired-laikago:d` of
# {glue:text}`rl-episodes-laikago:d` on Laikago. Of all the test episodes, Meta-LF-PID diverged
# on {glue:text}`rl-div-meta-franka:.0%` on Franka and {glue:text}`rl-div-meta-laikago:.0%` on
# Laikago, Meta-LF-PID+RL on {glue:text}`rl-div-rl-franka:.0%` and {glue:text}`rl-div-rl-laikago:.0%`.
# {glue:text}`spot-found:s`
#
# What PPO learns from is the reward. Of the three penalties, the joint-speed term carries
# {glue:text}`rl-qd-share:.0%` of the total and the tracking term {glue:text}`rl-e-share:.0%`. The
# reference sets the speed, so the controller can barely change that term; the tracking error is
# the part of the signal the scales can change. The paper's divergence criterion
# {glue:text}`rl-criterion`, {glue:text}`rl-qd-first:.3f` per step on {glue:text}`rl-first`.
# {glue:text}`rl-criterion-runs:d` of the {glue:text}`rl-ablation-runs:d` ablation runs meet it,
# while {glue:text}`rl-unstable:d` training episodes of all the runs went unstable, and
# {glue:text}`rl-diverged-runs:d` runs diverged by instability, the count Table D.1's column gives
# here.
#
# Started from the manual fuzzy-PID instead of the meta prediction, PPO ends at
# {glue:text}`rl-scratch-mae:.3f`° on {glue:text}`rl-first`'s test references, over the
# {glue:text}`rl-scratch-paired:d` episodes all four controllers of that table ran stable. The
# zero-shot Meta-LF-PID alone is at {glue:text}`rl-scratch-meta-mae:.3f`° on the same episodes.
#
# PPO runs at {glue:text}`rl-fps:.0f` environment steps per second per run here,
# {glue:text}`rl-workers:d` runs at a time on {glue:text}`rl-cores:d` cores (the paper: about
# {glue:text}`paper-fps:,d` on 8 cores). Collecting rollouts takes
# {glue:text}`rl-collect-share:.0%` of a run's time and updating the networks the rest. The policy
# costs {glue:text}`rl-policy-ms:.2f` ms per control step (Table C.1: {glue:text}`paper-policy-ms:d` ms),
# {glue:text}`rl-latency-fits` the {glue:text}`control-period-ms:.2f` ms control period of the 240 Hz loop.
