"""Figures of chapter 11, transfer beyond the three platforms: ratios to DE across robots, and the
search's progress from each start. Each function draws only what it is given (`lfpid.transfer`
and `lfpid.worth` compute)."""
from __future__ import annotations

from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np

from ..figstyle import styled

if TYPE_CHECKING:
    import pandas as pd

    from ..worth import Band


@styled
def ratio_ecdf(ratios: dict[str, np.ndarray], goal: float) -> plt.Figure:
    """The distribution of each controller's MAE over DE's across robots, as an empirical CDF on a
    log axis; a robot where the controller failed (ratio inf) keeps the curve below 1."""
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    finite = np.concatenate([r[np.isfinite(r)] for r in ratios.values()] or [np.ones(1)])
    hi = 1.5 * max(finite.max(), goal)
    for name, r in ratios.items():
        r = np.sort(r[~np.isnan(r)])
        if r.size == 0:
            continue
        x = np.minimum(r, hi)
        y = np.arange(1, r.size + 1) / r.size
        ax.step(np.concatenate([[min(finite.min(), 1) / 1.5], x]), np.concatenate([[0], np.where(np.isinf(r), np.nan, y)]),
                where="post", label=name)
    ax.axvline(goal, color="k", ls="--", lw=0.8, label=f"{goal:g} x DE")
    ax.set_xscale("log")
    ax.set(xlabel="MAE / DE's MAE on the robot", ylabel="share of robots at or below", ylim=(0, 1.02))
    ax.legend(frameon=False, fontsize=8)
    fig.tight_layout()
    return fig


@styled
def ratio_by_feature(df: pd.DataFrame, controllers: list[str]) -> plt.Figure:
    """Each controller's MAE over DE's per robot against the DOF count and against the largest joint
    friction (two panels, log y); a failed run is drawn at the top edge as a cross."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharey=True)
    ratios = np.concatenate([df[f"{c} /DE"].to_numpy(float) for c in controllers])
    finite = ratios[np.isfinite(ratios)]
    top = 2 * finite.max() if finite.size else 10.0
    panels = [("DOF", "DOF count", False), ("friction max", "largest joint friction (N m)", True)]
    for ax, (col, label, log) in zip(axes, panels):
        x = df[col].to_numpy(float)
        if log:
            x = np.maximum(x, 1e-3)
        for k, c in enumerate(controllers):
            y = df[f"{c} /DE"].to_numpy(float)
            jitter = 1 + 0.04 * (k - len(controllers) / 2) if log else 0.12 * (k - len(controllers) / 2)
            xs = x * jitter if log else x + jitter
            ok = np.isfinite(y)
            ax.scatter(xs[ok], y[ok], s=18, color=f"C{k}", label=c)
            ax.scatter(xs[np.isinf(y)], np.full(int(np.isinf(y).sum()), top), marker="x", s=30, color=f"C{k}")
        ax.set_xscale("log" if log else "linear")
        ax.set_yscale("log")
        ax.axhline(1, color="k", lw=0.8)
        ax.set_xlabel(label + (" (0 drawn at 1e-3)" if log else ""))
    axes[0].set_ylabel("MAE / DE's MAE")
    axes[0].legend(frameon=False, fontsize=8)
    fig.tight_layout()
    return fig


@styled
def budget_curves(bands: dict[str, Band], evaluations, zero_shot: Band | None = None,
                  goal: float | None = 1.2, ylabel: str = "best score / DE's final score") -> plt.Figure:
    """What a warm start is worth: per start (one line each), the median over robots of a ratio
    (the best score so far over DE's final one, say) against the search's evaluations, with the
    interquartile band, on a log y axis. `bands`: start -> `worth.quartile_band` of its ratios
    (robots, checkpoints); `evaluations`: the checkpoints; `zero_shot`: the prediction's band,
    drawn at 0 evaluations (median, interquartile bar); `goal`: a dashed horizontal line."""
    fig, ax = plt.subplots(figsize=(7, 3.6))
    x = np.asarray(evaluations, float)
    for k, (name, b) in enumerate(bands.items()):
        ax.plot(x, b.median, color=f"C{k}", label=name)
        ax.fill_between(x, b.low, b.high, color=f"C{k}", alpha=0.2)
    if zero_shot is not None:
        ax.vlines(0, zero_shot.low, zero_shot.high, color="k", lw=1.5)
        ax.scatter([0], [zero_shot.median], color="k", marker="D", s=30, zorder=3, label="zero-shot")
    if goal is not None:
        ax.axhline(goal, color="k", ls="--", lw=0.8, label=f"{goal:g} x DE")
    ax.set_yscale("log")
    ax.set_xlabel("search evaluations")
    ax.set_ylabel(ylabel)
    ax.legend(frameon=False, fontsize=8)
    fig.tight_layout()
    return fig
