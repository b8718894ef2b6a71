"""Chapter 09: what the released regime found, per platform and for the chapter."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...released import GAIN_BOUNDS, MATCH_DEG, STILL_DEG, Factor, largest_step
from ..claimrules import PP
from ..claims import paper
from ..phrases import force_effect, idle_factors, joints_phrase, within_phrase


@dataclass(frozen=True)
class ReleasedPlatform:
    """One platform in the released regime: the shared gains the released labelling found, the
    released MAE against the paper's and the book's zero-shot Meta-LF-PID; which joints match Table
    4, leave their limits, or read as held still; the factor of the decomposition that moves the MAE
    most, what the fixed force does and which factors change nothing; and RL in both settings beside
    the paper's (the released code's RL on the gains, the paper's on the scales)."""

    kp: float
    kd: float
    mae: float
    paper: float
    book: float
    vs_paper: str
    vs_book: float
    urdf: str
    joints: int
    near: str
    near_n: int
    outside: str
    outside_near: str
    held: str
    held_free: str
    first: float
    big_step: str
    big_ratio: float
    force: str
    idle: str
    paper_before: float
    paper_imp: float
    book_before: float
    book_imp: float
    rel_start: float
    rel_after: float
    rel_imp_gains: float
    rel_imp_scales: float
    headroom: str


@dataclass(frozen=True)
class ReleasedFindings:
    """Chapter 09's findings: the gain bounds of the released labelling, the per-joint match and
    stillness tolerances, a still joint's released reading, the PPO budget, and each platform's
    `ReleasedPlatform` (glued as "<platform>-<name>")."""

    bound_lo: float
    bound_hi: float
    match_deg: float
    still_deg: float
    still_mean: float
    rl_steps: int
    platforms: dict[str, ReleasedPlatform]


def _versus(mae: float, printed: float) -> str:
    return f"{printed / mae:.1f} times below the paper's" if mae < printed else f"{mae / printed:.1f} times above the paper's"


def released_platform(platform: str, robot, tuned: dict, mae: float, book_mae: float, joints: list[dict], still,
                      factors: list[Factor], compared: list[dict], rl: dict[str, dict]) -> ReleasedPlatform:
    """`platform`'s `ReleasedPlatform` (`robot` its model). tuned: `released.tune_shared_gains`; mae: the released
    episode's MAE; book_mae: chapter 06's Meta-LF-PID MAE; joints: `released.joint_rows`; still:
    per joint the released reading of a joint that never moves (deg); factors: its
    `released.decomposition`; compared: its rows of `released.rl_comparison`; rl: its
    `released.adaptation_rows` by subset."""
    printed = paper("C21")[platform]
    near = [j["joint"] for j in joints if abs(j["released - paper"]) < MATCH_DEG]
    outside = [j["joint"] for j in joints if j["leaves limits"]]
    held = [j["joint"] for j, s in zip(joints, still) if abs(j["paper"] - s) < STILL_DEG]
    big = largest_step(factors)
    by = {(x["setting"], x["adapted"]): x for x in compared}
    return ReleasedPlatform(
        kp=tuned["kp"], kd=tuned["kd"], mae=float(mae), paper=printed, book=float(book_mae), vs_paper=_versus(mae, printed),
        vs_book=float(mae / book_mae), urdf=Path(robot.urdf).name, joints=len(joints),
        near=joints_phrase(near), near_n=len(near), outside=joints_phrase(outside),
        outside_near=joints_phrase(sorted(set(outside) & set(near))), held=joints_phrase(held),
        held_free=joints_phrase(sorted(set(held) - set(outside))),
        first=factors[0].mae_deg, big_step=big["step"], big_ratio=big["ratio"], force=force_effect(factors, robot.effort),
        idle=idle_factors(factors, robot),
        paper_before=by[("paper", "scales")]["before (deg)"], paper_imp=by[("paper", "scales")]["improvement (%)"],
        book_before=by[("book", "scales")]["before (deg)"], book_imp=by[("book", "scales")]["improvement (%)"],
        rel_start=rl["gains"]["start MAE (deg)"], rel_after=rl["gains"]["adapted MAE (deg)"],
        rel_imp_gains=by[("released", "gains")]["improvement (%)"],
        rel_imp_scales=by[("released", "scales")]["improvement (%)"],
        headroom=within_phrase(by[("released", "gains")]["improvement (%)"], by[("paper", "scales")]["improvement (%)"], PP))


def released_findings(platforms: dict[str, ReleasedPlatform], still_first, rl_steps: int) -> ReleasedFindings:
    """Chapter 09's `ReleasedFindings`: `still_first` is the first platform's per-joint still reading."""
    return ReleasedFindings(bound_lo=GAIN_BOUNDS[0], bound_hi=GAIN_BOUNDS[1], match_deg=MATCH_DEG, still_deg=STILL_DEG,
                            still_mean=float(np.mean(still_first)), rl_steps=int(rl_steps), platforms=dict(platforms))
