"""The engineer's acceptance test (lfpid.acceptance): every criterion catches its case, at its
threshold, and a robot's controller is judged on the coupled, delayed loop."""
import math
from dataclasses import replace

import numpy as np
import pytest

from conftest import one_joint_urdf
from lfpid import acceptance as acc
from lfpid.controller import Controller
from lfpid.linearised import LoopFigures
from lfpid.rate import DT
from lfpid.response import StepInfo
from lfpid.robots import load_robot

CRITERIA = acc.Criteria()


class _Robot:
    """The joints' names are all `failures` reads of a robot."""

    def __init__(self, n):
        self.joints = [type("J", (), {"name": f"j{i}"}) for i in range(n)]


def _loop(radius=0.9, damping=0.8, pm=60.0):
    return LoopFigures(radius, damping, 10.0, 3.0, pm, np.array([3.0]), np.array([pm]))


def _pose(radius=0.9, damping=0.8, pm=60.0, stiff=None):
    return acc.PoseFigures(np.zeros(1), _loop(radius, damping, pm), radius if stiff is None else stiff)


def _step(over=5.0, sse=1.0, stable=True):
    return StepInfo("j0", 0.1, 0.05, 0.3, over, sse, stable)


def _hold(clamped=0.0, swing=0.0, above=0.0, stable=True):
    return acc.HoldFigures(np.array([clamped]), np.array([swing]), np.array([above]), stable)


def _failures(pose=None, step=None, hold=None, criteria=CRITERIA):
    return acc.failures(_Robot(1), criteria, [pose or _pose()], [step or _step()], hold or _hold())


def test_a_controller_inside_every_threshold_passes():
    assert _failures() == []


@pytest.mark.parametrize("case, relaxed, phrase", [
    (dict(pose=_pose(radius=1.01)), None, "unstable with 1 sample of delay at the nominal pose: spectral radius 1.010"),
    (dict(pose=_pose(stiff=1.2)), None, "unstable at the schedule's stiff end"),
    (dict(pose=_pose(pm=29.9)), dict(phase_margin_deg=29.9), "multiloop disk phase margin 29.9 deg < 30 deg"),
    (dict(pose=_pose(damping=0.49)), dict(damping=0.49), "damping ratio 0.49 < 0.5"),
    (dict(step=_step(over=20.1)), dict(overshoot_pct=20.1), "joint 'j0' steps 20.1 % past its target"),
    (dict(step=_step(sse=10.1)), dict(steady_state_pct=10.1), "does not settle: joint 'j0' ends 10.1 %"),
    (dict(step=_step(stable=False)), None, "step diverges: joint 'j0'"),
    (dict(hold=_hold(clamped=0.011)), dict(clamp_share=0.011), "saturates: joint 'j0' spends 1% of the hold"),
    (dict(hold=_hold(swing=0.01, above=0.51)), dict(chatter_share=0.51), "chatters: joint 'j0' swings by 1.0%"),
    (dict(hold=_hold(stable=False)), None, "the hold diverges"),
])
def test_each_criterion_fails_just_outside_its_threshold_and_passes_on_it(case, relaxed, phrase):
    [line] = _failures(**case)
    assert phrase in line
    if relaxed is not None:
        assert _failures(**case, criteria=replace(CRITERIA, **relaxed)) == []


def test_a_quiet_hold_does_not_chatter_whatever_its_spectrum():
    assert _failures(hold=_hold(swing=0.5 * acc.QUIET, above=1.0)) == []


def test_the_hold_figures_find_a_clamped_limit_cycle_and_chatter():
    t = np.arange(acc.HOLD_STEPS) * DT
    effort = np.array([10.0, 10.0, 10.0])
    quiet = np.full_like(t, 3.0)
    cycle = np.clip(40.0 * np.sign(np.sin(2 * math.pi * 120.0 * t + 0.3)), -10.0, 10.0)     # the clamp, at Nyquist
    chatter = 3.0 + 0.2 * np.sin(2 * math.pi * 100.0 * t)
    hold = acc.hold_figures(np.stack([quiet, cycle, chatter], axis=1), effort, kp=np.full(3, 100.0),
                            inertia=np.full(3, 1.0), stable=True, dt=DT)     # loop frequency 1.6 Hz, band 4.8 Hz
    np.testing.assert_allclose(hold.clamped, [0.0, 1.0, 0.0])
    assert hold.swing[0] == 0.0 and hold.above_band[0] == 0.0
    assert hold.swing[2] == pytest.approx(0.2 / math.sqrt(2) / 10.0, rel=1e-3)
    assert hold.above_band[1] > 0.99 and hold.above_band[2] > 0.99
    slow = acc.hold_figures((3.0 + 0.2 * np.sin(2 * math.pi * 1.0 * t))[:, None], effort[:1], np.array([100.0]),
                            np.array([1.0]), True, DT)
    assert slow.above_band[0] < 0.1                                # a slow swing is the loop's own motion


def test_the_poses_are_the_nominal_one_and_two_inside_the_span(robots):
    robot = robots["kuka"]
    poses = acc.acceptance_poses(robot)
    assert len(poses) == 1 + acc.POSES
    np.testing.assert_array_equal(poses[0], robot.nominal)
    lo, hi = np.array([j.span() for j in robot.joints]).T
    for p in poses[1:]:
        assert np.all((p >= lo) & (p <= hi)) and np.all(p != robot.nominal)
    np.testing.assert_array_equal(np.sign(poses[1] - robot.nominal)[:4], [1, -1, 1, -1])
    np.testing.assert_array_equal(np.sign(poses[2] - robot.nominal)[:4], [1, 1, -1, -1])


def test_the_hold_gains_of_an_lfpid_are_its_schedule_at_zero_error(robots):
    robot = robots["kuka"]
    pid = Controller.pid(robot)
    np.testing.assert_allclose(np.stack(acc.hold_gains(pid)), pid.kbar[0])
    from lfpid.controller import manual_fuzzy_theta
    fuzzy = Controller.lfpid(robot, manual_fuzzy_theta(robot.n_dof))
    g = np.stack(acc.hold_gains(fuzzy))
    assert np.all(g >= (1 - fuzzy.beta) * fuzzy.kbar[0] - 1e-12) and np.all(g <= (1 + fuzzy.beta) * fuzzy.kbar[0])


@pytest.fixture(scope="module")
def one_joint(tmp_path_factory):
    path = tmp_path_factory.mktemp("one") / "one.urdf"
    path.write_text(one_joint_urdf(j=0.05, effort="50"))
    return load_robot(str(path))


def _pd(robot, kp, kd, ki=0.0):
    return Controller(np.array([[kp], [ki], [kd]]), robot.effort)


def test_a_critically_damped_pd_with_a_slow_integrator_is_accepted(one_joint):
    j = float(one_joint.inertia[0])
    w = 20.0
    verdict = acc.accept(one_joint, _pd(one_joint, j * w * w, 2 * j * w, ki=j * w * w * 0.5))
    assert verdict.accepted, verdict.failures


def test_a_loop_stable_alone_but_not_with_a_sample_of_delay_is_refused(one_joint):
    j = float(one_joint.inertia[0])
    w = 150.0                        # w dt = 0.63: stable without delay, not with it
    ctl = _pd(one_joint, j * w * w, 2 * j * w)
    verdict = acc.accept(one_joint, ctl)
    assert any(f.startswith("unstable with 1 sample of delay") for f in verdict.failures)
    assert acc.accept(one_joint, ctl, replace(CRITERIA, delay=0)).poses[0].loop.stable


def test_a_lightly_damped_pd_overshoots_and_is_refused(one_joint):
    j = float(one_joint.inertia[0])
    w = 20.0
    verdict = acc.accept(one_joint, _pd(one_joint, j * w * w, 0.2 * j * w))
    assert any(f.startswith("overshoots") for f in verdict.failures)
    assert any(f.startswith("lightly damped") for f in verdict.failures)


def test_a_weak_actuator_under_a_gravity_load_saturates_in_the_hold(tmp_path):
    """2 N m against 5.9 N m of gravity: the hold's torque sits at the clamp."""
    path = tmp_path / "arm.urdf"
    path.write_text(one_joint_urdf(j=0.05, com=0.3, axis="0 1 0", effort="2"))
    robot = load_robot(str(path))
    j = float(robot.inertia[0])
    w = 30.0
    verdict = acc.accept(robot, _pd(robot, j * w * w, 2 * j * w))
    assert "saturates: joint 'spin' spends 100% of the hold at its effort limit (> 1%)" in verdict.failures


def test_frankas_default_pid_is_a_limit_cycle_held_by_saturation(robots):
    """The book's default PID on Franka at 240 Hz: its coupled loop is unstable even without delay
    (joints 1 and 3 turn about one axis at the nominal pose), and the effort clamp bounds it."""
    robot = robots["franka"]
    ctl = Controller.pid(robot)
    verdict = acc.accept(robot, ctl, replace(CRITERIA, delay=0))
    assert not verdict.poses[0].loop.stable
    assert any(f.startswith("saturates: joint 'panda_joint1'") for f in verdict.failures)
    assert verdict.hold.stable                     # bounded: the run alone would call it stable
