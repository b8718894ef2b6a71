"""lfpid.bench: the sweep's throughput fields and where its time goes (behaviour, not speed)."""
import pytest

from lfpid.bench import PARTS, _part, sweep_bench


def test_sweep_bench_reports_the_ratio_fields_and_a_breakdown_that_sums_to_one():
    out = sweep_bench(steps=40, rounds=2, episodes=1)
    for k in ("sweep_steps_per_s_per_core", "pid_loop_steps_per_s", "raw_step_per_s", "floor_steps_per_s",
              "sweep_to_floor", "pid_to_floor"):
        assert out[k] > 0
    assert out["sweep_ratio"] > 0 and out["sweep_scenarios"][-1] == "mixed"
    parts = out["sweep_breakdown"]
    assert set(parts) == {*PARTS, "bookkeeping"} and sum(parts.values()) == pytest.approx(1.0)
    assert parts["simulation"] > 0 and parts["policy"] > 0 and parts["state read"] > 0


def test_the_floor_loop_really_steps_the_released_robot_under_gravity():
    import numpy as np

    from lfpid import bullet
    from lfpid.bench import floor_loop
    from lfpid.robots import load_robot
    from lfpid.simulation import Plant
    r = load_robot("franka")
    with bullet.client() as cid:
        plant = Plant(r, cid)
        assert floor_loop(plant, 120) > 0
        q = np.array([s[0] for s in bullet.pb.getJointStates(plant.body, r.joint_indices, physicsClientId=cid)])
    assert np.abs(q - r.nominal).max() > 1e-3        # zero torque: the arm falls, so every step ran


@pytest.mark.parametrize("func, part", [
    (("~", 0, "<built-in method pybullet.stepSimulation>"), "simulation"),
    (("~", 0, "<built-in method pybullet.getJointStates>"), "state read"),
    (("~", 0, "<built-in method pybullet.loadURDF>"), "cell setup"),
    (("/x/lfpid/policy.py", 56, "action"), "policy"),
    (("/x/lfpid/controller.py", 190, "_step"), "controller"),
    (("/x/lfpid/scenarios.py", 80, "apply"), "disturbance"),
    (("/x/lfpid/adapt_env.py", 257, "step"), "bookkeeping"),
])
def test_each_function_counts_to_its_part(func, part):
    assert _part(func) == part


def test_labelling_bench_times_an_objective_evaluation_beside_the_pid_loop():
    from lfpid.bench import labelling_bench
    out = labelling_bench(steps=240, rounds=2)
    assert out["labelling_eval_steps_per_s"] > 0 and out["labelling_pid_loop_steps_per_s"] > 0
    assert out["labelling_ratio"] > 0


def test_bench_reports_each_goal_it_measured_against_its_threshold(monkeypatch):
    import lfpid.bench as b
    from lfpid.bench import GOALS
    from lfpid.cli import cmd_bench
    from lfpid.cliargs import parser
    monkeypatch.setattr(b, "bench", lambda **k: {"ratio": 1.0})
    monkeypatch.setattr(b, "sweep_bench", lambda **k: {"sweep_ratio": GOALS["sweep_ratio"] - 1e-9})
    out = cmd_bench(parser().parse_args(["bench", "--sweep"]))
    assert out["goals"] == {"sweep_ratio": {"goal": 0.5, "measured": 0.5 - 1e-9, "met": False}}
    monkeypatch.setattr(b, "sweep_bench", lambda **k: {"sweep_ratio": GOALS["sweep_ratio"]})
    assert cmd_bench(parser().parse_args(["bench", "--sweep"]))["goals"]["sweep_ratio"]["met"]
