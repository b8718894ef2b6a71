"""The claim arithmetic of `lfpid.book.measured` and the table helpers the chapters call, on hand-made inputs."""
import math

import numpy as np
import pandas as pd
import pytest

from lfpid.book import measured
from lfpid.book.claimrules import judge
from lfpid.book.claims import claims_table, paper_claims, values_table
from lfpid.book.ledger import LedgerRow
from lfpid.book.costs import method_costs, sweep_projection
from lfpid.profile import load_profile
from lfpid.evaluation import comparison, improvement
from lfpid.labelling import label_cost
from lfpid.labels import Label
from lfpid.ppo import subset_ablation
from lfpid.statistics import ceiling_rule, factor_moments, filter_counts
from lfpid.synthesis import RANGES, natural_frequency_bound


def _rec(base, mass, kept=True, by_min=False):
    return {"base": base, "kept": kept, "kept_by_minimum": by_min,
            "factors": {"mass": mass, "inertia": 2 * mass, "friction": mass / 10}}


def test_dataset_claims_count_round_and_compare_pre_with_post():
    filtered = [_rec("a", 1.0), _rec("a", 1.1, kept=False), _rec("b", 0.9, by_min=True), _rec("b", 1.2)]
    kept = [r for r in filtered if r["kept"]]
    ks = {f: {"D": 0.12345, "p": 0.98765} for f in ("mass", "inertia", "friction")}
    m = measured.dataset_claims(filtered, kept, ks, {"retention": 0.94321}, {"mean": 1.23456, "std": 0.5},
                                {"generated": 4, "passed_paper_checks": 4, "passed_all_checks": 3,
                                 "natural_frequency_ratio": [0.97654, 1.03211]},
                                {"seconds_per_variant": 12.345, "evals_per_variant": 99.6, "sim_steps_per_variant": 1999.5,
                                 "seconds_at_128_evals": 15.678})
    assert m["C01"] == 4 and m["C02"] == {"kept": 3, "budget": {"variants generated": 4}}
    assert m["C03"] == {"count": 1, "percent": 25.0}
    assert m["C04"] == {"a": 2, "b": 2}
    mass = np.array([1.0, 1.1, 0.9, 1.2])
    assert m["C05"]["pre"] == [round(mass.mean(), 3), round(mass.std(ddof=1), 3)]
    assert m["C05"]["post"] == [round(mass[[0, 2, 3]].mean(), 3), round(mass[[0, 2, 3]].std(ddof=1), 3)]
    assert m["C05"]["rejected"] == 1 and m["C05"]["ci"] == {k: [round(x, 4) for x in v]
                                                            for k, v in measured.moment_ci(mass[[0, 2, 3]]).items()}
    assert m["C07"] == {"D": 0.123, "p": 0.988, "rejected": 1}
    assert m["C10"] == {"percent": 94.3, "rejected": 1} and m["C11"] == {"mean": 1.235, "std": 0.5}
    assert m["C12"] == {"range": [0.977, 1.032]}
    assert m["C13"] == {"seconds": 12.3, "evals": 100, "sim_steps": 2000, "seconds_at_128_evals": 15.7}
    assert m["C14"] is True
    m2 = measured.dataset_claims(filtered, kept, ks, {"retention": 1.0}, {},
                                 {"generated": 4, "passed_paper_checks": 3, "passed_all_checks": 4,
                                  "natural_frequency_ratio": [1, 1]},
                                 {"seconds_per_variant": 1, "evals_per_variant": 1, "sim_steps_per_variant": 1,
                                  "seconds_at_128_evals": 1})
    assert m2["C14"] is False


def test_moment_ci_is_the_t_and_chi_square_interval():
    x = np.array([1.0, 2.0, 3.0, 4.0])
    ci = measured.moment_ci(x)
    half = 3.182446305284263 * x.std(ddof=1) / 2                  # t(0.975, 3)
    assert ci["mean"] == pytest.approx([2.5 - half, 2.5 + half])
    s = x.std(ddof=1)
    assert ci["std"] == pytest.approx([s * math.sqrt(3 / 9.348403604496148), s * math.sqrt(3 / 0.2157952826238981)])
    assert all(math.isnan(v) for v in measured.moment_ci([1.0])["mean"])


def test_meta_claims_judge_varying_columns_and_keep_the_papers_definition_beside():
    nmae = {("franka", "train"): 1.0, ("franka", "val"): 2.0, ("kuka", "train"): 3.0, ("kuka", "val"): math.nan}
    names = ("augmented (all variants)", "base robots only", "[Kbar, s] only", "low-rank consequents (rank 4)")
    abl = dict(zip(names, (3.0, 30.0, 9.0, 3.5)))
    m = measured.meta_claims(nmae={"varying": nmae, "all": {k: v / 4 for k, v in nmae.items()}},
                             ablation_nmae={"varying": abl, "all": {k: v / 4 for k, v in abl.items()}},
                             columns={"varying": 87, "total": 330}, parameters={"joint": 10, "dof": 20},
                             latency_us={"franka": 50.0, "kuka": 80.0}, training_seconds=120.0,
                             zero_shot_mae={"platform left out": {"franka": 0.2, "kuka": 0.3},
                                            "random split": {"franka": 0.1, "kuka": 0.4}}, training_samples=40,
                             zero_shot_printed={"platform left out": {"franka": 0.25, "kuka": 0.3},
                                                "random split": {"franka": 0.15, "kuka": 0.4}})
    assert m["C15"]["augmented"] == 3.0 and m["C15"]["base_only"] == 30.0
    assert m["C15"]["all_columns"] == {"augmented": 0.75, "base_only": 7.5} and m["C15"]["columns"]["varying"] == 87
    assert m["C16"]["franka"] == [1.0, 2.0] and math.isnan(m["C16"]["kuka"][1])
    assert m["C16"]["all_columns"]["franka"] == [0.25, 0.5]
    assert m["C17"]["K_s_only"] == 9.0 and m["C17"]["low_rank"] == 3.5
    assert m["C19"] == {"ms": 0.08} and m["C20"] == {"minutes": 2.0, "budget": {"labelled samples": 40}}
    # the paper's quantity: its protocol (the random split) over every joint as printed; KUKA is no paper platform
    assert {k: v for k, v in m["C21"].items() if k != "book_figures"} == {"franka": 0.15}
    assert m["C21"]["book_figures"] == {"random split, revolute joints": {"franka": 0.1},
                                        "platform left out, revolute joints": {"franka": 0.2},
                                        "random split, every joint": {"franka": 0.15},
                                        "platform left out, every joint": {"franka": 0.25}}
    assert m["C40"] == m["C21"]


def _table(before, after):
    return {"Meta-LF-PID": {k: before for k in ("MAE", "RMSE", "Max", "Std")},
            "Meta-LF-PID+RL": {k: after for k in ("MAE", "RMSE", "Max", "Std")},
            "improvement (%)": {k: improvement(before, after) for k in ("MAE", "RMSE", "Max", "Std")}}


def test_rl_claims_weight_the_improvement_by_dof_and_count_joints():
    tables = {"franka": _table(2.0, 1.0), "laikago": _table(1.0, 1.1)}
    joints = ([{"platform": "franka", "unit": u, "Meta-LF-PID": v, "Meta-LF-PID+RL": v / 2, "improvement (%)": 50.0}
               for v, u in ((1, "deg"), (2, "mm"))]
              + [{"platform": "laikago", "unit": "deg", "Meta-LF-PID": 1.0, "Meta-LF-PID+RL": a,
                  "improvement (%)": 100 * (1 - a)} for a in (0.5, 1.5, 1.5)])
    runs = {"franka": {"fps": 1000.0, "seconds": 60.0}, "laikago": {"fps": 3000.0, "seconds": 180.0}}
    m = measured.rl_claims(measured.AtBudget(tables, joints, 10), {"franka": 9, "laikago": 12}, runs,
                           {"total_steps": 10, "n_envs": 8},
                           {"scales_27": [1.0, 2.0, 0]},
                           {"scratch_test_mae": 3.0, "meta_rl_test_mae": 1.0, "scratch_stable": True}, 0.5,
                           ablation_steps=64, controller_ms=0.02)
    from lfpid.book.qualifiers import COST_KEY
    budget = {"budget": {"PPO steps": 10, COST_KEY: pytest.approx(1e6 / 2000 / 60)}}           # mean fps 2000
    finger = 2 / 1000 * 180 / math.pi                                 # Franka's second joint: 2 mm as printed
    before, after = (1 + finger) / 2, (0.5 + finger / 2) / 2
    assert m["C22"]["MAE"] == pytest.approx([before, after, 100 * (before - after) / before])    # every joint
    assert m["C22"]["book_figures"]["revolute joints"]["MAE"] == [2.0, 1.0, 50.0]                # the book's
    assert "RMSE" not in m["C22"] and m["C23"]["MAE"][2] == pytest.approx(100 * (1 - 3.5 / 3))
    assert m["C22"]["budget"] == budget["budget"]
    assert m["C24"] == {"before": 2.0, "after": 1.0, "improvement": 50.0, **budget}           # Franka's joint 2
    assert m["C25"]["franka"] == {"mae": [[1.0, 0.5], [2.0, 1.0]], "units": ["deg", "mm"]}
    assert m["C26"] == {"improve": 1, "degrade": 2, **budget}
    assert m["C27"]["percent"] == pytest.approx((50.0 * 9 + 100 * (1 - 3.5 / 3) * 12) / 21)
    assert m["C27"]["book_figures"]["revolute joints"] == pytest.approx((50.0 * 9 - 10.0 * 12) / 21)
    assert m["C28"]["fps"] == 2000.0 and m["C28"]["minutes"] == 2.0
    assert m["C28"]["minutes_per_1M_at_this_fps"] == pytest.approx(1e6 / 2000 / 60)
    assert m["C29"] == {"scales_27": [1.0, 2.0, 0], "before": m["C22"]["MAE"][0], "budget": {"PPO steps per run": 64}}
    assert m["C30"] == {"scratch_test_mae": 3.0, "meta_rl_test_mae": 1.0, "scratch_stable": True, **budget}
    assert m["C31"] == {"ms": [0.5, 0.02]}
    only_laikago = measured.rl_claims(measured.AtBudget({"laikago": tables["laikago"]}, joints[2:], 1), {"laikago": 12},
                                      {"laikago": runs["laikago"]}, {"total_steps": 1, "n_envs": 1}, {}, None, 1.0)
    assert only_laikago["C22"] == {} and only_laikago["C24"] == {} and only_laikago["C30"] == {}
    assert only_laikago["C29"] == {} and only_laikago["C31"] == {"ms": [1.0, None]}
    # a spot run at a larger budget carries C22-C27, the main runs' figures beside; the rest stays the main runs'
    spot_joints = [{**row, "Meta-LF-PID+RL": row["Meta-LF-PID"] / 4, "improvement (%)": 75.0} for row in joints]
    spotted = measured.rl_claims(measured.AtBudget(tables, joints, 10), {"franka": 9, "laikago": 12}, runs,
                                 {"total_steps": 10, "n_envs": 8}, {"scales_27": [1.0, 2.0, 0]}, None, 0.5,
                                 ablation_steps=64, spot=measured.AtBudget(tables, spot_joints, 1000))
    assert spotted["C24"]["improvement"] == 75.0 and spotted["C24"]["budget"]["PPO steps"] == 1000
    assert spotted["C24"]["book_figures"] == {"at 10 PPO steps": {"before": 2.0, "after": 1.0, "improvement": 50.0}}
    assert spotted["C26"]["improve"] == 3 and spotted["C26"]["book_figures"]["at 10 PPO steps"]["improve"] == 1
    assert spotted["C22"]["book_figures"]["at 10 PPO steps"]["MAE"] == m["C22"]["MAE"]
    assert spotted["C22"]["book_figures"]["revolute joints"]["MAE"] == [2.0, 1.0, 50.0]
    assert spotted["C28"] == m["C28"] and spotted["C29"] == m["C29"]


def test_robustness_claims_rank_the_representative_seed_and_pass_the_effects_on():
    avg = {0: 1.0, 1: 2.0, 2: 3.0, 3: 4.0, 4: math.nan}
    effects = {"franka": {"none": {"pairs": 4, "ci": [0.1, 2.0]}}}
    m = measured.robustness_claims({"none": [1.0, 0.9, 10.0]}, avg, 2, effects, {"spearman_rho": 0.5},
                                   {"franka": {"mean_per_joint_mae": 0.1, "rl_improvement": 7.0}},
                                   divergence={"Meta-LF-PID": 0.0}, ppo_steps=100)
    assert m["C33"]["percent"] == [2.5, pytest.approx(np.std([1, 2, 3, 4], ddof=1))]     # the seed without pairs is counted
    assert m["C33"]["n"] == {"seeds": 5, "seeds_without_pairs": 1} and m["C33"]["divergence"] == {"Meta-LF-PID": 0.0}
    assert m["C33"]["ci"]["mean"][0] < 2.5 < m["C33"]["ci"]["mean"][1]
    assert m["C34"] == {"representative_seed": 2, "percentile": 0.5}
    assert m["C35"]["franka"] == effects["franka"] and m["C35"]["budget"] == {"PPO steps": 100}
    assert m["C37"]["franka"] == {"mean_per_joint_mae": 0.1, "rl_improvement": 7.0}
    assert "holds" not in m["C37"] and "every_scenario" not in m["C35"]       # the ledger's rules decide


def test_one_meta_mae_is_carried_wherever_the_paper_prints_it_again():
    budget = {"PPO steps": 1000}
    m = {"C22": {"MAE": [2.0, 1.0, 50.0], "budget": budget}, "C23": {"MAE": [4.0, 3.0, 25.0], "budget": budget},
         "C21": {"franka": 0.5, "laikago": 0.7, "book_figures": {"x": 1}}, "C40": {"franka": 0.5, "laikago": 0.7},
         "C32": {"none": [0.4, 0.2, 50.0], "payload": [4.0, 2.0, 50.0], "average": [2.2, 1.1, 50.0],
                 "budget": {"PPO steps": 10}},
         "C37": {"franka": {"mean_per_joint_mae": 0.3, "rl_improvement": 9.0}, "budget": {"PPO steps": 10}}}
    out = measured.one_meta_mae(m)
    assert sorted(out) == ["C21", "C32", "C37", "C40"]
    assert out["C21"]["franka"] == out["C40"]["franka"] == out["C32"]["none"][0] == 2.0
    assert out["C37"]["franka"] == {"mean_per_joint_mae": 2.0, "rl_improvement": 50.0}
    assert out["C37"]["laikago"] == {"mean_per_joint_mae": 4.0, "rl_improvement": 25.0}   # Table 3's, beside
    assert out["C21"]["laikago"] == 4.0 and out["C21"]["book_figures"]["x"] == 1
    assert out["C21"]["book_figures"]["chapter 05's evaluation, every joint"] == {"franka": 0.5, "laikago": 0.7}
    assert out["C32"]["average"] == [3.0, 1.5, 50.0]                 # the mean of the rows, Table 2's among them
    assert out["C32"]["payload"] == [4.0, 2.0, 50.0] and out["C32"]["budget"]["PPO steps"] == 10
    assert out["C32"]["budget"]["PPO steps, no-disturbance row"] == 1000
    assert out["C32"]["book_figures"]["the sweep's own no-disturbance episodes"]["none"] == [0.4, 0.2, 50.0]
    assert out["C37"]["budget"] == budget
    assert measured.one_meta_mae({"C21": {"franka": 0.5}}) == {}     # without Tables 2-3 nothing moves


def test_budget_claims_price_both_methods_at_the_papers_budgets():
    m = measured.budget_claims({"seconds_at_128_evals": 90.0}, {"main/a": {"fps": 1000.0, "seconds": 120.0}}, 60.0,
                               30.0, {2: 16.0, 8: 4.0})
    assert m["C38"] == {"meta_rl_minutes": 2.0, "meta_rl_minutes_at_1M_steps": pytest.approx(1e6 / 1000 / 60 + 0.5),
                        "de_platform_minutes_at_128_evals": 1.5}
    assert m["C39"] == {"hours": 0.5, "paper_profile_projected_hours_2_cores": 16.0,
                        "paper_profile_projected_hours_8_cores": 4.0}
    assert judge("C39", paper_claims()["C39"]["paper"], m["C39"]).verdict == "not reproduced"  # 4 h > 3 h


def test_the_claims_table_holds_every_measured_claim_with_its_paper_value():
    t = claims_table({"C21": {"franka": 0.123456}, "C14": True})
    assert list(t.index) == ["C21", "C14"]
    assert t.loc["C21", "paper"] == str(paper_claims()["C21"]["paper"]) and t.loc["C21", "measured"] == "{'franka': 0.123}"
    verdict = judge("C21", {"franka": 7.51}, {"franka": 0.5}).verdict
    rows = [LedgerRow(0.5, "t", verdict, None, "n", id="C21", what="w", paper=1, where={"paper": "Table 2", "book": "05"})]
    assert claims_table({}, rows).loc["C21", "verdict"] == "not reproduced"
    assert claims_table({}, rows).loc["C21", "tolerance"] == "t" and "measured" not in claims_table({}, rows)
    assert values_table(rows).loc["C21"].tolist() == ["1", "0.5", "Table 2", "05"]


def test_factor_moments_and_filter_counts():
    recs = [_rec("a", 1.0), _rec("a", 3.0, kept=False), _rec("b", 2.0, by_min=True)]
    assert factor_moments(recs)["mass"] == [2.0, 1.0]
    assert filter_counts(recs) == {"a": {"generated": 2, "below threshold": 1, "kept by the minimum rule": 0, "kept": 1},
                                   "b": {"generated": 1, "below threshold": 0, "kept by the minimum rule": 1, "kept": 1}}


def test_ceiling_rule_band_shares_rank_correlation_and_empty_bands():
    rule = ceiling_rule([0.1, 0.15, 0.5, 0.6, 0.3], [1.0, 2.0, 10.0, 20.0, 5.0])
    assert rule["high_cv_points"] == 2 and rule["high_cv_large_share"] == 1.0
    assert rule["low_cv_points"] == 2 and rule["low_cv_minimal_share"] == 1.0
    assert rule["spearman_rho"] == pytest.approx(1.0) and rule["points"] == 5 and "holds" not in rule
    flipped = ceiling_rule([0.1, 0.15, 0.5, 0.6, 0.3], [20.0, 10.0, 1.0, 2.0, 5.0])
    assert flipped["high_cv_large_share"] == 0.0 and flipped["spearman_rho"] == pytest.approx(-0.9)
    assert ceiling_rule([0.3, 0.35, 0.25], [1.0, 2.0, 3.0])["low_cv_minimal_share"] is None


def _label(**figures):
    base = dict(id="v", params="params/v.json", z=[], rmse=1.0, rmse_unit="deg", stable=True, evals=1, sim_steps=1,
                stopped=0, seconds=1.0, finished=0.0, history=[], n_dof=1, robot="r", urdf="r.urdf")
    return Label(**{**base, **figures})


def test_label_cost_per_variant_and_scaled_to_the_papers_evaluations():
    recs = [_label(seconds=10.0, evals=100, sim_steps=1000, stopped=10),
            _label(seconds=30.0, evals=100, sim_steps=3000, stopped=40)]
    c = label_cost(recs, 128)
    assert c == {"seconds_per_variant": 20.0, "evals_per_variant": 100.0, "cut_short_share": 0.25,
                 "sim_steps_per_variant": 2000.0,
                 "steps_per_s_per_worker": 100.0, "seconds_at_128_evals": pytest.approx(0.2 * 128)}


def test_natural_frequency_bound_of_the_papers_ranges():
    lo, hi = natural_frequency_bound()
    assert lo == pytest.approx((RANGES["mass"][1] * RANGES["length"][1] ** 2) ** -0.5)
    assert hi == pytest.approx(min(RANGES["mass"][0] * RANGES["length"][0] ** 2, RANGES["inertia"][0]) ** -0.5)
    assert 0.9 < lo < 1.0 < hi < 1.2


def test_method_costs_and_sweep_projection():
    labels = [_label(sim_steps=10, evals=2, seconds=4.0)] * 3
    rows = {r["method"]: r for r in method_costs(labels, 2, 5.0, 60.0, {"f": _label(sim_steps=7, evals=1, seconds=3.0)},
                                                 {"f": 11})}
    assert rows["Meta-LF-PID: label the dataset (offline, once)"]["wall seconds"] == 6.0
    assert rows["Meta-LF-PID: tune a new platform"]["wall seconds"] == pytest.approx(60e-6)
    assert rows["Z-N (f)"]["simulated steps"] == 11 and rows["DE on the platform (f)"]["evaluations"] == 1
    paper = load_profile("paper")
    p = sweep_projection(1000, 2.0, paper, 2, 5, 4, 2)
    r = paper.robustness
    assert p["paper_profile_steps"] == 2 * 5 * r.seeds * r.episodes * r.steps * 4
    assert p["paper_projected_hours"] == pytest.approx(p["paper_profile_steps"] / (500.0 * 2) / 3600)


def test_rl_study_claims_are_rl_claims_of_the_studys_records():
    from dataclasses import asdict

    from lfpid.adaptation import FromScratch, OnTest, SubsetAblation
    from lfpid.ppo import PPOConfig
    tables = {"franka": _table(2.0, 1.0)}
    joints = [{"platform": "franka", "unit": "deg", "Meta-LF-PID": 2.0, "Meta-LF-PID+RL": 1.0, "improvement (%)": 50.0}] * 2
    main, no_spot = OnTest({}, {}, tables, joints), OnTest({}, {}, {}, [])
    records = {("main", "franka"): {"fps": 1000.0, "seconds": 60.0}, ("ablation", "scales", 42): {"fps": 1.0}}
    d1 = SubsetAblation(pd.DataFrame(), pd.DataFrame([{"subset": "scales", "dim": 27, "test MAE (deg)": 1.0,
                                                       "improvement (%)": 2.0, "diverged runs": 0}]))
    scratch = FromScratch(pd.DataFrame({"MAE": [5.0, 3.0, 1.0, 0.5], "diverged": [0, 1, 0, 0]}),
                          {"validation": [{"timesteps": 8, "mae_deg": 4.0}]})
    config = PPOConfig(total_steps=10, n_envs=8)
    m = measured.rl_study_claims(main, no_spot, {"franka": 9}, records, config, d1, scratch, 0.5, 0.02, 1000, 64)
    main_runs = {"franka": records[("main", "franka")]}
    assert m == measured.rl_claims(measured.AtBudget(tables, joints, 10), {"franka": 9}, main_runs, asdict(config),
                                   {"scales_27": [1.0, 2.0, 0]},
                                   {"scratch_test_mae": 3.0, "meta_rl_test_mae": 0.5, "scratch_stable": False,
                                    "scratch_start_mae": 5.0, "scratch_curve": [[8, 4.0]]}, 0.5,
                                   ablation_steps=64, controller_ms=0.02)
    assert m["C28"]["fps"] == 1000.0 and "book_figures" not in m["C24"]          # no spot check ran
    spot = OnTest({}, {}, tables, [{**joints[0], "Meta-LF-PID+RL": 0.5, "improvement (%)": 75.0}] * 2)
    spotted = measured.rl_study_claims(main, spot, {"franka": 9}, records, config, d1, scratch, 0.5, 0.02, 1000, 64)
    assert spotted["C24"]["improvement"] == 75.0 and spotted["C24"]["budget"]["PPO steps"] == 1000


def test_comparison_and_subset_ablation():
    from lfpid.evaluation import summary_row
    assert improvement(4.0, 3.0) == 25.0
    t = comparison([], [])
    assert math.isnan(t["Meta-LF-PID"]["MAE"]) and t["Meta-LF-PID"]["diverged"] == 0
    assert summary_row([]) == t["Meta-LF-PID"]
    rows = [{"subset": s, "dim": d, "seed": k, "test MAE (deg)": mae, "improvement (%)": imp, "diverged": div,
             "unstable_episodes": u}
            for s, d, k, mae, imp, div, u in (("scales", 27, 1, 1.0, 10.0, False, 0), ("scales", 27, 2, 3.0, 20.0, True, 2),
                                              ("both", 108, 1, 5.0, -5.0, True, 1))]
    d1 = subset_ablation(rows)
    assert isinstance(d1, pd.DataFrame) and list(d1.subset) == ["scales", "both"]
    scales = d1.iloc[0]
    assert scales["test MAE (deg)"] == 2.0 and scales["improvement (%)"] == 15.0 and scales["diverged runs"] == 1
    assert scales["runs"] == 2 and scales["unstable training episodes"] == 2


def _sweep_records():
    """Hand-made sweep cells: 2 seeds x 2 scenarios, Meta MAE 2 (seed 0) and 4 (seed 1), RL halves it
    except in "payload" on seed 1, and one unstable RL episode."""
    def ep(m, ok=True):
        return {"mae_deg": m, "mae_printed": m, "rmse_deg": m, "max_deg": m, "std_deg": 0.0, "stable": ok,
                "per_joint_mae": [m, 3 * m]}

    recs = []
    for seed in (0, 1):
        for sc in ("none", "payload"):
            meta = 2.0 + 2 * seed
            rl = meta if (sc == "payload" and seed == 1) else meta / 2
            recs.append({"robot": "r", "scenario": sc, "seed": seed,
                         "episodes": {"Meta-LF-PID": [ep(meta)], "Meta-LF-PID+RL": [ep(rl), ep(99.0, ok=False)]}})
    return recs


def test_the_sweep_tables_follow_the_episodes():
    from lfpid.robustness import (across_seeds, episode_frame, improvement_by_seed, paired_by_scenario, per_seed_mae,
                                  scenario_table)
    episodes = episode_frame(_sweep_records())
    assert len(episodes) == 12 and int((~episodes.stable).sum()) == 4
    per_seed = per_seed_mae(episodes)
    assert per_seed.loc[("r", "none", "Meta-LF-PID+RL"), 1] == 2.0            # the unstable episode is left out
    imp = improvement_by_seed(per_seed, "r", ("none", "payload"))
    assert imp.loc[0, "none"] == 50.0 and imp.loc[1, "payload"] == 0.0
    t = scenario_table(per_seed, "r", [0, 1], ("none", "payload"))
    assert t.loc["none", "Meta-LF-PID"] == 3.0 and t.loc["payload", "Meta-LF-PID+RL"] == pytest.approx(2.5)
    assert t.loc["average", "improvement (%)"] == pytest.approx(100 * (3.0 - (1.5 + 2.5) / 2) / 3.0)
    paired = paired_by_scenario(per_seed, ["r"], ("none", "payload"))
    assert paired.loc[("r", "none"), "share_helps"] == 1.0 and paired.loc[("r", "payload"), "share_helps"] == 0.5
    order = [("r", sc, c) for sc in ("none", "payload") for c in ("Meta-LF-PID", "Meta-LF-PID+RL")]
    across = across_seeds(episodes, per_seed, np.random.default_rng(0), order)
    assert list(across.index) == order
    assert across.loc[("r", "none", "Meta-LF-PID"), "mean MAE (deg)"] == 3.0
    assert across.loc[("r", "none", "Meta-LF-PID+RL"), "unstable episodes"] == 2
    lo, hi = across.loc[("r", "none", "Meta-LF-PID"), ["CI 2.5 %", "CI 97.5 %"]]
    assert 2.0 <= lo <= 3.0 <= hi <= 4.0


def test_a_ceiling_point_uses_the_revolute_joints_of_the_stable_episodes(robots):
    from types import SimpleNamespace

    from lfpid.robustness import ceiling_point
    robot = SimpleNamespace(name="r", revolute=np.array([True, False]))
    p = ceiling_point(_sweep_records(), robot)
    assert p["mean per-joint MAE (deg)"] == 3.0                                  # mean of 2 and 4, joint 1 only
    assert p["CV of per-joint MAE"] == 0.0                                       # one revolute joint
    assert p["RL improvement (%)"] == pytest.approx(100 * (3.0 - 2.0) / 3.0)         # RL: 1, 1, 2, 4


def test_tracking_runs_every_controller_on_every_reference(robots):
    from lfpid.controller import Controller
    from lfpid.references import random_reference
    from lfpid.tracking import tracking_runs, tracking_table
    r = robots["kuka"]
    rng = np.random.default_rng(0)
    refs = [random_reference(r, rng) for _ in range(2)]
    wild = Controller.pid(r, gains=(300.0, 0.05, 0.01))
    rows, first = tracking_runs(r, {"pid": Controller.pid(r), "wild": lambda: wild}, refs, 120)
    assert [(row["controller"], row["reference"]) for row in rows] == [("pid", 0), ("pid", 1), ("wild", 0), ("wild", 1)]
    assert set(first) == {"pid", "wild"} and first["pid"].steps == 120
    table = tracking_table(rows)
    assert table.loc[("kuka", "pid"), "stable runs"] == "2/2"
    assert table.loc[("kuka", "wild"), "stable runs"] == "0/2" and math.isnan(table.loc[("kuka", "wild"), "MAE (deg)"])
    assert "MAE fingers (mm)" not in table                                        # KUKA has no prismatic joint


def test_chapter_minutes_cv_bands_and_the_ledgers_default_chapter():
    from lfpid.book.ledger import ledger
    from lfpid.book.costs import chapter_minutes
    from lfpid.statistics import CV_BANDS, cv_band
    assert chapter_minutes({"02_b": 120.0, "01_a": 60.0, "10_claims": 6.0}, skip="10_claims") == {
        "01_a": 1.0, "02_b": 2.0, "total": 3.0}
    assert [cv_band(x) for x in (0.1, 0.2, 0.3, 0.4, 0.5)] == [CV_BANDS[0], CV_BANDS[1], CV_BANDS[1], CV_BANDS[1], CV_BANDS[2]]
    rows = {r.id: r for r in ledger({"C21": ({"franka": 7.5}, "05_meta")}, chapter="10_claims")}
    assert rows["C21"].where["book"] == "05_meta" and rows["C01"].where["book"] == "10_claims"


def test_the_books_sweep_controllers(robots):
    from lfpid.controller import Controller, Theta, manual_fuzzy_theta
    from lfpid.robustness import book_controllers
    r = robots["kuka"]
    meta = manual_fuzzy_theta(r.n_dof).pack()
    gains = Controller.pid(r).kbar[0]
    specs = book_controllers(r, meta, "p.zip", gains)
    assert [s.name for s in specs] == ["Meta-LF-PID", "Meta-LF-PID+RL", "Z-N", "manual fuzzy-PID"]
    assert specs[1].policy == "p.zip" and specs[0].policy is None and specs[0].theta is meta
    np.testing.assert_allclose(Controller.lfpid(r, Theta.unpack(specs[2].theta, r.n_dof)).kbar[0], gains, rtol=1e-12)


def test_released_claims_take_the_released_codes_rl_into_the_books_shapes():
    rl = {"franka": {"start MAE (deg)": 4.0, "adapted MAE (deg)": 3.0, "improvement (%)": 25.0,
                     "per_joint": [[1.0, 1.0], [8.0, 2.0]] + [[1.0, 1.0]] * 7},
          "laikago": {"start MAE (deg)": 2.0, "adapted MAE (deg)": 2.1, "improvement (%)": -5.0,
                      "per_joint": [[1.0, 0.5]] * 3 + [[1.0, 1.5]] * 8 + [[1.0, 1.0]]}}
    per_joint = {"franka": [{"unit": "deg"}] * 7 + [{"unit": "m*180/pi"}] * 2, "laikago": [{"unit": "deg"}] * 12}
    m = measured.released_claims({"franka": 3.9, "laikago": 2.2}, per_joint, rl, {"franka": 9, "laikago": 12}, 4096)
    assert m["C21"] == m["C40"] == {"franka": 3.9, "laikago": 2.2}
    assert m["C22"] == {"MAE": [4.0, 3.0, 25.0], "budget": {"PPO steps": 4096}} and m["C23"]["MAE"][2] == -5.0
    assert m["C24"] == {"before": 8.0, "after": 2.0, "improvement": 75.0, "budget": {"PPO steps": 4096}}
    assert m["C25"]["franka"]["units"][-1] == "m*180/pi" and m["C25"]["laikago"]["mae"][0] == [1.0, 0.5]
    assert (m["C26"]["improve"], m["C26"]["degrade"]) == (3, 8)                 # the unchanged joint is neither
    assert m["C27"]["percent"] == pytest.approx((25.0 * 9 - 5.0 * 12) / 21)
    assert judge("C22", paper_claims()["C22"]["paper"], m["C22"]).verdict == "not reproduced"   # 4.0 vs 7.51 before RL
