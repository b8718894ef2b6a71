import math

import numpy as np
import pytest
from conftest import one_joint_urdf

from lfpid import commissioning as cm
from lfpid import linearised as lin
from lfpid.acceptance import DEFAULT, Criteria, accept, hold_gains
from lfpid.controller import Controller, Theta
from lfpid.robots import load_robot

#: Two links in a horizontal plane (no gravity load), coupled through the mass matrix.
TWO_LINKS = """<?xml version="1.0"?>
<robot name="two_links">
  <link name="base"><inertial><origin xyz="0 0 0"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="upper"><inertial><origin xyz="0.15 0 0"/><mass value="1"/>
    <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial></link>
  <link name="fore"><inertial><origin xyz="0.15 0 0"/><mass value="0.5"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/><origin xyz="0 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="50" velocity="10"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/><origin xyz="0.3 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="50" velocity="10"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def pendulum(tmp_path_factory):
    """A bar on a pitch hinge: gravity loads it at its nominal pose."""
    path = tmp_path_factory.mktemp("bar") / "bar.urdf"
    path.write_text(one_joint_urdf(com=0.3, axis="0 1 0"))
    return load_robot(str(path))


@pytest.fixture(scope="module")
def two(tmp_path_factory):
    path = tmp_path_factory.mktemp("two") / "two.urdf"
    path.write_text(TWO_LINKS)
    return load_robot(str(path))


def _problem(robot, theta=None):
    ctl = Controller.lfpid(robot, theta if theta is not None else Theta.default(robot.n_dof))
    loop = cm.Loop(robot.rate, ctl.alpha, np.array(hold_gains(ctl)), np.array(hold_gains(ctl)))
    return cm.Problem(loop, cm.linearised_poses(robot), DEFAULT, 0.55)


def test_the_steps_by_eigendecomposition_are_the_recursion(pendulum, two):
    # x_k = x* + A^k (x_0 - x*) against x_{k+1} = A x_k + B w, from the settled hold, gravity loaded
    for robot in (pendulum, two):
        problem = _problem(robot)
        plants = problem.plants
        a = lin.closed_loop(plants.plants[0], lin.LoopGains(*problem.hold), robot.rate, problem.alpha, 1)
        over, sse = cm.linear_steps(a, problem.b, plants.plants[0], plants.load, plants.steps, 300)
        n, r = robot.n_dof, np.diag(plants.steps)
        push = problem.b @ (-plants.load[:, None] - plants.plants[0].stiffness @ r)
        x = np.repeat(np.linalg.solve(np.eye(len(a)) - a, problem.b @ -plants.load)[:, None], n, axis=1)
        x[:n] -= r
        rows = []
        for _ in range(300):
            rows.append(np.diag(x[:n]) / plants.steps)
            x = a @ x + push
        q = np.array(rows)
        np.testing.assert_allclose(over, 100 * np.maximum(q.max(axis=0), 0), atol=1e-7)
        np.testing.assert_allclose(sse, 100 * np.abs(q[-1]), atol=1e-7)


def test_the_tracking_score_is_the_error_a_sinusoid_leaves(pendulum):
    # |S| at the task's frequency is the amplitude of e = r - q over r's once the loop is settled on r
    # (one joint: the row sum is |S| itself)
    problem = _problem(pendulum)
    d = problem.design_of(problem.vector(problem.hold))
    hold = lin.LoopGains(*problem.gains(d))
    plant = problem.plants.plants[0]
    a = lin.closed_loop(plant, hold, pendulum.rate, problem.alpha, 1)
    bp = lin.plant_matrices(plant, pendulum.rate, 1)[1]
    _, bk, _, dk = lin.controller_matrices(hold, pendulum.rate.dt, problem.alpha)
    b_ref = -np.vstack([bp @ dk, bk])
    w, dt = 2 * math.pi * problem.frequency_hz, pendulum.rate.dt
    x, errors = np.zeros(len(a)), []
    for k in range(int(40 / (problem.frequency_hz * dt))):
        r, rd = math.sin(w * k * dt), w * math.cos(w * k * dt)
        errors.append(r - x[0])
        x = a @ x + b_ref @ np.array([r, rd])
    late = np.array(errors[len(errors) // 2:])
    assert np.abs(late).max() == pytest.approx(math.exp(problem.tracking(d)), rel=2e-3)
    stiffer = cm.Design(2 * d.omega, d.zeta, d.ratio)
    assert problem.tracking(stiffer) < problem.tracking(d)            # a stiffer loop tracks closer


def test_commissioning_brings_the_default_pid_inside_the_test_and_acts(pendulum):
    done = cm.commission(pendulum, Theta.default(1), evaluations=1500)
    assert done.acceptance.accepted and accept(pendulum, Controller.lfpid(pendulum, done.theta)).accepted
    default = np.array(hold_gains(Controller.pid(pendulum)))
    assert not np.allclose(done.gains, default)                       # the design changed the gains
    np.testing.assert_allclose(np.array(hold_gains(Controller.lfpid(pendulum, done.theta))), done.gains, rtol=1e-9)


def test_a_held_joint_keeps_its_gains_and_one_held_unstable_is_refused(two):
    # the default PID is unstable with a sample of delay at 240 Hz: held on the elbow, no design of
    # the shoulder can save the loop; held at a commissioned design, the shoulder is designed around it
    with pytest.raises(cm.NotAccepted, match="unstable at the nominal pose"):
        cm.commission(two, Theta.default(2), evaluations=600, fixed=(1,))
    theta = cm.commission(two, Theta.default(2), evaluations=3000).theta
    done = cm.commission(two, theta, evaluations=3000, fixed=(1,), seed=1)
    before = np.array(hold_gains(Controller.lfpid(two, theta)))
    np.testing.assert_allclose(done.gains[:, 1], before[:, 1], rtol=1e-9)
    assert done.acceptance.accepted


def test_a_test_no_design_can_pass_is_refused_naming_the_criterion(pendulum):
    # every dominant pole damped to 1.04: no oscillating pole can be, and a real one reads as 1
    with pytest.raises(cm.NotAccepted, match=r"falls short: lightly damped at .*damping ratio"):
        cm.commission(pendulum, Theta.default(1), Criteria(damping=0.99), evaluations=300)


def test_legs_are_designed_apart_and_an_arm_as_one(robots):
    assert [len(g) for g in cm.groups(cm.linearised_poses(robots["laikago"]))] == [3, 3, 3, 3]
    assert [len(g) for g in cm.groups(cm.linearised_poses(robots["kuka"]))] == [7]
