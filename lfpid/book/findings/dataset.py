"""Chapters 03 and 04: what labelling and the controllability filter found."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..claims import paper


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
