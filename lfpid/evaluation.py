"""Evaluation episodes of an LF-PID, fixed or adapted online by a policy, and their summaries.

An episode runs on `lfpid/Adapt-v0` (`lfpid.adapt_env`), so a fixed theta and an adapted one meet
the same reference, disturbance and closed loop. The summaries are the figures of Tables 2-4
(Sec 3.4 metrics, in degrees over the revolute joints) with the diverged episodes counted: a
comparison's means are over the episodes stable on both sides, so that a failure neither leaves a
mean nor moves the other side's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .adapt_env import AdaptEnv
from .controller import Theta
from .metrics import Metrics, ReleasedMetrics
from .policy import numpy_policy
from .robots import Robot
from .scenarios import Scenario
from .settings import BOOK, Setting

FIGURES = ("MAE", "RMSE", "Max", "Std")


@dataclass
class Episode:
    """One evaluated episode: tracking metrics, return, the error trace (T, n) and the final theta."""

    seed: int
    metrics: Metrics | ReleasedMetrics
    ret: float
    errors: np.ndarray = field(repr=False)
    theta: Theta = field(repr=False)
    terms: tuple[float, float, float] = (math.nan,) * 3     #: mean reward penalties while stable


def run_episode(env: AdaptEnv, seed: int, policy=None) -> Episode:
    """One episode on the reference drawn from `seed`.

    Parameters
    ----------
    env
        The environment (its `theta0` is where the episode starts).
    seed
        The episode's seed: its reference, then its disturbance.
    policy
        An SB3 model (or its `NumpyPolicy`) acting deterministically, through its numpy forward
        pass (`lfpid.policy`); None keeps theta fixed (zero actions): the Meta-LF-PID without RL.
    """
    policy = numpy_policy(policy)
    obs, _ = env.reset(seed=seed)
    if policy is None:
        ret, terms = env.run_fixed()
    else:
        ret, truncated, terms = 0.0, False, np.zeros(3)
        while not truncated:
            obs, r, _, truncated, _ = env.step(policy.predict(obs, deterministic=True)[0])
            ret += r
            if env.terms is not None:
                terms += env.terms
    m = env.metrics()
    steps = m.steps if m.stable else env.diverged_at
    return Episode(seed, m, ret, env.errors[:steps].copy(), env.theta, tuple(terms / max(steps, 1)))


def evaluate(robot: str | Robot, theta: Theta, seeds: list[int], episode_steps: int, subset: str = "scales",
             policy=None, scenario: Scenario | None = None, setting: Setting = BOOK,
             kbar: np.ndarray | None = None) -> list[Episode]:
    """Episodes on the reference (and disturbance) of each seed: fixed theta (policy None) or
    adapted online by `policy`.

    Parameters
    ----------
    robot, theta
        The platform and the LF-PID parameters every episode starts from.
    seeds
        One episode per seed (its reference, then its disturbance).
    episode_steps
        Control periods per episode.
    subset, policy
        The adapted subset and the SB3 policy adapting it (None: theta stays fixed).
    scenario
        A disturbance scenario drawn per episode, or None.
    setting, kbar
        The loop's setting and base gains (`lfpid.adapt_env.AdaptEnv`).

    Returns
    -------
    list of Episode
    """
    env = AdaptEnv(robot, params=theta, subset=subset, episode_steps=episode_steps, scenario=scenario,
                   setting=setting, kbar=kbar)
    try:
        return [run_episode(env, s, policy) for s in seeds]
    finally:
        env.close()


def paired_mask(episodes: list[Episode], paired_with: list[list[Episode]] = ()) -> np.ndarray:
    """Which of `episodes` enter the means (bool, (len(episodes),)): the stable ones that are stable
    in every list of `paired_with` too, episode k against episode k (the same reference seed).

    Raises
    ------
    ValueError
        If a list of `paired_with` does not hold the same seeds in the same order.
    """
    for other in paired_with:
        if [e.seed for e in other] != [e.seed for e in episodes]:
            raise ValueError("paired episode lists must hold the same seeds in the same order")
    return np.array([all(e.metrics.stable for e in group) for group in zip(episodes, *paired_with)], bool)


def summary_row(episodes: list[Episode], paired_with: list[list[Episode]] = ()) -> dict:
    """Tables 2-3's figures over episodes: MAE, RMSE, Max, Std (deg, revolute joints), each the mean
    over the episodes that `paired_mask` keeps (the stable ones, or those stable on every side of a
    comparison), with the failures beside them.

    Returns
    -------
    dict
        The four figures (NaN when no episode is kept), "diverged" (episodes of `episodes` that
        diverged), "divergence rate" (their share), "episodes" and "paired episodes" (the episodes
        the figures are means over).
    """
    keep = paired_mask(episodes, paired_with)
    ok = [e.metrics for e, k in zip(episodes, keep) if k]
    diverged = sum(not e.metrics.stable for e in episodes)
    row = {k: float(np.mean([getattr(m, f"{k.lower()}_deg") for m in ok])) if ok else math.nan for k in FIGURES}
    return {**row, "diverged": diverged, "divergence rate": diverged / len(episodes) if episodes else math.nan,
            "episodes": len(episodes), "paired episodes": len(ok)}


def improvement(before: float, after: float) -> float:
    """Relative improvement in percent of `before` (positive: `after` is lower)."""
    return 100.0 * (before - after) / before


def comparison(before: list[Episode], after: list[Episode]) -> dict[str, dict]:
    """Table 2/3 of one platform: {"Meta-LF-PID": row, "Meta-LF-PID+RL": row, "improvement (%)": row}.

    Both rows are `summary_row`s over the same episodes, those stable before and after, so that a
    failure of one side cannot move the other's mean; each row counts its own diverged episodes.
    The improvement row is that of the paired means and repeats the number of paired episodes.
    """
    b, a = summary_row(before, [after]), summary_row(after, [before])
    return {"Meta-LF-PID": b, "Meta-LF-PID+RL": a,
            "improvement (%)": {**{k: improvement(b[k], a[k]) for k in FIGURES}, "diverged": math.nan,
                                "divergence rate": math.nan, "episodes": b["episodes"],
                                "paired episodes": b["paired episodes"]}}


def per_joint_mae(episodes: list[Episode], paired_with: list[list[Episode]] = ()) -> np.ndarray:
    """Per-joint MAE (n,) over the episodes `paired_mask` keeps, in each joint's unit (deg, or mm if
    prismatic); NaN when it keeps none."""
    keep = paired_mask(episodes, paired_with)
    ok = [e.metrics for e, k in zip(episodes, keep) if k]
    if not ok:
        return np.full(len(episodes[0].metrics.per_joint), math.nan)
    return np.mean([[pj["mae"] for pj in m.per_joint] for m in ok], axis=0)


def per_joint_rows(robot: Robot, before: list[Episode], after: list[Episode]) -> list[dict]:
    """Table 4 for one platform: per joint, its unit and the MAE before and after RL over the
    episodes stable on both sides, and how many those are."""
    mb, ma = per_joint_mae(before, [after]), per_joint_mae(after, [before])
    paired = int(paired_mask(before, [after]).sum())
    return [{"platform": robot.name, "joint": j + 1, "name": joint.name, "unit": "deg" if joint.revolute else "mm",
             "Meta-LF-PID": mb[j], "Meta-LF-PID+RL": ma[j], "improvement (%)": improvement(mb[j], ma[j]),
             "paired episodes": paired}
            for j, joint in enumerate(robot.joints)]


def mean_terms(episodes: list[Episode]) -> np.ndarray:
    """The mean of each reward penalty per step over `episodes` (3,)."""
    return np.mean([e.terms for e in episodes], axis=0)


def revolute_errors_deg(episodes: list[Episode], robot: Robot, paired_with: list[list[Episode]] = ()) -> np.ndarray:
    """The revolute joints' error traces of the episodes `paired_mask` keeps, degrees
    (episodes, T, n_revolute)."""
    keep = paired_mask(episodes, paired_with)
    return np.degrees(np.stack([e.errors[:, robot.revolute] for e, k in zip(episodes, keep) if k]))
