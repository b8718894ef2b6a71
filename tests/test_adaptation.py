"""lfpid.adaptation: chapter 06's plan of PPO runs, and how the finished runs are read back and
paired with the zero-shot Meta-LF-PID, on hand-made episodes (training and evaluation stubbed)."""
import json
import math
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from lfpid import adaptation, seeds
from lfpid.adapt_env import SUBSETS, initial_theta
from lfpid.evaluation import Episode
from lfpid.ppo import Adaptation, PPOConfig
from lfpid.profile import load_profile


def _episode(seed, mae, stable=True, per_joint=(), terms=(0.0, 0.0, 0.0)):
    metrics = SimpleNamespace(stable=stable, mae_deg=mae, rmse_deg=2 * mae, max_deg=3 * mae, std_deg=mae / 2,
                              per_joint=[{"mae": m} for m in per_joint])
    return Episode(seed, metrics, 0.0, np.zeros((1, 1)), None, terms)


@pytest.mark.parametrize("spot_steps", [4096, 0])
def test_the_plan_keys_each_stored_run_as_chapter_06_did(robots, spot_steps):
    sz = replace(load_profile("smoke").ppo_adaptation, spot_steps=spot_steps)
    bases = {r: robots[r] for r in ("franka", "laikago")}
    init = {"franka": "theta-franka", "laikago": "theta-laikago"}       # passed through untouched
    config, out = PPOConfig(total_steps=2048, seed=seeds.ppo_seed(3)), Path("/runs")
    jobs = adaptation.ppo_jobs(bases, init, config, sz, 3, out)
    spot = [("spot", r) for r in bases] if spot_steps else []
    ablation = [("ablation", sub, s) for sub in SUBSETS for s in sz.ablation_seeds]
    assert list(jobs) == [("main", "franka"), ("main", "laikago"), *spot, ("scratch", "franka"), *ablation]
    for r in bases:                        # the folders name the stored runs: a change would retrain them
        assert jobs[("main", r)] == {"robot": r, "theta": init[r], "subset": "scales", "config": config, "out": out / r}
        if spot_steps:
            assert jobs[("spot", r)] == {**jobs[("main", r)], "config": replace(config, total_steps=spot_steps),
                                         "out": out / f"spot-{r}"}
    scratch = jobs[("scratch", "franka")]
    assert scratch["out"] == Path("/runs/scratch-franka") and scratch["subset"] == "scales"
    assert scratch["config"] == replace(config, total_steps=sz.scratch_steps)
    np.testing.assert_array_equal(scratch["theta"].pack(), initial_theta(bases["franka"]).pack())
    for key in ablation:
        _, sub, s = key
        assert jobs[key]["out"] == out / f"ablation-{sub}-{s}" and jobs[key]["subset"] == sub
        assert (jobs[key]["robot"], jobs[key]["theta"]) == ("franka", "theta-franka")      # the first platform
        assert jobs[key]["config"].seed == seeds.ppo_seed(3, s) and jobs[key]["config"].total_steps == sz.ablation_steps
    assert jobs[("ablation", "both", 101)]["config"].total_steps == 1024


def _stub(monkeypatch, evaluate):
    """Training that hands back a run named by its folder, and `evaluate` in its place."""
    trained = []

    def train_ppo(**job):
        trained.append(job["out"])
        return Adaptation(f"policy:{job['out']}", {"validation": [{"timesteps": 8, "mae_deg": 4.0}]}, job["out"])
    monkeypatch.setattr(adaptation, "train_ppo", train_ppo)
    monkeypatch.setattr(adaptation, "evaluate", evaluate)
    monkeypatch.setattr(adaptation, "training_divergence", lambda out: {"diverged": "both" in str(out),
                                                                         "unstable_episodes": 1})
    return trained


def test_finished_runs_are_read_by_platform_for_one_kind(monkeypatch):
    trained = _stub(monkeypatch, None)
    jobs = {("main", "a"): {"out": "a"}, ("spot", "a"): {"out": "spot-a"}, ("main", "b"): {"out": "b"}}
    runs = adaptation.finished(jobs, "main")
    assert list(runs) == ["a", "b"] and runs["b"].policy == "policy:b" and trained == ["a", "b"]
    assert adaptation.finished(jobs, "ablation") == {}


def test_on_test_pairs_each_policy_with_the_fixed_start_and_reuses_a_given_start(monkeypatch, robots):
    calls = []

    def evaluate(robot, theta, test, steps, policy=None):
        calls.append(policy)
        mae = 2.0 if policy is None else 1.0
        return [_episode(s, mae, per_joint=[mae] * robot.n_dof) for s in test]
    _stub(monkeypatch, evaluate)
    bases = {"laikago": robots["laikago"]}
    runs = {"laikago": Adaptation("pi", {}, None)}
    got = adaptation.on_test(runs, bases, {"laikago": "th"}, [5, 6], 10)
    assert calls == [None, "pi"]
    assert got.tables["laikago"]["improvement (%)"]["MAE"] == 50.0 and got.tables["laikago"]["Meta-LF-PID"]["MAE"] == 2.0
    assert len(got.per_joint) == robots["laikago"].n_dof and got.per_joint[0]["Meta-LF-PID+RL"] == 1.0
    again = adaptation.on_test(runs, bases, {"laikago": "th"}, [5, 6], 10, before=got.before)
    assert calls == [None, "pi", "pi"] and again.before is got.before       # the start is not run again
    nothing = adaptation.on_test({}, bases, {"laikago": "th"}, [5, 6], 10, before=got.before)
    assert nothing.tables == {} and nothing.per_joint == []


def test_each_ablation_run_is_paired_with_meta_lf_pids_episodes(monkeypatch, robots):
    def evaluate(robot, theta, test, steps, subset="scales", policy=None):
        assert theta == "init" and robot is robots["franka"]
        if subset == "scales":
            return [_episode(s, 1.0) for s in test]
        return [_episode(test[0], 1.5), _episode(test[1], math.nan, stable=False)]     # "both": one blew up
    _stub(monkeypatch, evaluate)
    jobs = {("main", "franka"): {"out": "franka", "theta": "init", "subset": "scales"},
            **{("ablation", sub, s): {"out": f"ablation-{sub}-{s}", "theta": "init", "subset": sub}
               for sub in ("scales", "both") for s in (42, 101)}}
    before = [_episode(1, 2.0), _episode(2, 4.0)]
    runs, table = adaptation.subset_ablation_runs(jobs, robots["franka"], [1, 2], before, 10)
    assert list(runs.subset) == ["scales", "scales", "both", "both"] and list(runs.seed) == [42, 101, 42, 101]
    n = robots["franka"].n_dof
    assert list(runs.dim) == [3 * n, 3 * n, 12 * n, 12 * n]
    scales, both = runs.iloc[0], runs.iloc[2]
    assert scales["test MAE (deg)"] == 1.0 and scales["improvement (%)"] == pytest.approx(100 * (3 - 1) / 3)
    assert both["test MAE (deg)"] == 1.5 and both["improvement (%)"] == 25.0             # over episode 1 alone
    assert both["paired test episodes"] == 1 and both["test divergence rate"] == 0.5
    assert list(table.subset) == ["scales", "both"] and list(table["diverged runs"]) == [0, 2]
    assert list(table["unstable training episodes"]) == [2, 2]


def test_ppo_from_scratch_sits_beside_both_starts_on_the_episodes_all_four_ran_stable(monkeypatch, robots):
    def evaluate(robot, theta, test, steps, policy=None):
        assert theta == "manual"
        if policy is None:
            return [_episode(1, 5.0), _episode(2, 6.0)]
        return [_episode(1, 3.0), _episode(2, math.nan, stable=False)]
    _stub(monkeypatch, evaluate)
    meta, meta_rl = [_episode(1, 1.0), _episode(2, 1.0)], [_episode(1, 0.5), _episode(2, 0.5)]
    got = adaptation.from_scratch({"out": "scratch-franka", "theta": "manual"}, robots["franka"], [1, 2], 10, meta, meta_rl)
    assert list(got.table.controller) == list(adaptation.SCRATCH_ROWS)
    assert list(got.table.MAE) == [5.0, 3.0, 1.0, 0.5] and list(got.table["paired episodes"]) == [1, 1, 1, 1]
    assert list(got.table.diverged) == [0, 1, 0, 0]
    assert got.record["validation"] == [{"timesteps": 8, "mae_deg": 4.0}]


def test_the_penalty_table_names_the_rewards_weights_and_averages_per_step():
    assert adaptation.PENALTIES == ("10 ||e|| / sqrt(n)", "0.1 ||qd|| / sqrt(n)", "0.1 ||a||")
    before = {"r": [_episode(1, 1.0, terms=(1.0, 2.0, 0.0)), _episode(2, 1.0, terms=(3.0, 4.0, 0.0))]}
    after = {"r": [_episode(1, 1.0, terms=(0.5, 2.0, 0.1))] * 2}
    t = adaptation.penalty_table(before, after)
    assert list(t.columns) == ["platform", "controller", *adaptation.PENALTIES]
    assert t.iloc[0].tolist() == ["r", "Meta-LF-PID", 2.0, 3.0, 0.0]
    assert t.iloc[1].tolist() == ["r", "Meta-LF-PID+RL", 0.5, 2.0, 0.1]


def test_the_run_table_holds_the_main_runs_only():
    rec = {"timesteps": 64, "seconds": 120.0, "fps": 0.5, "collect_seconds": 90.0, "update_seconds": 30.0,
           "best": {"timesteps": 32, "mae_deg": 1.5}}
    t = adaptation.run_table({("main", "a"): rec, ("spot", "a"): rec, ("ablation", "scales", 42): rec})
    assert list(t.index) == ["a"]
    assert t.loc["a"].to_dict() == {"timesteps": 64, "minutes": 2.0, "env steps/s": 0.5, "collecting (s)": 90.0,
                                    "updating (s)": 30.0, "best at timestep": 32, "best validation MAE (deg)": 1.5}


def test_starts_and_the_platform_table(monkeypatch, robots):
    predicted = []
    meta = SimpleNamespace(predict=lambda robot: predicted.append(robot.name) or robot.name)
    monkeypatch.setattr(adaptation, "divergence_checked", lambda robot, theta: (f"checked {theta}", 0.5))
    bases = {r: robots[r] for r in ("franka", "laikago")}
    starts = adaptation.zero_shot_starts(meta, bases)
    assert predicted == [robots["franka"].name, robots["laikago"].name]
    assert starts["laikago"] == adaptation.Start(f"checked {robots['laikago'].name}", 0.5)
    t = adaptation.platform_table(bases, starts)
    n = robots["franka"].n_dof
    assert t.loc["franka"].to_dict() == {"DOF": n, "stability back-off of the prediction": 0.5,
                                         "observation (5n + d)": 8 * n, "action dim, scales": 3 * n,
                                         "action dim, consequents": 9 * n, "action dim, both": 12 * n}


def test_unstable_training_episodes_are_counted_over_every_run(tmp_path):
    for name, flags in (("a", [True, False, True]), ("b", [False]), ("c", [])):
        folder = tmp_path / name
        folder.mkdir()
        lines = ["#" + json.dumps({"t_start": 0.0, "env_id": "x"}), "r,l,t,diverged"]
        lines += [f"-1.0,10,{k + 1.0},{d}" for k, d in enumerate(flags)]
        (folder / "monitor.csv").write_text("\n".join(lines) + "\n")
    assert adaptation.unstable_episodes({k: {"out": tmp_path / k} for k in ("a", "b", "c")}) == 2
