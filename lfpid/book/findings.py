"""What a chapter's prose says it found, as one typed record per chapter: every number and phrase
its "Findings" glue, computed from the chapter's tables by one tested function, so that a notebook
only narrates (`glue_names` turns a record into the names its prose pastes)."""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..dataset import GAINS_SCALES
from ..meta import ABLATIONS
from ..rate import DT
from ..robustness import band_shares_text, ceiling_reading, scenarios_with
from ..stability import BACKOFF, EXTRA_RUNS, GAIN_MARGIN, KICKS, TRACK_RATIO
from ..statistics import wilcoxon_floor
from .chapter import interval_text
from .claims import paper
from .phrases import spot_phrase


def glue_names(record) -> dict[str, object]:
    """A findings record as glue names: a field `a_b` is "a-b"; a dict field is one name per key,
    "a-b-<key>" (per platform, say)."""
    out = {}
    for f in dataclasses.fields(record):
        name, value = f.name.replace("_", "-"), getattr(record, f.name)
        if isinstance(value, dict):
            out.update({f"{name}-{k}": v for k, v in value.items()})
        else:
            out[name] = value
    return out


#: The paper's divergence criterion of Table D.1 read per step: -200 per 2000-step episode.
REWARD_CRITERION = -0.1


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
                scratch, first: str, first_name: str, steps: int, spot_steps: int, unstable: int, policy_ms: float,
                workers: int, cores: int) -> RLFindings:
    """Chapter 06's `RLFindings`.

    tables / spot_tables: per platform `evaluation.comparison` of the main runs and of the spot
    check; terms: the reward terms' table (platform, controller, then one column per penalty,
    the tracking term first and the speed term second); runs: the main PPO runs' records; ablation:
    the Table D.1 runs (low_reward, diverged per run); scratch: the from-scratch table (rows: the
    manual fuzzy-PID start, PPO from scratch, Meta-LF-PID, Meta-LF-PID+RL); first / first_name:
    the ablations' platform and its robot's name; unstable: the training episodes that went unstable over every run."""
    penalties = terms.columns[2:]
    total = terms[penalties].to_numpy().sum()
    speed = terms.set_index(["platform", "controller"])[penalties[1]]
    qd_first = float(speed.loc[(first, "Meta-LF-PID")])
    criterion = (f"says little here: a mean reward below {REWARD_CRITERION} per step (-200 per 2000-step episode) "
                 "is reached by the speed penalty alone" if qd_first > -REWARD_CRITERION else
                 f"is not met by the speed penalty alone here, which stays short of {REWARD_CRITERION} per step "
                 "(-200 per 2000-step episode)")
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
        rl_qd_first=qd_first, rl_criterion=criterion, rl_first=first_name,
        rl_criterion_runs=int(ablation["low_reward"].sum()), rl_diverged_runs=int(ablation["diverged"].sum()),
        rl_ablation_runs=len(ablation), rl_unstable=int(unstable),
        rl_scratch_mae=float(scratch.loc[1, "MAE"]), rl_scratch_meta_mae=float(scratch.loc[2, "MAE"]),
        rl_scratch_paired=int(scratch.loc[1, "paired episodes"]),
        rl_fps=float(np.mean([r["fps"] for r in runs])), paper_fps=float(paper("C28")["fps"]),
        rl_workers=int(workers), rl_cores=int(cores),
        rl_collect_share=float(np.mean([r["collect_seconds"] / (r["collect_seconds"] + r["update_seconds"])
                                        for r in runs])),
        rl_policy_ms=float(policy_ms), paper_policy_ms=float(paper("C31")["ms"][0]), control_period_ms=DT * 1e3,
        rl_latency_fits="within" if policy_ms < DT * 1e3 else "longer than")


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


@dataclass(frozen=True)
class MetaFindings:
    """Chapter 05's findings: the label columns that vary, the ablations' validation NMAE over them
    against the training mean's, how the raw and the checked predictions ran on the platforms and
    what the stability check did (with its constants), the training history, and per platform
    (dict fields) the platform-left-out network against DE on the platform."""

    varying_columns: int
    constant_columns: int
    varying_consequents: int
    dilution: float
    nmae_aug_varying: float
    nmae_ks_varying: float
    nmae_mean_varying: float
    aug_vs_mean: str
    ks_vs_aug: str
    meta_runs: int
    meta_diverged: int
    meta_diverged_robots: str
    checked_runs: int
    checked_diverged: int
    predictions: int
    backoffs: int
    refused: int
    check_seconds: float
    check_extra: int
    check_margin: float
    check_backoff: float
    check_kicks: int
    check_track: float
    best_epoch: int
    epochs_run: int
    train_loss_ratio: float
    val_loss_rise: float
    platforms: int
    lopo_higher: int
    zero_shot_vs_de: str
    mae_lopo: dict[str, float]
    mae_de: dict[str, float]
    lopo_vs_de: dict[str, float]
    nmae_lopo: dict[str, float]


def _below(a: float, b: float) -> str:
    return "below" if a < b else "not below"


def meta_findings(varying: int, columns: int, ablation_nmae: dict[str, float], mean_nmae: float, runs, backoffs: list,
                  refusals: list, check_seconds: float, history: dict, nmae_left_out: dict[str, float],
                  nmae_in_training: dict[str, float], lopo_mae: dict[str, float], de_mae: dict[str, float]) -> MetaFindings:
    """Chapter 05's `MetaFindings`.

    varying / columns: the label columns that vary and all of them; ablation_nmae: validation NMAE
    (%) over the varying columns per `meta.ABLATIONS` entry; mean_nmae: the training mean's; runs:
    the platforms' runs (controller, robot, stable, refused; the Meta-LF-PID rows are the raw and
    the "checked" predictions); backoffs / refusals: per checked prediction its back-off (None
    where refused) and its refusal (None where let out); history: the network's training history;
    the rest per platform: the left-out network's NMAE and the in-training one's, and the MAE (deg)
    of the left-out network and of DE on the platform."""
    aug, ks = ablation_nmae[ABLATIONS[0]], ablation_nmae[ABLATIONS[2]]
    meta = runs[runs.controller.str.startswith("Meta")]
    raw, safe = meta[~meta.controller.str.contains("checked")], meta[meta.controller.str.contains("checked")]
    worse = [r for r in lopo_mae if lopo_mae[r] > de_mae[r]]
    versus = (("less accurate than DE on ", worse),
              ("at least as accurate as DE on ", [r for r in lopo_mae if r not in worse]))
    return MetaFindings(
        varying_columns=int(varying), constant_columns=int(columns - varying),
        varying_consequents=int(varying - GAINS_SCALES), dilution=varying / columns,
        nmae_aug_varying=aug, nmae_ks_varying=ks, nmae_mean_varying=mean_nmae,
        aug_vs_mean=_below(aug, mean_nmae), ks_vs_aug=_below(ks, aug),
        meta_runs=len(raw), meta_diverged=int((~raw.stable).sum()),
        meta_diverged_robots=", ".join(sorted(set(raw.robot[~raw.stable]))) or "none",
        checked_runs=int((~safe.refused).sum()), checked_diverged=int((~safe.stable & ~safe.refused).sum()),
        predictions=len(refusals), backoffs=sum(c is not None and c < 1 for c in backoffs),
        refused=sum(why is not None for why in refusals), check_seconds=float(check_seconds),
        check_extra=EXTRA_RUNS, check_margin=GAIN_MARGIN, check_backoff=BACKOFF, check_kicks=KICKS,
        check_track=TRACK_RATIO,
        best_epoch=history["best_epoch"] + 1, epochs_run=history["epochs"],
        train_loss_ratio=history["train_loss"][-1] / history["train_loss"][0],
        val_loss_rise=history["val_loss"][-1] / min(history["val_loss"]),
        platforms=len(lopo_mae), lopo_higher=sum(nmae_left_out[r] > nmae_in_training[r] for r in nmae_left_out),
        zero_shot_vs_de="; ".join(text + ", ".join(rs) for text, rs in versus if rs),
        mae_lopo=dict(lopo_mae), mae_de=dict(de_mae), lopo_vs_de={r: lopo_mae[r] / de_mae[r] for r in lopo_mae},
        nmae_lopo=dict(nmae_left_out))


@dataclass(frozen=True)
class LabellingFindings:
    """Chapter 03's findings: the labels' RMSE against the paper's, the audit of labels against the
    default PID, Z-N and random perturbations, and what labelling cost (runs cut short, the 2-worker
    speedup and the per-variant slowdown that caps it, the objective's and the workers' speed as
    shares of the plain PID loop)."""

    rmse_mean: float
    rmse_min: float
    rmse_max: float
    rmse_ratio: float
    paper_rmse_mean: float
    paper_rmse_std: float
    paper_rmse_lo: float
    paper_rmse_hi: float
    n_audited: int
    n_perturb: int
    n_audit_total: int
    beats_pid: int
    beats_zn: int
    improving_share: float
    best_gain: float
    paper_evals: int
    cut_short: float
    speedup: float
    slowdown: float
    speedup_cap: float
    parallel_share: float
    wall_minutes: float
    eval_ratio: float
    worker_ratio: float


def labelling_findings(rmse, audit, checks: int, perturbations: int, cost: dict, speed: dict, evaluation: dict,
                       wall_seconds: float) -> LabellingFindings:
    """Chapter 03's `LabellingFindings`.

    rmse: every label's RMSE; audit: `labelling.audit_dataset`'s rows (label, pid, zn,
    perturbed_min, improving_share) of `checks` variants per robot with `perturbations` each; cost:
    `labelling.label_cost` of every label at the paper's evaluations; speed: `bench.labelling_speedup`;
    evaluation: `bench.labelling_bench`; wall_seconds: this execution's labelling wall time."""
    rmse = np.asarray(rmse, float)
    c11 = paper("C11")
    label, pid, zn = (np.asarray(audit[k], float) for k in ("label", "pid", "zn"))
    slowdown = speed["labelling_per_variant_slowdown_2_workers"]
    return LabellingFindings(
        rmse_mean=float(rmse.mean()), rmse_min=float(rmse.min()), rmse_max=float(rmse.max()),
        rmse_ratio=c11["mean"] / float(rmse.mean()), paper_rmse_mean=c11["mean"], paper_rmse_std=c11["std"],
        paper_rmse_lo=c11["range"][0], paper_rmse_hi=c11["range"][1],
        n_audited=int(checks), n_perturb=int(perturbations), n_audit_total=len(label),
        beats_pid=int((label < pid).sum()), beats_zn=int((label < zn).sum()),
        improving_share=float(np.mean(audit["improving_share"])),
        best_gain=max(float(np.max(1 - np.asarray(audit["perturbed_min"], float) / label)), 0.0),
        paper_evals=int(paper("C13")["evals"]), cut_short=float(cost["cut_short_share"]),
        speedup=float(speed["labelling_speedup_2_workers"]), slowdown=float(slowdown), speedup_cap=2 / slowdown,
        parallel_share=speed["labelling_speedup_2_workers"] * slowdown / 2, wall_minutes=wall_seconds / 60,
        eval_ratio=float(evaluation["labelling_ratio"]),
        worker_ratio=cost["steps_per_s_per_worker"] / evaluation["labelling_pid_loop_steps_per_s"])


@dataclass(frozen=True)
class FilteringFindings:
    """Chapter 04's findings: the filter's threshold and minimum per robot, what it kept and
    rejected beside the paper's counts, the largest label error, the variants the minimum rule
    kept, and how much of the features' variance the kept set retains."""

    threshold: float
    minimum: int
    n_generated: int
    n_kept: int
    n_rejected: int
    rejected_share: float
    paper_generated: int
    paper_rejected: int
    paper_rejected_share: float
    label_max: float
    n_by_minimum: int
    pca_explained: float
    pca_retention: float


def filtering_findings(filtered: list[dict], threshold: float, minimum: int, pca: dict) -> FilteringFindings:
    """Chapter 04's `FilteringFindings` from the filter's rows (`statistics.controllability_filter`:
    rmse, kept, kept_by_minimum per variant) and `statistics.pca_retention`."""
    kept = sum(bool(r["kept"]) for r in filtered)
    return FilteringFindings(
        threshold=float(threshold), minimum=int(minimum), n_generated=len(filtered), n_kept=kept,
        n_rejected=len(filtered) - kept, rejected_share=(len(filtered) - kept) / len(filtered),
        paper_generated=paper("C01"), paper_rejected=paper("C03")["count"],
        paper_rejected_share=paper("C03")["percent"] / 100, label_max=max(r["rmse"] for r in filtered),
        n_by_minimum=int(sum(r["kept_by_minimum"] for r in filtered)),
        pca_explained=float(pca["explained_pre"]), pca_retention=float(pca["retention"]))
