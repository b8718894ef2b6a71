"""Chapter 07: what the robustness sweep and the ceiling analysis found, and the claims (C32-C37) they measure."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...ceiling import GAIN
from ...representative import ScenarioTables
from ...robustness import (PAIR, band_shares_text, ceiling_reading, divergence_summary, per_seed_mae, scenario_table,
                           scenarios_with)
from ...scenarios import SCENARIOS
from ...statistics import EFFECT_KEYS, wilcoxon_floor
from ..chapter import interval_text
from ..claims import paper
from ..measured import robustness_claims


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


def robustness_claims_of(episodes, tables: ScenarioTables, paired, rule: dict, ceiling, platform: str,
                         ppo_steps: int | None) -> dict:
    """C32-C37 (`measured.robustness_claims`) from chapter 07's frames, Table 6's on `platform`: the
    sweep's `episodes` (`robustness.episode_frame`), its `tables` (`representative.scenario_tables`), the
    `paired` comparison (`robustness.paired_by_scenario`, whose `statistics.EFFECT_KEYS` are C35's
    effects, platform -> scenario), the ceiling `rule` (`ceiling.ceiling_test`) over the `ceiling`
    points (`ceiling.ceiling_study`) and the policy's `ppo_steps`. Table 6 is claimed over every
    joint as the paper prints it, the revolute-joint table (the book's figure) riding beside."""
    printed = scenario_table(per_seed_mae(episodes, figure="mae_printed"), platform, [tables.seed[platform]], SCENARIOS)
    own = ceiling.set_index("robot")
    effects = {r: {sc: paired.loc[(r, sc), list(EFFECT_KEYS)].to_dict() for sc in SCENARIOS} for r in tables.seed}
    return robustness_claims(
        _rows(printed), tables.average[platform].to_dict(), tables.seed[platform], effects, rule,
        {p: {"mean_per_joint_mae": own.loc[p, "mean per-joint MAE (deg)"], "rl_improvement": own.loc[p, GAIN]}
         for p in tables.seed}, divergence=divergence_summary(episodes, platform), ppo_steps=ppo_steps,
        revolute_table=_rows(tables.representative(platform)))


def _rows(table) -> dict[str, list[float]]:
    """A Table 6 as the claims take it: row -> [Meta MAE, Meta+RL MAE, improvement %]."""
    return {sc: list(table.loc[sc, [*PAIR, "improvement (%)"]]) for sc in table.index}


def robustness_findings(measured: dict, platform: str, name: str, points: int, overall: dict, paired_share_helps,
                        meta_mae, seeds: int) -> RobustnessFindings:
    """Chapter 07's `RobustnessFindings` on one platform, `platform` (the robot `name`).

    measured: the chapter's claims (`robustness_claims_of`), whose C33 gives the seeds' average
    improvement, its spread, the failed seeds and the divergence; C34 the representative seed, C35
    the paired effects and C36 the ceiling rule; points: the ceiling's points, with figures or not;
    overall: the pooled row ("IQM (%)", "IQM CI"); paired_share_helps: per scenario the share of
    seeds RL helps; meta_mae: per scenario the Meta-LF-PID MAE over all seeds."""
    rule, avg, effects = measured["C36"], measured["C33"], measured["C35"][platform]
    divergence = avg["divergence"]
    return RobustnessFindings(
        ceiling_verdict=ceiling_reading(rule), ceiling_shares=band_shares_text(rule),
        ceiling_rho=rule["spearman_rho"], ceiling_rho_ci=interval_text(rule["spearman_ci"]),
        ceiling_p=rule["spearman_p"], ceiling_n=rule["points"], ceiling_out=int(points - rule["points"]),
        ceiling_low=rule["low_cv_points"], ceiling_high=rule["high_cv_points"],
        rob_platform=name, rob_helps=scenarios_with(effects, lambda c: c[0] > 0),
        rob_hurts=scenarios_with(effects, lambda c: c[1] < 0), rob_seeds=int(seeds),
        rob_min_p=wilcoxon_floor(seeds),
        rob_div_meta=divergence["Meta-LF-PID"], rob_div_rl=divergence["Meta-LF-PID+RL"],
        rob_paired=int(divergence["paired_episodes"]), rob_episodes=int(divergence["episodes"]),
        rob_failed_seeds=avg["n"]["seeds_without_pairs"], rob_iqm=float(overall["IQM (%)"]),
        rob_iqm_ci=interval_text(overall["IQM CI"], unit=" %"), rob_rep_seed=measured["C34"]["representative_seed"],
        rob_avg_imp=avg["percent"][0], rob_avg_imp_std=avg["percent"][1],
        rob_share_helps=float(np.mean(np.asarray(paired_share_helps, float))),
        rob_min_mae=float(np.min(meta_mae)), rob_max_mae=float(np.max(meta_mae)),
        paper_avg_imp=paper("C33")["percent"][0], paper_avg_imp_std=paper("C33")["percent"][1],
        paper_mae_none=paper("C32")["none"][0], paper_mae_mixed=paper("C32")["mixed"][0])
