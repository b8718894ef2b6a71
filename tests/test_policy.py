"""lfpid.policy: the numpy forward pass is SB3's deterministic action."""
import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import PPO

from lfpid.adapt_env import ACTION_LIMIT
from lfpid.errors import LfpidError
from lfpid.policy import NumpyPolicy, numpy_policy


@pytest.fixture(scope="module", params=["Tanh", "ReLU"])
def model(request):
    # actions bounded as lfpid/Adapt-v0's are (ACTION_LIMIT)
    env = gym.wrappers.RescaleAction(gym.make("Pendulum-v1"), -ACTION_LIMIT, ACTION_LIMIT)
    act = getattr(torch.nn, request.param)
    m = PPO("MlpPolicy", env, device="cpu", seed=3, policy_kwargs={"net_arch": {"pi": [256, 256], "vf": [64]},
                                                                     "activation_fn": act})
    with torch.no_grad():       # a head of N(0, 0.05) weights, so that many actions reach the bounds
        m.policy.action_net.weight.normal_(0.0, 0.05, generator=torch.Generator().manual_seed(1))
    return m


def test_the_numpy_action_equals_sb3s_deterministic_predict(model):
    rng = np.random.default_rng(5)
    obs = rng.normal(0, 3, size=(500, *model.observation_space.shape)).astype(np.float32)
    mine = numpy_policy(model)
    ours = np.array([mine.predict(o)[0] for o in obs])
    theirs = np.array([model.predict(o, deterministic=True)[0] for o in obs])
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-6)
    high = model.action_space.high[0]
    assert 0 < np.mean(np.abs(theirs) == high) < 1           # the clip is exercised, and not everywhere


def test_a_numpy_policy_passes_through_and_refuses_sampling(model):
    mine = NumpyPolicy.from_sb3(model)
    assert numpy_policy(mine) is mine and numpy_policy(None) is None
    with pytest.raises(LfpidError, match="deterministically"):
        mine.predict(np.zeros(3, np.float32), deterministic=False)


def test_policy_latency_times_the_actor_the_evaluation_runs(robots):
    from lfpid.adapt_env import initial_theta
    from lfpid.ppo import policy_latency_ms
    seen = []

    class Actor:                 # not an SB3 model: numpy_policy passes it through, as a NumpyPolicy
        def predict(self, obs, deterministic=True):
            seen.append(obs.shape)
            return np.zeros(27), None
    r = robots["franka"]
    ms = policy_latency_ms(Actor(), r, initial_theta(r), 0, 100, calls=3, blocks=2)
    assert ms > 0 and len(seen) == 1 + 3 * 2 and len(set(seen)) == 1
