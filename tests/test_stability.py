"""lfpid.stability: the check every controller `lfpid` hands out passes, with its margin."""
import numpy as np
import pytest

from lfpid.controller import Controller, Theta, manual_fuzzy_theta, softplus
from lfpid.errors import LfpidError
from lfpid.references import AMPLITUDE, FREQUENCY, RANGE_USE, random_reference
from lfpid.simulation import rollout
from lfpid.stability import (BACKOFF, CORNERS, GAIN_MARGIN, HOLD_RAD, check_references, checked_prediction,
                             first_failure, not_held, still_reference, with_gain_factor)

STEPS = 400


def test_the_check_spans_the_corners_of_the_reference_distribution(robots):
    r = robots["laikago"]
    refs = check_references(r, extra=2)
    assert len(refs) == len(CORNERS) + 2 == 6
    assert set(CORNERS) == {(a, f) for a in AMPLITUDE for f in FREQUENCY}
    half = RANGE_USE * np.diff([j.span() for j in r.joints], axis=1).ravel() / 2
    visits = np.zeros((r.n_dof, len(CORNERS)), int)
    for label, ref in refs[:4]:
        assert label.startswith("corner reference")
        for i in range(r.n_dof):
            a = next(a for a, f in CORNERS if f == ref.frequency[i] and np.isclose(ref.amplitude[i], min(a, half[i])))
            visits[i, CORNERS.index((a, ref.frequency[i]))] += 1
        counts = np.bincount([CORNERS.index(c) for c in zip(np.where(np.isclose(ref.amplitude, 0.8), 0.8, 0.2),
                                                               ref.frequency)], minlength=4)
        assert counts.max() - counts.min() <= 1                    # a quarter of the joints at each corner
    assert np.all(visits == 1)                                     # every joint visits every corner once
    assert [label for label, _ in refs[4:]] == ["random reference 1", "random reference 2"]
    again = check_references(r, extra=2)
    assert all(np.array_equal(a.phase, b.phase) for (_, a), (_, b) in zip(refs, again))     # its own fixed stream


def test_gain_factor_scales_every_base_gain_and_nothing_else(robots):
    th = manual_fuzzy_theta(robots["kuka"].n_dof)
    big = with_gain_factor(th, 1.5)
    np.testing.assert_allclose(softplus(big.k_raw), 1.5 * softplus(th.k_raw))
    assert big.s is th.s and big.c is th.c


def test_a_stable_theta_passes_unchanged(robots):
    r = robots["kuka"]
    fine = manual_fuzzy_theta(r.n_dof)
    same, c = checked_prediction(r, fine, steps=STEPS)
    assert c == 1.0
    np.testing.assert_allclose(same.pack(), fine.pack())


def test_an_unstable_theta_is_backed_off_until_every_run_holds(robots):
    r = robots["kuka"]
    wild = Theta.default(r.n_dof, gains=(60.0, 0.05, 2.0))
    ref = random_reference(r, np.random.default_rng(4242))
    assert not rollout(r, Controller.lfpid(r, wild), ref, STEPS).stable
    safe, c = checked_prediction(r, wild, steps=STEPS)
    k = round(np.log(c) / np.log(BACKOFF))
    assert c < 1.0 and np.isclose(c, BACKOFF ** k)
    np.testing.assert_allclose(softplus(safe.k_raw), softplus(wild.k_raw) * np.array([c ** 2, c ** 3, c])[:, None])
    np.testing.assert_array_equal(safe.c, wild.c)
    np.testing.assert_array_equal(safe.s, wild.s)
    from lfpid import bullet
    from lfpid.simulation import Plant
    with bullet.client() as cid:
        plant = Plant(r, cid)
        refs = check_references(r)
        assert first_failure(r, safe, refs, STEPS, GAIN_MARGIN, plant) is None
        # one back-off less fails somewhere: the check stopped at the first level that holds
        assert first_failure(r, wild.with_bandwidth(c / BACKOFF), refs, STEPS, GAIN_MARGIN, plant) is not None


def test_the_margin_acts(robots):
    """A theta stable as it is but not with its gains x1.5 passes without the margin, and is backed
    off with it."""
    r = robots["kuka"]
    from lfpid import bullet
    from lfpid.simulation import Plant
    refs = check_references(r)
    edge = None
    with bullet.client() as cid:
        plant = Plant(r, cid)
        for kp in np.arange(1.0, 20.0):                 # the stiffness crosses the loop's limit in this range
            th = Theta.default(r.n_dof, gains=(float(kp), 0.05, 2.0))
            if first_failure(r, th, refs, STEPS, 1.0, plant) is None and \
                    first_failure(r, th, refs, STEPS, GAIN_MARGIN, plant) is not None:
                edge = th
                break
    assert edge is not None
    assert checked_prediction(r, edge, steps=STEPS, margin=1.0)[1] == 1.0
    assert checked_prediction(r, edge, steps=STEPS)[1] < 1.0


def test_no_stable_controller_is_refused_in_one_line(robots, monkeypatch):
    import lfpid.stability as stability
    monkeypatch.setattr(stability, "MAX_BACKOFFS", 0)
    r = robots["kuka"]
    with pytest.raises(LfpidError) as err:
        checked_prediction(r, Theta.default(r.n_dof, gains=(60.0, 0.05, 2.0)), steps=STEPS)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith("no stable controller for kuka: after 0 back-offs")
    assert "fails: joint" in msg and "at step" in msg
    with pytest.raises(LfpidError, match="margin"):
        checked_prediction(r, manual_fuzzy_theta(r.n_dof), margin=0.5)


def test_a_robot_its_efforts_cannot_hold_is_refused(tmp_path):
    from conftest import one_joint_urdf

    from lfpid.robots import load_robot
    path = tmp_path / "weak.urdf"
    path.write_text(one_joint_urdf(com=0.3, axis="0 1 0", effort="0.05"))    # 5.9 N m of gravity, 0.05 N m of effort
    weak = load_robot(str(path))
    trace = rollout(weak, Controller.lfpid(weak, manual_fuzzy_theta(1)), still_reference(weak), STEPS)
    assert trace.stable                                 # the divergence test alone lets it hang
    why = not_held(weak, trace)
    assert why.criterion == "held error" and abs(why.value) > HOLD_RAD and why.limit == HOLD_RAD
    refusal = r"no stable controller for weak: .* fails: joint 1 \(spin\): \|error\| [\d.]+ over the 1 the check allows"
    with pytest.raises(LfpidError, match=refusal):
        checked_prediction(weak, manual_fuzzy_theta(1), steps=STEPS)
    strong = tmp_path / "strong.urdf"
    strong.write_text(one_joint_urdf(com=0.3, axis="0 1 0", effort="100"))
    assert checked_prediction(load_robot(str(strong)), manual_fuzzy_theta(1), steps=STEPS)[1] == 1.0


@pytest.fixture(scope="module")
def zoo_robots(tmp_path_factory):
    from lfpid.robots import load_robot
    from lfpid.zoo import generate
    out = tmp_path_factory.mktemp("zoo")
    return [load_robot(str(out / e["file"])) for e in generate(3, 2, out)]


def test_a_checked_controller_stays_stable_on_fresh_references_or_is_refused(robots, zoo_robots):
    """The contract of `lfpid tune`: a prediction too stiff for the robot is either refused or, once
    checked, stable on 8 references the check never saw. The platforms are never refused."""
    steps = 1000
    for r in [robots[n] for n in ("franka", "kuka", "laikago")] + zoo_robots:
        stiff = manual_fuzzy_theta(r.n_dof, gains=(20.0, 0.5, 6.0))
        try:
            safe, _ = checked_prediction(r, stiff, steps=steps)
        except LfpidError as refusal:
            assert r.name.startswith("zoo") and str(refusal).startswith(f"no stable controller for {r.name}")
            continue
        rng = np.random.default_rng(777)
        for _ in range(8):
            trace = rollout(r, Controller.lfpid(r, safe), random_reference(r, rng), steps)
            assert trace.stable, (r.name, trace.failure)


def test_a_refusal_is_counted_never_dropped(robots, monkeypatch):
    import lfpid.stability as stability
    from lfpid.references import random_reference as draw
    from lfpid.tracking import tracking_runs, tracking_table
    r = robots["kuka"]
    monkeypatch.setattr(stability, "MAX_BACKOFFS", 0)
    theta, c, why = stability.checked_or_refused(r, Theta.default(r.n_dof, gains=(60.0, 0.05, 2.0)), steps=STEPS)
    assert theta is None and c is None and why.startswith("no stable controller for kuka")
    assert stability.checked_or_refused(r, manual_fuzzy_theta(r.n_dof), steps=STEPS)[1:] == (1.0, None)
    with pytest.raises(LfpidError, match="parameters are for a 3-DOF robot"):   # other errors are no refusals
        stability.checked_or_refused(r, manual_fuzzy_theta(3), steps=STEPS)
    refs = [draw(r, np.random.default_rng(k)) for k in range(2)]
    rows, first = tracking_runs(r, {"PID": Controller.pid(r), "refused": None}, refs, 60)
    table = tracking_table(rows)
    assert table.loc[("kuka", "refused"), "stable runs"] == "0/2 refused" and "refused" not in first
    assert table.loc[("kuka", "PID"), "stable runs"] == "2/2" and np.isnan(table.loc[("kuka", "refused"), "MAE (deg)"])


def test_the_tracking_bound_at_its_edge(robots):
    """A joint whose mean |error| is TRACK_RATIO times the reference's mean swing tracks; 1e-9 more does not."""
    from lfpid.references import Reference
    from lfpid.trace import Trace
    from lfpid.stability import TRACK_RATIO, not_tracked
    r = robots["kuka"]
    ref = Reference(np.full(7, 0.5), np.full(7, 0.2), np.zeros(7), np.zeros(7))
    q_ref = np.zeros((100, 7))
    for factor, caught in ((1.0, False), (1.0 + 1e-9, True)):
        e = np.full(7, TRACK_RATIO * 2 / np.pi * 0.5)
        e[3] *= factor
        why = not_tracked(r, Trace(q_ref, q_ref - e, q_ref, None, True, 100, r.revolute), ref)
        assert (why is not None) == caught
        if caught:
            assert why.criterion == "tracking" and why.joint == 3 and why.name == "lbr_iiwa_joint_4"


def test_a_bounded_run_at_the_size_of_its_reference_is_refused(tmp_path, monkeypatch):
    """A rotor with 0.001 N m of effort barely moves: its run on a slow reference stays bounded at
    the reference's size. Only the tracking bound catches it; without it the check hands it out."""
    from conftest import one_joint_urdf

    import lfpid.stability as stability
    from lfpid import bullet
    from lfpid.robots import load_robot
    from lfpid.simulation import Plant
    from lfpid.stability import not_tracked
    path = tmp_path / "feeble.urdf"
    path.write_text(one_joint_urdf(j=1.0, effort="0.001"))
    r = load_robot(str(path))
    theta = manual_fuzzy_theta(1)
    slow = check_references(r)[:1]          # amplitude 0.2 rad at 0.1 Hz
    steps = 1200
    trace = rollout(r, Controller.lfpid(r, theta), slow[0][1], steps)
    assert trace.stable and not_tracked(r, trace, slow[0][1]).criterion == "tracking"
    with bullet.client() as cid:
        plant = Plant(r, cid)
        assert first_failure(r, theta, slow, steps, GAIN_MARGIN, plant, track=np.inf) is None
        assert first_failure(r, theta, slow, steps, GAIN_MARGIN, plant)[1].criterion == "tracking"
    monkeypatch.setattr(stability, "check_references", lambda *a: slow)
    with pytest.raises(LfpidError, match=r"no stable controller for feeble: after 0 back-offs .*mean \|error\|"):
        checked_prediction(r, theta, steps=steps)
    assert checked_prediction(r, theta, steps=steps, track=np.inf)[1] == 1.0


def test_a_kicked_start_finds_an_unstable_equilibrium(tmp_path, monkeypatch):
    """An upright pendulum with 0.001 N m stays up when started exactly upright; kicked, it falls."""
    from conftest import upright_urdf

    import lfpid.stability as stability
    from lfpid import bullet
    from lfpid.robots import load_robot
    from lfpid.simulation import Plant
    path = tmp_path / "upright.urdf"
    path.write_text(upright_urdf(effort=0.001))
    r = load_robot(str(path))
    theta = manual_fuzzy_theta(1)
    with bullet.client() as cid:
        plant = Plant(r, cid)
        run, why = first_failure(r, theta, [], 1200, GAIN_MARGIN, plant)
        assert run.startswith("kicked start") and why.criterion in ("held error", "error")
        monkeypatch.setattr(stability, "KICKS", 0)
        assert first_failure(r, theta, [], 1200, GAIN_MARGIN, plant) is None


def test_a_failure_at_another_rate_reads_its_time_at_that_rate(robots):
    # 480 periods at 1 kHz are 0.48 s, not the 2 s they would last at 240 Hz
    from lfpid.rate import Rate
    from lfpid.stability import not_held
    from lfpid.trace import Trace
    r = robots["kuka"]
    n = r.n_dof
    q = np.tile(r.nominal, (480, 1))
    q[-1, 0] += 1.5                                       # the last period off by 1.5 rad
    trace = Trace(np.tile(r.nominal, (480, 1)), q, np.zeros((480, n)), None, True, 480, r.revolute,
                  dt=Rate(1000.0).dt)
    assert not_held(r, trace).text().endswith("at step 479 (0.479 s)")
