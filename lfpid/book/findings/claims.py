"""Chapter 10: what the claims ledger counts, and what the paper profile's projection found."""
from __future__ import annotations

from dataclasses import dataclass

from ..claimrules import RELEASED_RULES
from ..costs import GOAL_CORES, WALL_GOALS
from ..ledger import LedgerRow, measured_side_counts, verdict_counts


def slug(verdict: str) -> str:
    """A verdict class as a glue name's part: "below the paper's budget" -> "below-the-papers-budget"."""
    return verdict.replace(" ", "-").replace("'", "")


@dataclass(frozen=True)
class LedgerFindings:
    """Chapter 10's counts, each per verdict class (by `slug`).

    :param n: claims per verdict; ids their ids, joined ("none")
    :param side: the measured side of the claims the paper contradicts, per class
    :param n_claims: claims in the ledger
    :param released_ids: the claims judged again in the released setting, joined
    :param n_both: the claims judged in both settings; moved those whose measured verdict differs
        between them, joined ("none"), n_moved their count
    """

    n: dict
    ids: dict
    side: dict
    n_claims: int
    released_ids: str
    n_both: int
    moved: str
    n_moved: int


def ledger_findings(rows: list[LedgerRow]) -> LedgerFindings:
    """Chapter 10's `LedgerFindings` of the ledger `rows`."""
    both = [r for r in rows if r.released]
    moved = [r.id for r in both if r.released.earned != r.earned]
    counts = verdict_counts(rows)
    return LedgerFindings(
        n={slug(v): k for v, k in counts.items()},
        ids={slug(v): ", ".join(r.id for r in rows if r.verdict == v) or "none" for v in counts},
        side={slug(v): k for v, k in measured_side_counts(rows).items()}, n_claims=len(rows),
        released_ids=", ".join(RELEASED_RULES), n_both=len(both), moved=", ".join(moved) or "none", n_moved=len(moved))


def floor_verdict(floor_hours: float, cores: int) -> str:
    """Where the paper profile's projection at the loops' floor falls against the project's goal."""
    goal = WALL_GOALS["paper_hours_2_cores"]
    if cores != GOAL_CORES:
        return f"the project's goal of {goal:.0f} hours is for {GOAL_CORES} cores"
    if floor_hours <= goal:
        return f"within the project's goal of {goal:.0f} hours, which asks the simulating stages to run closer to it"
    return f"over the project's goal of {goal:.0f} hours, which no speed-up of the loops' own Python reaches"


@dataclass(frozen=True)
class ProjectionFindings:
    """Chapter 10's projection of the paper profile.

    :param projected_hours: hours on this machine's `cores`; projected_paper on the paper's `paper_cores`
    :param workers: the labelling workers the projection assumes
    :param floor_hours: hours on this machine at the loops' floor; floor_verdict against the goal
    """

    projected_hours: float
    cores: int
    projected_paper: float
    paper_cores: int
    workers: int
    floor_hours: float
    floor_verdict: str


def projection_findings(projected: dict[int, float], floor_hours: float, cores: int, paper_cores: int,
                        workers: int) -> ProjectionFindings:
    """Chapter 10's `ProjectionFindings`; projected: hours by cores (this machine's and the paper's among them)."""
    return ProjectionFindings(projected_hours=projected[cores], cores=cores, projected_paper=projected[paper_cores],
                              paper_cores=paper_cores, workers=workers, floor_hours=floor_hours,
                              floor_verdict=floor_verdict(floor_hours, cores))
