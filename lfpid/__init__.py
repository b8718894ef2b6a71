"""lfpid: the learnable fuzzy gain-scheduled PID (LF-PID) of the paper, as a tested library.

One module per pipeline stage: `robots` (platforms and features), `controller` (LF-PID, PID,
manual fuzzy-PID), `simulation` (the rollout engine), `metrics` (Sec 3.4), `baselines`
(Ziegler-Nichols), `params` (params files), `synthesis`, `labelling`, `statistics`, `meta`
(meta-learning), `adaptation` (the RL environment `lfpid/Adapt-v0` and PPO), `scenarios`
(disturbances, the robustness sweep), `parallel`, `claims` (the claims ledger), `book` (the
notebook pipeline), `cli`. Importing lfpid registers `lfpid/Adapt-v0` with gymnasium.
"""
__version__ = "0.1.0"


def _register_env() -> None:
    import gymnasium as gym
    if "lfpid/Adapt-v0" not in gym.registry:
        gym.register("lfpid/Adapt-v0", entry_point="lfpid.adaptation:AdaptEnv")


_register_env()
