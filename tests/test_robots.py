import math
import re

import numpy as np
import pytest
from conftest import one_joint_urdf

from lfpid.acceptance import DEFAULT, HoldFigures
from lfpid.controller import Theta
from lfpid.errors import LfpidError
from lfpid.rate import Rate
from lfpid.robots import FEATURE_NAMES, load_robot, resolve_urdf
from lfpid.stability import Refused, checked_prediction, divergence_checked


def test_base_platforms(robots):
    f, k, lk = robots["franka"], robots["kuka"], robots["laikago"]
    assert (f.n_dof, k.n_dof, lk.n_dof) == (9, 7, 12)
    assert [j.type for j in f.joints].count("prismatic") == 2
    assert "hand" in _link_name(f, f.ee_link)


def _link_name(robot, index):
    from lfpid import bullet
    with bullet.client() as cid:
        body = bullet.load(cid, robot.urdf)
        return bullet.pb.getJointInfo(body, index, physicsClientId=cid)[12].decode()


def test_features_have_ten_named_finite_components(robots):
    for r in robots.values():
        f = r.feature_vector()
        assert f.shape == (10,) and np.all(np.isfinite(f)) and list(r.features) == list(FEATURE_NAMES)
        assert r.features["n_dof"] == r.n_dof and r.features["m_total"] > 0
    # the base link counts: PyBullet reports 0 kg for a fixed base
    assert robots["franka"].features["m_total"] == pytest.approx(17.96, abs=0.01)


def test_unlimited_joints_are_handled(robots):
    lk = robots["laikago"]
    assert not any(j.limited for j in lk.joints)
    assert all(j.span() == (-math.pi, math.pi) for j in lk.joints)
    assert np.all(lk.nominal == 0)


def test_zero_effort_urdf_gets_a_physical_fallback(tmp_path):
    _, src = resolve_urdf("kuka")
    text = re.sub(r'effort="[0-9.]+"', 'effort="0"', open(src).read())
    urdf = tmp_path / "kuka_zero_effort.urdf"
    urdf.write_text(text.replace('filename="meshes', f'filename="{src.rsplit("/", 1)[0]}/meshes'))
    r = load_robot(str(urdf))
    assert r.n_dof == 7 and not any(j.effort_from_urdf for j in r.joints)
    assert all(j.effort >= 1.0 and math.isfinite(j.effort) for j in r.joints)
    # the fallback must be able to hold the arm against gravity: the shoulder needs tens of N m
    assert r.joints[1].effort > 20


def test_effort_fallback_carries_the_fastest_reference_not_only_gravity(tmp_path):
    # a rotor about the vertical axis carries no gravity load: the fallback is its inertia times
    # the fastest reference's peak acceleration, twice over (a static sizing would give 1 N m)
    from conftest import one_joint_urdf

    from lfpid.references import AMPLITUDE, FREQUENCY
    urdf = tmp_path / "rotor.urdf"
    urdf.write_text(one_joint_urdf(j=0.5, effort="0"))
    joint = load_robot(str(urdf)).joints[0]
    assert not joint.effort_from_urdf
    assert joint.effort == pytest.approx(2 * 0.5 * AMPLITUDE[1] * (2 * math.pi * FREQUENCY[1]) ** 2, rel=1e-6)


def test_damping_above_the_explicit_stability_limit_is_capped(robots):
    last = robots["kuka"].joints[-1]
    assert last.damping_urdf == 0.5 and last.damping < last.damping_urdf


def test_path_inside_pybullet_data_resolves():
    assert load_robot("kuka_iiwa/model.urdf").n_dof == 7


@pytest.mark.parametrize("content,match", [
    (None, "unknown robot"),
    ("this is not xml", "not a URDF"),
    ("<sdf><model/></sdf>", "not a URDF"),
    ('<robot name="x"><link name="a"/></robot>', "no movable"),
])
def test_bad_robots_are_refused(tmp_path, content, match):
    path = tmp_path / "r.urdf"
    if content is not None:
        path.write_text(content)
    with pytest.raises(LfpidError, match=match):
        load_robot(str(path) if content is not None else "no-such-robot")


def test_end_effector_and_payload_link_by_name_then_by_chain(robots):
    from lfpid.robots import end_effector
    assert (robots["franka"].ee_link, robots["franka"].payload_link) == (8, 8)           # panda_hand, by name
    kuka = robots["kuka"]
    assert kuka.ee_link == kuka.payload_link == kuka.n_dof - 1                          # a chain: its last link
    laikago = robots["laikago"]
    assert laikago.payload_link == -1 and laikago.ee_link >= 0                          # branched: the trunk
    # a finger is never the end effector, and a branch without a hand carries no payload
    assert end_effector(["a", "b_finger"], [-1, 0]) == (0, 0)
    assert end_effector(["leg1", "leg2"], [-1, -1]) == (0, -1)
    assert end_effector(["upper", "knee", "foot"], [-1, 0, 1]) == (2, 2)                # "knee" holds no hand key
    assert end_effector([], []) == (-1, -1)


def test_an_infinite_joint_limit_is_read_as_unlimited(tmp_path):
    path = tmp_path / "inf.urdf"
    path.write_text(one_joint_urdf(j=0.1, upper="inf", effort="0"))
    robot = load_robot(str(path))
    assert robot.n_dof == 1 and math.isinf(robot.joints[0].upper) and robot.effort[0] >= 1.0


def test_effective_inertia_is_m_ii_unless_the_coupling_cap_binds(robots):
    from lfpid import bullet
    from lfpid.bullet import pb
    from lfpid.robots import COUPLING_CAP, effective_inertia
    for r in robots.values():                    # the platforms: M_ii exactly
        with bullet.client() as cid:
            m = np.array(pb.calculateMassMatrix(r.load(cid), r.nominal.tolist(), physicsClientId=cid))
        np.testing.assert_array_equal(r.inertia, np.diag(m))
    coupled = np.array([[1.0, 0.999], [0.999, 1.0]])     # apparent inertia 1 - 0.999^2 = 0.001999
    np.testing.assert_allclose(effective_inertia(coupled), COUPLING_CAP * (1 - 0.999 ** 2), rtol=1e-9)
    np.testing.assert_array_equal(effective_inertia(np.diag([2.0, 3.0])), [2.0, 3.0])


def test_a_point_mass_on_its_own_axis_is_refused_naming_the_joint_that_moves_nothing(tmp_path):
    """A link of zero inertia centred on its joint's axis (a quirk of real URDFs) moves nothing:
    M is singular, and no gain unit exists for that joint."""
    from lfpid.robots import SINGULAR_FLOOR, effective_inertia
    path = tmp_path / "point.urdf"
    path.write_text(one_joint_urdf(j=0.0, com=0.0))
    with pytest.raises(LfpidError, match="joint 'spin' moves no inertia at the nominal pose"):
        load_robot(str(path))
    # off its axis the point mass is an ordinary joint: m r^2
    path.write_text(one_joint_urdf(j=0.0, com=0.1))
    assert load_robot(str(path)).inertia == pytest.approx([2.0 * 0.1 ** 2])
    # a joint the others follow at no cost has apparent inertia 0 (the Schur complement), a free one its own
    np.testing.assert_array_equal(effective_inertia(np.ones((2, 2))), [SINGULAR_FLOOR, SINGULAR_FLOOR])
    np.testing.assert_array_equal(effective_inertia(np.diag([0.0, 2.0])), [SINGULAR_FLOOR, 2.0])


#: Two coupled joints whose URDF damping `{d}` (each joint alone below the cap of `stable_damping`
#: at d < 0.56) makes the plant's own explicit damping unstable above d = 0.0797.
TWO_DAMPED = """<?xml version="1.0"?>
<robot name="two_damped">
  <link name="base"><inertial><origin xyz="0 0 0"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="upper"><inertial><origin xyz="0.05 0 0"/><mass value="0.1"/>
    <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial></link>
  <link name="fore"><inertial><origin xyz="0.3 0 0"/><mass value="1"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/><origin xyz="0 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="50" velocity="5"/><dynamics damping="{d}" friction="0"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/><origin xyz="0.1 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="50" velocity="5"/><dynamics damping="{d}" friction="0"/></joint>
</robot>
"""


def _coasting_speed(robot, periods: int = 600) -> float:
    """The largest joint speed over `periods` of zero torque from a start at 0.01 rad/s (the
    unstable mode grows until the arm's motion changes its mass matrix)."""
    from lfpid import bullet
    from lfpid.bullet import pb
    with bullet.client() as cid:
        body = robot.load(cid)
        for j in robot.joint_indices:
            pb.resetJointState(body, j, 0.0, 0.01, physicsClientId=cid)
        peak = 0.0
        for _ in range(periods * robot.rate.substeps):
            for j in robot.joint_indices:
                pb.setJointMotorControl2(body, j, pb.TORQUE_CONTROL, force=0.0, physicsClientId=cid)
            pb.stepSimulation(physicsClientId=cid)
            peak = max(peak, *(abs(pb.getJointState(body, j, physicsClientId=cid)[1]) for j in robot.joint_indices))
        return peak


@pytest.mark.parametrize("d, stable", [(0.0788, True), (0.0810, False)])
def test_the_plant_whose_own_damping_diverges_is_named(tmp_path, d, stable):
    # each joint's damping is below its own cap, yet coupled the explicit damping passes 2 / dt
    # just above d = 0.0797: the figure says so, and PyBullet, coasting with no torque, agrees
    urdf = tmp_path / "two.urdf"
    urdf.write_text(TWO_DAMPED.format(d=d))
    robot = load_robot(str(urdf))
    assert all(j.damping == j.damping_urdf == d for j in robot.joints)
    assert robot.plant.stable is stable and abs(robot.plant.eig_dt - 2.0) < 0.04
    assert (_coasting_speed(robot) < 0.1) is stable
    if not stable:
        assert robot.plant.joint == "elbow" and "diverges whatever the controller" in robot.plant.text()
        with pytest.raises(Refused, match=r"explicit joint damping: eig.*elbow"):
            checked_prediction(robot, Theta.default(2))
        from lfpid.acceptance import failures
        assert failures(robot, DEFAULT, [], [], HoldFigures(np.zeros(2), np.zeros(2), np.zeros(2)))[0].startswith(
            "the plant itself is unstable")
        # the cure the line names: that many physics steps per period, the damping as written
        assert robot.plant.cure == 2 and "--substeps 2 cures it" in robot.plant.text()
        cured = load_robot(str(urdf), Rate(240.0, robot.plant.cure))
        assert cured.plant.stable and abs(cured.plant.eig_dt - robot.plant.eig_dt / 2) < 1e-12
        assert _coasting_speed(cured) < 0.1
        divergence_checked(cured, Theta.default(2))         # no longer refused for its plant: it holds


def test_info_shows_the_damping_simulated_beside_the_urdfs(robots):
    info = robots["kuka"].info()
    last = info["joints"][-1]
    assert last["damping_urdf"] == 0.5 and last["damping"] == robots["kuka"].joints[-1].damping < 0.5
    assert info["plant"]["joint"] in [j.name for j in robots["kuka"].joints]
    assert 0 < info["plant"]["eig_dt"] < info["plant"]["limit"]


def test_a_joint_whose_limits_are_one_value_is_locked_not_unlimited(tmp_path):
    # PyBullet holds a joint with lower = upper where it is, whatever its torque: lfpid reads it so
    # (no reference swings it, no step is taken), tune holds it and names it
    from lfpid import bullet
    from lfpid.bullet import pb
    from lfpid.selection import select
    urdf = tmp_path / "locked.urdf"
    urdf.write_text(TWO_DAMPED.format(d=0.0).replace('<limit lower="-2" upper="2"', '<limit lower="0" upper="0"', 2)
                    .replace('<limit lower="0" upper="0"', '<limit lower="-2" upper="2"', 1))
    robot = load_robot(str(urdf))
    shoulder, elbow = robot.joints
    assert not shoulder.locked and elbow.locked and elbow.limited and elbow.span() == (0.0, 0.0)
    assert [j["locked"] for j in robot.info()["joints"]] == [False, True]
    with bullet.client() as cid:
        body = robot.load(cid)
        for _ in range(240):
            pb.setJointMotorControlArray(body, robot.joint_indices, pb.TORQUE_CONTROL, forces=[0.0, 1.0],
                                         physicsClientId=cid)
            pb.stepSimulation(physicsClientId=cid)
        assert pb.getJointState(body, elbow.index, physicsClientId=cid)[0] == 0.0
    from lfpid.stability import check_references
    assert all(ref.amplitude[1] == 0.0 for _, ref in check_references(robot))
    chosen = select(robot)
    assert chosen.held == (1,) and "locked by their limits" in chosen.note and "elbow" in chosen.note
    from lfpid.response import step_responses
    from lfpid.controller import Controller
    info = [s for s, _ in step_responses(robot, Controller.pid(robot))]
    assert info[1].step == 0.0 and info[1].overshoot_pct == 0.0 and info[0].step != 0.0
    from lfpid.dataset import joint_descriptors
    assert np.all(np.isfinite(joint_descriptors(robot)))        # the network reads a finite range
    from lfpid.synthesis import velocity_limit_check
    assert velocity_limit_check(robot)["malformed"] == ["elbow"]    # a variant with it is refused, as before
