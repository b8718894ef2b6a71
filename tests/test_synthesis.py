import json

import numpy as np
import pytest

from lfpid import bullet
from lfpid.errors import LfpidError
from lfpid.robots import load_robot
from lfpid.synthesis import (Factors, energy_drift_check, read_variants, synthesize, write_variant)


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
        assert all(c["passed"] for c in e["checks"].values())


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
