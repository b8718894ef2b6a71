"""lfpid.book.findings: each chapter's findings record follows the tables it is given."""
import dataclasses

import numpy as np
import pandas as pd
import pytest

from lfpid.book.chapter import glue_names
from lfpid.book.claims import paper
from lfpid.book.findings.rl import PAPER_EPISODE_REWARD, REWARD_CRITERION, RLFindings, rl_findings, spot_found
from lfpid.rate import DT


def _table(before, after, paired=4, episodes=5):
    row = {"MAE": before, "divergence rate": 0.2}
    return {"Meta-LF-PID": row, "Meta-LF-PID+RL": {"MAE": after, "divergence rate": 0.0},
            "improvement (%)": {"MAE": 100 * (before - after) / before, "paired episodes": paired, "episodes": episodes}}


def test_glue_names_spell_each_field_and_each_key_of_a_dict_field():
    @dataclasses.dataclass(frozen=True)
    class R:
        rl_imp: dict
        rl_first: str
    assert glue_names(R({"franka": 1.0, "laikago": 2.0}, "panda")) == {"rl-imp-franka": 1.0, "rl-imp-laikago": 2.0,
                                                                       "rl-first": "panda"}

    @dataclasses.dataclass(frozen=True)
    class Chapter:
        platforms: dict
        steps: int
    assert glue_names(Chapter({"franka": R({}, "a"), "kuka": R({"x": 1}, "b")}, 3)) == {
        "franka-rl-first": "a", "kuka-rl-imp-x": 1, "kuka-rl-first": "b", "steps": 3}


def _findings(qd, spot=None, policy_ms=1.0):
    terms = pd.DataFrame([{"platform": "franka", "controller": c, "e": 1.0, "qd": qd, "a": 0.5}
                          for c in ("Meta-LF-PID", "Meta-LF-PID+RL")])
    runs = [{"collect_seconds": 3.0, "update_seconds": 1.0}, {"collect_seconds": 1.0, "update_seconds": 1.0}]
    ablation = pd.DataFrame({"low_reward": [True, False, True], "diverged": [False, False, True]})
    scratch = pd.DataFrame({"MAE": [5.0, 3.0, 1.0, 0.5], "paired episodes": [5, 4, 5, 5]})
    measured = {"C28": {"fps": 1234.0}, "C31": {"ms": [policy_ms, 0.01]}}     # read, not recomputed from runs
    return rl_findings({"franka": _table(2.0, 1.0)}, spot or {}, terms, runs, ablation, scratch, "franka", "panda", 100, 0, 7,
                       2, 2, measured)


def test_rl_findings_follow_the_tables():
    f = _findings(qd=0.05)
    assert isinstance(f, RLFindings)
    assert f.rl_mae_meta == {"franka": 2.0} and f.rl_imp == {"franka": 50.0} and f.rl_paired == {"franka": 4}
    assert f.rl_div_meta == {"franka": 0.2} and f.rl_div_rl == {"franka": 0.0}
    assert f.rl_qd_share == pytest.approx(0.1 / 3.1) and f.rl_e_share == pytest.approx(2 / 3.1)
    assert f.rl_criterion_runs == 2 and f.rl_diverged_runs == 1 and f.rl_ablation_runs == 3 and f.rl_unstable == 7
    assert f.rl_scratch_mae == 3.0 and f.rl_scratch_meta_mae == 1.0 and f.rl_scratch_paired == 4
    assert f.rl_fps == 1234.0 and f.rl_policy_ms == 1.0 and f.rl_collect_share == pytest.approx((0.75 + 0.5) / 2)
    assert f.paper_imp == {"franka": paper("C22")["MAE"][2], "laikago": paper("C23")["MAE"][2]}
    assert f.paper_mae == paper("C21")
    assert f.spot_found == "No spot check ran at this profile."


def test_the_reward_criterion_phrase_turns_at_the_speed_penalty():
    assert _findings(qd=-REWARD_CRITERION).rl_criterion.startswith("is not met")
    assert _findings(qd=-REWARD_CRITERION + 1e-9).rl_criterion.startswith("says little here")


def test_the_reward_criterion_is_the_papers_episode_reward_per_step_as_training_divergence_applies_it():
    import inspect

    from lfpid import EPISODE_STEPS
    from lfpid.ppo import training_divergence
    assert REWARD_CRITERION == PAPER_EPISODE_REWARD / EPISODE_STEPS
    assert REWARD_CRITERION == inspect.signature(training_divergence).parameters["per_step_floor"].default
    f = _findings(qd=0.05)
    assert (f.paper_episode_reward, f.paper_episode_steps, f.rl_reward_floor) == (-200, 2000, -0.1)
    assert f.rl_criterion.endswith("stays short of -0.1 per step (-200 per 2000-step episode)")
    assert _findings(qd=0.5).rl_criterion == ("says little here: a mean reward below -0.1 per step (-200 per 2000-step "
                                              "episode) is reached by the speed penalty alone")


def test_the_latency_phrase_turns_at_the_control_period():
    assert _findings(qd=0.0, policy_ms=DT * 1e3 - 1e-9).rl_latency_fits == "within"
    assert _findings(qd=0.0, policy_ms=DT * 1e3).rl_latency_fits == "longer than"


def test_the_spot_check_says_what_it_found():
    assert spot_found({"franka": _table(2.0, 1.5)}, 1_000_000) == ("At the spot check's 1,000,000 steps, RL moves "
                                                                   "Franka's MAE from 2° to 1.5° (25.0 %).")


def test_the_wilcoxon_floor_is_the_exact_tests_smallest_p():
    from scipy.stats import wilcoxon

    from lfpid.statistics import wilcoxon_floor
    for n in (3, 5, 8):
        assert wilcoxon_floor(n) == pytest.approx(wilcoxon(list(range(1, n + 1)), method="exact").pvalue)


def _sweep_frames():
    """A sweep of platform "r" over every scenario and four seeds of two episodes: RL halves the MAE,
    except on seed 3, where its every episode of "mixed" diverged (that seed has no average); the
    printed figure is the book's times ten."""
    from lfpid.robustness import episode_frame, improvement_by_seed, paired_by_scenario, per_seed_mae
    from lfpid.representative import scenario_tables
    from lfpid.scenarios import SCENARIOS

    def ep(m, ok=True):
        return {"mae_deg": m, "mae_printed": 10 * m, "rmse_deg": m, "max_deg": m, "std_deg": 0.0, "stable": ok,
                "per_joint_mae": [m]}
    records = [{"robot": "r", "scenario": sc, "seed": s,
                "episodes": {"Meta-LF-PID": [ep(2.0 + s)] * 2,
                             "Meta-LF-PID+RL": [ep((2.0 + s) / 2, not (s == 3 and sc == "mixed"))] * 2}}
               for sc in SCENARIOS for s in range(4)]
    episodes = episode_frame(records)
    per_seed = per_seed_mae(episodes)
    tables = scenario_tables(per_seed, {"r": improvement_by_seed(per_seed, "r", SCENARIOS)}, SCENARIOS, episodes)
    paired = paired_by_scenario(per_seed, ["r"], SCENARIOS, rng=np.random.default_rng(0), episodes=episodes)
    return episodes, tables, paired


RULE = {"spearman_rho": 0.5, "spearman_ci": [0.1, 0.9], "spearman_p": 0.04, "low_cv_points": 1, "high_cv_points": 2,
        "high_cv_large_share": 0.5, "low_cv_minimal_share": 1.0, "points": 8}


def test_the_robustness_claims_take_table_6_as_printed_with_the_book_figure_beside():
    from lfpid.book.findings.robustness import robustness_claims_of
    from lfpid.robustness import divergence_summary
    episodes, tables, paired = _sweep_frames()
    points = pd.DataFrame({"robot": ["r", "r-variant"], "mean per-joint MAE (deg)": [3.0, 4.0],
                           "RL improvement (%)": [50.0, 40.0]})
    m = robustness_claims_of(episodes, tables, paired, RULE, points, "r", 500)
    assert tables.seed == {"r": 1} and m["C34"]["representative_seed"] == 1          # seeds 0-2 gain 50 %: the middle one
    assert m["C32"]["none"] == [30.0, 15.0, 50.0] and m["C32"]["book_figures"]["revolute joints"]["none"] == [3.0, 1.5, 50.0]
    assert m["C32"]["budget"] == {"PPO steps": 500} and m["C33"]["n"] == {"seeds": 4, "seeds_without_pairs": 1}
    assert m["C33"]["percent"][0] == pytest.approx(50.0) and m["C33"]["divergence"] == divergence_summary(episodes, "r")
    assert m["C35"]["r"]["mixed"]["diverged_after"] == 1 and m["C35"]["r"]["none"]["pairs"] == 4
    assert m["C36"]["spearman_rho"] == 0.5 and m["C37"]["r"] == {"mean_per_joint_mae": 3.0, "rl_improvement": 50.0}


def test_robustness_findings_follow_the_sweep():
    from lfpid.book.findings.robustness import robustness_findings
    from lfpid.book.measured import robustness_claims
    effects = {"r": {"none": {"ci": [1.0, 2.0]}, "payload": {"ci": [-2.0, -1.0]}, "mixed": {"ci": [-1.0, 1.0]}}}
    measured = robustness_claims({"none": [1.0, 0.9, 10.0]}, {0: 1.0, 1: float("nan"), 2: 3.0}, 2, effects, RULE,
                                 {"r": {"mean_per_joint_mae": 0.1, "rl_improvement": 7.0}},
                                 divergence={"Meta-LF-PID": 0.0, "Meta-LF-PID+RL": 0.1, "paired_episodes": 9,
                                             "episodes": 10}, ppo_steps=100)
    f = robustness_findings(measured, "r", "panda", 10, {"IQM (%)": 2.0, "IQM CI": [1.0, 3.0]}, [0.5, 1.0],
                            [0.3, 0.1, 0.2], 3)
    assert f.ceiling_out == 2 and f.ceiling_n == 8 and f.rob_failed_seeds == 1 and f.rob_rep_seed == 2
    assert f.rob_helps == "1 of the 3 scenarios (none)" and f.rob_hurts == "1 of the 3 scenarios (payload)"
    # the seeds' average and its spread are C33's, not computed again
    assert [f.rob_avg_imp, f.rob_avg_imp_std] == measured["C33"]["percent"] == [2.0, pytest.approx(2 ** 0.5)]
    assert f.rob_share_helps == 0.75 and f.rob_div_rl == 0.1 and f.rob_paired == 9 and f.rob_platform == "panda"
    assert f.rob_min_mae == 0.1 and f.rob_max_mae == 0.3 and f.rob_min_p == 0.25
    assert f.rob_iqm_ci == "95 % interval [1.00 %, 3.00 %]" and f.paper_avg_imp == paper("C33")["percent"][0]


def test_meta_findings_count_the_runs_and_set_each_platform_beside_de():
    from lfpid.book.findings.meta import meta_findings
    from lfpid.meta import ABLATIONS
    runs = pd.DataFrame([{"controller": c, "robot": r, "stable": s, "refused": f} for c, r, s, f in (
        ("Meta-LF-PID (random split)", "kuka", False, False), ("Meta-LF-PID (random split)", "franka", True, False),
        ("Meta-LF-PID (random split, checked)", "kuka", False, True),
        ("Meta-LF-PID (random split, checked)", "franka", True, False), ("DE on the platform", "kuka", True, False))])
    history = {"best_epoch": 4, "epochs": 9, "train_loss": [2.0, 1.0], "val_loss": [3.0, 1.0, 1.5]}
    f = meta_findings(12, 330, {ABLATIONS[0]: 20.0, ABLATIONS[2]: 18.0}, 25.0, runs, [1.0, 0.5, None], [None, None, "x"],
                      0.2, history, {"kuka": 30.0, "franka": 10.0}, {"kuka": 20.0, "franka": 15.0},
                      {"kuka": 2.0, "franka": 1.0}, {"kuka": 1.0, "franka": 1.0})
    assert f.varying_consequents == 6 and f.constant_columns == 318 and f.aug_vs_mean == "below"
    assert f.ks_vs_aug == "below" and f.meta_runs == 2 and f.meta_diverged == 1 and f.meta_diverged_robots == "kuka"
    assert f.checked_runs == 1 and f.checked_diverged == 0 and f.backoffs == 1 and f.refused == 1 and f.predictions == 3
    assert f.best_epoch == 5 and f.train_loss_ratio == 0.5 and f.val_loss_rise == 1.5 and f.lopo_higher == 1
    assert f.zero_shot_vs_de == "less accurate than DE on kuka; at least as accurate as DE on franka"
    assert f.lopo_vs_de == {"kuka": 2.0, "franka": 1.0} and glue_names(f)["mae-lopo-kuka"] == 2.0


def test_labelling_findings_audit_and_cost():
    from lfpid.book.findings.dataset import labelling_findings
    audit = pd.DataFrame({"label": [1.0, 2.0], "pid": [2.0, 1.0], "zn": [3.0, 3.0], "perturbed_min": [1.2, 1.0],
                          "improving_share": [0.0, 0.5]})
    cost = {"cut_short_share": 0.3, "steps_per_s_per_worker": 500.0}
    speed = {"labelling_per_variant_slowdown_2_workers": 1.25, "labelling_speedup_2_workers": 1.5}
    f = labelling_findings([0.1, 0.2, 0.3], audit, 1, 3, cost, speed,
                           {"labelling_ratio": 0.8, "labelling_pid_loop_steps_per_s": 1000.0}, 120.0)
    assert f.rmse_mean == pytest.approx(0.2) and f.rmse_ratio == pytest.approx(f.paper_rmse_mean / 0.2)
    assert f.beats_pid == 1 and f.beats_zn == 2 and f.n_audit_total == 2 and f.improving_share == 0.25
    assert f.best_gain == pytest.approx(0.5) and f.speedup_cap == 1.6 and f.parallel_share == pytest.approx(0.9375)
    assert f.worker_ratio == 0.5 and f.wall_minutes == 2.0 and f.paper_evals == paper("C13")["evals"]
    worse = labelling_findings([0.1], audit.assign(perturbed_min=[2.0, 3.0]), 1, 3, cost, speed,
                               {"labelling_ratio": 0.8, "labelling_pid_loop_steps_per_s": 1000.0}, 0.0)
    assert worse.best_gain == 0.0                                   # no perturbation improved: no gain, not a loss


def test_filtering_findings_count_what_the_filter_kept():
    from lfpid.book.findings.dataset import filtering_findings
    rows = [{"rmse": 1.0, "kept": True, "kept_by_minimum": False}, {"rmse": 40.0, "kept": False, "kept_by_minimum": False},
            {"rmse": 35.0, "kept": True, "kept_by_minimum": True}]
    f = filtering_findings(rows, 30.0, 1, {"explained_pre": 0.9, "retention": 0.99})
    assert (f.n_generated, f.n_kept, f.n_rejected, f.n_by_minimum, f.label_max) == (3, 2, 1, 1, 40.0)
    assert f.rejected_share == pytest.approx(1 / 3) and (f.paper_generated, f.paper_rejected) == (
        paper("C01"), paper("C03")["count"])
    assert f.paper_rejected_share == pytest.approx(paper("C03")["percent"] / 100)


def test_released_findings_set_each_platform_beside_the_paper():
    from types import SimpleNamespace


    from lfpid.book.findings.released import released_findings, released_platform
    from lfpid.released import FACTORS, MATCH_DEG, Factor
    robot = SimpleNamespace(urdf="/x/panda.urdf", effort=np.array([87.0, 87.0]), revolute=np.array([True, True]))
    steps = ["book", *(f[0] for f in FACTORS)]
    factors = [Factor(s, {}, {}, "book", 0.1 * 2 ** k, True, 1, []) for k, s in enumerate(steps)]
    joints = [{"joint": 1, "released - paper": MATCH_DEG / 2, "leaves limits": True, "paper": 1.0},
              {"joint": 2, "released - paper": 2 * MATCH_DEG, "leaves limits": False, "paper": 9.0}]
    compared = [{"setting": "paper", "adapted": "scales", "before (deg)": 7.51, "improvement (%)": 16.6},
                {"setting": "book", "adapted": "scales", "before (deg)": 0.1, "improvement (%)": 2.0},
                {"setting": "released", "adapted": "gains", "before (deg)": 3.0, "improvement (%)": 16.0},
                {"setting": "released", "adapted": "scales", "before (deg)": 3.0, "improvement (%)": 1.0}]
    rl = {"gains": {"start MAE (deg)": 3.0, "adapted MAE (deg)": 2.5}}
    p = released_platform("franka", robot, {"kp": 0.3, "kd": 1.0}, 3.0, 0.1, joints, [1.0, 0.0], factors, compared, rl)
    printed = paper("C21")["franka"]
    assert p.paper == printed and p.vs_paper == f"{printed / 3.0:.1f} times below the paper's"
    assert p.vs_book == pytest.approx(30.0)
    assert (p.near, p.near_n, p.outside, p.outside_near) == ("joint 1", 1, "joint 1", "joint 1")
    assert p.held == "joint 1" and p.held_free == "no joint" and p.urdf == "panda.urdf"
    assert p.big_ratio == 2.0 and p.first == 0.1 and p.rel_imp_gains == 16.0
    above = released_platform("franka", robot, {"kp": 0.3, "kd": 1.0}, 9.0, 0.1, joints, [1.0, 0.0], factors, compared, rl)
    assert p.headroom.startswith("within") and above.vs_paper == f"{9.0 / printed:.1f} times above the paper's"
    f = released_findings({"franka": p}, [1.0, 3.0], 100)
    names = glue_names(f)
    assert names["franka-mae"] == 3.0 and names["still-mean"] == 2.0 and names["rl-steps"] == 100


def test_ablation_findings_say_which_way_the_order_runs_against_the_paper():
    from lfpid.book.findings.ablations import ablation_findings
    from lfpid.meta import ABLATIONS
    d1 = pd.DataFrame({"subset": ["scales", "both"], "improvement (%)": [1.0, 3.0], "diverged runs": [0, 2], "runs": [5, 5]})
    reverse = ablation_findings({ABLATIONS[0]: 18.8, ABLATIONS[2]: 18.7}, 87, d1)
    assert reverse.ks_vs_full == "below" and reverse.ks_direction == "the reverse of the paper's order"
    same = ablation_findings({ABLATIONS[0]: 3.0, ABLATIONS[2]: 8.0}, 87, d1)
    assert same.ks_vs_full == "not below" and same.ks_direction == "the paper's order"
    assert (same.best_subset, same.diverged_total, same.runs_total, same.paper_ks) == ("both", 2, 10, paper("C17")["K_s_only"])


def test_beyond_findings_count_the_zoo_the_check_and_the_searches():
    from lfpid import worth
    from lfpid.book.findings.beyond import beyond_findings
    from lfpid.transfer import TUNED, Choice
    zoo = pd.DataFrame({"kind": ["arm", "arm", "hand"], "friction max": [0.1, 0.3, 0.0], "damping max": [0.0, 0.2, 0.1],
                        "effort 0 / absent": [0, 1, 2], "mimic": [0, 0, 1], "massless frames": [0, 0, 0],
                        "point masses": [1, 0, 0]})
    rates = {c: {"stable robots": k, "refused": 10 - k, "diverged runs": 0}
             for k, c in enumerate((TUNED, "wide", "default PID", "manual fuzzy-PID", "Z-N", "DE"))}
    warm, pid, scratch = worth.STARTS
    curves = {warm: {"median saved": 40.0, "reached": 3}, pid: {"median saved": -5.0, "reached": 1},
              "seconds": {warm: 1.0, pid: 1.0, scratch: 9.0}}
    f = beyond_findings(zoo, Choice(TUNED, {TUNED: 1.5}, {TUNED: 0}, "why"), 6, 13, 10, rates, "wide", 1,
                        {TUNED: 2.0, "wide": 3.0, "default PID": 4.0}, 5, 3, {TUNED: 1, "wide": 2}, curves, 4, 64, 128,
                        [1.0, 2.0, np.nan, 4.0], [0.1, 0.3, 0.2])
    assert (f.zoo_size, f.zoo_fallback, f.zoo_quirky, f.zoo_kinds) == (3, 2, 2, "2 arm, 1 hand")
    assert f.zoo_friction == 0.3 and f.meta_refused == 10 and f.de_stable == 5 and f.wide_stable == 1
    assert f.shipped_model == TUNED and f.shipped_ratio == 1.5 and f.wide_goals_met == 2
    assert f.zero_median_score == 2.0 and f.warm_saved == 40.0 and f.pid_reached == 1 and f.de_seconds == 9.0
    assert f.check_median == pytest.approx(0.2) and f.check_max == 0.3 and f.paper_de_min == "-".join(
        f"{m:g}" for m in paper("C38")["de_minutes"])
