"""Figures of a joint loop's response, for `lfpid evaluate --plot`: what a run did per joint, and
each joint's step. They draw what `simulation.rollout` and `response.step_responses` measured."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .figstyle import styled


def _unit(revolute: bool) -> tuple[float, str, str]:
    """Display factor and units of a joint's position and torque: deg and N m, or mm and N."""
    return (180 / np.pi, "deg", "N m") if revolute else (1000.0, "mm", "N")


@styled
def tracking(trace, joints: list[str], effort: np.ndarray) -> plt.Figure:
    """Per joint (rows): q against q_ref, the error, and the torque against its effort limit."""
    n = len(joints)
    fig, axes = plt.subplots(n, 3, figsize=(10, 1.7 * n + 0.6), squeeze=False, sharex=True)
    for i, name in enumerate(joints):
        k, pos, torque = _unit(bool(trace.revolute[i]))
        ax_q, ax_e, ax_u = axes[i]
        ax_q.plot(trace.t, k * trace.q_ref[:, i], color="k", lw=0.8, ls="--", label=r"$q_{ref}$")
        ax_q.plot(trace.t, k * trace.q[:, i], lw=1, label="q")
        ax_q.set_ylabel(f"{name}\n({pos})", fontsize=8)
        ax_e.plot(trace.t, k * trace.error[:, i], lw=1, color="C1")
        ax_e.set_ylabel(f"error ({pos})", fontsize=8)
        ax_u.plot(trace.t, trace.tau[:, i], lw=1, color="C2")
        for sign in (-1, 1):
            ax_u.axhline(sign * effort[i], color="C3", lw=0.8, ls=":")
        ax_u.set_ylabel(f"torque ({torque})", fontsize=8)
    axes[0, 0].legend(frameon=False, fontsize=8, ncol=2, loc="lower left", bbox_to_anchor=(0.0, 1.0))
    axes[0, 2].set_title("dotted: effort limit", fontsize=8, loc="right")
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.tight_layout()
    return fig


@styled
def steps(traces: list, infos: list) -> plt.Figure:
    """Each joint's step (its own run, `response.step_responses`), as the share of the step covered,
    with the 2 % settling band; the legend gives rise time, overshoot and settling time."""
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for k, (trace, info) in enumerate(zip(traces, infos)):
        i = next(j for j, v in enumerate(trace.q_ref[-1] - trace.q_ref[0]) if v != 0)     # the joint stepped
        y0 = trace.q_ref[0, i]
        covered = (trace.q[:, i] - y0) / info.step
        rise = "-" if info.rise_time is None else f"{1000 * info.rise_time:.0f} ms"
        ax.plot(trace.t, covered, lw=1, color=f"C{k % 8}",
                label=f"{info.joint}: rise {rise}, overshoot {info.overshoot_pct:.0f} %, settles {info.settling_time:.2f} s")
    for level in (0.98, 1.02):
        ax.axhline(level, color="k", lw=0.6, ls=":")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("share of the step")
    ax.legend(frameon=False, fontsize=7, loc="lower right")
    fig.tight_layout()
    return fig
