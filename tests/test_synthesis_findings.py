"""lfpid.book.findings.synthesis: chapter 02's tables, findings and summary follow the variants."""
from lfpid.book.chapter import glue_names
from lfpid.book.claims import paper
from lfpid.book.findings.synthesis import check_counts, check_values, synthesis_findings, synthesis_summary
from lfpid.synthesis import CHECKS, natural_frequency_bound


def _entry(name, k, failing=(), nf=1.0, drift=1e-4):
    checks = {c: {"passed": c not in failing, "value": 0.5} for c in CHECKS}
    checks["energy_drift"]["value"] = drift
    return {"id": f"{name}-{k}", "checks": checks, "natural_frequency_ratio": nf, "m_total_ratio": 1.0}


VARIANTS = {"franka": [_entry("franka", "base"), _entry("franka", 1, ("velocity_limits",), nf=0.95, drift=3e-3)],
            "kuka": [_entry("kuka", "base"), _entry("kuka", 1, ("energy_drift",), nf=1.07)]}
DRIFT = ({"passed": True, "value": 1e-5}, {"passed": False, "value": 0.04})


def test_check_counts_count_each_check_per_robot_and_in_total():
    counts = check_counts(VARIANTS)
    assert list(counts.index) == ["franka", "kuka", "total"]
    assert counts.loc["franka", "velocity_limits"] == 1 and counts.loc["kuka", "energy_drift"] == 1
    assert counts.loc["total", "generated"] == 4 and counts.loc["total", "mass_matrix_pd"] == 4


def test_check_values_keep_one_row_per_robot_in_order():
    values = check_values(VARIANTS)
    assert list(values["id"]) == ["franka-base", "franka-1", "kuka-base", "kuka-1"]
    assert values["energy drift"].max() == 3e-3


def test_synthesis_findings_follow_the_variants_and_the_drift_experiment():
    f = synthesis_findings(VARIANTS, check_values(VARIANTS), DRIFT)
    assert (f.n_generated, f.n_variants, f.n_base) == (4, 2, 2)
    assert f.n_all_checks == 2                               # each robot's variant fails one check
    assert f.n_paper_checks == 3                             # the velocity check is not the paper's
    assert (f.nf_min, f.nf_max) == (0.95, 1.07) and (f.nf_bound_lo, f.nf_bound_hi) == natural_frequency_bound()
    assert f.velocity_failing.startswith("franka (1 of 2)")
    assert f.drift_verdict == "rejects" and f.drift_change_dynamics == 0.04 and f.drift_urdf_max == 3e-3
    assert f.paper_generated == paper("C01") and f.paper_franka == paper("C04")["franka"]
    assert glue_names(f)["n-paper-checks"] == 3
    kept = (DRIFT[0], {"passed": True, "value": 0.0})
    assert synthesis_findings(VARIANTS, check_values(VARIANTS), kept).drift_verdict == "passes"


def test_synthesis_summary_carries_what_the_ledger_reads():
    values = check_values(VARIANTS)
    s = synthesis_summary(VARIANTS, check_counts(VARIANTS), values, synthesis_findings(VARIANTS, values, DRIFT))
    assert s["generated"] == 4 and s["passed_paper_checks"] == 3 and s["passed_all_checks"] == 2
    assert s["passed"] == {"mass_matrix_pd": 4, "velocity_limits": 3, "energy_drift": 3, "inertia_physical": 4}
    assert s["natural_frequency_ratio"] == [0.95, 1.07] and s["generated_per_robot"] == {"franka": 2, "kuka": 2}
