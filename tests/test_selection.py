"""lfpid.selection: the joints `lfpid tune` tunes, and those it holds by the default PID."""
import numpy as np
import pytest

from lfpid.api import tune
from lfpid.controller import Controller, Theta, manual_fuzzy_theta
from lfpid.errors import LfpidError
from lfpid.gains import export
from lfpid.references import Task
from lfpid.robots import load_robot
from lfpid.selection import GRIPPER, held_by_pid, select
from lfpid.stability import check_references
from lfpid.zoo import generate

#: An arm joint and a gripper's finger whose 0.01 N cannot carry the task's motion.
ARM_AND_FINGER = """<?xml version="1.0"?>
<robot name="arm_and_finger">
  <link name="base"><inertial><origin xyz="0 0 0"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="arm"><inertial><origin xyz="0.2 0 0"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="pad"><inertial><origin xyz="0 0 0"/><mass value="0.2"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/><origin xyz="0 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="200" velocity="10"/></joint>
  <joint name="{finger}" type="prismatic"><parent link="arm"/><child link="pad"/><origin xyz="0.4 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-0.5" upper="0.5" effort="0.01" velocity="10"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def gripped(tmp_path_factory):
    def robot(finger: str):
        path = tmp_path_factory.mktemp("gripped") / f"{finger}.urdf"
        path.write_text(ARM_AND_FINGER.format(finger=finger))
        return load_robot(str(path))
    return robot


def test_joints_and_exclude_select_by_name_on_a_platform(robots):
    franka = robots["franka"]
    assert select(franka) == ((), None)           # Franka's fingers can carry the task: nothing left out
    fingers = select(franka, exclude="finger")
    assert fingers.held == (7, 8) and fingers.note.endswith("panda_finger_joint1, panda_finger_joint2")
    two = select(franka, joints=r"joint[12]$", exclude="finger")
    assert two.held == (2, 3, 4, 5, 6, 7, 8)         # joint1 and joint2; the fingers match too, excluded
    with pytest.raises(LfpidError, match="no regular expression"):
        select(franka, joints="(")
    with pytest.raises(LfpidError, match="leave no joint of franka"):
        select(franka, exclude=".")


def test_a_gripper_that_cannot_carry_the_task_is_left_out_by_default_with_a_line(gripped):
    robot = gripped("finger_joint")
    assert GRIPPER.search("finger_joint")
    chosen = select(robot)
    assert chosen.held == (1,) and "cannot carry the task" in chosen.note and "finger_joint" in chosen.note
    assert select(robot, joints=".").held == ()               # asked for by name: tuned
    # the same joint under another name is no gripper's: tuned (and the task scaled to it)
    assert select(gripped("slider")).held == ()


def test_a_zoo_robots_joints_select_and_a_hand_is_not_left_without_joints(tmp_path):
    hand, arm = (load_robot(str(tmp_path / e["file"])) for e in generate(2, 5, tmp_path, kinds=("hand", "arm")))
    assert select(hand).held == ()                 # every joint a finger: none is left out by default
    picked = select(arm, joints="joint[13]$")
    assert [arm.joints[i].name for i in range(arm.n_dof) if i not in picked.held] == ["joint1", "joint3"]


def test_held_joints_run_the_default_pid_exactly(robots):
    kuka = robots["kuka"]
    theta = manual_fuzzy_theta(7, gains=(3.0, 0.2, 1.0))
    held = (1, 5)
    masked = held_by_pid(theta, held)
    free = [i for i in range(7) if i not in held]
    np.testing.assert_array_equal(masked.k_raw[:, free], theta.k_raw[:, free])
    np.testing.assert_array_equal(masked.c[:, free], theta.c[:, free])
    rng = np.random.default_rng(0)
    lf, pid, plain = Controller.lfpid(kuka, masked), Controller.lfpid(kuka, Theta.default(7)), Controller.pid(kuka)
    for _ in range(50):
        e, de = rng.normal(0, 0.05, 7), rng.normal(0, 0.5, 7)
        tau = lf.step(e, de)[list(held)]
        np.testing.assert_array_equal(tau, pid.step(e, de)[list(held)])
        np.testing.assert_allclose(tau, plain.step(e, de)[list(held)], rtol=1e-12)    # up to softplus's round trip


def test_a_task_holds_its_held_joints_still_and_draws_the_others_as_before(robots):
    franka = robots["franka"]
    free, held = check_references(franka), check_references(franka, task=Task(1.0, (7, 8)))
    for (_, a), (_, b) in zip(free, held):
        np.testing.assert_array_equal(b.amplitude[7:], 0.0)
        np.testing.assert_array_equal(b.offset[7:], franka.nominal[7:])
        np.testing.assert_array_equal(a.amplitude[:7], b.amplitude[:7])
        np.testing.assert_array_equal(a.offset[:7], b.offset[:7])


def test_tune_leaves_the_held_joints_out_of_gains_and_exports(robots, tmp_path):
    tuned = tune(robots["franka"], exclude="finger")
    assert tuned.task.held == (7, 8) and tuned.task.scale < 1          # the feasible task, on the arm
    assert [j.joint for j in tuned.gains.joints] == [f"panda_joint{k}" for k in range(1, 8)]
    assert tuned.gains.held == ("panda_finger_joint1", "panda_finger_joint2")
    np.testing.assert_array_equal(tuned.theta.k_raw[:, 7:], Theta.default(9).k_raw[:, 7:])
    text = export(tuned.gains, "ros2_control")
    assert "panda_finger_joint1" not in text.split("controller_manager:")[1]
    assert "Not in this controller" in text
    tuned.save(tmp_path / "p.json")
    from lfpid.paramfile import params_gains
    assert params_gains(tmp_path / "p.json") == tuned.gains
