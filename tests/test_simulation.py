import numpy as np
import pytest

from lfpid.controller import Controller, gain_units
from lfpid.settings import Setting
from lfpid.simulation import random_reference, rollout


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
