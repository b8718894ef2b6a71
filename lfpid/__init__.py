"""lfpid: the learnable fuzzy gain-scheduled PID (LF-PID) of the paper, as a tested library.

One module per pipeline stage: `robots` (platforms and features), `controller` (LF-PID, PID,
manual fuzzy-PID), `simulation` (the rollout engine), `metrics` (Sec 3.4), `baselines`
(Ziegler-Nichols), `params` (params files), `book` (the notebook pipeline), `cli`.
"""
__version__ = "0.1.0"
