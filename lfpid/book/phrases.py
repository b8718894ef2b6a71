"""The words a chapter's prose takes from its measurements: each phrase is computed here, from the
rows the method measured, so that a sentence changes when its numbers do, and is tested."""
from __future__ import annotations

import itertools

import numpy as np

from ..released import FORCE_STEP, METRIC_STEP, Factor


def joints_phrase(joints: list[int]) -> str:
    """"joint 3", "joints 2, 5" or "no joint"."""
    return f"joint{'s' if len(joints) > 1 else ''} {', '.join(map(str, joints))}" if joints else "no joint"


def force_effect(rows: list[Factor], efforts) -> str:
    """What the released code's fixed force does on one platform's `decomposition` rows, given the
    URDF's joint `efforts`: the efforts it replaces, and whether the MAE moved."""
    k = next(i for i, row in enumerate(rows) if row.step == FORCE_STEP)
    before, after = rows[k - 1].mae_deg, rows[k].mae_deg
    listed = ", ".join(f"{e:g}" for e in sorted(set(np.asarray(efforts, float))))
    moved = "changes nothing" if after == before else f"moves the MAE from {before:.2f}° to {after:.2f}°"
    return f"the URDF efforts {listed} (N m, N) replaced by {FORCE_STEP.split()[-1]} {moved}"


def idle_factors(rows: list[Factor], robot) -> str:
    """The factors of a `decomposition` that leave the MAE unchanged on `robot`, each with the
    reason the robot gives for it (or "no measured effect"), or "none"."""
    force = float(FORCE_STEP.split()[-1])
    reasons = {METRIC_STEP: "no prismatic joint" if robot.revolute.all() else None,
               FORCE_STEP: f"its URDF effort is {force:g} on every joint" if (robot.effort == force).all() else None}
    same = [b.step for a, b in itertools.pairwise(rows) if a.mae_deg == b.mae_deg]
    return "; ".join(f'"{step}" ({reasons.get(step) or "no measured effect"})' for step in same) or "none"


def spot_phrase(main_steps: int, spot_steps: int, paper_steps: int) -> str:
    """What chapter 06's spot check is, from the profile's budgets: a run per platform at
    `spot_steps` (named the paper's when it is `paper_steps`), or none."""
    if not spot_steps:
        return (f"The main runs are at the paper's budget of {paper_steps:,} steps already, so no further run is made"
                if main_steps >= paper_steps else "The profile runs no spot check")
    which = "the paper's budget" if spot_steps == paper_steps else f"the paper's is {paper_steps:,}"
    return (f"One more run per platform, with the same seed and start, trains for {spot_steps:,} steps ({which}) "
            "and runs on the same test references")


def within_phrase(value: float, paper: float, tolerance: float, unit: str = "pp") -> str:
    """Where a measured `value` lands against the paper's by a ledger tolerance: "within (or
    outside) the ledger's +-5 pp of the paper's"."""
    side = "within" if abs(value - paper) <= tolerance else "outside"
    return f"{side} the ledger's +-{tolerance:g} {unit} of the paper's"
