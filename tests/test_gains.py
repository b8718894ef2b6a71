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
from lfpid.gains import DEFAULT_ROS_DISTRO, ROS_DISTROS, Gains, JointGains, export, gains_of, to_csv, to_ros2_control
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
        assert row["i_clamp_max"] == row["u_clamp_max"] == j.effort == -row["i_clamp_min"]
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
    assert "N m/rad, N m/(rad s), N m s/rad, N m" in lines[1] and "N/m, N/(m s), N s/m, N" in lines[8]
    assert all(math.isfinite(float(x)) for x in lines[1].split()[1:5])


#: A revolute joint and a continuous one (no limits: lfpid's unlimited revolute joint).
WHEEL = """  <link name="wheel">
    <inertial><origin xyz="0 0 0"/><mass value="0.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="wheel_joint" type="continuous">
    <parent link="rotor"/><child link="wheel"/><origin xyz="0.2 0 0"/><axis xyz="0 0 1"/>
    <limit effort="5" velocity="10"/>
  </joint>
</robot>"""

#: What each distribution's pid_controller must get per joint besides angle_wraparound, from its
#: sources (the table in `lfpid.gains`): no output clamp nor strategy on Humble, no `antiwindup` after.
REQUIRED = {"humble": {"p", "i", "d", "i_clamp_max", "i_clamp_min", "antiwindup"},
            **{d: {"p", "i", "d", "i_clamp_max", "i_clamp_min", "u_clamp_max", "u_clamp_min", "antiwindup_strategy"}
               for d in ("jazzy", "kilted", "rolling")}}


@pytest.fixture(scope="module")
def wheeled(tmp_path_factory):
    from conftest import one_joint_urdf

    from lfpid.robots import load_robot
    path = tmp_path_factory.mktemp("wheeled") / "wheeled.urdf"
    path.write_text(one_joint_urdf(effort="100").replace("</robot>", WHEEL))
    return load_robot(str(path))


@pytest.mark.parametrize("distro", ["humble", "jazzy", "kilted", "rolling"])
def test_each_ros_distro_gets_the_keys_its_pid_controller_reads(wheeled, distro):
    g = gains_of(wheeled, _scheduled(wheeled.n_dof, np.random.default_rng(2), slopes=True), 0.8)
    assert [j.continuous for j in g.joints] == [False, True]
    text = export(g, "ros2_control", distro)
    doc = yaml.safe_load(text)
    manager = doc["controller_manager"]["ros__parameters"]
    assert manager == {"update_rate": 240, "lfpid_pid_controller": {"type": "pid_controller/PidController"}}
    params = doc["lfpid_pid_controller"]["ros__parameters"]
    assert params["update_rate"] == 240 and params["dof_names"] == ["spin", "wheel_joint"]
    assert set(params) == {"update_rate", "dof_names", "command_interface", "reference_and_state_interfaces", "gains"}
    for j in g.joints:
        row = params["gains"][j.joint]
        assert set(row) <= ROS_DISTROS[distro].gains_keys and set(row) - {"angle_wraparound"} == REQUIRED[distro]
        assert (row["p"], row["i"], row["d"]) == (j.kp, j.ki, j.kd)
        assert (row["i_clamp_max"], row["i_clamp_min"]) == (j.effort, -j.effort)
        assert row.get("angle_wraparound", False) is j.continuous
        if distro == "humble":
            assert row["antiwindup"] is True
        else:
            assert (row["u_clamp_max"], row["u_clamp_min"]) == (j.effort, -j.effort)
            assert row["antiwindup_strategy"] == "conditional_integration"
    assert ("UNCLAMPED" in text and "enforce the" in text) == (distro == "humble")
    assert ("antiwindup" in ROS_DISTROS[distro].gains_keys) == (distro in ("humble", "jazzy"))
    assert ("u_clamp_max" in ROS_DISTROS[distro].gains_keys) == (distro != "humble")


def test_the_default_distro_and_a_refused_one(wheeled):
    g = gains_of(wheeled, Theta.default(wheeled.n_dof))
    assert DEFAULT_ROS_DISTRO == "jazzy" and export(g, "ros2_control") == to_ros2_control(g, "jazzy")
    with pytest.raises(ValueError, match="unknown ROS 2 distribution 'foxy': one of humble, jazzy, kilted, rolling"):
        to_ros2_control(g, "foxy")


def test_a_params_file_without_continuous_reads_as_joints_that_do_not_wrap(wheeled):
    d = gains_of(wheeled, Theta.default(wheeled.n_dof)).as_dict()
    assert [j["continuous"] for j in d["joints"]] == [False, True]
    for j in d["joints"]:
        del j["continuous"]
    assert [j.continuous for j in Gains.from_dict(d).joints] == [False, False]


def test_joint_names_that_need_quoting_survive():
    names = ["a: b", "#c", '"q"', "it's", "yes", "null", "1e3", "- x", "tab\tand\nnewline", "ün", "\U0001F600", "[x]"]
    joints = tuple(JointGains(n, False, 10.0, 1e-05, 0.5, (5.0, 15.0), (0.0, 2e-05), (0.2, 0.8), 3.0, k % 2 == 0)
                   for k, n in enumerate(names))
    g = Gains("robot: \"odd\"\nname", joints, False, None)
    for distro in ROS_DISTROS:
        text = to_ros2_control(g, distro)
        assert text.isascii()
        params = yaml.safe_load(text)["lfpid_pid_controller"]["ros__parameters"]
        assert params["dof_names"] == names and list(params["gains"]) == names
        assert [params["gains"][n]["i"] for n in names] == [1e-05] * len(names)        # a float, not the text 1e-05
        assert [params["gains"][n].get("angle_wraparound", False) for n in names] == [j.continuous for j in joints]


def test_a_joint_name_a_spreadsheet_would_run_is_written_as_text(robots):
    g = gains_of(robots["kuka"], Theta.default(7))
    hostile = g._replace(joints=(g.joints[0]._replace(joint='=HYPERLINK("http://x","y")'),
                                 g.joints[1]._replace(joint="-2+3"), *g.joints[2:]))
    rows = list(csv.reader(io.StringIO(to_csv(hostile))))
    assert rows[1][0] == '\'=HYPERLINK("http://x","y")' and rows[2][0] == "'-2+3"
    assert rows[3][0] == g.joints[2].joint                       # an ordinary name is left as it is


def _edited(path, tmp_path, edit):
    doc = json.loads(path.read_text())
    edit(doc)
    out = tmp_path / "edited.json"
    out.write_text(json.dumps(doc))
    return out


@pytest.mark.parametrize("edit, why", [
    (lambda d: d["gains"].update(rate_hz=0.0), "which no loop can"),
    (lambda d: d["gains"].update(joints=[]), "name no joint"),
    (lambda d: d["gains"]["joints"][0].update(kp=-1.0), "kp = -1, negative or outside"),
    (lambda d: d["gains"]["joints"][1].update(kd=1e9), "kd = 1e\\+09, negative or outside"),
    (lambda d: d["gains"]["joints"][0].update(effort=0.0), "an effort limit of 0"),
    (lambda d: d["gains"]["joints"][1].update(joint=d["gains"]["joints"][0]["joint"]), "twice"),
    (lambda d: d["gains"]["joints"].pop(), "are for joints"),
    (lambda d: d.update(joints=list(reversed(d["joints"]))), "are for joints"),
    (lambda d: d["k_raw"][0].__setitem__(0, None), "k_raw is not all finite"),
])
def test_export_refuses_gains_that_cannot_be_the_controller_the_file_describes(robots, tmp_path, edit, why):
    path = tmp_path / "k.json"
    save_params(path, robots["kuka"], Theta.default(7))
    assert params_gains(path) is not None                         # the file as written is sound
    with pytest.raises(LfpidError, match=why):
        params_gains(_edited(path, tmp_path, edit))
