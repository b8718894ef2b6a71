"""lfpid: the learnable fuzzy gain-scheduled PID (LF-PID) of the paper, as a tested library.

One module per concept (the README's layout lists them). The names a user needs are here
(`lfpid.api`): `load_robot`, `tune`, `evaluate` and the records they return, imported on first
use so that `import lfpid` stays light. Importing lfpid registers the RL environment
`lfpid/Adapt-v0` (`lfpid.adapt_env.AdaptEnv`) with gymnasium.
"""
import gymnasium as gym

__version__ = "0.1.0"
ENV_ID = "lfpid/Adapt-v0"
#: Episode length of App A.4 (control periods): `lfpid.adapt_env.AdaptEnv`'s default, and the
#: registered env's `max_episode_steps`.
EPISODE_STEPS = 2000
#: The public API, from `lfpid.api`.
API = ("load_robot", "tune", "evaluate", "TunedGains", "Evaluation", "load_model")
__all__ = ["ENV_ID", "EPISODE_STEPS", "__version__", *API]


def __getattr__(name: str):
    if name in API:
        from . import api  # lazy: `import lfpid` (the CLI's first import) loads no PyBullet, numba or scipy
        return getattr(api, name)
    raise AttributeError(f"module 'lfpid' has no attribute {name!r}")


def _register_env() -> None:
    if ENV_ID not in gym.registry:
        gym.register(ENV_ID, entry_point="lfpid.adapt_env:AdaptEnv", max_episode_steps=EPISODE_STEPS)


_register_env()
