"""Physical gains per joint, their exports, and portable params files."""
import csv
import io
import json
import math

import numpy as np
import pytest
import yaml

from lfpid.controller import BETA, Controller, Theta
from lfpid.errors import LfpidError
from lfpid.gains import Gains, export, gains_of, to_csv, to_ros2_control
from lfpid.paramfile import load_params, params_gains, save_params


def _scheduled(n, rng, slopes: bool):
    th = Theta.default(n)
    th.c = rng.uniform(-1.0, 1.0, th.c.shape)
    if not slopes:
        th.c[..., :3] = 0.0
    return th


def test_a_static_lfpid_exports_the_pid_it_is(robots):
    r = robots["kuka"]
    g = gains_of(r, Theta.default(r.n_dof))
    kbar = Controller.lfpid(r, Theta.default(r.n_dof)).kbar[0]      # the PID's gains, through the softplus
    np.testing.assert_allclose(kbar, Controller.pid(r).kbar[0], rtol=1e-14)
    assert g.static
    for i, j in enumerate(g.joints):
        assert (j.joint, j.kp, j.ki, j.kd, j.effort) == (r.joints[i].name, *kbar[:, i], r.joints[i].effort)
        assert j.kp_range == (j.kp, j.kp) and j.kd_range == (j.kd, j.kd)
    doc = yaml.safe_load(to_ros2_control(g))["lfpid_pid_controller"]["ros__parameters"]
    assert doc["dof_names"] == [j.name for j in r.joints] and doc["command_interface"] == "effort"
    for i, j in enumerate(r.joints):
        row = doc["gains"][j.name]
        assert (row["p"], row["i"], row["d"]) == tuple(kbar[:, i])
        assert row["i_clamp_max"] == row["u_clamp_max"] == j.effort == -row["i_clamp_min"] and row["antiwindup"]
    assert "reproduces the LF-PID exactly" in to_ros2_control(g)


def test_the_schedule_stays_within_the_range_reported(robots):
    """Biases alone: the gains the controller really uses move, and stay within the reported range;
    with slopes, the bound is Kbar (1 +- beta)."""
    r, rng = robots["kuka"], np.random.default_rng(3)
    th = _scheduled(r.n_dof, rng, slopes=False)
    g = gains_of(r, th)
    ctl = Controller.lfpid(r, th)
    used = []
    for _ in range(400):
        ctl.reset()
        ctl.step(rng.normal(0, 0.2, r.n_dof), rng.normal(0, 2.0, r.n_dof))
        used.append(ctl.current_gains().copy())
    used = np.array(used)                                       # (draws, 3, n)
    for k, key in enumerate(("kp_range", "ki_range", "kd_range")):
        lo, hi = np.array([getattr(j, key) for j in g.joints]).T
        assert np.all(used[:, k] >= lo * (1 - 1e-12)) and np.all(used[:, k] <= hi * (1 + 1e-12))
    assert not g.static and np.all(np.ptp(used, axis=0) > 0)
    wide = gains_of(r, _scheduled(r.n_dof, rng, slopes=True)).joints[0]
    assert wide.kp_range == pytest.approx((wide.kp * (1 - BETA), wide.kp * (1 + BETA)))
    assert "schedule moves each gain within" in to_ros2_control(g)


def test_a_params_file_round_trips_to_the_controllers_gains_in_every_format(robots, tmp_path):
    r = robots["franka"]
    th = _scheduled(r.n_dof, np.random.default_rng(1), slopes=False)
    save_params(tmp_path / "p.json", r, th, source="test", backoff=0.7)
    kbar = Controller.lfpid(r, load_params(tmp_path / "p.json", r)).kbar[0]
    g = params_gains(tmp_path / "p.json")
    assert g == gains_of(r, th, 0.7) and g.backoff == 0.7
    assert Gains.from_dict(json.loads(export(g, "json"))) == g
    rows = list(csv.DictReader(io.StringIO(to_csv(g))))
    assert [row["joint"] for row in rows] == [j.name for j in r.joints]
    np.testing.assert_array_equal([[float(row[k]) for row in rows] for k in ("kp", "ki", "kd")], kbar)
    assert rows[7]["kp_unit"] == "N/m" and rows[0]["kp_unit"] == "N m/rad"      # a finger is prismatic
    gains = yaml.safe_load(export(g, "ros2_control"))["lfpid_pid_controller"]["ros__parameters"]["gains"]
    np.testing.assert_array_equal([[gains[j.name][k] for j in r.joints] for k in "pid"], kbar)
    with pytest.raises(ValueError, match="unknown format"):
        export(g, "xml")


def test_a_params_file_is_portable_and_refused_for_another_urdf(robots, tmp_path):
    from conftest import one_joint_urdf

    from lfpid.robots import load_robot
    (tmp_path / "a").mkdir(), (tmp_path / "b").mkdir()
    (tmp_path / "a" / "arm.urdf").write_text(one_joint_urdf(com=0.1))
    (tmp_path / "b" / "arm.urdf").write_text(one_joint_urdf(com=0.2))
    mine = load_robot(str(tmp_path / "a" / "arm.urdf"))
    save_params(tmp_path / "p.json", mine, Theta.default(1))
    text = (tmp_path / "p.json").read_text()
    doc = json.loads(text)
    assert doc["urdf"] == "arm.urdf" and str(tmp_path) not in text
    assert len(doc["urdf_sha256"]) == 64 and doc["constants"]["omega_c_rad_s"] > 0 and doc["lfpid"]
    load_params(tmp_path / "p.json", mine)
    with pytest.raises(LfpidError, match=r"written for arm.urdf \(sha256 \w{12}\), not for arm.urdf \(sha256"):
        load_params(tmp_path / "p.json", load_robot(str(tmp_path / "b" / "arm.urdf")))
    r = robots["kuka"]
    save_params(tmp_path / "k.json", r, Theta.default(r.n_dof))
    doc = json.loads((tmp_path / "k.json").read_text())
    doc["urdf_sha256"], doc["joints"][2] = None, "elbow"
    (tmp_path / "q.json").write_text(json.dumps(doc))
    with pytest.raises(LfpidError, match="names joint 3 'elbow'; kuka's is 'lbr_iiwa_joint_3'"):
        load_params(tmp_path / "q.json", r)


def test_the_table_names_every_joint_with_its_units(robots):
    r = robots["franka"]
    text = gains_of(r, Theta.default(r.n_dof), 0.49).table()
    lines = text.splitlines()
    assert len(lines) == r.n_dof + 2 and lines[1].startswith("panda_joint1") and "N/m" in lines[8]
    assert "240 Hz" in lines[-1] and "back-off x0.49" in lines[-1]
    assert all(math.isfinite(float(x)) for x in lines[1].split()[1:5])
