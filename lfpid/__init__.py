"""lfpid: the learnable fuzzy gain-scheduled PID (LF-PID) of the paper, as a tested library.

One module per concept (the README's layout lists them). Importing lfpid registers the RL
environment `lfpid/Adapt-v0` (`lfpid.adapt_env.AdaptEnv`) with gymnasium.
"""
__version__ = "0.1.0"
ENV_ID = "lfpid/Adapt-v0"


def _register_env() -> None:
    import gymnasium as gym
    if ENV_ID not in gym.registry:
        gym.register(ENV_ID, entry_point="lfpid.adapt_env:AdaptEnv")


_register_env()
