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
# parameters are the random-split model's prediction after its stability check (a back-off of 1
# means the prediction was used unchanged). It shows the
# training dashboard of Fig 5, compares Meta-LF-PID with Meta-LF-PID+RL on held-out test
# references (Tables 2-4), repeats the adaptation-subset ablation of Table D.1 over five seeds, and
# trains PPO without the meta initialisation (Sec 5.4.3).

# %% tags=["parameters"]
profile = "default"
seed = 0
artifacts = "artifacts"

# %%
import time
from dataclasses import asdict, replace

import numpy as np
import pandas as pd

from lfpid import plots
from lfpid.adaptation import (SUBSETS, AdaptEnv, PPOConfig, action_dim, evaluate, held_out_seeds,
                              initial_theta, per_joint_mae, summary_row, train_ppo,
                              train_runs, training_divergence)
from lfpid.bullet import DT
from lfpid.book import Chapter
from lfpid.claims import paper_claims, rounded
from lfpid.meta import MetaModel, checked_prediction
from lfpid.parallel import torch_threads
from lfpid.params import save_params
from lfpid.robots import load_robot

ch = Chapter("06_ppo_adaptation", profile, seed, artifacts)
ch.banner()
meta = MetaModel.load(ch.upstream("05_meta_training") / "meta.pt")
platforms = [r for r in ch.sizes["robots"] if r in ch.synthesised_robots()]
bases = {r: load_robot(r) for r in platforms}
checked = {r: checked_prediction(bases[r], meta.predict(bases[r])) for r in platforms}
init = {r: th for r, (th, _) in checked.items()}
for r in platforms:                    # the initial theta, for chapter 07
    save_params(ch.dir / "params" / f"{r}-meta.json", bases[r], init[r], source="checked zero-shot prediction")
config = PPOConfig(total_steps=ch.sizes["total_steps"], n_steps=ch.sizes["n_steps"],
                   episode_steps=ch.sizes["episode_steps"], validation_episodes=ch.sizes["validation_episodes"],
                   seed=42 + seed)
pd.DataFrame({r: {"DOF": b.n_dof, "stability back-off of the prediction": checked[r][1],
                  "observation (5n + d)": 5 * b.n_dof + action_dim(b.n_dof, "scales"),
                  **{f"action dim, {s}": action_dim(b.n_dof, s) for s in SUBSETS}} for r, b in bases.items()}).T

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
# platforms, PPO from scratch, and the ablation's subsets and seeds. A finished run is stored with
# its key and is not redone.

# %%
out = ch.dir / "runs"
jobs = {("main", r): {"robot": r, "theta": init[r], "subset": "scales", "config": config, "out": out / r}
        for r in platforms}
if "franka" in platforms:
    jobs[("scratch", "franka")] = {"robot": "franka", "theta": initial_theta(bases["franka"]), "subset": "scales",
                                   "config": replace(config, total_steps=ch.sizes["scratch_steps"]),
                                   "out": out / "scratch-franka"}
    for sub in SUBSETS:
        for s in ch.sizes["ablation_seeds"]:
            jobs[("ablation", sub, s)] = {
                "robot": "franka", "theta": init["franka"], "subset": sub,
                "config": replace(config, total_steps=ch.sizes["ablation_steps"], seed=s),
                "out": out / f"ablation-{sub}-{s}"}
t0 = time.perf_counter()
records = dict(zip(jobs, train_runs(list(jobs.values()), workers=ch.sizes["workers"], scheduler=ch.scheduler,
                                    progress=False)))
train_wall = time.perf_counter() - t0
adapted = {r: train_ppo(**jobs[("main", r)]) for r in platforms}      # loads the finished runs
pd.DataFrame({r: {"timesteps": rec["timesteps"], "minutes": rec["seconds"] / 60, "env steps/s": rec["fps"],
                  "collecting (s)": rec["collect_seconds"], "updating (s)": rec["update_seconds"],
                  "best at timestep": rec["best"]["timesteps"], "best validation MAE (deg)": rec["best"]["mae_deg"]}
              for (kind, r, *_), rec in records.items() if kind == "main"}).T.style.format(precision=3)

# %% [markdown]
# {numref}`fig-ppo-dashboard` is the dashboard of Fig 5, drawn from the runs' own logs
# (`progress.csv`, written beside TensorBoard event files in the run folders).

# %%
logs = {r: pd.read_csv(out / r / "progress.csv") for r in platforms}
ch.glue("fig-ppo-dashboard", plots.ppo_dashboard(logs))

# %% [markdown]
# ```{glue:figure} fig-ppo-dashboard
# :name: fig-ppo-dashboard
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
# MAE, RMSE, Max and Std as in Sec 3.4, in degrees over the revolute joints, mean over the test
# episodes; improvement in percent of the Meta-LF-PID figure.

# %%
seeds = held_out_seeds(ch.sizes["test_episodes"])
before = {r: evaluate(bases[r], init[r], seeds, config.episode_steps) for r in platforms}
after = {r: evaluate(bases[r], init[r], seeds, config.episode_steps, policy=adapted[r].policy) for r in platforms}


def comparison(r):
    b, a = summary_row(before[r]), summary_row(after[r])
    imp = {k: 100 * (b[k] - a[k]) / b[k] for k in ("MAE", "RMSE", "Max", "Std")}
    return pd.DataFrame({"Meta-LF-PID": b, "Meta-LF-PID+RL": a, "improvement (%)": {**imp, "diverged": np.nan}}).T


tables = {r: comparison(r) for r in platforms}
pd.concat(tables, names=["platform"]).style.format(precision=3, na_rep="-")

# %% [markdown]
# Table 4 of the paper, per joint, for every joint of both platforms. Franka's two finger joints
# are prismatic and are given in mm.

# %%
joint_rows = []
for r in platforms:
    mb, ma = per_joint_mae(before[r]), per_joint_mae(after[r])
    for j, joint in enumerate(bases[r].joints):
        joint_rows.append({"platform": r, "joint": j + 1, "name": joint.name, "unit": "deg" if joint.revolute else "mm",
                           "Meta-LF-PID": mb[j], "Meta-LF-PID+RL": ma[j], "improvement (%)": 100 * (mb[j] - ma[j]) / mb[j]})
per_joint = pd.DataFrame(joint_rows)
per_joint.to_csv(ch.dir / "per_joint.csv", index=False)
per_joint.style.format(precision=3).hide(axis="index")

# %%
r0 = platforms[0]
rev = bases[r0].revolute


def degrees(episodes):
    return np.degrees(np.stack([e.errors[:, rev] for e in episodes if e.metrics.stable]))


ch.glue("fig-rl-tracking", plots.adaptation_panels(degrees(before[r0]), degrees(after[r0]),
                                                   [j.name for j in bases[r0].joints if j.revolute], DT))

# %% [markdown]
# ```{glue:figure} fig-rl-tracking
# :name: fig-rl-tracking
#
# Meta-LF-PID and Meta-LF-PID+RL on the first platform's test references (revolute joints):
# (a) error norm over the first test episode, (b) error distribution, (c) per-joint MAE with the
# improvement on the right axis, (d) error CDF.
# ```
#
# The optimisation-ceiling view of Sec 6.2.3 ({numref}`fig-rl-ceiling`) sets each joint's
# Meta-LF-PID error against what RL gained on it.

# %%
rj = per_joint[per_joint.unit == "deg"]
ch.glue("fig-rl-ceiling", plots.ceiling({r: rj[rj.platform == r]["Meta-LF-PID"].to_numpy() for r in platforms},
                                        {r: rj[rj.platform == r]["improvement (%)"].to_numpy() for r in platforms}))

# %% [markdown]
# ```{glue:figure} fig-rl-ceiling
# :name: fig-rl-ceiling
#
# Per revolute joint: Meta-LF-PID MAE on the test references against the improvement RL brought.
# ```
#
# ## What the reward rewards
#
# The mean size of the three reward penalties over the test episodes, per step:

# %%
terms = pd.DataFrame([{"platform": r, "controller": name, **dict(zip(
    ("10 ||e|| / sqrt(n)", "0.1 ||qd|| / sqrt(n)", "0.1 ||a||"), np.mean([e.terms for e in eps], axis=0)))}
    for r in platforms for name, eps in (("Meta-LF-PID", before[r]), ("Meta-LF-PID+RL", after[r]))])
terms.style.format(precision=4).hide(axis="index")

# %% [markdown]
# ## Which parameters to adapt (Table D.1)
#
# PPO on Franka adapting the scales (3n = 27), App D's consequent biases (rules 1, 5 and 27 of
# every gain and joint, 9n = 81) or both (108), with the seeds of Table D.1. Each selected policy
# runs on the same test references. The paper calls a run diverged when the episode reward is
# below -200 for more than 20 % of the final 100k of 1M steps. Here the same share is taken over
# the final 10 % of the steps, with -200 per 2000-step episode read as a mean reward of -0.1 per
# step. Unstable episodes (the closed loop blew up during training) are counted as well.

# %%
ablation_rows = []
if "franka" in platforms:
    meta_mae = summary_row(before["franka"])["MAE"]
    for (kind, *rest), rec in records.items():
        if kind != "ablation":
            continue
        sub, s = rest
        run = train_ppo(**jobs[(kind, sub, s)])
        test = summary_row(evaluate(bases["franka"], init["franka"], seeds, config.episode_steps, subset=sub,
                                    policy=run.policy))
        div = training_divergence(run.out)
        ablation_rows.append({"subset": sub, "dim": action_dim(9, sub), "seed": s, "test MAE (deg)": test["MAE"],
                              "improvement (%)": 100 * (meta_mae - test["MAE"]) / meta_mae,
                              "low-reward share, final 10 %": div["low_reward_share"],
                              "diverged (paper's criterion)": div["diverged"],
                              "unstable training episodes": div["unstable_episodes"]})
ablation = pd.DataFrame(ablation_rows)
ablation.to_csv(ch.dir / "ablation.csv", index=False)
ablation_table = ablation.groupby(["subset", "dim"], sort=False).agg(
    **{"test MAE (deg)": ("test MAE (deg)", "mean"), "improvement (%)": ("improvement (%)", "mean"),
       "diverged runs": ("diverged (paper's criterion)", "sum"), "runs": ("seed", "count"),
       "unstable training episodes": ("unstable training episodes", "sum")}) if len(ablation) else ablation
ablation_table.style.format(precision=3) if len(ablation) else ablation_table

# %% [markdown]
# ## PPO without the meta initialisation (Sec 5.4.3)
#
# The same PPO on Franka's scales, started from the manual fuzzy-PID table (the environment's
# documented default) instead of the meta prediction.

# %%
scratch_rows = []
if "franka" in platforms:
    scratch = train_ppo(**jobs[("scratch", "franka")])
    theta0 = initial_theta(bases["franka"])
    for name, th, pol in (("manual fuzzy-PID (start)", theta0, None), ("PPO from scratch", theta0, scratch.policy),
                          ("Meta-LF-PID (start)", init["franka"], None),
                          ("Meta-LF-PID+RL", init["franka"], adapted["franka"].policy)):
        scratch_rows.append({"controller": name, **summary_row(evaluate(bases["franka"], th, seeds, config.episode_steps,
                                                                       policy=pol))})
scratch_table = pd.DataFrame(scratch_rows)
scratch_table.style.format(precision=3).hide(axis="index")

# %% [markdown]
# ## Cost at deployment
#
# Meta-LF-PID+RL runs the policy network at every control step; the fixed LF-PID does not. The
# policy's inference time per step (Table C.1 gives 4 ms):

# %%
env = AdaptEnv(bases[r0], params=init[r0], episode_steps=config.episode_steps)
obs, _ = env.reset(seed=seeds[0])
env.close()
policy = adapted[r0].policy
best = np.inf
with torch_threads(1):
    policy.predict(obs, deterministic=True)
    for _ in range(5):                      # the fastest of 5 blocks, as timeit advises
        t = time.perf_counter()
        for _ in range(200):
            policy.predict(obs, deterministic=True)
        best = min(best, (time.perf_counter() - t) / 200)
policy_ms = best * 1e3
pd.DataFrame([{"policy inference per step (ms)": policy_ms}])

# %% [markdown]
# ## The paper's claims beside these measurements

# %%
claims = paper_claims()
imp = {r: float(tables[r].loc["improvement (%)", "MAE"]) for r in platforms}
dof = {r: bases[r].n_dof for r in platforms}


def table_claim(r):
    t = tables[r]
    return {k: [float(t.loc["Meta-LF-PID", k]), float(t.loc["Meta-LF-PID+RL", k]), float(t.loc["improvement (%)", k])]
            for k in ("MAE", "RMSE", "Max", "Std")}


def joints(r):
    return per_joint[per_joint.platform == r]


measured = {
    "C22": table_claim("franka") if "franka" in platforms else {},
    "C23": table_claim("laikago") if "laikago" in platforms else {},
    "C24": ({k: float(joints("franka").iloc[1][c]) for k, c in
             (("before", "Meta-LF-PID"), ("after", "Meta-LF-PID+RL"), ("improvement", "improvement (%)"))}
            if "franka" in platforms else {}),
    "C25": {r: joints(r)[["Meta-LF-PID", "Meta-LF-PID+RL"]].round(3).to_numpy().tolist() for r in platforms},
    "C26": ({"improve": int((joints("laikago")["improvement (%)"] > 0).sum()),
             "degrade": int((joints("laikago")["improvement (%)"] < 0).sum())} if "laikago" in platforms else {}),
    "C27": {"percent": float(sum(imp[r] * dof[r] for r in platforms) / sum(dof.values()))},
    "C28": {"steps": config.total_steps, "envs": config.n_envs,
            "minutes": float(np.mean([records[("main", r)]["seconds"] for r in platforms]) / 60),
            "fps": float(np.mean([records[("main", r)]["fps"] for r in platforms])),
            "minutes_per_1M_at_this_fps": float(1e6 / np.mean([records[("main", r)]["fps"] for r in platforms]) / 60)},
    "C29": ({f"{sub}_{int(d)}": [float(row["test MAE (deg)"]), float(row["improvement (%)"]), int(row["diverged runs"])]
             for (sub, d), row in ablation_table.iterrows()} if len(ablation) else {}),
    "C30": ({"scratch_test_mae": float(scratch_table.loc[1, "MAE"]), "meta_rl_test_mae": float(scratch_table.loc[3, "MAE"]),
             "converges": bool(scratch_table.loc[1, "MAE"] <= scratch_table.loc[3, "MAE"])}
            if len(scratch_table) else {}),
    "C31": {"ms": [policy_ms, None]},
}
rl_claims = pd.DataFrame([{"id": cid, "what": claims[cid]["what"], "paper": str(claims[cid]["paper"]),
                           "measured": str(rounded(val))} for cid, val in measured.items()]).set_index("id")
rl_claims.to_csv(ch.dir / "rl_claims.csv")
rl_claims.style.set_properties(**{"text-align": "left"})

# %%
for r in platforms:
    ch.glue(f"rl-mae-{r}-meta", float(tables[r].loc["Meta-LF-PID", "MAE"]))
    ch.glue(f"rl-mae-{r}-rl", float(tables[r].loc["Meta-LF-PID+RL", "MAE"]))
    ch.glue(f"rl-imp-{r}", imp[r])
ch.glue("rl-fps", measured["C28"]["fps"])
for r in ("franka", "laikago"):
    ch.glue(f"paper-imp-{r}", claims["C22" if r == "franka" else "C23"]["paper"]["MAE"][2])
    ch.glue(f"paper-mae-{r}", claims["C21"]["paper"][r])
ch.glue("paper-steps", claims["C28"]["paper"]["steps"])
ch.glue("paper-fps", claims["C28"]["paper"]["fps"])
ch.glue("paper-policy-ms", claims["C31"]["paper"]["ms"][0])
ch.glue("control-period-ms", DT * 1e3)
ch.glue("rl-steps", config.total_steps)
ch.glue("rl-policy-ms", policy_ms)
ch.glue("rl-qd-share", float(terms["0.1 ||qd|| / sqrt(n)"].sum() / terms.iloc[:, 2:].to_numpy().sum()))
ch.glue("rl-qd-franka", float(terms.set_index(["platform", "controller"]).loc[(r0, "Meta-LF-PID"), "0.1 ||qd|| / sqrt(n)"]))
ch.glue("rl-criterion-runs", int(ablation["diverged (paper's criterion)"].sum()) if len(ablation) else 0)
ch.glue("rl-ablation-runs", len(ablation))
ch.glue("rl-unstable", int(sum(training_divergence(job["out"])["unstable_episodes"] for job in jobs.values())))
ch.glue("rl-scratch-mae", float(scratch_table.loc[1, "MAE"]) if len(scratch_table) else float("nan"))
main_runs = [rec for (kind, *_), rec in records.items() if kind == "main"]
ch.glue("rl-collect-share", float(np.mean([r["collect_seconds"] / (r["collect_seconds"] + r["update_seconds"]) for r in main_runs])))
_ = ch.summary({
    "tables": {r: tables[r].to_dict() for r in platforms},
    "per_joint": per_joint.to_dict(orient="records"),
    "ablation": ablation.to_dict(orient="records"),
    "scratch": scratch_table.to_dict(orient="records"),
    "runs": {"/".join(map(str, k)): {x: rec[x] for x in ("timesteps", "seconds", "fps", "best")} for k, rec in records.items()},
    "train_wall_seconds": train_wall,
    "policy_ms": policy_ms,
    "measured": measured,
})

# %% [markdown]
# ## Findings
#
# With {glue:text}`rl-steps:d` PPO steps per platform (the paper: {glue:text}`paper-steps:,d`), RL changes the test MAE on
# Franka from {glue:text}`rl-mae-franka-meta:.3f`° to {glue:text}`rl-mae-franka-rl:.3f`°
# ({glue:text}`rl-imp-franka:.1f` %) and on Laikago from {glue:text}`rl-mae-laikago-meta:.4f`° to
# {glue:text}`rl-mae-laikago-rl:.4f`° ({glue:text}`rl-imp-laikago:.1f` %). The paper reports
# {glue:text}`paper-imp-franka:.1f` % and {glue:text}`paper-imp-laikago:.1f` %, from a zero-shot MAE
# of {glue:text}`paper-mae-franka:.2f`° and {glue:text}`paper-mae-laikago:.2f`°.
#
# The reward explains much of it. Of the three penalties, the joint-speed term carries
# {glue:text}`rl-qd-share:.0%` of the total. The reference sets the speed, so the controller can
# barely change that term. The tracking error, which the scales can change, is a small part of the
# signal PPO receives. For the same reason the paper's divergence criterion says little here:
# a mean reward below -0.1 per step (-200 per 2000-step episode) is reached by the speed penalty
# alone, {glue:text}`rl-qd-franka:.3f` per step on Franka. {glue:text}`rl-criterion-runs:d` of the
# {glue:text}`rl-ablation-runs:d` ablation runs meet it, while {glue:text}`rl-unstable:d` training
# episodes of all the runs went unstable.
#
# Started from the manual fuzzy-PID instead of the meta prediction, PPO ends at
# {glue:text}`rl-scratch-mae:.3f`° on Franka's test references. The zero-shot Meta-LF-PID alone is at
# {glue:text}`rl-mae-franka-meta:.3f`°.
#
# PPO runs at {glue:text}`rl-fps:.0f` environment steps per second per run here, two runs at a time
# on 2 cores (the paper: about {glue:text}`paper-fps:,d` on 8 cores). Collecting rollouts takes
# {glue:text}`rl-collect-share:.0%` of a run's time and updating the networks the rest. The policy
# costs {glue:text}`rl-policy-ms:.2f` ms per control step (Table C.1: {glue:text}`paper-policy-ms:d` ms),
# within the {glue:text}`control-period-ms:.2f` ms control period of the 240 Hz loop.
