"""Figures of the book. Each function returns a matplotlib Figure and draws only what it is given."""
from __future__ import annotations

from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np

from ..figstyle import styled
from ..schedule import GainSurface, MembershipCurves

if TYPE_CHECKING:
    import pandas as pd

    from ..labels import ConvergenceBand
    from ..released import Factor

INPUT_LABELS = (r"$s_e e / e_{ref}$", r"$s_{\dot e} \dot e / \dot e_{ref}$", r"$s_I \int e / I_{ref}$")
MF_LABELS = ("N", "Z", "P")


@styled
def memberships(curves: MembershipCurves) -> plt.Figure:
    """The shared Gaussian partitions of the three fuzzy inputs (`schedule.membership_curves`)."""
    fig, axes = plt.subplots(1, 3, figsize=(10, 2.6), sharey=True)
    for d, ax in enumerate(axes):
        for m in range(curves.mu.shape[2]):
            ax.plot(curves.x, curves.mu[d, :, m], label=MF_LABELS[m])
        ax.set_xlabel(INPUT_LABELS[d])
    axes[0].set_ylabel("membership")
    axes[0].legend(frameon=False)
    fig.tight_layout()
    return fig


@styled
def gain_surface(surface: GainSurface) -> plt.Figure:
    """K(e, de) / Kbar - 1 for Kp, Ki, Kd of one joint (`schedule.gain_surface`)."""
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.2), sharey=True)
    for k, (ax, name) in enumerate(zip(axes, ("K_p", "K_i", "K_d"))):
        im = ax.contourf(surface.e, surface.de, surface.relative[k], levels=21, cmap="RdBu_r", vmin=-0.5, vmax=0.5)
        ax.set_title(rf"${name}/\bar {name[0]}_{{{name[2]}}} - 1$")
        ax.set_xlabel(INPUT_LABELS[0])
    axes[0].set_ylabel(INPUT_LABELS[1])
    fig.colorbar(im, ax=axes, shrink=0.9)
    return fig


@styled
def tracking_errors(traces: dict[str, dict], unit: str = "deg") -> plt.Figure:
    """Per robot (rows), the revolute-joint error norm ||e(t)|| over time for each controller."""
    robots = list(traces)
    fig, axes = plt.subplots(len(robots), 1, figsize=(9, 2.3 * len(robots)), squeeze=False)
    for ax, name in zip(axes[:, 0], robots):
        for label, tr in traces[name].items():
            e = np.degrees(tr.error[:, tr.revolute])
            ax.plot(tr.t, np.linalg.norm(e, axis=1), label=label, lw=1)
        ax.set_ylabel(rf"$\|e\|$ ({unit})")
        ax.set_title(name, loc="left", fontsize=10)
        ax.set_yscale("log")
    axes[-1, 0].set_xlabel("time (s)")
    axes[0, 0].legend(frameon=False, ncol=3)
    fig.tight_layout()
    return fig


FACTOR_LABELS = {"mass": r"$\alpha_{mass}$", "length": r"$\alpha_{length}$", "inertia": r"$\alpha_{inertia}$",
                 "friction": r"$\mu_{friction}$ (N m)", "damping": r"$\beta_{damping}$ (N m s/rad)"}


@styled
def factor_histograms(groups: dict[str, list[dict]], bins: int = 12) -> plt.Figure:
    """Histograms of the five perturbation factors, one series per group (e.g. pre / post filter)."""
    fig, axes = plt.subplots(1, len(FACTOR_LABELS), figsize=(13, 2.6))
    for ax, (key, label) in zip(axes, FACTOR_LABELS.items()):
        for name, recs in groups.items():
            vals = [r["factors"][key] for r in recs]
            ax.hist(vals, bins=bins, alpha=0.55, label=f"{name} (n={len(vals)})")
        ax.set_xlabel(label)
    axes[0].set_ylabel("variants")
    axes[0].legend(frameon=False, fontsize=8)
    fig.tight_layout()
    return fig


@styled
def per_robot_histogram(values: dict[str, list[float]], xlabel: str, bins: int = 15, log: bool = False) -> plt.Figure:
    """One histogram per robot of a per-variant quantity."""
    fig, ax = plt.subplots(figsize=(7, 3))
    allv = np.concatenate([np.asarray(v, float) for v in values.values()])
    edges = (np.geomspace(allv.min(), allv.max(), bins + 1) if log and allv.min() > 0
             else np.linspace(allv.min(), allv.max(), bins + 1))
    for name, v in values.items():
        ax.hist(v, bins=edges, alpha=0.6, label=name)
    if log:
        ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("variants")
    ax.legend(frameon=False)
    fig.tight_layout()
    return fig


@styled
def convergence(bands: dict[str, ConvergenceBand]) -> plt.Figure:
    """Best-so-far objective against evaluations, per robot: the median over its variants and the
    band `labels.convergence_band` gives."""
    fig, ax = plt.subplots(figsize=(7, 3.2))
    for name, b in bands.items():
        ax.plot(b.evaluations, b.median, label=name)
        ax.fill_between(b.evaluations, b.low, b.high, alpha=0.2)
    ax.set_yscale("log")
    ax.set_xlabel("objective evaluations")
    ax.set_ylabel("best RMSE so far (deg)")
    ax.legend(frameon=False)
    fig.tight_layout()
    return fig


@styled
def pca_projection(z: np.ndarray, robots: list[str], kept: np.ndarray) -> plt.Figure:
    """Variants on the first two principal components, by robot; rejected ones crossed."""
    fig, ax = plt.subplots(figsize=(6, 4))
    robots = np.asarray(robots)
    for name in dict.fromkeys(robots):
        sel = robots == name
        ax.scatter(z[sel & kept, 0], z[sel & kept, 1], s=18, label=name)
        if np.any(sel & ~kept):
            ax.scatter(z[sel & ~kept, 0], z[sel & ~kept, 1], s=30, marker="x", color="k")
    ax.set_xlabel("PC 1")
    ax.set_ylabel("PC 2")
    ax.legend(frameon=False)
    fig.tight_layout()
    return fig


@styled
def training_curves(histories: dict[str, dict]) -> plt.Figure:
    """Train and validation loss per epoch for each model; the restored best epoch marked."""
    fig, ax = plt.subplots(figsize=(7, 3.2))
    for k, (name, h) in enumerate(histories.items()):
        c = f"C{k}"
        ax.plot(h["train_loss"], color=c, lw=1, label=f"{name}: train")
        ax.plot(h["val_loss"], color=c, lw=1, ls="--", label=f"{name}: validation")
        ax.axvline(h["best_epoch"], color=c, lw=0.8, ls=":")
    ax.set_yscale("log")
    ax.set_xlabel("epoch")
    ax.set_ylabel("weighted MSE (normalised)")
    ax.legend(frameon=False, fontsize=8)
    fig.tight_layout()
    return fig


@styled
def prediction_vs_label(pred: np.ndarray, label: np.ndarray, groups: list[str]) -> plt.Figure:
    """Normalised predicted against labelled parameters (one point per value), by group."""
    fig, ax = plt.subplots(figsize=(4.2, 4))
    groups = np.asarray(groups)
    for name in dict.fromkeys(groups):
        sel = groups == name
        ax.scatter(label[sel], pred[sel], s=3, alpha=0.4, label=name)
    ax.plot([0, 1], [0, 1], color="k", lw=0.8)
    ax.set_xlabel("label (normalised)")
    ax.set_ylabel("prediction (normalised)")
    ax.legend(frameon=False, markerscale=4)
    fig.tight_layout()
    return fig


#: The eight panels of the PPO dashboard (Fig 5): (title, progress.csv column).
DASHBOARD = (("(a) episode reward", "rollout/ep_rew_mean"), ("(b) value loss", "train/value_loss"),
             ("(c) policy loss", "train/policy_gradient_loss"), ("(d) entropy", "train/entropy_loss"),
             ("(e) explained variance", "train/explained_variance"), ("(f) clip fraction", "train/clip_fraction"),
             ("(g) learning rate", "train/learning_rate"), ("(h) gradient norm (before clipping)", "train/grad_norm"))


@styled
def ppo_dashboard(logs: dict[str, pd.DataFrame]) -> plt.Figure:
    """Fig 5's eight panels from SB3 progress logs (one DataFrame per run), against timesteps.
    SB3 logs the entropy *loss*, minus the policy's entropy; panel (d) shows the entropy itself."""
    fig, axes = plt.subplots(2, 4, figsize=(13, 5.4))
    for ax, (title, col) in zip(axes.ravel(), DASHBOARD):
        for name, df in logs.items():
            d = df[["time/total_timesteps", col]].dropna()
            y = -d[col] if col == "train/entropy_loss" else d[col]
            ax.plot(d["time/total_timesteps"], y, marker=".", lw=1, label=name)
        if col == "train/value_loss":
            ax.set_yscale("log")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("timesteps", fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0, 0].legend(frameon=False, fontsize=8)
    fig.tight_layout()
    return fig


@styled
def adaptation_panels(before: np.ndarray, after: np.ndarray, per_joint: list[dict], dt: float,
                      labels: tuple[str, str] = ("Meta-LF-PID", "Meta-LF-PID+RL")) -> plt.Figure:
    """The four-panel tracking figure: (a) error norm over one episode, (b) error histograms,
    (c) per-joint MAE bars with the improvement (right axis), (d) error CDF.
    `before`, `after`: errors (episodes, T, n) in degrees on the same test references; `per_joint`:
    the same joints' rows of Table 4 (`evaluation.per_joint_rows`: name, the MAE under each of
    `labels`, "improvement (%)")."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 7))
    t = np.arange(before.shape[1]) * dt
    for k, (e, lab) in enumerate(zip((before, after), labels)):
        norm = np.linalg.norm(e, axis=2)
        axes[0, 0].plot(t, norm[0], lw=0.8, label=lab, color=f"C{k}")
        axes[0, 1].hist(np.abs(e).ravel(), bins=60, alpha=0.5, density=True, label=lab, color=f"C{k}")
        x = np.sort(np.abs(e).ravel())
        axes[1, 1].plot(x, np.linspace(0, 1, x.size), label=lab, color=f"C{k}")
    axes[0, 0].set(xlabel="time (s)", ylabel=r"$\|e(t)\|$ (deg)", title="(a) error, first test episode")
    axes[0, 1].set(xlabel="|e| (deg)", ylabel="density", title="(b) error distribution", yscale="log")
    x = np.arange(len(per_joint))
    ax = axes[1, 0]
    ax.bar(x - 0.2, [row[labels[0]] for row in per_joint], 0.4, label=labels[0])
    ax.bar(x + 0.2, [row[labels[1]] for row in per_joint], 0.4, label=labels[1])
    ax.set(xticks=x, ylabel="MAE (deg)", title="(c) per-joint MAE and improvement")
    ax.set_xticklabels([row["name"] for row in per_joint], rotation=60, fontsize=7)
    ax2 = ax.twinx()
    ax2.plot(x, [row["improvement (%)"] for row in per_joint], color="k", marker="o", lw=1)
    ax2.axhline(0, color="k", lw=0.5, ls=":")
    ax2.set_ylabel("improvement (%)")
    axes[1, 1].set(xlabel="|e| (deg)", ylabel="share of samples", title="(d) error CDF", xscale="log")
    for a in (axes[0, 0], axes[0, 1], axes[1, 1]):
        a.legend(frameon=False, fontsize=8)
    ax.legend(frameon=False, fontsize=8, loc="upper left")
    fig.tight_layout()
    return fig


@styled
def ceiling(baseline: dict[str, np.ndarray], gain: dict[str, np.ndarray],
            x_label: str = "Meta-LF-PID per-joint MAE (deg)") -> plt.Figure:
    """The optimisation-ceiling view: per platform, each point's `baseline` (the axis `x_label`:
    a joint's Meta-LF-PID MAE, or a robot's CV of them) against the RL improvement (%)."""
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    for name in baseline:
        ax.scatter(baseline[name], gain[name], s=22, label=name)
    ax.axhline(0, color="k", lw=0.5, ls=":")
    ax.set_xlabel(x_label)
    ax.set_ylabel("RL improvement (%)")
    ax.legend(frameon=False)
    fig.tight_layout()
    return fig


@styled
def robustness_panels(rep: pd.DataFrame, per_seed: pd.DataFrame, average: pd.Series, rep_seed: int) -> plt.Figure:
    """Fig 4: (a) MAE by scenario, Meta vs Meta+RL, representative seed; (b) improvement by scenario
    there; (c) distribution over seeds of the average improvement, representative seed marked;
    (d) per-scenario improvement over all seeds. `rep`: rows scenarios, columns "Meta-LF-PID",
    "Meta-LF-PID+RL", "improvement (%)"; `per_seed`: rows seeds, columns scenarios, improvement (%);
    `average`: each seed's average improvement (NaN for a failed seed, counted in (c)'s title)."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 7))
    x = np.arange(len(rep))
    ax = axes[0, 0]
    ax.bar(x - 0.2, rep["Meta-LF-PID"], 0.4, label="Meta-LF-PID")
    ax.bar(x + 0.2, rep["Meta-LF-PID+RL"], 0.4, label="Meta-LF-PID+RL")
    ax.set(xticks=x, ylabel="MAE (deg)", title=f"(a) MAE by scenario, seed {rep_seed}")
    ax.set_xticklabels(rep.index, rotation=20, fontsize=8)
    ax.legend(frameon=False, fontsize=8)
    ax = axes[0, 1]
    ax.bar(x, rep["improvement (%)"], color=["C2" if v > 0 else "C3" for v in rep["improvement (%)"]])
    ax.axhline(0, color="k", lw=0.5)
    ax.set(xticks=x, ylabel="improvement (%)", title=f"(b) RL improvement, seed {rep_seed}")
    ax.set_xticklabels(rep.index, rotation=20, fontsize=8)
    ax = axes[1, 0]
    shown = average.dropna()
    ax.hist(shown, bins=min(20, max(5, len(shown) // 2)), color="C0", alpha=0.7)
    ax.axvline(average.loc[rep_seed], color="k", ls="--", label=f"representative seed {rep_seed}")
    ax.axvline(0, color="k", lw=0.5)
    failed = f", {len(average) - len(shown)} failed (not shown)" if len(shown) < len(average) else ""
    ax.set(xlabel="average improvement over scenarios (%)", ylabel="seeds", title=f"(c) all seeds{failed}")
    ax.legend(frameon=False, fontsize=8)
    ax = axes[1, 1]
    ax.boxplot([per_seed[c].dropna() for c in per_seed.columns], showfliers=True)
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xticks(np.arange(1, per_seed.shape[1] + 1))
    ax.set_xticklabels(per_seed.columns, rotation=20, fontsize=8)
    ax.set(ylabel="improvement (%)", title="(d) per scenario, all seeds")
    fig.tight_layout()
    return fig


@styled
def decomposition(rows: dict[str, list[Factor]], paper: dict[str, float] | None = None) -> plt.Figure:
    """The gap from the book's setting to the released one (`lfpid.released.decomposition`): per
    platform (panels), the MAE (deg, log scale) after each factor, in the row's own metric (book:
    blue, released: orange). A run the book's divergence test stopped (NaN) is marked x on the axis;
    `paper` (platform -> deg) draws the paper's value as a dashed line."""
    fig, axes = plt.subplots(1, len(rows), figsize=(5.2 * len(rows), 3.9), squeeze=False)
    for ax, (name, steps) in zip(axes[0], rows.items()):
        x = np.arange(len(steps))
        mae = np.array([r.mae_deg for r in steps], float)
        colours = ["C1" if r.metric == "released" else "C0" for r in steps]
        ax.bar(x, np.where(np.isfinite(mae), mae, np.nan), color=colours)
        floor = np.nanmin(mae) / 3 if np.isfinite(mae).any() else 0.1
        stopped = ~np.isfinite(mae)
        ax.plot(x[stopped], np.full(stopped.sum(), floor * 1.2), "kx", ms=9, label="stopped by the book's test")
        if paper and name in paper:
            ax.axhline(paper[name], color="k", ls="--", lw=1, label=f"paper: {paper[name]:.2f} deg")
        ax.set_yscale("log")
        ax.set_ylim(floor, 3 * max(np.nanmax(mae), paper.get(name, 0) if paper else 0))   # room for the legend
        ax.set(xticks=x, ylabel="MAE (deg)", title=name)
        ax.set_xticklabels([r.step for r in steps], rotation=35, ha="right", fontsize=8)
        ax.legend(frameon=False, fontsize=8, loc="best")
    fig.tight_layout()
    return fig


@styled
def rl_settings(rows: list[dict]) -> plt.Figure:
    """The RL improvement (%) per platform (panels) in the paper, the book setting and the released
    setting, one bar per (setting, adapted subset) of `lfpid.released.rl_comparison`."""
    platforms = list(dict.fromkeys(r["platform"] for r in rows))
    fig, axes = plt.subplots(1, len(platforms), figsize=(4.6 * len(platforms), 3.4), squeeze=False, sharey=True)
    colours = {"paper": "0.55", "book": "C0", "released": "C1"}
    for ax, p in zip(axes[0], platforms):
        mine = [r for r in rows if r["platform"] == p]
        ax.bar(range(len(mine)), [r["improvement (%)"] for r in mine], color=[colours[r["setting"]] for r in mine])
        ax.set_xticks(range(len(mine)), [f"{r['setting']}\n{r['adapted']}" for r in mine])
        ax.axhline(0, color="k", lw=0.8)
        ax.set_title(p)
    axes[0][0].set_ylabel("RL improvement of the MAE (%)")
    fig.tight_layout()
    return fig
