"""A trained PPO policy's deterministic action in numpy, read from the SB3 weights.

Evaluation episodes ask the policy for an action at every 240 Hz control step. SB3's
`policy.predict` wraps a forward pass of a few microseconds in tensor conversion, a no-grad
context and shape checks, which cost more than the simulation step. The deterministic action of
SB3's `MlpPolicy` for a Box action space is the Gaussian's mean, the action net on the actor's
latent, clipped to the action space: `NumpyPolicy` computes exactly that. Training stays in SB3.
"""
from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .artifacts import read_json
from .cache import per_file
from .errors import LfpidError

#: The activations SB3's MlpExtractor may use, by torch class name.
ACTIVATIONS = {"Tanh": np.tanh, "ReLU": lambda x: np.maximum(x, 0.0)}


@dataclass(frozen=True)
class NumpyPolicy:
    """The actor of an SB3 `ActorCriticPolicy`: hidden layers (W (out, in), b (out,)) with one
    activation, the action head, and the action space's bounds (d,)."""

    hidden: tuple[tuple[np.ndarray, np.ndarray], ...]
    head: tuple[np.ndarray, np.ndarray]
    activation: str
    low: np.ndarray
    high: np.ndarray

    @classmethod
    def from_sb3(cls, model) -> NumpyPolicy:
        """The actor of an SB3 model (PPO and the like) with an MlpPolicy on a Box action space."""
        # stable_baselines3: only converting an SB3 model needs it
        from stable_baselines3.common.distributions import DiagGaussianDistribution
        # stable_baselines3: only converting an SB3 model needs it
        from stable_baselines3.common.torch_layers import FlattenExtractor
        from torch import nn  # torch: only converting an SB3 model needs it
        policy = model.policy
        if not isinstance(policy.action_dist, DiagGaussianDistribution) or policy.squash_output:
            raise LfpidError("only a Gaussian policy without squashing has a numpy forward pass here")
        if not isinstance(policy.pi_features_extractor, FlattenExtractor):
            raise LfpidError("only flat observations (FlattenExtractor) have a numpy forward pass here")
        linear = [m for m in policy.mlp_extractor.policy_net if isinstance(m, nn.Linear)]
        acts = {type(m).__name__ for m in policy.mlp_extractor.policy_net if not isinstance(m, nn.Linear)}
        if len(acts) > 1 or not acts <= set(ACTIVATIONS):
            raise LfpidError(f"activation {sorted(acts)} has no numpy forward pass here")

        def weights(m):
            return m.weight.detach().cpu().numpy().copy(), m.bias.detach().cpu().numpy().copy()
        space = policy.action_space
        return cls(tuple(weights(m) for m in linear), weights(policy.action_net), acts.pop() if acts else "Tanh",
                   np.asarray(space.low, np.float32), np.asarray(space.high, np.float32))

    def action(self, obs: np.ndarray) -> np.ndarray:
        """The deterministic action (d,) for one observation (obs_dim,), float32 as SB3 computes it."""
        act = ACTIVATIONS[self.activation]
        h = np.asarray(obs, np.float32).reshape(-1)
        for w, b in self.hidden:
            h = act(w.dot(h) + b)
        w, b = self.head
        return np.minimum(np.maximum(w.dot(h) + b, self.low), self.high)     # np.clip, at a third of its cost

    def predict(self, obs: np.ndarray, deterministic: bool = True):
        """SB3's `predict` signature, for the deterministic action only: (action, None)."""
        if not deterministic:
            raise LfpidError("the numpy policy acts deterministically only; sample with SB3")
        return self.action(obs), None


def numpy_policy(policy):
    """An SB3 model (anything with an SB3 `.policy`) as its `NumpyPolicy`; anything else (None, a
    NumpyPolicy, an object with SB3's `predict`) as it is."""
    from stable_baselines3.common.policies import BasePolicy  # stable_baselines3: evaluation imports this module without it
    return NumpyPolicy.from_sb3(policy) if isinstance(getattr(policy, "policy", None), BasePolicy) else policy


@per_file()
def load_policy(path: str | os.PathLike) -> NumpyPolicy:
    """The numpy actor of the SB3 PPO model saved at `path` (a .zip). Building the SB3 model costs
    more than a sweep cell's episodes at small sizes, so a worker converts each file once
    (`cache.per_file`). An SB3 zip holds pickles: it is opened only when the training run's own
    record beside it (result.json, `ppo.train_ppo`) holds its sha256."""
    from stable_baselines3 import PPO  # stable_baselines3: only converting an SB3 zip needs it
    p = Path(path)
    try:
        recorded = read_json(p.parent / "result.json").get("files", {}).get(p.name)
    except (OSError, ValueError, AttributeError):
        recorded = None
    if recorded is None or recorded != hashlib.sha256(p.read_bytes()).hexdigest():
        raise LfpidError(f"policy {path} is not the one its training run recorded (sha256): not unpickling it")
    return NumpyPolicy.from_sb3(PPO.load(path, device="cpu"))
