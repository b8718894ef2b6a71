import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import lfpid
from lfpid.adapt_env import (ACTION_LIMIT, BIAS_LIMIT, CONSEQUENT_RULES, REWARD_RANGE, AdaptEnv, action_dim,
                             initial_theta, reward)
from lfpid.controller import S_MAX, S_MIN, Controller, Theta, input_refs
from lfpid.errors import LfpidError
from lfpid.evaluation import run_episode
from lfpid.ppo import PPOConfig, train_ppo
from lfpid.simulation import rollout


@pytest.fixture(scope="module")
def franka_env(robots):
    env = AdaptEnv(robots["franka"], episode_steps=40)
    yield env
    env.close()


@pytest.mark.parametrize("subset, dim", [("scales", 27), ("consequents", 81), ("both", 108)])
def test_check_env_and_action_dimension_on_franka(robots, subset, dim):
    env = gym.make("lfpid/Adapt-v0", robot=robots["franka"], subset=subset, episode_steps=30)
    try:
        check_env(env.unwrapped, skip_render_check=True)
        assert env.action_space.shape == (dim,)
        assert np.all(env.action_space.high == ACTION_LIMIT) and np.all(env.action_space.low == -ACTION_LIMIT)
        assert env.observation_space.shape == (5 * 9 + dim,)
    finally:
        env.close()


def test_action_dimension_is_3n_for_any_robot(robots):
    for name in ("kuka", "laikago"):
        n = robots[name].n_dof
        assert action_dim(n, "scales") == 3 * n
        assert action_dim(n, "consequents") == 9 * n and action_dim(n, "both") == 12 * n
        assert action_dim(n, "gains") == 2               # the released code's [dKp, dKd], any DOF
    with pytest.raises(LfpidError, match="subset must be one of"):
        action_dim(7, "kp")


def test_scales_update_multiplicatively_and_clip(franka_env):
    env = franka_env
    env.reset(seed=0)
    env.scales[:] = 1.0
    env.scales[0] = [9.0, 0.11, 2.0]
    a = np.zeros(27)
    a[:3] = [0.2, -0.2, 0.1]
    a[3] = -0.2
    env.step(a)
    np.testing.assert_allclose(env.scales[0], [S_MAX, S_MIN, 2.2])           # 10.8 -> 10, 0.088 -> 0.1
    np.testing.assert_allclose(env.scales[1], [0.8, 1.0, 1.0])
    np.testing.assert_allclose(env.ctl.scales[0], env.scales / input_refs(env.robot))   # the controller uses them
    np.testing.assert_allclose(env.theta.s, env.scales)


def test_consequent_biases_update_additively_and_clip(robots):
    env = AdaptEnv(robots["kuka"], subset="consequents", episode_steps=10)
    try:
        env.reset(seed=1)
        before = env.biases.copy()
        env.biases[0, 0, 0] = BIAS_LIMIT - 0.1
        a = np.full(env.action_space.shape, 0.2)
        env.step(a)
        assert env.biases[0, 0, 0] == BIAS_LIMIT
        np.testing.assert_allclose(env.biases.ravel()[1:], before.ravel()[1:] + 0.2)
        th = env.theta
        for k, r in enumerate(CONSEQUENT_RULES):
            np.testing.assert_allclose(th.c[:, :, r, 3], env.biases[:, :, k])
            np.testing.assert_allclose(env.ctl._table[0][:, r, 3::4].T, env.biases[:, :, k])
        np.testing.assert_allclose(th.s, env.theta0.s)                         # scales untouched
    finally:
        env.close()


def test_reward_formula_on_a_hand_computed_state():
    e, qd, a = np.array([0.3, 0.4]), np.array([1.0, 2.0, 2.0])[:2], np.array([0.1, -0.2, 0.2])
    expected = -10 * 0.5 / math.sqrt(2) - 0.1 * math.sqrt(5) / math.sqrt(2) - 0.1 * 0.3
    assert reward(e, qd, a) == pytest.approx(expected, rel=1e-12)
    assert reward(np.full(4, 50.0), np.zeros(4), np.zeros(3)) == REWARD_RANGE[0]


def test_zero_actions_reproduce_the_rollout_exactly(franka_env):
    env = franka_env
    ep = run_episode(env, seed=4)
    trace = rollout(env.robot, Controller.lfpid(env.robot, env.theta0), env.reference, env.episode_steps)
    np.testing.assert_array_equal(ep.errors, trace.error)
    assert ep.metrics.mae_deg == trace.metrics().mae_deg


def test_same_seed_same_first_rollout_and_other_seeds_differ(robots):
    def first(seed):
        env = AdaptEnv(robots["laikago"], episode_steps=25)
        rng = np.random.default_rng(7)
        obs = [env.reset(seed=seed)[0]]
        rewards = []
        for _ in range(25):
            o, r, *_ = env.step(rng.uniform(-0.2, 0.2, env.action_space.shape))
            obs.append(o)
            rewards.append(r)
        env.close()
        return np.array(obs), np.array(rewards)

    (o1, r1), (o2, r2), (o3, _) = first(11), first(11), first(12)
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(r1, r2)
    assert not np.allclose(o1[0], o3[0])


def test_a_diverged_episode_runs_to_the_end_at_the_reward_floor(robots):
    r = robots["kuka"]
    env = AdaptEnv(r, params=Theta.default(r.n_dof, gains=(300.0, 0.05, 0.01)), episode_steps=300)
    try:
        env.reset(seed=0)
        rewards, info = [], {}
        for _ in range(300):
            _, rew, terminated, truncated, info = env.step(np.zeros(21))
            assert not terminated
            rewards.append(rew)
        assert truncated and info["diverged"]
        k = env.diverged_at
        assert 0 < k < 300 and all(x == REWARD_RANGE[0] for x in rewards[k - 1:])
        assert not info["metrics"].stable and math.isnan(info["metrics"].mae_deg)
    finally:
        env.close()


def test_ppo_is_seeded_logs_the_dashboard_and_resumes(tmp_path, robots):
    r = robots["kuka"]
    theta = initial_theta(r)
    cfg = PPOConfig(total_steps=256, n_envs=2, n_steps=64, batch_size=64, n_epochs=2, episode_steps=64,
                    validation_episodes=1, net_arch=(32, 32), seed=3)
    a = train_ppo(r, theta, "scales", cfg, out=tmp_path / "a")
    b = train_ppo(r, theta, "scales", cfg, out=tmp_path / "b")
    assert a.record["validation"] == b.record["validation"] and a.record["timesteps"] == 256
    # validation before each of the 2 rollouts and at the end; the best of them is restored
    assert len(a.record["validation"]) == 3
    assert a.record["best"]["mae_deg"] == min(v["mae_deg"] for v in a.record["validation"])
    env = AdaptEnv(r, params=theta, episode_steps=64)
    restored = run_episode(env, cfg.validation_seeds[0], a.policy).metrics.mae_deg
    env.close()
    assert restored == a.record["best"]["mae_deg"]
    header = (tmp_path / "a" / "progress.csv").read_text().splitlines()[0].split(",")
    assert {"train/grad_norm", "train/value_loss", "train/clip_fraction", "rollout/ep_rew_mean"} <= set(header)
    assert any(p.name.startswith("events.out.tfevents") for p in (tmp_path / "a").iterdir())
    assert sorted(p.name for p in (tmp_path / "a" / "checkpoints").iterdir()) == [
        "rl_model_128_steps.zip", "rl_model_256_steps.zip"]                   # SB3's CheckpointCallback
    again = train_ppo(r, theta, "scales", cfg, out=tmp_path / "a")            # finished: loaded, not re-run
    assert again.record == a.record


# ---- the released setting -----------------------------------------------------------------------
def _released_env(robot, steps=120):
    from lfpid.settings import SETTINGS
    rel = SETTINGS["released"]
    return AdaptEnv(robot, params=Theta.default(robot.n_dof), subset="gains", episode_steps=steps, setting=rel,
                    kbar=rel.pid_gains(robot, 0.4, 1.2))


def test_released_gains_env_at_rest_is_the_released_rollout_whatever_the_seed(robots):
    from lfpid.simulation import released_rollout
    env = _released_env(robots["franka"])
    try:
        a, b = run_episode(env, 3), run_episode(env, 77)
    finally:
        env.close()
    run = released_rollout(robots["franka"], 0.4, 1.2, steps=120)
    assert np.array_equal(a.errors, run.trace.error) and np.array_equal(b.errors, a.errors)
    assert a.metrics.mae_deg == run.mae_deg                  # the released metric, fingers as "degrees"
    assert a.metrics.per_joint[-1]["unit"] == "m*180/pi"


def test_released_gains_action_scales_the_shared_gains_and_does_not_accumulate(robots):
    env = _released_env(robots["franka"], steps=10)
    n = robots["franka"].n_dof
    try:
        obs, _ = env.reset(seed=0)
        assert env.action_space.shape == (2,) and obs.shape == env.observation_space.shape == (3 * n + 1,)
        base = env.ctl.kbar[0].copy()
        for _ in range(3):                              # the same action thrice: the same gains, not 1.1^3
            obs, *_ = env.step(np.array([0.1, -0.2], np.float32))
        g = env.ctl.current_gains()
        assert np.allclose(g[0], 0.4 * 1.1) and np.allclose(g[2], 1.2 * 0.8) and np.all(g[1] == 0)
        assert obs[-1] == pytest.approx(3 / 10)          # t/T
        env.step(np.array([0.0, 0.0], np.float32))
        assert np.array_equal(env.ctl.current_gains()[[0, 2]], base[[0, 2]])
    finally:
        env.close()


def test_lfpid_with_given_base_gains_and_zero_rules_is_that_pid(robots):
    r = robots["kuka"]
    gains = np.vstack([np.full(r.n_dof, 30.0), np.zeros(r.n_dof), np.full(r.n_dof, 2.0)])
    a = Controller.lfpid(r, Theta.default(r.n_dof), kbar=gains, effort=np.full(r.n_dof, 5.0))
    b = Controller(gains, np.full(r.n_dof, 5.0))
    e, de = np.linspace(-0.3, 0.3, r.n_dof), np.linspace(0.2, -0.1, r.n_dof)
    assert np.array_equal(a.step(e, de), b.step(e, de))
    assert np.all(np.abs(a.step(e, de)) <= 5.0)                 # the given effort saturates
    with pytest.raises(LfpidError, match="shape"):
        Controller.lfpid(r, Theta.default(r.n_dof), kbar=gains[:2])
    with pytest.raises(LfpidError, match="non-negative"):
        Controller.lfpid(r, Theta.default(r.n_dof), kbar=-gains)


def test_the_run_key_tells_the_settings_and_base_gains_apart(robots):
    from lfpid.ppo import run_key
    from lfpid.settings import SETTINGS
    r, th, cfg = robots["franka"], Theta.default(9), PPOConfig()
    kbar = SETTINGS["released"].pid_gains(r, 0.4, 1.2)
    keys = {run_key(r, th, "gains", cfg), run_key(r, th, "gains", cfg, SETTINGS["released"]),
            run_key(r, th, "gains", cfg, SETTINGS["released"], kbar), run_key(r, th, "gains", cfg, SETTINGS["released"],
                                                                              kbar * 1.01)}
    assert len(keys) == 4


@pytest.mark.parametrize("subset", ["scales", "consequents", "both", "gains"])
def test_the_observation_and_the_penalties_are_the_documented_ones(robots, subset):
    from lfpid.adapt_env import reward_terms
    env = AdaptEnv(robots["franka"], subset=subset, episode_steps=20)
    try:
        env.reset(seed=4)
        rng = np.random.default_rng(0)
        for k in range(5):
            a = rng.uniform(-0.3, 0.3, env.action_space.shape) * (k % 2)       # zero actions, then random ones
            obs, r, *_ = env.step(a)
            head = [np.array(env.loop.q), env._qd, env.loop.e[0]]
            tail = [[env.t / env.episode_steps]] if subset == "gains" else [env._subset_values(), env.q_ref[env.t],
                                                                             env.qd_ref[env.t]]
            np.testing.assert_array_equal(obs, np.concatenate(head + tail).astype(np.float32))
            clipped = np.clip(a, -ACTION_LIMIT, ACTION_LIMIT)
            assert env.terms == reward_terms(env.e, env.qd, clipped)
            assert r == max(-sum(env.terms), REWARD_RANGE[0])
    finally:
        env.close()


def _stepped(env, seed):
    """The episode of `seed` with zero actions through `step`, as a policy of zeros would run it."""
    env.reset(seed=seed)
    ret, terms, truncated = 0.0, np.zeros(3), False
    while not truncated:
        _, r, _, truncated, _ = env.step(np.zeros(env.action_space.shape, np.float32))
        ret += r
        if env.terms is not None:
            terms += env.terms
    return ret, terms, env.errors.copy(), env.diverged_at, env.theta


@pytest.mark.parametrize("subset, wild", [("scales", False), ("consequents", True), ("gains", False), ("scales", True)])
def test_a_fixed_theta_episode_is_the_zero_action_episode_exactly(robots, subset, wild):
    """`run_fixed` (what `run_episode` runs without a policy) against `step` with zero actions: the same
    errors, divergence step, return, penalties and final theta, bit for bit; with biases beyond
    BIAS_LIMIT (clipped by the first step either way), and with gains that diverge."""
    r = robots["kuka"]
    theta = Theta.default(r.n_dof)
    if wild:        # KUKA's loop diverges at these gains (as in the test above)
        theta = Theta.default(r.n_dof, gains=(300.0, 0.05, 0.01)) if subset == "scales" else \
            Theta(theta.k_raw, theta.s, theta.c + 5.0)
    env = AdaptEnv(r, params=theta, subset=subset, episode_steps=300)
    try:
        ret, terms, errors, diverged, final = _stepped(env, 2)
        ep = run_episode(env, 2)
        assert ep.ret == ret and ep.theta.pack().tolist() == final.pack().tolist()
        steps = len(ep.errors)
        np.testing.assert_array_equal(ep.errors, errors[:steps])
        assert env.diverged_at == diverged and (diverged is not None) == (subset == "scales" and wild)
        np.testing.assert_array_equal(np.array(ep.terms) * max(steps, 1), terms)
    finally:
        env.close()


def test_the_registered_env_ends_its_episode_and_refuses_a_step_past_it(robots):
    assert gym.spec(lfpid.ENV_ID).max_episode_steps == lfpid.EPISODE_STEPS
    env = AdaptEnv(robots["kuka"], episode_steps=3)
    env.reset(seed=0)
    truncated = [env.step(np.zeros(env.action_space.shape))[3] for _ in range(3)]
    assert truncated == [False, False, True]
    with pytest.raises(LfpidError, match="call reset"):
        env.step(np.zeros(env.action_space.shape))
    env.close()
