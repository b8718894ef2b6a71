"""Chapter 08: what the ablations found, beside the paper's App E.3 and Table D.1."""
from __future__ import annotations

from dataclasses import dataclass

from ...meta import ABLATIONS
from ..claimrules import CONVERGE_REL, PLATEAU
from ..claims import paper


@dataclass(frozen=True)
class AblationFindings:
    """Chapter 08's findings: the validation NMAE over the varying label columns of the full model
    and of the [K, s]-only one beside the paper's (App E.3, Table 5), which way their order runs
    against the paper's, Table D.1's best subset and diverged runs, and the from-scratch rule's
    constants (`claimrules.CONVERGE_REL`, `claimrules.PLATEAU`) its prose names."""

    varying_cols: int
    full_nmae: float
    ks_nmae: float
    paper_full: float
    paper_ks: float
    paper_lowrank: float
    ks_vs_full: str
    ks_direction: str
    best_subset: str
    diverged_total: int
    runs_total: int
    converge_rel: float = CONVERGE_REL
    plateau: float = PLATEAU


def ablation_findings(nmae: dict[str, float], varying: int, subsets) -> AblationFindings:
    """Chapter 08's `AblationFindings`. nmae: validation NMAE (%) over the varying columns per
    `meta.ABLATIONS` entry; subsets: `ppo.subset_ablation`'s table (subset, improvement (%),
    diverged runs, runs)."""
    full, ks = nmae[ABLATIONS[0]], nmae[ABLATIONS[2]]
    paper_full, paper_ks = paper("C15")["augmented"], paper("C17")["K_s_only"]
    beats = ks < full
    direction = "the reverse of the paper's order" if beats != (paper_ks < paper_full) else "the paper's order"
    best = subsets.loc[subsets["improvement (%)"].idxmax(), "subset"]
    return AblationFindings(
        varying_cols=int(varying), full_nmae=float(full), ks_nmae=float(ks), paper_full=paper_full, paper_ks=paper_ks,
        paper_lowrank=paper("C17")["low_rank"], ks_vs_full="below" if beats else "not below", ks_direction=direction,
        best_subset=str(best), diverged_total=int(subsets["diverged runs"].sum()), runs_total=int(subsets["runs"].sum()))
