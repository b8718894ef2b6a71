"""Chapter 02: what the synthesis of Algorithm 1 produced and what its validity checks found."""
from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

from ... import references, synthesis
from ...synthesis import CHECKS, PAPER_CHECKS, check_failures, natural_frequency_bound
from ..claims import paper, paper_claims
from ..consistency import TABLE_A3_PER_ROBOT, frequency_spread


def check_counts(variants: dict[str, list[dict]]) -> pd.DataFrame:
    """Per robot of `variants` (name -> entries of `synthesis.synthesize`) and in total: the robots
    generated and how many pass each check of `synthesis.CHECKS`."""
    counts = pd.DataFrame({name: {"generated": len(vs), **{c: sum(v["checks"][c]["passed"] for v in vs) for c in CHECKS}}
                           for name, vs in variants.items()}).T
    counts.loc["total"] = counts.sum()
    return counts


def check_values(variants: dict[str, list[dict]]) -> pd.DataFrame:
    """One row per generated robot: the value behind each check and the two spreads of App B."""
    return pd.DataFrame([{
        "robot": name, "id": v["id"],
        "min eig M(q)": v["checks"]["mass_matrix_pd"]["value"],
        "velocity-limit ratio": v["checks"]["velocity_limits"]["value"],
        "energy drift": v["checks"]["energy_drift"]["value"],
        "natural-frequency ratio": v["natural_frequency_ratio"],
        "total-mass ratio": v["m_total_ratio"]} for name, vs in variants.items() for v in vs])


@dataclass(frozen=True)
class SynthesisFindings:
    """Chapter 02's findings.

    :param pd_configs: configurations the mass-matrix check samples; pd_eps its eigenvalue floor
    :param drift_steps: steps of the energy-drift check; drift_limit its relative limit
    :param a_max: the references' largest amplitude (rad); f_max their highest frequency (Hz)
    :param velocity_failing: the robots with a variant failing the velocity-limit check, or "none"
    :param drift_change_dynamics: Franka's energy drift after `changeDynamics` scaled its masses;
        drift_before the same before; drift_urdf_max the worst rewritten variant's
    :param drift_verdict: whether the drift check "passes" or "rejects" the changed robot
    :param nf_min: the variants' smallest natural-frequency ratio to their base; nf_max the largest;
        nf_bound_lo / nf_bound_hi the bound Algorithm 1's ranges allow; nf_paper_lo / nf_paper_hi
        the paper's printed range (C12); nf_verdict whether the printed range lies in the bound
    :param n_generated: robots generated (variants and base robots); n_variants, n_base those two
    :param n_all_checks: robots passing every check; n_paper_checks those passing the paper's two
    :param paper_generated: the paper's count of robots (C01); paper_franka / paper_kuka its variants
        per robot in Sec 4.2.2 (C04), paper_per_robot Table A.3's
    """

    pd_configs: int
    pd_eps: float
    drift_steps: int
    drift_limit: float
    a_max: float
    f_max: float
    velocity_failing: str
    drift_change_dynamics: float
    drift_before: float
    drift_urdf_max: float
    drift_verdict: str
    nf_min: float
    nf_max: float
    nf_bound_lo: float
    nf_bound_hi: float
    nf_paper_lo: float
    nf_paper_hi: float
    nf_verdict: str
    n_generated: int
    n_variants: int
    n_base: int
    n_all_checks: int
    n_paper_checks: int
    paper_generated: int
    paper_franka: int
    paper_kuka: int
    paper_per_robot: int


def synthesis_findings(variants: dict[str, list[dict]], values: pd.DataFrame, drift: tuple[dict, dict]) -> SynthesisFindings:
    """Chapter 02's `SynthesisFindings`. variants: name -> entries of `synthesis.synthesize`;
    values: their `check_values`; drift: `synthesis.stale_dynamics_drift`'s checks (before, after
    `changeDynamics`)."""
    entries = [v for vs in variants.values() for v in vs]
    nf = values["natural-frequency ratio"]
    bound, printed = natural_frequency_bound(), paper("C12")["range"]
    inside = frequency_spread(paper_claims()).consistent
    return SynthesisFindings(
        pd_configs=synthesis.PD_CONFIGS, pd_eps=synthesis.PD_EPS, drift_steps=synthesis.DRIFT_STEPS,
        drift_limit=synthesis.DRIFT_LIMIT, a_max=references.AMPLITUDE[1], f_max=references.FREQUENCY[1],
        velocity_failing=check_failures(variants, "velocity_limits"),
        drift_change_dynamics=drift[1]["value"], drift_before=drift[0]["value"],
        drift_urdf_max=float(values["energy drift"].max()), drift_verdict="passes" if drift[1]["passed"] else "rejects",
        nf_min=float(nf.min()), nf_max=float(nf.max()), nf_bound_lo=bound[0], nf_bound_hi=bound[1],
        nf_paper_lo=printed[0], nf_paper_hi=printed[1],
        nf_verdict="lies within that bound" if inside else "reaches outside that bound: it cannot come from those "
                   "ranges, and the claim is inconsistent with the paper's own Algorithm 1",
        n_generated=len(entries), n_variants=len(entries) - len(variants), n_base=len(variants),
        n_all_checks=int(sum(all(v["checks"][c]["passed"] for c in CHECKS) for v in entries)),
        n_paper_checks=int(sum(all(v["checks"][c]["passed"] for c in PAPER_CHECKS) for v in entries)),
        paper_generated=paper("C01"), paper_franka=paper("C04")["franka"], paper_kuka=paper("C04")["kuka"],
        paper_per_robot=TABLE_A3_PER_ROBOT)


def synthesis_summary(variants: dict[str, list[dict]], counts: pd.DataFrame, values: pd.DataFrame,
                      found: SynthesisFindings) -> dict:
    """Chapter 02's summary.json figures (chapter 10's C01, C12 and C14 read them), from the
    variants, their `check_counts` and `check_values`, and the chapter's findings."""
    return {
        "generated": found.n_generated, "generated_per_robot": {n: len(vs) for n, vs in variants.items()},
        "passed_all_checks": found.n_all_checks, "passed_paper_checks": found.n_paper_checks,
        "passed": {c: int(v) for c, v in counts.loc["total", list(CHECKS)].items()},
        "natural_frequency_ratio": [found.nf_min, found.nf_max],
        "natural_frequency_bound": [found.nf_bound_lo, found.nf_bound_hi],
        "energy_drift_max": found.drift_urdf_max, "energy_drift_change_dynamics": found.drift_change_dynamics,
        "min_eig_mass_matrix": float(values["min eig M(q)"].min()),
    }
