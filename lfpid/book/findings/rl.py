"""Chapter 06: what PPO's adaptation found."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ... import EPISODE_STEPS
from ...rate import DT
from ..claims import paper
from ..phrases import spot_phrase

#: Table D.1's divergence criterion: an episode reward below this, over App A.4's episodes.
PAPER_EPISODE_REWARD = -200
#: That criterion read per step, as `ppo.training_divergence` applies it (its `per_step_floor`).
REWARD_CRITERION = PAPER_EPISODE_REWARD / EPISODE_STEPS


def _per(tables: dict[str, dict], row: str, figure: str) -> dict[str, float]:
    return {r: float(t[row][figure]) for r, t in tables.items()}


@dataclass(frozen=True)
class RLFindings:
    """Chapter 06's findings: per platform (dict fields) the test MAE without and with RL, its
    improvement, the paired and all test episodes and each side's divergence rate, and the paper's
    figures; what the spot check is and what it found; the reward's make-up and
    what the paper's reward criterion says here; the ablation's and the from-scratch run's counts;
    and PPO's speed and the policy's cost against the control period."""

    rl_mae_meta: dict[str, float]
    rl_mae_rl: dict[str, float]
    rl_imp: dict[str, float]
    rl_paired: dict[str, int]
    rl_episodes: dict[str, int]
    rl_div_meta: dict[str, float]
    rl_div_rl: dict[str, float]
    spot_what: str
    spot_found: str
    paper_imp: dict[str, float]
    paper_mae: dict[str, float]
    rl_steps: int
    paper_steps: int
    rl_qd_share: float
    rl_e_share: float
    rl_qd_first: float
    rl_criterion: str
    paper_episode_reward: int
    paper_episode_steps: int
    rl_reward_floor: float
    rl_first: str
    rl_criterion_runs: int
    rl_diverged_runs: int
    rl_ablation_runs: int
    rl_unstable: int
    rl_scratch_mae: float
    rl_scratch_meta_mae: float
    rl_scratch_paired: int
    rl_fps: float
    paper_fps: float
    rl_workers: int
    rl_cores: int
    rl_collect_share: float
    rl_policy_ms: float
    paper_policy_ms: float
    control_period_ms: float
    rl_latency_fits: str


def spot_found(spot_tables: dict[str, dict], spot_steps: int) -> str:
    """What the spot check found, per platform: the MAE with RL at its budget and the improvement,
    or that none ran."""
    if not spot_tables:
        return "No spot check ran at this profile."
    each = [f"{r.capitalize()}'s MAE from {t['Meta-LF-PID']['MAE']:.4g}° to {t['Meta-LF-PID+RL']['MAE']:.4g}° "
            f"({t['improvement (%)']['MAE']:.1f} %)"
            for r, t in spot_tables.items()]
    return f"At the spot check's {spot_steps:,} steps, RL moves {' and '.join(each)}."


def rl_findings(tables: dict[str, dict], spot_tables: dict[str, dict], terms, runs: list[dict], ablation,
                scratch, first: str, first_name: str, steps: int, spot_steps: int, unstable: int, workers: int,
                cores: int, measured: dict) -> RLFindings:
    """Chapter 06's `RLFindings`.

    tables / spot_tables: per platform `evaluation.comparison` of the main runs and of the spot
    check; terms: the reward terms' table (platform, controller, then one column per penalty,
    the tracking term first and the speed term second); runs: the main PPO runs' records; ablation:
    the Table D.1 runs (low_reward, diverged per run); scratch: the from-scratch table (rows: the
    manual fuzzy-PID start, PPO from scratch, Meta-LF-PID, Meta-LF-PID+RL); first / first_name:
    the ablations' platform and its robot's name; unstable: the training episodes that went unstable over every run;
    measured: the chapter's claims (`measured.rl_claims`), whose PPO speed (C28) and policy latency (C31) are read."""
    penalties = terms.columns[2:]
    total = terms[penalties].to_numpy().sum()
    speed = terms.set_index(["platform", "controller"])[penalties[1]]
    qd_first = float(speed.loc[(first, "Meta-LF-PID")])
    per_episode = f"({PAPER_EPISODE_REWARD} per {EPISODE_STEPS}-step episode)"
    criterion = (f"says little here: a mean reward below {REWARD_CRITERION} per step {per_episode} "
                 "is reached by the speed penalty alone" if qd_first > -REWARD_CRITERION else
                 f"is not met by the speed penalty alone here, which stays short of {REWARD_CRITERION} per step "
                 + per_episode)
    policy_ms = measured["C31"]["ms"][0]
    return RLFindings(
        rl_mae_meta=_per(tables, "Meta-LF-PID", "MAE"), rl_mae_rl=_per(tables, "Meta-LF-PID+RL", "MAE"),
        rl_imp=_per(tables, "improvement (%)", "MAE"),
        rl_paired={r: int(t["improvement (%)"]["paired episodes"]) for r, t in tables.items()},
        rl_episodes={r: int(t["improvement (%)"]["episodes"]) for r, t in tables.items()},
        rl_div_meta=_per(tables, "Meta-LF-PID", "divergence rate"),
        rl_div_rl=_per(tables, "Meta-LF-PID+RL", "divergence rate"),
        spot_what=spot_phrase(steps, spot_steps, paper("C28")["steps"]), spot_found=spot_found(spot_tables, spot_steps),
        paper_imp={r: paper(cid)["MAE"][2] for r, cid in (("franka", "C22"), ("laikago", "C23"))},
        paper_mae=dict(paper("C21")),
        rl_steps=int(steps), paper_steps=int(paper("C28")["steps"]),
        rl_qd_share=float(speed.sum() / total), rl_e_share=float(terms[penalties[0]].sum() / total),
        rl_qd_first=qd_first, rl_criterion=criterion, paper_episode_reward=PAPER_EPISODE_REWARD,
        paper_episode_steps=EPISODE_STEPS, rl_reward_floor=REWARD_CRITERION, rl_first=first_name,
        rl_criterion_runs=int(ablation["low_reward"].sum()), rl_diverged_runs=int(ablation["diverged"].sum()),
        rl_ablation_runs=len(ablation), rl_unstable=int(unstable),
        rl_scratch_mae=float(scratch.loc[1, "MAE"]), rl_scratch_meta_mae=float(scratch.loc[2, "MAE"]),
        rl_scratch_paired=int(scratch.loc[1, "paired episodes"]),
        rl_fps=float(measured["C28"]["fps"]), paper_fps=float(paper("C28")["fps"]),
        rl_workers=int(workers), rl_cores=int(cores),
        rl_collect_share=float(np.mean([r["collect_seconds"] / (r["collect_seconds"] + r["update_seconds"])
                                        for r in runs])),
        rl_policy_ms=float(policy_ms), paper_policy_ms=float(paper("C31")["ms"][0]), control_period_ms=DT * 1e3,
        rl_latency_fits="within" if policy_ms < DT * 1e3 else "longer than")
