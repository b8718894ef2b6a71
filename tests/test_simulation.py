import numpy as np
import pytest

from lfpid.controller import Controller, gain_units
from lfpid.errors import LfpidError
from lfpid.references import random_reference
from lfpid.settings import Setting
from lfpid.simulation import rollout


@pytest.mark.parametrize("name", ["franka", "kuka", "laikago"])
def test_references_stay_inside_joint_limits(robots, name):
    r = robots[name]
    lo, hi = np.array([j.span() for j in r.joints]).T
    t = np.linspace(0, 60, 3000)
    for seed in range(20):
        q, _ = random_reference(r, np.random.default_rng(seed)).at(t)
        assert np.all(q >= lo) and np.all(q <= hi)


def test_rollout_is_deterministic_by_seed(robots):
    r = robots["kuka"]
    runs = [rollout(r, Controller.pid(r), random_reference(r, np.random.default_rng(s)), 200) for s in (4, 4, 5)]
    np.testing.assert_array_equal(runs[0].q, runs[1].q)
    assert not np.array_equal(runs[0].q, runs[2].q)


def test_pid_tracks_and_reports_stable(robots):
    r = robots["franka"]
    tr = rollout(r, Controller.pid(r), random_reference(r, np.random.default_rng(0)), 480)
    m = tr.metrics()
    assert tr.stable and tr.steps == 480 and m.mae_deg < 2.0 and m.mae_mm is not None


def test_divergence_is_reported_not_raised(robots):
    r = robots["kuka"]
    # Kd dt / J far above 2: the discrete loop is unstable on every joint
    ctl = Controller(np.array([0.0, 0.0, 200.0])[:, None] * gain_units(r), np.full(r.n_dof, np.inf))
    tr = rollout(r, ctl, random_reference(r, np.random.default_rng(0)), 2000)
    assert not tr.stable and tr.steps < 2000
    m = tr.metrics()
    assert not m.stable and np.isnan(m.mae_deg)
    f = tr.failure                           # the first joint over a bound, at the step the run stopped
    assert f.step == tr.steps and f.criterion in ("error", "speed") and abs(f.value) >= f.limit
    assert f.name == r.joints[f.joint].name and f.text().startswith(f"joint {f.joint + 1} ({f.name}): |")
    assert rollout(r, Controller.pid(r), random_reference(r, np.random.default_rng(0)), 50).failure is None


def test_the_failure_names_the_joint_and_the_criterion(robots):
    from lfpid import bullet
    from lfpid.simulation import DIVERGED_RAD, DIVERGED_SPEED_RAD, ClosedLoop, Plant
    r = robots["kuka"]
    with bullet.client() as cid:
        loop = ClosedLoop(Plant(r, cid))
        n = r.n_dof
        loop.e[0] = 0.0
        loop.qd = (0.0,) * n
        with pytest.raises(Exception, match="did not fail"):
            loop.failure(5)
        loop.qd = (0.0, 0.0, -60.0) + (0.0,) * (n - 3)
        loop.e[0, 4] = DIVERGED_RAD + 0.1                 # joint 3's speed comes first
        assert (loop.failure(5).joint, loop.failure(5).criterion, loop.failure(5).limit) == (2, "speed", DIVERGED_SPEED_RAD)
        loop.e[0, 1] = -4.0
        assert (loop.failure(7).joint, loop.failure(7).criterion, loop.failure(7).value) == (1, "error", -4.0)
        loop.e[0, 6] = np.nan                             # a non-finite state outranks every bound
        f = loop.failure(9)
        assert (f.joint, f.criterion, f.step) == (6, "non-finite", 9) and "non-finite state at step 9" in f.text()


def test_position_actuation_runs(robots):
    r = robots["kuka"]
    tr = rollout(r, Controller.pid(r), random_reference(r, np.random.default_rng(0)), 240,
                 setting=Setting(actuation="position"))
    assert tr.stable and np.isfinite(tr.metrics().mae_deg)
    with pytest.raises(ValueError):
        Setting(actuation="velocity")


def test_reused_plant_gives_the_same_trace_as_a_fresh_load(robots):
    from lfpid import bullet
    from lfpid.simulation import Plant
    r = robots["franka"]
    ref = random_reference(r, np.random.default_rng(2))
    fresh = rollout(r, Controller.pid(r), ref, 300)
    with bullet.client() as cid:
        plant = Plant(r, cid)
        rollout(r, Controller.pid(r, (3.0, 0.1, 1.0)), random_reference(r, np.random.default_rng(9)), 300, plant=plant)
        reused = rollout(r, Controller.pid(r), ref, 300, plant=plant)
    np.testing.assert_array_equal(fresh.q, reused.q)


def test_bodies_load_without_visual_shapes_and_the_same_dynamics(robots):
    """`bullet.load` skips the URDF's visual meshes (PyBullet then shows the collision shapes), and
    under the same torques the body's joints move exactly as the body loaded with them (each in a
    client of its own)."""
    from lfpid import bullet
    from lfpid.bullet import pb

    def run(cid, body):
        joints = list(r.joint_indices)
        pb.setJointMotorControlArray(body, joints, pb.VELOCITY_CONTROL, forces=[0.0] * len(joints), physicsClientId=cid)
        for tau in np.random.default_rng(1).normal(0, 5, size=(50, len(joints))):
            pb.setJointMotorControlArray(body, joints, pb.TORQUE_CONTROL, forces=tau.tolist(), physicsClientId=cid)
            pb.stepSimulation(physicsClientId=cid)
        meshes = {v[4] for v in pb.getVisualShapeData(body, physicsClientId=cid)}
        return np.array([s[:2] for s in pb.getJointStates(body, joints, physicsClientId=cid)]), meshes

    r = robots["laikago"]
    with bullet.client() as a, bullet.client() as b:
        lean = run(a, bullet.load(a, r.urdf))
        with bullet.quiet():
            full = run(b, pb.loadURDF(r.urdf, useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=b))
    np.testing.assert_array_equal(lean[0], full[0])
    assert np.abs(lean[0]).max() > 0.01 and lean[1] != full[1]       # the torques moved it; other meshes


def test_stop_rmse_cuts_a_losing_run_short_and_keeps_a_winning_one_whole(robots):
    from lfpid.metrics import rmse_floor
    from lfpid.simulation import STOP_EVERY
    r = robots["kuka"]
    ref = random_reference(r, np.random.default_rng(3))
    ctl = Controller.pid(r, (0.3, 0.0, 0.5))
    full = rollout(r, ctl, ref, 1200)
    rmse = full.metrics().rmse_deg
    assert rmse_floor(full.error, full.revolute, 1200) == pytest.approx(rmse, rel=1e-12)
    # a bound just under the run's RMSE stops it, at a check, with a floor over the bound
    cut = rollout(r, ctl, ref, 1200, stop_rmse=rmse * 0.7)
    assert cut.stopped and cut.stable and cut.steps % STOP_EVERY == 0 and cut.steps < 1200
    assert rmse * 0.7 < rmse_floor(cut.error, cut.revolute, 1200) <= rmse
    np.testing.assert_array_equal(cut.q, full.q[:cut.steps])
    # a bound at the run's RMSE never stops it: the run is the unbounded one
    kept = rollout(r, ctl, ref, 1200, stop_rmse=rmse)
    assert not kept.stopped and kept.steps == 1200
    np.testing.assert_array_equal(kept.q, full.q)


def _kicked_hold(robot, **deployed):
    """Kuka's default PID holding its nominal pose for 2 s from a 0.01 rad kick, in the book's
    setting with the `deployed` fields (`Setting.latency`, `Setting.encoder_counts`)."""
    from dataclasses import replace

    from lfpid.response import StepReference
    from lfpid.settings import BOOK
    still = StepReference(robot.nominal, np.zeros(robot.n_dof))
    return rollout(robot, Controller.pid(robot), still, 480, replace(BOOK, **deployed), q0=robot.nominal + 0.01)


def test_latency_applies_each_torque_that_many_periods_late(robots):
    # the torque log is what the controller computed; PyBullet gets it `latency` periods later, so a
    # run with latency 1 is the same loop with a sample of delay: the default PID, stable without
    # it, is unstable with one at 240 Hz (as the linearised loop says) and its hold no longer quiet
    from lfpid.settings import BOOK
    now, late = _kicked_hold(robots["kuka"]), _kicked_hold(robots["kuka"], latency=1)
    assert now.stable and np.abs(now.error[-60:]).max() < 1e-4
    assert not late.stable or np.abs(late.error[-60:]).max() > 10 * np.abs(now.error[-60:]).max()
    with pytest.raises(LfpidError, match="latency"):
        Setting(latency=-1)
    assert BOOK.latency == 0


def test_an_encoder_quantizes_what_the_controller_reads_not_where_the_joint_is(robots):
    # a 512-count encoder (12 mrad a count) leaves the hold a limit cycle of about a count, and the
    # log keeps true positions; one of 2^32 counts is the exact run to within its resolution
    r = robots["kuka"]
    exact, coarse, fine = (_kicked_hold(r, encoder_counts=c) for c in (0, 512, 2 ** 32))
    count = 2 * np.pi / 512
    late = np.abs(coarse.error[-240:]).max()
    assert late > 0.1 * count and late > 5 * np.abs(exact.error[-240:]).max()
    assert not np.allclose(np.round(coarse.q / count) * count, coarse.q)       # the log is not the reading
    np.testing.assert_allclose(fine.q, exact.q, atol=1e-6)
    with pytest.raises(LfpidError, match="encoder_counts"):
        Setting(encoder_counts=-1)
