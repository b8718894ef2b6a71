import json

import numpy as np
import pytest

from lfpid import bullet
from lfpid.errors import LfpidError
from lfpid.references import random_reference
from lfpid.robots import load_robot
from lfpid.synthesis import (CHECKS, RANGES, Factors, check_failures, energy_drift_check, fastest_reference_speed,
                             read_variants, synthesize, velocity_limit_check, velocity_limit_summary, write_variant)

ONE_JOINT = """<?xml version="1.0"?>
<robot name="one_joint">
  <link name="base">
    <inertial><mass value="1.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="arm">
    <inertial><origin xyz="0.1 0 0"/><mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="spin" type="revolute">
    <parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit {limit}/>
  </joint>
</robot>
"""


def _mass_matrix(robot, q):
    with bullet.client() as cid:
        body = robot.load(cid)
        return np.array(bullet.pb.calculateMassMatrix(body, list(q), physicsClientId=cid))


def test_mass_matrix_and_total_mass_follow_the_factors(tmp_path, robots):
    base = robots["kuka"]
    k = 1.08
    write_variant(base.urdf, Factors(mass=k, inertia=k), tmp_path / "v.urdf")
    v = load_robot(str(tmp_path / "v.urdf"))
    q = np.random.default_rng(0).uniform(-1, 1, base.n_dof)
    np.testing.assert_allclose(_mass_matrix(v, q), k * _mass_matrix(base, q), rtol=1e-9)
    assert v.features["m_total"] == pytest.approx(k * base.features["m_total"], rel=1e-12)


def test_random_variants_record_the_factors_applied(tmp_path, robots):
    entries = synthesize("franka", 2, 5, tmp_path)
    assert [e["id"] for e in entries] == ["franka-base", "franka-v000", "franka-v001"]
    base = robots["franka"]
    for e in entries[1:]:
        f = e["factors"]
        assert e["m_total_ratio"] == pytest.approx(f["mass"], rel=1e-12)
        assert e["features"]["L_chain"] == pytest.approx(f["length"] * base.features["L_chain"], rel=1e-9)
        v = load_robot(str(tmp_path / e["urdf"]))
        assert all(j.friction == pytest.approx(f["friction"]) and j.damping_urdf == pytest.approx(f["damping"])
                   for j in v.joints)
        assert set(e["checks"]) == set(CHECKS)
        # Franka's shoulder (2.175 rad/s) is slower than the fastest reference: the one check it fails
        assert all(e["checks"][c]["passed"] for c in CHECKS if c != "velocity_limits")
        assert not e["checks"]["velocity_limits"]["passed"]


def test_same_seed_same_variants_whatever_the_count(tmp_path):
    a = synthesize("kuka", 2, 11, tmp_path / "a")
    b = synthesize("kuka", 3, 11, tmp_path / "b")
    c = synthesize("kuka", 2, 12, tmp_path / "c")
    assert [e["factors"] for e in a] == [e["factors"] for e in b[:3]]
    assert (tmp_path / "a" / "kuka-v001.urdf").read_bytes() == (tmp_path / "b" / "kuka-v001.urdf").read_bytes()
    assert a[1]["factors"] != c[1]["factors"]


def test_energy_drift_sees_the_variant_but_not_change_dynamics(robots):
    # the check is meaningful: once the dynamics queries have been used, a mass changed with
    # changeDynamics no longer reaches them (bullet3 #4809), and the gravity-compensated robot drifts
    r = robots["franka"]
    with bullet.client() as cid:
        body = r.load(cid)
        assert energy_drift_check(r, cid, body)["passed"]
        for li in range(bullet.pb.getNumJoints(body, physicsClientId=cid)):
            m = bullet.pb.getDynamicsInfo(body, li, physicsClientId=cid)[0]
            bullet.pb.changeDynamics(body, li, mass=1.1 * m, physicsClientId=cid)
        assert not energy_drift_check(r, cid, body)["passed"]


def test_joint_friction_takes_effect(tmp_path, robots):
    write_variant(robots["kuka"].urdf, Factors(friction=0.5, damping=0.0), tmp_path / "f.urdf")
    v = load_robot(str(tmp_path / "f.urdf"))
    speeds = []
    for robot in (robots["kuka"], v):
        with bullet.client() as cid:
            bullet.pb.setGravity(0, 0, 0, physicsClientId=cid)
            body = robot.load(cid)
            for j in robot.joint_indices:   # undamped for the comparison
                bullet.pb.changeDynamics(body, j, jointDamping=0.0, physicsClientId=cid)
            for _ in range(240):           # 0.3 N m, below the 0.5 N m friction
                bullet.pb.setJointMotorControlArray(body, robot.joint_indices, bullet.pb.TORQUE_CONTROL,
                                                    forces=[0.3] + [0.0] * 6, physicsClientId=cid)
                bullet.pb.stepSimulation(physicsClientId=cid)
            speeds.append(bullet.pb.getJointState(body, 0, physicsClientId=cid)[1])
    assert speeds[0] > 1.0 and abs(speeds[1]) < 1e-3


def test_corrupt_or_missing_variant_files_are_refused(tmp_path):
    synthesize("kuka", 1, 0, tmp_path)
    (tmp_path / "kuka-v000.urdf").unlink()
    with pytest.raises(LfpidError, match=r"kuka-v000.*missing"):
        read_variants(tmp_path)
    (tmp_path / "variants.json").write_text("[{broken")
    with pytest.raises(LfpidError, match="corrupt"):
        read_variants(tmp_path)
    (tmp_path / "variants.json").write_text(json.dumps({"id": 1}))
    with pytest.raises(LfpidError, match="corrupt"):
        read_variants(tmp_path)
    with pytest.raises(LfpidError, match=r"no variants\.json"):
        read_variants(tmp_path / "nowhere")


@pytest.mark.parametrize("name", ["franka", "kuka", "laikago"])
def test_fastest_reference_speed_bounds_every_reference_and_is_nearly_reached(robots, name):
    r = robots[name]
    bound = fastest_reference_speed(r)
    rng = np.random.default_rng(0)
    refs = [random_reference(r, rng) for _ in range(2000)]
    peaks = np.array([ref.amplitude * 2 * np.pi * ref.frequency for ref in refs])   # max |qd| of a sinusoid
    assert np.all(peaks <= bound) and np.all(peaks.max(0) > 0.9 * bound)


def _one_joint(tmp_path, limit):
    path = tmp_path / "one.urdf"
    path.write_text(ONE_JOINT.format(limit=limit))
    return load_robot(str(path))


@pytest.mark.parametrize("limit, passed, value", [
    ('lower="-3" upper="3" effort="10" velocity="100"', True, 100 / (0.8 * np.pi)),
    ('lower="-3" upper="3" effort="10" velocity="0"', True, None),       # no velocity limit given
    ('lower="-3" upper="3" effort="10" velocity="1"', False, 1 / (0.8 * np.pi)),
    ('lower="-0.1" upper="0.1" effort="10" velocity="1"', True, 1 / (0.09 * np.pi)),  # amplitude scaled in
])
def test_velocity_limit_check_holds_the_fastest_reference_to_the_urdf_limit(tmp_path, limit, passed, value):
    c = velocity_limit_check(_one_joint(tmp_path, limit))
    assert c["passed"] is passed and c["malformed"] == []
    assert c["value"] == (None if value is None else pytest.approx(value))
    assert c["joint"] == (None if value is None else "spin")


@pytest.mark.parametrize("limit", [
    'lower="-3" effort="10" velocity="100"',               # half given
    'lower="3" upper="3" effort="10" velocity="100"',      # empty range
    'lower="-3" upper="3" effort="10" velocity="inf"',
])
def test_malformed_urdf_limits_fail_the_check(tmp_path, limit):
    """(An inverted range, which PyBullet reads as no limit, and a negative velocity limit are refused on
    loading: test_urdf.)"""
    c = velocity_limit_check(_one_joint(tmp_path, limit))
    assert not c["passed"] and c["malformed"] == ["spin"]


def test_velocity_limits_of_the_base_platforms(robots):
    # the fastest reference, 0.8 rad at 0.5 Hz, asks 2.51 rad/s of a joint
    franka = velocity_limit_check(robots["franka"])
    assert not franka["passed"] and franka["velocity_limit"] == pytest.approx(2.175)
    assert franka["peak_speed"] == pytest.approx(0.8 * np.pi)
    assert velocity_limit_check(robots["kuka"])["passed"] and velocity_limit_check(robots["laikago"])["passed"]


def _entry(passed, value, joint="j"):
    return {"checks": {"velocity_limits": {"passed": passed, "value": value, "joint": joint,
                                           "velocity_limit": 2.0, "peak_speed": 2.0 / value if value else None}}}


def test_velocity_limit_summary_and_failures_name_the_worst_variant():
    variants = {"a": [_entry(True, 3.0), _entry(False, 0.5, "shoulder"), _entry(True, 1.5)],
                "b": [_entry(True, None, None)]}
    summary = velocity_limit_summary(variants)
    assert summary["a"] == {"passed": 2, "variants": 3, "joint": "shoulder", "velocity_limit": 2.0,
                            "peak_speed": 4.0, "value": 0.5}
    assert summary["b"]["passed"] == 1 and summary["b"]["value"] is None
    assert check_failures(variants, "velocity_limits") == "a (1 of 3)"
    assert check_failures({"b": variants["b"]}, "velocity_limits") == "none"


def test_wide_variants_draw_friction_and_damping_from_the_wide_ranges_on_streams_of_their_own(tmp_path):
    from lfpid.synthesis import WIDE_RANGES
    wide = synthesize("kuka", 6, 11, tmp_path / "w", include_base=False, wide=True)
    paper = synthesize("kuka", 6, 11, tmp_path / "p", include_base=False)
    assert [e["id"] for e in wide[:2]] == ["kuka-w000", "kuka-w001"]
    for key in ("friction", "damping"):
        values = np.array([e["factors"][key] for e in wide])
        lo, hi = WIDE_RANGES[key]
        assert np.all((values >= lo) & (values <= hi)) and values.max() > RANGES[key][1]   # beyond the paper's
    assert all(w["factors"]["mass"] != p["factors"]["mass"] for w, p in zip(wide, paper))
