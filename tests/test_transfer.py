"""The transfer study: a failed controller is counted, never averaged away; the goals' rules at
their edges; the baselines sound on the platforms; a study that resumes."""
import json
import math
import re
from dataclasses import replace

import numpy as np
import pytest

from lfpid import transfer, widening
from lfpid.profile import Budget
from lfpid.controller import Theta, manual_fuzzy_theta
from lfpid.transferrow import AcceptanceFigures, ControllerRun, RobotRow, Tuning, read_row


def entry(mae, runs=2, refused=None, diverged=0):
    maes = [mae] * runs if mae is not None else [None] * runs
    if diverged:
        maes[:diverged] = [None] * diverged
    ok = all(m is not None for m in maes)
    return ControllerRun(backoff=None if refused else 1.0, refused=refused, check_seconds=1.0, runs=runs,
                         diverged=diverged, failures=["joint 0 (j): |speed| 60 over 50 at step 3 (0.013 s)"] * diverged,
                         mae_deg=maes, mae_deg_mean=float(np.mean(maes)) if ok else None)


def robot(name, controllers, infeasible=None, tuning=None):
    return RobotRow(robot=name, n_dof=3, urdf=f"{name}.urdf", mass_kg=1.0, infeasible=infeasible, friction_max=0.1,
                    damping_max=0.0, effort_fallback=0, tuning=tuning, seconds=1.0, controllers=controllers)


def row(name, meta, pid=1.0, de=0.1, infeasible=None):
    return robot(name, {"Meta-LF-PID": meta, "default PID": entry(pid), "manual fuzzy-PID": entry(pid),
                        "Z-N": entry(pid), "DE": entry(de)}, infeasible)


def test_a_failed_controller_counts_as_failed_and_its_ratio_is_infinite():
    rows = [row("a", entry(0.1)), row("b", entry(0.2, diverged=1)),
            row("c", entry(None, refused="no stable controller for c: after 8 back-offs ...: joint 1 ..."))]
    rates = transfer.stability_rates(rows)["Meta-LF-PID"]
    assert (rates["stable robots"], rates["refused"], rates["diverged runs"], rates["runs"]) == (1, 1, 1, 6)
    assert rates["stable run share"] == pytest.approx(3 / 6)       # 2 + 1 + 0: the refused robot's runs all failed
    assert [transfer.ratio_to_optimum(r, "Meta-LF-PID") for r in rows] == [1.0, math.inf, math.inf]
    misses = transfer.zero_shot_failures(rows)
    assert [m["robot"] for m in misses] == ["b", "c"]
    assert misses[0]["why"].startswith("1 of 2 runs diverged; first: joint 0") and misses[1]["why"].startswith("after 8")


def test_a_robot_where_de_failed_is_left_out_of_the_ratio_and_counted():
    rows = [row("a", entry(0.1)), row("b", entry(0.1), de=None)]
    rows[1] = replace(rows[1], controllers={**rows[1].controllers, "DE": entry(None, diverged=2)})
    g = transfer.goals(rows)
    assert math.isnan(transfer.ratio_to_optimum(rows[1], "Meta-LF-PID"))
    assert (g["judged against DE"], g["DE failed"], g["within ratio share"]) == (1, 1, 1.0)


def test_the_ratio_goal_holds_at_its_share_and_fails_just_below():
    def zoo(outside):
        return [row(f"r{k}", entry(0.1 * (2.01 if k < outside else 2.0))) for k in range(10)]
    assert transfer.goals(zoo(1))["goal ratio met"]                       # 9 of 10 within 2x: 90 %
    assert not transfer.goals(zoo(2))["goal ratio met"]                   # 8 of 10
    assert transfer.goals(zoo(0))["within ratio share"] == 1.0            # exactly 2x is within


def test_zero_shot_must_match_the_default_pid_on_every_robot():
    assert transfer.goals([row("a", entry(0.5), pid=0.5)])["goal default PID met"]
    assert not transfer.goals([row("a", entry(0.51), pid=0.5)])["goal default PID met"]
    beaten = row("b", entry(0.9), pid=None)
    beaten = replace(beaten, controllers={**beaten.controllers, "default PID": entry(None, diverged=1)})  # counts as beaten
    assert transfer.goals([beaten])["as good as default PID"] == 1
    assert not transfer.goals([row("c", entry(None, diverged=1))])["goal default PID met"]
    assert not transfer.goals([row("c", entry(0.1, diverged=1))])["goal divergences met"]


def test_the_frame_keeps_failures_visible():
    df = transfer.frame([row("a", entry(None, diverged=2)), row("b", entry(0.2))], {"b": "arm"})
    assert df.kind.tolist() == ["platform", "arm"]
    assert math.isnan(df["Meta-LF-PID"][0]) and math.isinf(df["Meta-LF-PID /DE"][0])
    assert df["Meta-LF-PID /DE"][1] == pytest.approx(2.0)


def test_the_baselines_pass_the_check_unchanged_on_kuka_and_laikago(robots):
    """There the commissioning changes nothing: the book's baselines are the hand-set ones. On
    Franka the hand-set gains leave a finger sagging and lagging by more than half its few
    millimetres of swing, so the check refuses them for not tracking (a finding, not a failure)."""
    for name in ("kuka", "laikago"):
        r = robots[name]
        for theta in (Theta.default(r.n_dof), manual_fuzzy_theta(r.n_dof)):
            c = transfer.commissioned(r, theta)
            assert c["refused"] is None and c["backoff"] == 1.0, (name, c["refused"])
    c = transfer.commissioned(robots["franka"], Theta.default(9))
    assert c["theta"] is None and "after 0 back-offs" in c["refused"]
    assert re.search(r"joint [89] \(panda_finger_joint[12]\): mean \|error\| [\d.]+ over the [\d.]+ a joint that "
                     r"follows this reference shows", c["refused"]), c["refused"]


def test_ziegler_nichols_is_commissioned_or_refused_for_not_tracking(robots):
    """Z-N's own fallback (rules, less Ki, a slower loop) leaves gains that never diverge in the
    check; where that fallback made the loop too slow to follow the references, the check says so."""
    from lfpid.baselines import ziegler_nichols
    for name in ("franka", "kuka", "laikago"):
        r = robots[name]
        c = transfer.commissioned(r, Theta.of_pid(r, ziegler_nichols(r, seed=0).gains))
        assert c["refused"] is None or ("after 0 back-offs" in c["refused"] and "mean |error|" in c["refused"]), \
            c["refused"]


def test_the_study_runs_every_controller_and_resumes(tmp_path, monkeypatch):
    from lfpid.zoo import generate
    entries = generate(1, 5, tmp_path / "zoo")
    urdfs = [str(tmp_path / "zoo" / entries[0]["file"])]
    budget = Budget(population=5, generations=1, polish_evals=2, steps=120)
    predict = lambda robot: manual_fuzzy_theta(robot.n_dof)    # noqa: E731
    predictors = {"Meta-LF-PID": predict}
    rows = transfer.study(urdfs, predictors, tmp_path, budget, 0, references=2, steps=240, progress=False)
    assert len(rows) == 1 and set(rows[0].controllers) == set(transfer.CONTROLLERS)
    assert all(len(e.mae_deg) == 2 for e in rows[0].controllers.values())
    assert isinstance(rows[0].tuning, Tuning) and rows[0].tuning.de_evals > 0
    assert read_row(tmp_path / "rows" / f"{rows[0].robot}.json") == rows[0]
    def redone(**task):
        raise RuntimeError("redone")
    monkeypatch.setattr(transfer, "robot_row", redone)
    assert transfer.study(urdfs, predictors, tmp_path, budget, 0, references=2, steps=240, progress=False) == rows
    with pytest.raises(RuntimeError, match="redone"):       # another size is another key: the row is redone
        transfer.study(urdfs, predictors, tmp_path, budget, 0, references=3, steps=240, progress=False)


def test_a_row_written_and_read_back_is_the_same_row(tmp_path):
    """A refused controller's figures (None) and a study without the baselines (no tuning) come
    back as they went, the controllers in their order, the store's key aside."""
    from lfpid.cache import store
    refused = entry(None, refused="no stable controller for a: after 8 back-offs ...")
    assert (refused.backoff, refused.mae_deg, refused.mae_deg_mean) == (None, [None, None], None)
    rows = [robot("a", {"Meta-LF-PID": refused, "default PID": entry(0.5, diverged=1), "DE": entry(0.25)},
                  tuning=Tuning("classic", 0.7, "deg", 12)),
            robot("b", {"default PID": entry(0.5)}, infeasible="b cannot do the paper's task: ..."),
            robot("c", {"default PID": replace(entry(0.5), acceptance=AcceptanceFigures(
                False, 1.2, -0.1, 0.0, None, 0.4, "unstable with 1 sample of delay at the nominal pose: ..."))})]
    for r in rows:
        store(tmp_path / f"{r.robot}.json", r.as_record(), "key")
        back = read_row(tmp_path / f"{r.robot}.json")
        assert back == r and list(back.controllers) == list(r.controllers)
    assert json.loads((tmp_path / "a.json").read_text())["controllers"]["Meta-LF-PID"]["mae_deg_mean"] is None


def test_a_stored_row_of_other_fields_is_not_taken_as_done(tmp_path, monkeypatch):
    """An extra or a missing field, in the row, its tuning or a controller's run: the row is
    recomputed, as a row of another version would be; a whole one is read back."""
    budget = Budget(population=5, generations=1, polish_evals=2, steps=120)
    made = robot("kuka", {"default PID": entry(0.5)})
    computed = []

    def fake(**task):
        computed.append(task["urdf"])
        return made

    def study():
        return transfer.study(["kuka"], {}, tmp_path, budget, 0, references=1, steps=10, progress=False,
                              baselines=False)
    monkeypatch.setattr(transfer, "robot_row", fake)
    assert study() == [made] and study() == [made] and len(computed) == 1
    path, = (tmp_path / "rows").glob("*.json")
    damages = [lambda rec: {**rec, "extra": 1}, lambda rec: {k: v for k, v in rec.items() if k != "seconds"},
               lambda rec: {**rec, "tuning": {"zn_rule": "classic"}},
               lambda rec: {**rec, "controllers": {"default PID": {**rec["controllers"]["default PID"], "extra": 1}}},
               lambda rec: {**rec, "controllers": {"default PID": {"mae_deg": [0.5]}}},
               lambda rec: {**rec, "controllers": [0.5]}]
    for k, damage in enumerate(damages):
        path.write_text(json.dumps(damage(json.loads(path.read_text()))))
        assert study() == [made] and len(computed) == k + 2, k
    assert study() == [made] and len(computed) == len(damages) + 1


def test_the_widened_set_keeps_only_controllable_variants_that_pass_the_paper_checks(tmp_path):
    from lfpid.artifacts import write_json
    from lfpid.labels import Label
    folder = tmp_path / "set"
    ok = {"passed": True, "value": None}
    variants = [{"id": vid, "urdf": "kuka", "checks": {"mass_matrix_pd": ok, "energy_drift": ok,
                                                       "velocity_limits": {"passed": False, "value": 3.0}}}
                for vid in ("a", "b", "c", "d")]
    variants[3]["checks"]["energy_drift"] = {"passed": False, "value": 0.2}
    (folder / "labels").mkdir(parents=True)
    (folder / "kuka").write_text("")            # read_variants wants each URDF to exist
    write_json(folder / "variants.json", variants)
    labels = {"a": (1.0, True), "b": (30.0, True), "c": (29.9, False), "d": (1.0, True)}
    write_json(folder / "labels.json", {k: {} for k in labels})
    for vid, (rmse, stable) in labels.items():
        write_json(folder / "labels" / f"{vid}.json", Label(vid, f"params/{vid}.json", [], rmse, "deg", stable, 1, 1, 0, 1.0,
                                                           0.0, [], 7, "kuka", "kuka"))
    assert widening.controllable([folder], 30.0) == {"a"}       # b at the threshold, c unstable, d fails a check


def test_a_commissioned_baseline_on_zoo_robots_is_refused_or_stable_on_fresh_references(tmp_path):
    """On zoo robots the default PID, the manual fuzzy-PID and Z-N (finite gains: a joint without
    an oscillation period gets its natural one), once through the check, either are refused in one
    line or stay stable on 8 references the check never saw; most pass."""
    from lfpid.baselines import ziegler_nichols
    from lfpid.controller import Controller
    from lfpid.references import random_reference
    from lfpid.robots import load_robot
    from lfpid.simulation import rollout
    from lfpid.zoo import generate
    passed = 0
    for e in generate(3, 2, tmp_path):
        r = load_robot(str(tmp_path / e["file"]))
        zn = ziegler_nichols(r, seed=0)
        assert np.all(np.isfinite(zn.gains)) and np.all(zn.gains > 0), r.name
        for theta in (Theta.default(r.n_dof), manual_fuzzy_theta(r.n_dof), Theta.of_pid(r, zn.gains)):
            c = transfer.commissioned(r, theta)
            if c["refused"] is not None:
                assert c["theta"] is None and c["refused"].startswith(f"no stable controller for {r.name}")
                continue
            passed += 1
            rng = np.random.default_rng(31)
            for _ in range(8):
                trace = rollout(r, Controller.lfpid(r, c["theta"]), random_reference(r, rng), 1000)
                assert trace.stable, (r.name, trace.failure)
    assert passed >= 6


def test_parameters_that_make_no_controller_are_refused_with_the_reason(robots):
    r = robots["kuka"]
    with np.errstate(divide="ignore"):
        broken = Theta.of_pid(r, np.stack([np.ones(r.n_dof), np.zeros(r.n_dof), np.full(r.n_dof, np.inf)]))
    c = transfer.commissioned(r, broken)
    assert c["theta"] is None and c["backoff"] is None
    assert c["refused"].startswith("no controller for kuka: parameter vector holds") and "\n" not in c["refused"]


def test_a_platform_keeps_its_name_and_its_key_reads_its_urdf():
    budget = Budget(population=5, generations=1, polish_evals=2, steps=120)
    keys = {transfer.row_key(name, {}, budget, 0, 1, 10) for name in ("kuka", "franka")}
    assert len(keys) == 2 and transfer.row_key("kuka", {}, budget, 0, 1, 10) in keys


def test_the_model_is_chosen_by_its_failures_then_its_median_ratio_to_the_default_pid():
    def vrow(name, a, b, pid=1.0):
        return robot(name, {"A": a, "B": b, "default PID": entry(pid)})
    rows = [vrow("r1", entry(0.25), entry(0.5)), vrow("r2", entry(0.375), entry(0.625)),
            vrow("r3", entry(None, refused="no stable controller"), entry(0.75))]
    c = transfer.choose(rows, ["A", "B"])
    assert (c.model, c.median_ratio, c.failed) == ("B", {"A": 0.375, "B": 0.625}, {"A": 1, "B": 0})
    assert "3 validation-zoo robots" in c.why
    rows[2] = vrow("r3", entry(0.875), entry(0.75))         # without its refusal, A's smaller median wins
    assert transfer.choose(rows, ["A", "B"]).model == "A"
    assert transfer.choose([vrow("r", entry(0.5), entry(0.5))], ["B", "A"]).model == "B"    # a tie: the first
    both = vrow("r", entry(None, refused="x"), entry(0.5), pid=None)
    assert math.isnan(transfer.ratio_to_default(both, "A")) and transfer.ratio_to_default(both, "B") == 0.0


def test_a_validation_study_runs_the_predictions_and_the_default_pid_alone(tmp_path):
    from lfpid.zoo import generate
    entries = generate(1, 5, tmp_path / "zoo")
    urdfs = [str(tmp_path / "zoo" / entries[0]["file"])]
    budget = Budget(population=5, generations=1, polish_evals=2, steps=120)
    rows = transfer.study(urdfs, {"A": lambda robot: manual_fuzzy_theta(robot.n_dof)}, tmp_path, budget, 0,
                          references=2, steps=240, progress=False, baselines=False)
    assert list(rows[0].controllers) == ["A", "default PID"] and rows[0].tuning is None


def test_an_infeasible_robot_is_counted_apart_from_the_goals():
    rows = [row("a", entry(0.1)), row("b", entry(None, refused="x"), infeasible="b cannot do the paper's task: ...")]
    g = transfer.goals(rows)
    assert (g["robots"], g["infeasible robots"], g["refused robots"], g["goal default PID met"]) == (1, 1, 0, True)
    assert transfer.goal_rows(g, g)[1]["measured"] == "1 of 1 feasible robots"
    assert transfer.frame(rows)["feasible"].tolist() == [True, False]


def test_a_row_says_when_the_robot_cannot_do_the_task(tmp_path):
    from conftest import upright_urdf

    from lfpid.robots import load_robot
    assert transfer.infeasible_because(load_robot("kuka")) is None
    (tmp_path / "upright.urdf").write_text(upright_urdf(effort=0.001))
    weak = load_robot(str(tmp_path / "upright.urdf"))
    assert "cannot do the paper's task" in transfer.infeasible_because(weak)


def test_the_class_table_ranks_a_failure_worst_and_keeps_infeasible_robots_apart():
    rows = [row("a1", entry(0.2)), row("a2", entry(0.3)), row("a3", entry(None, refused="x")),
            row("h1", entry(2.0)), row("h2", entry(0.1), infeasible="h2 cannot do the paper's task"), row("kuka", entry(0.1))]
    kinds = {"a1": "arm", "a2": "arm", "a3": "arm", "h1": "hand", "h2": "hand"}
    table = {t["class"]: t for t in transfer.class_table(rows, kinds, ["Meta-LF-PID", "default PID"])}
    assert "default PID >= default PID" not in table["arm"] and "default PID /DE q1, median, q3" in table["arm"]
    assert list(table) == ["arm", "hand", "platform"]
    arm = table["arm"]
    assert (arm["robots"], arm["infeasible"]) == (3, 0)
    assert arm["Meta-LF-PID /DE q1, median, q3"] == "2.00, 3.00, inf"
    assert arm["Meta-LF-PID >= default PID"] == pytest.approx(2 / 3)
    hand = table["hand"]
    assert (hand["robots"], hand["infeasible"], hand["Meta-LF-PID >= default PID"]) == (2, 1, 0.0)


def figures(accepted=False, radius=1.2, damping=-0.1, pm=0.0, over=5.0, clamp=0.0, failure="unstable with 1 sample of "
            "delay at the nominal pose: spectral radius 1.2"):
    return AcceptanceFigures(accepted, radius, damping, pm, over, clamp, None if accepted else failure)


def test_the_acceptance_table_counts_and_takes_medians_over_the_checked_controllers():
    judged = lambda f: replace(entry(0.5), acceptance=f)          # noqa: E731
    rows = [robot("a", {"X": judged(figures(True, 0.9, 0.6, 40.0, 10.0, failure=None))}),
            robot("b", {"X": judged(figures(over=None))}),            # a step that diverged: infinite overshoot
            robot("c", {"X": judged(figures(radius=0.95, damping=0.2, pm=12.0, over=30.0,
                                            failure="lightly damped at test pose 1: a pole ..."))}),
            robot("d", {"X": judged(figures(radius=1.5))}),
            robot("e", {"X": entry(None, refused="no stable controller for e: ...")})]
    line = transfer.acceptance_table(rows, ["X"])[0]
    assert (line["passed the check"], line["accepted"]) == (4, 1)      # the refused one is not judged
    assert line["spectral radius, median"] == pytest.approx(1.2 / 2 + 0.95 / 2)
    assert line["step overshoot (%), median"] == pytest.approx(20.0)   # of 5, 10, 30 and the infinite one
    assert line["first failure, most often"] == "unstable with 1 sample of delay"


def test_acceptance_figures_read_the_test_itself(robots):
    """Kuka's default PID, whose loop one sample of delay drives unstable (`lfpid.acceptance`): the
    simulation with that delay agrees, its steps diverge and its hold sits at the effort clamp."""
    f = transfer.acceptance_figures(robots["kuka"], Theta.default(7))
    assert not f.accepted and f.spectral_radius > 1 and f.failure.startswith("unstable with 1 sample of delay")
    assert f.phase_margin_deg == 0.0 and f.overshoot_pct is None and f.clamp_share > 0.5
