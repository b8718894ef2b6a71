"""lfpid.ppo.training_divergence: instability in the final episodes, and Table D.1's reward
criterion beside it, on SB3 monitor logs written by hand."""
import json
import math

import numpy as np
import pytest

from lfpid.ppo import training_divergence


def _monitor(folder, episodes, t_start=0.0, name="monitor.csv"):
    """An SB3 (Vec)Monitor file: a JSON header line, then r,l,t,diverged rows.
    `episodes`: (reward, length, wall time, diverged) tuples, written in the given order."""
    folder.mkdir(parents=True, exist_ok=True)
    lines = ["#" + json.dumps({"t_start": t_start, "env_id": "x"}), "r,l,t,diverged"]
    lines += [f"{r},{n},{t},{d}" for r, n, t, d in episodes]
    (folder / name).write_text("\n".join(lines) + "\n")
    return folder


def _run(tail_rewards, early_reward=-1.0, length=100, episodes=100, unstable=()):
    """`episodes` episodes of `length` steps ending in time order; the last len(tail_rewards) get
    those rewards, the others `early_reward`; the episodes in `unstable` went unstable."""
    rewards = [early_reward] * (episodes - len(tail_rewards)) + list(tail_rewards)
    return [(r, length, float(k + 1), k in unstable) for k, r in enumerate(rewards)]


LOW, FINE = -15.0, -5.0          # per step over 100 steps: -0.15 (below the -0.1 floor) and -0.05


def test_more_than_a_fifth_of_the_final_episodes_below_the_floor_is_divergence(tmp_path):
    # 100 episodes of 100 steps: the final 10 % of the steps are the last 10 episodes; 3 are low
    out = training_divergence(_monitor(tmp_path, _run([LOW] * 3 + [FINE] * 7)))
    assert out["episodes"] == 100 and out["tail_episodes"] == 10
    assert out["low_reward_share"] == pytest.approx(0.3) and out["low_reward"] is True


def test_exactly_a_fifth_is_not_divergence(tmp_path):
    out = training_divergence(_monitor(tmp_path, _run([LOW] * 2 + [FINE] * 8)))
    assert out["tail_episodes"] == 10 and out["low_reward_share"] == 0.2
    assert out["low_reward"] is False                                # the rule is "> 20 %"


def test_a_run_above_the_floor_everywhere_is_not_diverged(tmp_path):
    out = training_divergence(_monitor(tmp_path, _run([FINE] * 10, early_reward=FINE)))
    assert out["low_reward_share"] == 0.0 and out["low_reward"] is False and out["unstable_episodes"] == 0


def test_only_the_final_tail_counts_and_its_boundary_is_exclusive(tmp_path):
    # every early episode is low, including the one ending exactly at 90 % of the steps
    out = training_divergence(_monitor(tmp_path, _run([FINE] * 10, early_reward=LOW)))
    assert out["tail_episodes"] == 10 and out["low_reward_share"] == 0.0 and out["low_reward"] is False
    # a wider tail takes in the low episodes
    wide = training_divergence(tmp_path, tail=0.5)
    assert wide["tail_episodes"] == 50 and wide["low_reward_share"] == 0.8 and wide["low_reward"] is True


def test_the_floor_is_per_step_so_episode_length_does_not_matter(tmp_path):
    # -150 over 2000 steps is -0.075 per step: not low, although far below -100 per episode;
    # exactly -0.1 per step is not below the floor either
    eps = [(-150.0, 2000, float(k + 1), False) for k in range(7)]
    eps += [(-10.0, 100, 8.0, False), (-10.0, 100, 9.0, False), (-10.0, 100, 10.0, False)]
    out = training_divergence(_monitor(tmp_path, eps), tail=1.0)
    assert out["tail_episodes"] == 10 and out["low_reward_share"] == 0.0 and out["low_reward"] is False
    out = training_divergence(tmp_path, tail=1.0, per_step_floor=-0.07)
    assert out["low_reward_share"] == pytest.approx(1.0) and out["low_reward"] is True


def test_episodes_are_taken_in_the_order_they_ended_not_the_file_order(tmp_path):
    eps = _run([LOW] * 3 + [FINE] * 7)
    rng = np.random.default_rng(0)
    shuffled = [eps[i] for i in rng.permutation(len(eps))]
    assert training_divergence(_monitor(tmp_path, shuffled)) == training_divergence(_monitor(tmp_path / "b", eps))
    assert training_divergence(tmp_path)["low_reward"] is True


def test_a_run_diverged_when_more_than_a_fifth_of_its_final_episodes_went_unstable(tmp_path):
    """Instability, not a low reward: the book's reward is not the paper's, and a run whose every
    final episode is low-rewarded but stable did not diverge (Table D.1's '5/5 diverged' artefact)."""
    low_but_stable = training_divergence(_monitor(tmp_path / "a", _run([LOW] * 10, early_reward=LOW)))
    assert low_but_stable["low_reward"] is True and low_but_stable["diverged"] is False
    three = training_divergence(_monitor(tmp_path / "b", _run([FINE] * 10, unstable={90, 91, 92})))
    assert three["unstable_share"] == pytest.approx(0.3) and three["diverged"] is True
    two = training_divergence(_monitor(tmp_path / "c", _run([FINE] * 10, unstable={90, 91})))
    assert two["unstable_share"] == pytest.approx(0.2) and two["diverged"] is False   # "> 20 %"


def test_unstable_episodes_are_counted_over_the_whole_run(tmp_path):
    out = training_divergence(_monitor(tmp_path, _run([FINE] * 10, early_reward=FINE, unstable={0, 5, 99})))
    assert out["unstable_episodes"] == 3 and out["diverged"] is False


def test_several_monitor_files_are_read_together(tmp_path):
    # two files (e.g. two processes): 50 episodes each, interleaved in time through t_start
    a = [(FINE, 100, float(k), False) for k in range(50)]
    b = [(LOW if k >= 45 else FINE, 100, float(k) + 0.5, k == 3) for k in range(50)]
    _monitor(tmp_path, a, name="0.monitor.csv")
    _monitor(tmp_path, b, name="1.monitor.csv")
    out = training_divergence(tmp_path)
    # the last 10 episodes to end alternate between the files: the 5 low ones of b are among them
    assert out["episodes"] == 100 and out["tail_episodes"] == 10
    assert out["low_reward_share"] == 0.5 and out["low_reward"] is True and out["unstable_episodes"] == 1
    assert out["diverged"] is False                                  # the unstable episode was early


def test_a_run_without_a_finished_episode_reports_nothing_diverged(tmp_path):
    """A monitor file with its header only (the smoke profile's ablation runs: 1024 steps over 8
    environments, less than one 240-step episode each). SB3's load_results then returns a frame
    without the info columns; at commit 1099b05 this raised KeyError: 'diverged'."""
    out = training_divergence(_monitor(tmp_path, []))
    assert out["episodes"] == 0 and out["tail_episodes"] == 0 and math.isnan(out["low_reward_share"])
    assert out["diverged"] is False and out["unstable_episodes"] == 0


def test_a_ppo_seed_whose_environments_reach_the_reserved_seeds_is_refused(robots):
    from lfpid.adapt_env import initial_theta
    from lfpid.errors import LfpidError
    from lfpid.ppo import PPOConfig, train_ppo
    r = robots["kuka"]
    with pytest.raises(LfpidError, match="reserved for validation and test"):
        train_ppo(r, initial_theta(r), "scales", PPOConfig(total_steps=64, n_envs=8, seed=9995))
