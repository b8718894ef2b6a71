"""Chapter 07: what the robustness sweep and the ceiling analysis found."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...robustness import band_shares_text, ceiling_reading, scenarios_with
from ...statistics import wilcoxon_floor
from ..chapter import interval_text
from ..claims import paper


@dataclass(frozen=True)
class RobustnessFindings:
    """Chapter 07's findings on the claims' platform (`rob_platform`): the ceiling rule's reading
    and figures; which scenarios RL helps or hurts with confidence; the Wilcoxon test's floor at
    this many seeds; the sweep's divergence and failed seeds; the pooled IQM and the seeds'
    average improvement; the representative seed; and the range of the Meta-LF-PID MAE over the
    scenarios, with the paper's figures."""

    ceiling_verdict: str
    ceiling_shares: str
    ceiling_rho: float
    ceiling_rho_ci: str
    ceiling_p: float
    ceiling_n: int
    ceiling_out: int
    ceiling_low: int
    ceiling_high: int
    rob_platform: str
    rob_helps: str
    rob_hurts: str
    rob_seeds: int
    rob_min_p: float
    rob_div_meta: float
    rob_div_rl: float
    rob_paired: int
    rob_episodes: int
    rob_failed_seeds: int
    rob_iqm: float
    rob_iqm_ci: str
    rob_rep_seed: int
    rob_avg_imp: float
    rob_avg_imp_std: float
    rob_share_helps: float
    rob_min_mae: float
    rob_max_mae: float
    paper_avg_imp: float
    paper_avg_imp_std: float
    paper_mae_none: float
    paper_mae_mixed: float


def robustness_findings(rule: dict, points: int, fitted: int, effects: dict[str, dict], divergence: dict,
                        average_improvement, overall: dict, paired_share_helps, meta_mae, seeds: int,
                        representative_seed: int, name: str) -> RobustnessFindings:
    """Chapter 07's `RobustnessFindings` on one platform.

    rule: `statistics.ceiling_rule` over `fitted` of the `points` ceiling points; effects: scenario
    -> `statistics.paired_effect`; divergence: `robustness.divergence_summary`; average_improvement:
    each seed's mean improvement over the scenarios (NaN where a seed failed); overall: the pooled
    row ("IQM (%)", "IQM CI"); paired_share_helps: per scenario the share of seeds RL helps;
    meta_mae: per scenario the Meta-LF-PID MAE over all seeds; name: the platform's robot name."""
    avg = np.asarray(average_improvement, float)
    ok = avg[np.isfinite(avg)]
    return RobustnessFindings(
        ceiling_verdict=ceiling_reading(rule), ceiling_shares=band_shares_text(rule),
        ceiling_rho=rule["spearman_rho"], ceiling_rho_ci=interval_text(rule["spearman_ci"]),
        ceiling_p=rule["spearman_p"], ceiling_n=int(fitted), ceiling_out=int(points - fitted),
        ceiling_low=rule["low_cv_points"], ceiling_high=rule["high_cv_points"],
        rob_platform=name, rob_helps=scenarios_with(effects, lambda c: c[0] > 0),
        rob_hurts=scenarios_with(effects, lambda c: c[1] < 0), rob_seeds=int(seeds),
        rob_min_p=wilcoxon_floor(seeds),
        rob_div_meta=divergence["Meta-LF-PID"], rob_div_rl=divergence["Meta-LF-PID+RL"],
        rob_paired=int(divergence["paired_episodes"]), rob_episodes=int(divergence["episodes"]),
        rob_failed_seeds=int(avg.size - ok.size), rob_iqm=float(overall["IQM (%)"]),
        rob_iqm_ci=interval_text(overall["IQM CI"], unit=" %"), rob_rep_seed=int(representative_seed),
        rob_avg_imp=float(ok.mean()) if ok.size else math.nan,
        rob_avg_imp_std=float(ok.std(ddof=1)) if ok.size > 1 else math.nan,
        rob_share_helps=float(np.mean(np.asarray(paired_share_helps, float))),
        rob_min_mae=float(np.min(meta_mae)), rob_max_mae=float(np.max(meta_mae)),
        paper_avg_imp=paper("C33")["percent"][0], paper_avg_imp_std=paper("C33")["percent"][1],
        paper_mae_none=paper("C32")["none"][0], paper_mae_mixed=paper("C32")["mixed"][0])
