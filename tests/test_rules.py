"""Every verdict rule of the ledger: a value just inside its tolerance passes, one just outside fails."""
import math

import pytest

from lfpid.book import claimrules, rules
from lfpid.book.claimrules import RULES, judge
from lfpid.book.claims import paper, paper_claims
from lfpid.book.ledger import LedgerRow, verdict_counts
from lfpid.book.qualifiers import Budget, ByConstruction
from lfpid.book.rules import (BELOW_BUDGET, BY_CONSTRUCTION, INCONSISTENT, NOT_MEASURABLE, NOT_REPRODUCED, REPRODUCED,
                              AtMost, Equals, InsideCI, Interval, Spans, Values)

EPS = 1e-6
SCRATCH = {"scratch_stable": True, "scratch_test_mae": 1.0, "meta_rl_test_mae": 0.1, "scratch_start_mae": 5.0}
PPO = {"budget": {"PPO steps": 1_000_000}}
SMALL = {"budget": {"PPO steps": 1000}}


def v(cid, measured):
    return judge(cid, paper(cid), measured)


def test_values_absolute_in_the_claims_unit_with_no_relative_floor():
    rule = Values(abs_tol=2.0, unit="pp")
    assert rule.judge({"percent": 94.2}, {"percent": 94.2 + 2 - EPS}).verdict == REPRODUCED
    assert rule.judge({"percent": 94.2}, {"percent": 94.2 + 2 + EPS}).verdict == NOT_REPRODUCED
    assert "+-2 pp" in rule.tolerance


def test_values_relative_and_improvements_in_points():
    rule = Values(rel=0.25, pp_index=2, pp_tol=5.0)
    p = {"MAE": [8.0, 6.0, 25.0]}
    assert rule.judge(p, {"MAE": [10 - EPS, 7.5 - EPS, 30 - EPS]}).verdict == REPRODUCED
    assert rule.judge(p, {"MAE": [10 + EPS, 6.0, 25.0]}).verdict == NOT_REPRODUCED
    assert rule.judge(p, {"MAE": [8.0, 6.0, 30 + EPS]}).verdict == NOT_REPRODUCED
    assert rule.judge(p, {"budget": {"PPO steps": 5}}).verdict == NOT_MEASURABLE     # context is never compared


def test_at_most_interval_spans_equals():
    assert AtMost("ms", "ms").judge({"ms": 0.8}, {"ms": 0.8}).verdict == REPRODUCED
    assert AtMost("ms", "ms").judge({"ms": 0.8}, {"ms": 0.8 + EPS}).verdict == NOT_REPRODUCED
    assert AtMost("m", "min").judge({"m": [5, 8]}, {"m": 8 + EPS}).verdict == NOT_REPRODUCED
    iv = Interval("range", "franka", "deg")
    assert iv.judge({"range": [6.8, 8.2]}, {"franka": 6.8}).verdict == REPRODUCED
    assert iv.judge({"range": [6.8, 8.2]}, {"franka": 6.8 - EPS}).verdict == NOT_REPRODUCED
    sp = Spans("range", 0.05)
    assert sp.judge({"range": [0.8, 1.3]}, {"range": [0.85, 1.25]}).verdict == REPRODUCED
    assert sp.judge({"range": [0.8, 1.3]}, {"range": [0.85 + EPS, 1.25]}).verdict == NOT_REPRODUCED
    eq = Equals("x")
    assert eq.judge(True, True).verdict == REPRODUCED and eq.judge(True, False).verdict == NOT_REPRODUCED
    assert eq.judge(True, None).verdict == NOT_MEASURABLE


def test_inside_ci_is_an_equivalence_that_a_smaller_sample_cannot_pass_more_easily():
    rule = InsideCI(("mean", "std"), path="post", margin=0.10, min_n=10)
    paper = {"post": [1.0, 0.05]}
    tight = {"ci": {"mean": [0.9, 1.1], "std": [0.045, 0.055]}, "samples": 200}        # at the +-10 % edges
    assert rule.judge(paper, tight).verdict == REPRODUCED
    assert rule.judge({"post": [1.1 + EPS, 0.05]}, tight).verdict == NOT_REPRODUCED    # outside the interval
    wide = {"ci": {"mean": [0.9 - EPS, 1.1], "std": [0.045, 0.055]}, "samples": 200}   # just wider than the margin
    assert rule.judge(paper, wide).verdict == BELOW_BUDGET
    few = {"ci": {"mean": [0.5, 1.5], "std": [0.01, 0.2]}, "samples": 12}              # few samples: a wide interval
    assert rule.judge(paper, few).verdict == BELOW_BUDGET and "more samples would decide" in rule.judge(paper, few).note
    assert rule.judge(paper, {**tight, "samples": 9}).verdict == NOT_MEASURABLE        # below the minimum n
    assert rule.judge(paper, {**tight, "samples": 10}).verdict == REPRODUCED
    assert rule.judge({"post": [1.0, 0.056]}, {"ci": {"mean": [math.nan] * 2, "std": [0, 1]}}).verdict == NOT_MEASURABLE
    assert "+-10%" in rule.tolerance and "at least 10 samples" in rule.tolerance


def test_nothing_is_decided_before_the_measurement_is_read():
    for cid in RULES:
        assert judge(cid, paper(cid), None).verdict == NOT_MEASURABLE, cid
        assert judge(cid, paper(cid), {}).verdict == NOT_MEASURABLE, cid


def test_the_filters_figures_hold_by_construction_only_when_nothing_was_filtered():
    m = {"pre": [1.0, 0.058], "post": [1.0, 0.058], "rejected": 0, "ci": {"mean": [0.99, 1.01], "std": [0.051, 0.061]},
         "samples": 232}
    assert v("C05", m).verdict == BY_CONSTRUCTION
    assert v("C05", {**m, "rejected": 3}).verdict == REPRODUCED
    assert v("C05", {**m, "rejected": 3, "ci": {"mean": [0.999, 1.01], "std": [0.051, 0.061]}}).verdict == NOT_REPRODUCED
    assert v("C05", {**m, "rejected": 3, "ci": {"mean": [0.99, 1.01], "std": [0.05, 0.07]}}).verdict == BELOW_BUDGET
    assert v("C07", {"D": 0.0, "p": 1.0, "rejected": 0}).verdict == BY_CONSTRUCTION
    assert v("C10", {"percent": 100.0, "rejected": 0}).verdict == BY_CONSTRUCTION
    assert v("C10", {"percent": 94.2 - 2 - EPS, "rejected": 2}).verdict == NOT_REPRODUCED
    assert v("C07", {"D": 0.082 + 0.05 - EPS, "p": 0.2, "rejected": 5}).verdict == REPRODUCED
    assert v("C07", {"D": 0.082 + 0.05 + EPS, "p": 0.2, "rejected": 5}).verdict == NOT_REPRODUCED
    assert v("C07", {"D": 0.09, "p": 0.049, "rejected": 5}).verdict == NOT_REPRODUCED   # p on the other side of 0.05


def test_counts_the_profile_sets():
    assert v("C01", 303).verdict == BY_CONSTRUCTION
    below = v("C01", 63)
    assert below.verdict == BELOW_BUDGET and "63" in below.note and "303" in below.note
    full = {"budget": {"variants generated": 303}}
    assert v("C02", {"kept": 232 + 12, **full}).verdict == REPRODUCED
    assert v("C02", {"kept": 232 + 13, **full}).verdict == NOT_REPRODUCED
    assert v("C02", {"kept": 63, "budget": {"variants generated": 63}}).verdict == BELOW_BUDGET
    assert v("C03", {"count": 70, "percent": 23.4 - 5 - EPS}).verdict == NOT_REPRODUCED
    c04 = v("C04", {"franka": 21, "kuka": 21, "laikago": 21})
    assert c04.verdict == INCONSISTENT and c04.measured_side == BY_CONSTRUCTION and "300" in c04.arithmetic


def test_budget_below_the_papers_names_both_and_keeps_what_no_budget_changes():
    good = {"MAE": [7.51, 6.26, 16.6], "RMSE": [29.32, 25.45, 13.2], "Max": [48.49, 42.12, 13.1], "Std": [4.94, 4.40, 10.9]}
    assert v("C22", {**good, **PPO}).verdict == REPRODUCED
    below = v("C22", {**good, **SMALL})
    assert below.verdict == BELOW_BUDGET and below.measured_side == REPRODUCED
    assert "1,000 of the paper's 1,000,000" in below.note
    far = {k: [x / 50 if i < 2 else x for i, x in enumerate(vals)] for k, vals in good.items()}
    assert v("C22", {**far, **SMALL}).verdict == NOT_REPRODUCED      # the error before RL fails at any budget
    assert v("C22", good).verdict == NOT_MEASURABLE                  # a budget that was not recorded
    rule = Budget(Values(abs_tol=1, unit="joints"), "PPO steps", 10)
    assert rule.judge({"improve": 6}, {"improve": 6, "budget": {"PPO steps": 10}}).verdict == REPRODUCED


def test_inconsistent_claims_still_judge_the_measured_side():
    c23 = v("C23", {"MAE": [5.91, 5.79, 2.1], "RMSE": [29.7, 29.29, 1.4], "Max": [53.09, 50.44, 5.0],
                    "Std": [5.25, 5.18, 1.3], **PPO})
    assert c23.verdict == INCONSISTENT and c23.measured_side == REPRODUCED and "5.912 -> 5.912" in c23.arithmetic
    c27 = v("C27", {"percent": 7.8 + 2 + EPS, **PPO})
    assert c27.verdict == INCONSISTENT and c27.measured_side == NOT_REPRODUCED and "8.31" in c27.arithmetic
    c13 = v("C13", {"seconds_at_128_evals": 60 + EPS})
    assert c13.measured_side == NOT_REPRODUCED and "256,000" in c13.arithmetic
    assert v("C13", {"seconds_at_128_evals": 60}).measured_side == REPRODUCED
    c34 = v("C34", {"representative_seed": 4, "percentile": 0.5})
    assert c34.verdict == INCONSISTENT and c34.measured_side == BY_CONSTRUCTION and "3.16" in c34.arithmetic
    assert v("C22", {"MAE": [1, 1, 0], **PPO}).arithmetic is None                   # Table 2 agrees with Table 4
    c39 = v("C39", {"paper_profile_projected_hours_8_cores": 3.0})                # RL counted once: 2.8 h, as printed
    assert c39.verdict == REPRODUCED and c39.arithmetic is None
    assert "256,000" in c13.arithmetic and "6.6-13.2 min on 23" in c13.arithmetic          # both of C13's checks
    c36 = v("C36", {"spearman_rho": 0.6, "spearman_ci": [EPS, 0.9], "points": 10, **PPO})
    assert c36.verdict == INCONSISTENT and "Laikago 0.63" in c36.arithmetic and c36.measured_side == REPRODUCED


def test_nmae_augmentation_cut_and_parameter_counts():
    want = 100 * (31.2 - 3.33) / 31.2
    inside = {"augmented": 100 - (want - 10 + 0.01), "base_only": 100.0}
    outside = {"augmented": 100 - (want - 10 - 0.01), "base_only": 100.0}
    assert v("C15", inside).measured_side == REPRODUCED and v("C15", outside).measured_side == NOT_REPRODUCED
    assert v("C15", inside).verdict == INCONSISTENT and "47.07" in v("C15", inside).arithmetic
    c18 = v("C18", {"dof": 1_294_488, "joint": 5, "franka_head": 485_658})     # architecture arithmetic
    assert c18.measured_side == BY_CONSTRUCTION
    assert "485,658 parameters, +363.5 % from 104,789, +7.9 % from 450,000" in c18.note
    assert claimrules._parameters(paper("C18"), {"franka_head": 485_658})[0] is True      # 7.9 % from ~450k
    assert claimrules._parameters(paper("C18"), {"franka_head": 495_001})[0] is False     # 10 % and one past it


def test_table4_reads_the_fingers_as_the_paper_prints_them():
    p = paper("C25")
    units = ["deg"] * 7 + ["mm", "mm"]
    rows = [[b, a] for b, a in p["franka"]]
    for j in (7, 8):                                   # a finger's mm whose m x 180/pi is the paper's "degrees"
        rows[j] = [x * 1000 * math.pi / 180 for x in p["franka"][j]]
    ok = v("C25", {"franka": {"mae": rows, "units": units}, **PPO})
    assert ok.verdict == REPRODUCED and "2 prismatic joints read as the paper prints them" in ok.note
    fingers_as_degrees = [r if j < 7 else p["franka"][j] for j, r in enumerate(rows)]   # 10.23 mm is not 10.23 "deg"
    assert v("C25", {"franka": {"mae": fingers_as_degrees, "units": units}, **PPO}).verdict == NOT_REPRODUCED
    rows[0] = [p["franka"][0][0] * 1.25 + 0.01, p["franka"][0][1]]
    assert v("C25", {"franka": {"mae": rows, "units": units}, **PPO}).verdict == NOT_REPRODUCED
    assert v("C25", {"franka": {"mae": rows, "units": units}, **SMALL}).verdict == NOT_REPRODUCED   # before RL


def test_ablation_subsets_convergence_and_latency():
    good = {"scales_27": [6.26, 16.6, 0], "consequents_81": [6.89, 8.3, 2], "both_108": [6.42, 14.5, 3]}
    run = {"budget": {"PPO steps per run": 1_000_000}}
    assert v("C29", {**good, **run}).verdict == REPRODUCED
    assert v("C29", {**good, "scales_27": [6.26, 16.6, 2], **run}).verdict == NOT_REPRODUCED     # 2 of 5, not 0 +- 1
    assert v("C29", {**good, "scales_27": [6.26, 16.6, 1], **run}).verdict == REPRODUCED
    assert v("C29", {**good, "budget": {"PPO steps per run": 65536}}).verdict == BELOW_BUDGET
    before = sum(m / (1 - i / 100) for m, i, _ in paper("C29").values()) / 3          # about 7.5 deg
    small = {**good, "budget": {"PPO steps per run": 65536}}
    assert v("C29", {**small, "before": before * (1 + claimrules.REL)}).verdict == BELOW_BUDGET
    far = v("C29", {**small, "before": before * (1 + claimrules.REL) + 0.01})                # decided at any budget
    assert far.verdict == NOT_REPRODUCED and far.failed == "the error before RL" and "already fails" in far.note
    still_learning = {**SCRATCH, "scratch_curve": [[0, 5.0], [60, 3.0], [80, 2.0], [100, 1.0]], **PPO}
    assert v("C30", still_learning).verdict == REPRODUCED           # the paper: from scratch does not converge
    flat = {**still_learning, "scratch_curve": [[0, 5.0], [60, 1.05], [80, 1.02], [100, 1.0]]}
    assert v("C30", flat).verdict == NOT_REPRODUCED                 # it converged, behind Meta+RL or not
    assert "80 % better" in v("C30", flat).note
    assert v("C30", {**flat, "scratch_stable": False}).verdict == REPRODUCED
    lost = {**still_learning, "scratch_curve": [[0, 5.0], [60, 1.0], [80, 1.2], [100, 1.3]]}   # worse at its end
    assert v("C30", lost).verdict == REPRODUCED and "-16.7 % gained" in v("C30", lost).note
    assert v("C30", {**flat, "scratch_curve": [[0, 5.0]]}).verdict == NOT_MEASURABLE
    assert v("C31", {"ms": [4.0, 0.1]}).verdict == REPRODUCED
    assert v("C31", {"ms": [4.0, 0.1 + EPS]}).verdict == NOT_REPRODUCED
    assert "Meta+RL" in v("C31", {"ms": [1.0, None]}).note


def _effect(lo, hi=5.0):
    return {"pairs": 10, "diverged_before": 0, "diverged_after": 0, "improvement_pct": (lo + hi) / 2, "ci": [lo, hi],
            "p_value": 0.01}


def test_rl_effects_need_a_paired_interval_above_zero():
    helps = {"franka": {"none": _effect(EPS), "payload": _effect(0.5)}, **PPO}
    assert v("C35", helps).verdict == REPRODUCED
    assert v("C35", {"franka": {"none": _effect(-EPS), "payload": _effect(0.5)}, **PPO}).verdict == NOT_REPRODUCED
    assert v("C35", {"laikago": {"none": _effect(1.0)}, **PPO}).verdict == NOT_MEASURABLE   # a Franka claim
    assert v("C36", {"spearman_rho": 0.6, "spearman_ci": [EPS, 0.9], "points": 10, **PPO}).measured_side == REPRODUCED
    assert v("C36", {"spearman_rho": 0.6, "spearman_ci": [-EPS, 0.9], "points": 10, **PPO}).measured_side == NOT_REPRODUCED
    assert v("C36", {"spearman_rho": 0.6, "spearman_ci": [math.nan] * 2, "points": 3, **PPO}).measured_side == NOT_MEASURABLE


def test_gains_little_is_not_vacuous_and_costs_need_both_sides():
    assert v("C37", {"franka": {"mean_per_joint_mae": 5.0, "rl_improvement": 20.0}, **PPO}).measured_side == NOT_MEASURABLE
    little = {"franka": {"mean_per_joint_mae": 5 - EPS, "rl_improvement": 5 - EPS}, **PPO}
    assert v("C37", little).measured_side == REPRODUCED                    # the paper itself has no such platform
    assert v("C37", little).verdict == INCONSISTENT and "no platform of the paper" in v("C37", little).arithmetic
    assert v("C37", {"franka": {"mean_per_joint_mae": 1.0, "rl_improvement": 5.0}, **PPO}).measured_side == NOT_REPRODUCED
    cheap = v("C38", {"meta_rl_minutes_at_1M_steps": 12.5, "de_platform_minutes_at_128_evals": 12.5 + EPS})
    assert cheap.verdict == INCONSISTENT and cheap.measured_side == REPRODUCED and "60x" in cheap.arithmetic
    inverted = v("C38", {"meta_rl_minutes_at_1M_steps": 10.0, "de_platform_minutes_at_128_evals": 0.5})
    assert inverted.measured_side == NOT_REPRODUCED                          # DE is the cheaper one here
    assert v("C38", {"meta_rl_minutes_at_1M_steps": 12.5 + EPS,
                     "de_platform_minutes_at_128_evals": 60.0}).measured_side == NOT_REPRODUCED


def test_the_average_improvement_needs_the_papers_mean_and_std_inside_the_intervals():
    m = {"percent": [4.8, 1.6], "ci": {"mean": [4.0, 4.81], "std": [1.3, 2.0]}, "samples": 100, **PPO}
    assert v("C33", m).verdict == REPRODUCED
    assert v("C33", {**m, "ci": {"mean": [4.0, 4.81 - EPS], "std": [1.3, 2.0]}}).verdict == NOT_REPRODUCED
    assert v("C33", {**m, "samples": 3}).verdict == NOT_MEASURABLE                    # 3 seeds decide nothing
    assert v("C33", {**m, "budget": {"PPO steps": 10}}).verdict == BELOW_BUDGET


def test_every_claim_states_a_tolerance_and_the_counts_cover_every_class():
    for cid, rule in RULES.items():
        assert isinstance(rule.tolerance, str) and rule.tolerance, cid
    rows = [LedgerRow(None, "", x, None, "", id=f"C0{k}") for k, x in enumerate((REPRODUCED, REPRODUCED, INCONSISTENT))]
    assert verdict_counts(rows) == {x: {REPRODUCED: 2, INCONSISTENT: 1}.get(x, 0) for x in rules.VERDICTS}


@pytest.mark.parametrize("cid", sorted(paper_claims()))
def test_the_papers_own_values_never_crash_a_rule(cid):
    assert judge(cid, paper(cid), paper(cid)).verdict in rules.VERDICTS


def test_by_construction_without_a_rule_still_needs_a_measurement():
    rule = ByConstruction("set")
    assert rule.judge(1, None).verdict == NOT_MEASURABLE and rule.judge(1, 2).verdict == BY_CONSTRUCTION


@pytest.mark.parametrize("cid, check, paper, edge, beyond, stated", [
    ("C02", "_kept", 63, {"kept": 63 + claimrules.KEPT_TOL}, {"kept": 64 + claimrules.KEPT_TOL},
     f"+-{claimrules.KEPT_TOL} variants"),
    ("C07", "_ks", {"D": 0.0, "p": 0.2}, {"D": claimrules.KS_D_TOL, "p": 0.3}, {"D": claimrules.KS_D_TOL + 1e-9, "p": 0.3},
     f"+-{claimrules.KS_D_TOL:g} of the paper's"),
    ("C15", "_augmentation", {"base_only": 10.0, "augmented": 5.0},
     {"base_only": 10.0, "augmented": 5.0 - claimrules.AUGMENT_PP / 10},
     {"base_only": 10.0, "augmented": 5.0 - claimrules.AUGMENT_PP / 10 - 1e-6}, f"+-{claimrules.AUGMENT_PP:g} pp"),
    ("C18", "_parameters", {"count": 10**6, "also_reported": 10**8},
     {"franka_head": 10**6 + claimrules.PARAMETERS_REL * 10**6},
     {"franka_head": 10**6 + claimrules.PARAMETERS_REL * 10**6 + 1}, f"+-{claimrules.PARAMETERS_REL:.0%}"),
    ("C29", "_subsets", {"a": [1.0, 10.0, 2]}, {"a": [1.0, 10.0, 2 + claimrules.SUBSET_DIVERGED_TOL]},
     {"a": [1.0, 10.0, 3 + claimrules.SUBSET_DIVERGED_TOL]}, f"diverged runs +-{claimrules.SUBSET_DIVERGED_TOL}"),
    ("C28", "_fps", {"fps": 1000}, {"fps": (1 - claimrules.REL) * 1000}, {"fps": (1 - claimrules.REL) * 1000 - 1e-9},
     f"at least {1 - claimrules.REL:.0%} of the paper's"),
    ("C30", "_converges", True, {**SCRATCH, "scratch_curve": [[0, 5.0], [70, 1 + claimrules.CONVERGE_REL - 1e-9], [100, 1.0]]},
     {**SCRATCH, "scratch_curve": [[0, 5.0], [70, 1 + claimrules.CONVERGE_REL], [100, 1.0]]},
     f"moves under {claimrules.CONVERGE_REL:.0%} in the last"),
])
def test_a_rules_stated_tolerance_is_the_one_its_check_applies(cid, check, paper, edge, beyond, stated):
    """The number in a rule's tolerance text is the constant its check reads: the check holds at
    that edge and fails just past it, and the text states the same constant."""
    fn = getattr(claimrules, check)
    extra = {"budget": {"variants generated": claimrules.PAPER_VARIANTS}} if cid == "C02" else {}
    assert fn(paper, {**edge, **extra})[0] is True
    assert fn(paper, {**beyond, **extra})[0] is False
    assert stated in RULES[cid].tolerance, RULES[cid].tolerance


def test_a_count_a_coin_flip_passes_more_often_than_not_is_uninformative():
    from lfpid.book.qualifiers import Uninformative
    from lfpid.book.rules import MEANINGS, UNINFORMATIVE, VERDICTS
    assert claimrules._coin_flips(paper("C26")) == pytest.approx((792 + 924 + 792) / 4096)     # 61 %
    c26 = v("C26", {"improve": 6, "degrade": 6, **PPO})
    assert c26.verdict == INCONSISTENT and c26.measured_side == UNINFORMATIVE and "61%" in c26.note
    rule = Values(abs_tol=1, unit="joints")
    rare = Uninformative(rule, lambda p: 0.5 - EPS, "chance")
    assert rare.judge({"count": 6}, {"count": 6}).verdict == REPRODUCED                     # under CHANCE_PASS: it decides
    common = Uninformative(rule, lambda p: 0.5, "chance")
    assert common.judge({"count": 6}, {"count": 6}).verdict == UNINFORMATIVE
    assert common.judge({"count": 6}, {"count": 6}).measured_side == REPRODUCED
    assert set(MEANINGS) == set(VERDICTS)


def test_c12_is_implausible_under_the_stated_model_not_inconsistent():
    from lfpid.book.rules import IMPLAUSIBLE, MEANINGS
    c12 = v("C12", {"range": [0.9, 1.1]})
    assert c12.verdict == IMPLAUSIBLE and "under a rigid body's natural frequency" in c12.note
    assert c12.measured_side == NOT_REPRODUCED and "omega_n by 0.908-1.110" in c12.arithmetic
    assert v("C12", {"range": [0.8, 1.3]}).measured_side == REPRODUCED
    assert IMPLAUSIBLE in MEANINGS


def test_what_the_measurement_says_of_the_papers_budget_decides_c02_and_c20():
    small = {"kept": 63, "budget": {"variants generated": 63}, "threshold_deg": 30.0}
    keeps_all = v("C02", {**small, "largest_deg": 30.0 / claimrules.KEEPS_ALL_FACTOR - EPS})
    assert keeps_all.verdict == NOT_REPRODUCED and "keeps all 303" in keeps_all.note          # 303, not 232 +- 12
    assert "kept 303 of 303, paper 232 of 303" in keeps_all.note
    assert v("C02", {**small, "largest_deg": 30.0 / claimrules.KEEPS_ALL_FACTOR}).verdict == BELOW_BUDGET
    assert v("C02", small).verdict == BELOW_BUDGET                                          # no label errors given
    hi = max(paper("C20")["minutes"])
    fast = {"minutes": hi * 63 / claimrules.PAPER_SAMPLES, "budget": {"labelled samples": 63}}
    assert v("C20", fast).measured_side == REPRODUCED and "scaled to the paper's 232" in v("C20", fast).note
    slow = {**fast, "minutes": hi * 63 / claimrules.PAPER_SAMPLES + EPS}
    assert v("C20", slow).measured_side == NOT_REPRODUCED


def test_a_claim_below_the_budget_says_what_the_papers_budget_would_cost_here():
    from lfpid.book.qualifiers import COST_KEY
    m = {"MAE": [7.51, 6.26, 16.6], "budget": {"PPO steps": 1000, COST_KEY: 12.8}}
    c22 = v("C22", m)
    assert c22.verdict == BELOW_BUDGET and "would take about 13 min per run here" in c22.note
    assert "would take" not in v("C22", {**m, "budget": {"PPO steps": 1000}}).note
