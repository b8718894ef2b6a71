"""The named settings: the book's loop unchanged, the released code's regime as specified."""
import dataclasses
import math

import numpy as np
import pytest
from conftest import one_joint_urdf

from lfpid import bullet, simulation
from lfpid.controller import Controller, gain_units
from lfpid.errors import LfpidError
from lfpid.metrics import released_metrics, tracking_metrics
from lfpid.references import random_reference, released_reference
from lfpid.robots import load_robot
from lfpid.settings import BOOK, RELEASED_FORCE, SETTINGS, Setting
from lfpid.simulation import released_rollout, rollout

RELEASED = SETTINGS["released"]

def _one(tmp_path, kind="revolute", lower=-3.0, upper=3.0, effort=1000.0, com=0.0, axis="0 0 1"):
    path = tmp_path / f"one_{kind}_{effort}_{com}.urdf"
    path.write_text(one_joint_urdf(kind, j=0.05, com=com, axis=axis, lower=lower, upper=upper, effort=effort))
    return load_robot(str(path))


@pytest.fixture
def prismatic(tmp_path):
    """A finger-like slider: 0-0.04 m along the horizontal x axis (no gravity load), 20 N."""
    return _one(tmp_path, "prismatic", 0.0, 0.04, 20.0, axis="1 0 0")


def test_named_settings():
    assert SETTINGS["book"] == BOOK == Setting()
    assert RELEASED == Setting(actuation="position", gains="shared", units="raw", force=100.0, reference="released",
                               start="zero", velocity_target="zero", metric="released", divergence="nonfinite")
    for bad in ({"actuation": "velocity"}, {"gains": "per_leg"}, {"force": -1.0}, {"force": "max"},
                {"force": math.inf}, {"metric": "rad"}):
        with pytest.raises(LfpidError):
            Setting(**bad)


def test_released_metric_counts_metres_as_degrees():
    """A prismatic joint's metres enter the released MAE times 180/pi (57.3) as "degrees"; the book
    keeps it out of the degree MAE and reports it in mm."""
    t = np.arange(100)
    error = np.stack([np.full(100, 0.02), 0.01 * np.sin(t)], axis=1)      # a revolute joint (rad), a finger (m)
    revolute = np.array([True, False])
    rel, book = released_metrics(error, revolute), tracking_metrics(error, revolute)
    finger = np.abs(error[:, 1]).mean()
    assert rel.per_joint[1]["mae"] == pytest.approx(finger * 57.29578, rel=1e-6)
    assert rel.per_joint[1]["unit"] == "m*180/pi" and rel.per_joint[0]["unit"] == "deg"
    assert rel.mae_deg == pytest.approx((math.degrees(0.02) + math.degrees(finger)) / 2, rel=1e-12)
    assert rel.overall_deg == pytest.approx(np.degrees(np.linalg.norm(error, axis=1)).mean(), rel=1e-12)
    assert book.mae_deg == pytest.approx(math.degrees(0.02)) and book.mae_mm == pytest.approx(1000 * finger)
    assert math.isnan(released_metrics(error, revolute, stable=False).mae_deg)


def test_released_run_on_a_prismatic_joint_reports_its_metres_as_degrees(prismatic):
    run = released_rollout(prismatic, 0.1, 1.0, steps=480)
    mean_m = np.abs(run.trace.error[:, 0]).mean()
    assert run.trace.stable and mean_m > 0.05                   # the slider cannot follow a 0.3 m sinusoid
    assert run.mae_deg == pytest.approx(math.degrees(mean_m), rel=1e-12)
    assert math.isnan(run.book.mae_deg) and run.book.mae_mm == pytest.approx(1000 * mean_m, rel=1e-12)


def test_released_reference_is_the_fixed_sinusoid_not_clipped(robots, prismatic):
    franka = robots["franka"]
    t = np.arange(2000) / 240
    q, qd = released_reference(franka).at(t)
    i = np.arange(franka.n_dof)
    np.testing.assert_allclose(q, 0.3 * np.sin(2 * np.pi * 0.5 * t[:, None] + 0.5 * i), rtol=0, atol=1e-15)
    np.testing.assert_allclose(qd, 0.3 * np.pi * np.cos(np.pi * t[:, None] + 0.5 * i), rtol=0, atol=1e-14)
    upper = np.array([j.upper for j in franka.joints])
    assert np.all(q.max(axis=0)[[3, 7, 8]] > upper[[3, 7, 8]] + 0.2)   # joint 4 (upper 0) and the 4 cm fingers
    # the run follows that reference, unclipped; the slider stays inside its 0-0.04 m, from rest at 0
    run = released_rollout(prismatic, 0.1, 1.0, steps=480)
    np.testing.assert_allclose(run.trace.q_ref[:, 0], 0.3 * np.sin(np.pi * np.arange(480) / 240), atol=1e-15)
    assert run.trace.q[0, 0] == 0.0 and run.trace.q_ref[:, 0].max() > 0.29
    assert -1e-3 < run.trace.q[:, 0].min() and run.trace.q[:, 0].max() < 0.04 + 1e-3


def test_shared_raw_gains_and_force_100_reach_every_joint(robots, monkeypatch):
    """What the released loop hands PyBullet: Kp and Kd on every joint as given, force 100 on
    every joint (Franka's URDF says 87, 12 and 20), the reference as target, velocity target 0."""
    franka = robots["franka"]
    assert set(franka.effort) == {87.0, 12.0, 20.0}
    calls = []
    real = simulation.pb.setJointMotorControlArray

    def spy(*args, **kw):
        calls.append((args, kw))
        return real(*args, **kw)

    monkeypatch.setattr(simulation.pb, "setJointMotorControlArray", spy)
    run = released_rollout(franka, 0.07, 0.9, steps=5)
    motor = [(a, kw) for a, kw in calls if a[2] == simulation.pb.POSITION_CONTROL]
    assert len(motor) == 5
    n = franka.n_dof
    for t, (_, kw) in enumerate(motor):
        assert kw["positionGains"] == [0.07] * n and kw["velocityGains"] == [0.9] * n
        assert kw["forces"] == [RELEASED_FORCE] * n and kw["targetVelocities"] == [0.0] * n
        np.testing.assert_array_equal(kw["targetPositions"], run.trace.q_ref[t])
    g = RELEASED.pid_gains(franka, 0.07, 0.9)
    np.testing.assert_array_equal(g, np.array([[0.07] * n, [0.0] * n, [0.9] * n]))
    with pytest.raises(LfpidError, match="shared"):
        RELEASED.pid_gains(franka, np.full(n, 0.07), 0.9)
    # per joint in book units: the normalised gains times each joint's unit
    np.testing.assert_allclose(BOOK.pid_gains(franka, 1.0, 2.0), np.array([1.0, 0.0, 2.0])[:, None] * gain_units(franka))


def test_force_100_overrides_the_urdf_effort(tmp_path):
    """A 2 kg arm 0.5 m out on a horizontal axis needs 9.8 N m against gravity: its URDF's 1 N m
    lets it fall, the released force of 100 holds it on the reference."""
    arm = _one(tmp_path, effort=1.0, com=0.5, axis="0 1 0")
    assert arm.effort.tolist() == [1.0]
    np.testing.assert_array_equal(RELEASED.effort(arm), [100.0])
    held = released_rollout(arm, 0.5, 1.0, steps=480)
    fallen = released_rollout(arm, 0.5, 1.0, steps=480, setting=dataclasses.replace(RELEASED, force="urdf"))
    assert held.mae_deg < 2.0 and fallen.mae_deg > 10 * held.mae_deg
    # under torque actuation the fixed force is the controller's saturation
    assert Setting(force=100.0).controller(arm, 1.0, 2.0).effort.tolist() == [[100.0]]


#: Franka, the default PID, the reference of rng 3, 240 steps: figures measured before settings existed.
BOOK_BEFORE = {"torque": (197.2199873795342, 0.2478271538909112, 0.7358021307372504, -2081.4150895938947),
               "position": (197.62104609375234, 0.07352734198126147, 0.3401986116804635, -5666.3481863976485)}


@pytest.mark.parametrize("actuation", ["torque", "position"])
def test_the_book_setting_is_the_loop_as_before(robots, actuation):
    r = robots["franka"]
    ref = random_reference(r, np.random.default_rng(3))
    tr = rollout(r, Controller.pid(r), ref, 240, setting=dataclasses.replace(BOOK, actuation=actuation))
    m = tr.metrics()
    got = (float(tr.q.sum()), m.mae_deg, m.mae_mm, float(tr.tau.sum()))
    assert got == pytest.approx(BOOK_BEFORE[actuation], rel=1e-9, abs=0)
    if actuation == "torque":
        np.testing.assert_array_equal(rollout(r, Controller.pid(r), ref, 240).q, tr.q)    # the default


def test_released_rollout_with_the_book_reference_needs_a_generator(robots):
    kuka = robots["kuka"]
    book_ref = dataclasses.replace(RELEASED, reference="book", metric="book")
    with pytest.raises(LfpidError, match="random generator"):
        released_rollout(kuka, 0.1, 1.0, steps=10, setting=book_ref)
    run = released_rollout(kuka, 0.1, 1.0, steps=10, setting=book_ref, rng=np.random.default_rng(0))
    assert run.mae_deg == run.book.mae_deg


def test_a_reused_plant_returns_to_torque_control_after_position_actuation(robots):
    """PyBullet keeps a body's last POSITION_CONTROL motors: a torque run on a plant that ran under
    position actuation must trace exactly as on a fresh one."""
    r = robots["franka"]
    ref = random_reference(r, np.random.default_rng(3))
    fresh = rollout(r, Controller.pid(r), ref, 240)
    with bullet.client() as cid:
        plant = simulation.Plant(r, cid)
        released_rollout(r, 0.1, 1.0, steps=50, plant=plant)
        assert plant.position_motors
        again = rollout(r, Controller.pid(r), ref, 240, plant=plant)
    np.testing.assert_array_equal(again.q, fresh.q)
