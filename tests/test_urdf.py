"""Real robot descriptions: package:// meshes, missing meshes, and every load failure named."""
import os
import re

import numpy as np
import pytest

from lfpid.bullet import client, load, pb
from lfpid.errors import LfpidError
from lfpid.robots import load_robot
from lfpid.urdf import check, loadable, read

CUBE = "v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nv 0 0 0.05\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
INERTIAL = ('<inertial><origin xyz="0 0 {com}"/><mass value="{mass}"/>'
            '<inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{i}"/></inertial>')


def arm(mesh="package://my_robot/meshes/link.obj", mass="1.0", inertia="0.01", joint="revolute",
        lower="-2", upper="2", extra=""):
    geometry = f'<geometry><mesh filename="{mesh}"/></geometry>'
    return f"""<robot name="my_robot">
  <link name="base_link">{INERTIAL.format(com=0, mass=2, i=0.01)}<visual>{geometry}</visual></link>
  <link name="link1">{INERTIAL.format(com=0.1, mass=mass, i=inertia)}<visual>{geometry}</visual>
    <collision>{geometry}</collision></link>
  <joint name="joint1" type="{joint}"><parent link="base_link"/><child link="link1"/><axis xyz="0 1 0"/>
    <limit lower="{lower}" upper="{upper}" effort="50" velocity="5"/></joint>{extra}
</robot>"""


#: A second joint and link for `arm(extra=...)`.
SECOND = ('<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/><axis xyz="0 1 0"/>'
          '<limit lower="-2" upper="2" effort="50" velocity="5"/></joint>')
LINK2 = '<link name="link2">' + INERTIAL.format(com=0.1, mass=1, i=0.01) + "</link>"


@pytest.fixture
def package(tmp_path):
    """A ROS-style package folder: share/my_robot/{urdf,meshes}."""
    share = tmp_path / "share"
    (share / "my_robot" / "meshes").mkdir(parents=True)
    (share / "my_robot" / "urdf").mkdir()
    (share / "my_robot" / "meshes" / "link.obj").write_text(CUBE)
    path = share / "my_robot" / "urdf" / "my_robot.urdf"
    path.write_text(arm())
    return share, path


def _mass_matrix(path):
    with client() as cid:
        return np.array(pb.calculateMassMatrix(load(cid, str(path)), [0.3], physicsClientId=cid))


def test_package_meshes_resolve_by_the_package_path_and_the_dynamics_need_none(package, monkeypatch, capsys, tmp_path):
    share, path = package
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(share))
    copy = loadable(str(path))
    assert copy != str(path) and str(share / "my_robot" / "meshes" / "link.obj") in open(copy).read()
    with_meshes = _mass_matrix(path)
    assert capsys.readouterr().err == ""
    bare = tmp_path / "bare.urdf"
    bare.write_text(arm().replace("<visual>", "<!--").replace("</visual>", "-->").replace("<collision>", "<!--")
                    .replace("</collision>", "-->"))
    np.testing.assert_array_equal(with_meshes, _mass_matrix(bare))
    monkeypatch.delenv("ROS_PACKAGE_PATH")
    load_robot(str(path))                                     # found above the URDF, as in a ROS source tree
    assert capsys.readouterr().err == ""
    alone = tmp_path / "elsewhere" / "a" / "b" / "c" / "my_robot.urdf"   # a package nobody installed
    alone.parent.mkdir(parents=True)
    alone.write_text(path.read_text())
    robot = load_robot(str(alone))
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not found, first package://my_robot/meshes/link.obj" in err[0]
    np.testing.assert_array_equal(_mass_matrix(alone), with_meshes)
    assert robot.n_dof == 1


@pytest.mark.parametrize("urdf, match", [
    (arm(mass="-1"), "link 'link1' has a negative mass"),
    (arm(mass="nan"), "link 'link1' mass: value is nan"),
    (arm(mass="heavy"), "link 'link1' mass: value 'heavy' is not a number"),
    (arm(inertia="-0.01"), "link 'link1' has a negative moment of inertia"),
    (arm(lower="1", upper="-1"), "joint 'joint1' has its lower limit 1 above its upper limit -1"),
    (arm(joint="spherical"), "joint 'joint1' is spherical"),
    (arm().replace('velocity="5"', 'velocity="-1"'), "joint 'joint1' has a negative velocity limit (-1)"),
    (arm().replace('effort="50"', 'effort="-5"'), "joint 'joint1' has a negative effort limit (-5)"),
    (arm(mass="1e300"), "link 'link1' has a mass of 1e+300 kg, beyond 1e+06"),
    (arm(inertia="nan"), "link 'link1' inertia: ixx is nan"),
    (arm().replace('<mass value="1.0"/><inertia ixx="0.01" ixy="0"', '<mass value="1.0"/><inertia ixx="0.01" ixy="0.05"'),
     "link 'link1' has an inertia tensor that is not positive semi-definite"),
    (arm(joint="planar"), "joint 'joint1' is planar"),
    (arm(extra='<link name="stray">' + INERTIAL.format(com=0, mass=1, i=0.01) + "</link>"),
     "has 2 root links (base_link, stray)"),
    # PyBullet crashed the process (exit 139) on the first two, and raised a traceback on a long joint name
    (arm(extra=SECOND.format(name="joint1", parent="link1", child="link2") + LINK2), "two joints are named 'joint1'"),
    (arm().replace('name="joint1"', 'name=""'), "a joint has no name"),
    (arm().replace('name="joint1"', f'name="{"j" * 1001}"'), "a joint name is 1001 characters long, beyond 1000"),
    (arm(extra='<link name="link1">' + INERTIAL.format(com=0, mass=1, i=0.01) + "</link>"), "two links are named 'link1'"),
    (arm().replace('<parent link="base_link"/>', '<parent link="link1"/>'), "has link 'link1' as its own parent"),
    (arm().replace('<parent link="base_link"/>', '<parent link="ghost"/>'),
     "joint 'joint1' names a parent link 'ghost' the URDF does not have"),
    (arm(extra=SECOND.format(name="joint2", parent="link2", child="link1") + LINK2),
     "link 'link1' has two parents, joints 'joint1' and 'joint2'"),
])
def test_every_load_failure_names_its_cause_in_one_line_and_exit_2(tmp_path, urdf, match):
    import subprocess
    import sys
    path = tmp_path / "bad.urdf"
    path.write_text(urdf.replace("package://my_robot/meshes/link.obj", "link.obj"))
    with pytest.raises(LfpidError, match=re.escape(match)):
        load_robot(str(path))
    p = subprocess.run([sys.executable, "-m", "lfpid", "info", str(path)], capture_output=True, text=True, timeout=120)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and match in lines[0] and "Traceback" not in p.stderr


def test_a_trailing_nul_byte_that_pybullet_accepts_is_accepted(tmp_path):
    path = tmp_path / "nul.urdf"
    (tmp_path / "link.obj").write_text(CUBE)
    path.write_bytes(arm(mesh="link.obj").encode() + b"\n\0")
    check(read(str(path)), str(path))
    assert load_robot(str(path)).n_dof == 1
    (tmp_path / "junk.urdf").write_bytes(b"<robot><link")
    with pytest.raises(LfpidError, match="is not a URDF file"):
        read(str(tmp_path / "junk.urdf"))


def test_pybullets_own_humanoid_is_refused_for_its_spherical_joints():
    with pytest.raises(LfpidError, match=r"joint '\w+' is spherical: lfpid controls revolute, continuous and prismatic"):
        load_robot("humanoid/humanoid.urdf")


def test_the_cli_finds_package_meshes_by_package_path_and_refuses_bad_files_in_one_line(package, tmp_path):
    import subprocess
    import sys
    share, path = package
    env = {k: v for k, v in __import__("os").environ.items() if k != "ROS_PACKAGE_PATH"}
    run = lambda *a: subprocess.run([sys.executable, "-m", "lfpid", *a], capture_output=True, text=True,  # noqa: E731
                                    env=env, timeout=120)
    p = run("info", str(path), "--package-path", str(share), "--json")
    assert p.returncode == 0 and p.stderr == "", p.stderr
    alone = tmp_path / "x" / "y" / "z" / "w" / "my_robot.urdf"
    alone.parent.mkdir(parents=True)
    alone.write_text(path.read_text())
    assert "not found" in run("info", str(alone)).stderr                 # no package anywhere: a warning, and it loads
    bad = tmp_path / "bad.urdf"
    bad.write_text(arm(joint="spherical", mesh="link.obj"))
    p = run("info", str(bad))
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and "joint 'joint1' is spherical" in lines[0], p.stderr


def test_variants_keep_every_mesh_resolvable_from_where_they_are_written(package, monkeypatch, tmp_path, capsys):
    from lfpid.synthesis import read_variants, synthesize
    share, path = package
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(share))
    relative = share / "my_robot" / "urdf" / "relative.urdf"
    relative.write_text(arm(mesh="../meshes/link.obj"))
    for base in (path, relative):
        out = tmp_path / base.stem
        synthesize(str(base), 2, 0, out)
        capsys.readouterr()
        for v in read_variants(out):
            load_robot(v["urdf"])
            assert "not found" not in capsys.readouterr().err, v["urdf"]
            meshes = [m.get("filename") for m in read(v["urdf"]).iter("mesh")]
            assert meshes and all(m.startswith("package://") or m.startswith(str(share)) for m in meshes)


def test_pybullet_datas_own_robots_load_without_a_warning(capsys):
    for name in ("franka", "kuka", "laikago"):
        load_robot(name)
        assert loadable(load_robot(name).urdf) == load_robot(name).urdf
    assert capsys.readouterr().err == ""


def test_a_ros_urdf_with_transmissions_and_gazebo_blocks_loads(tmp_path):
    """ROS descriptions name their joints again inside <transmission> (and links inside <gazebo>):
    those are no joints of the robot (pybullet_data's xarm6 and a1 have them)."""
    extra = ('<transmission name="t1"><type>transmission_interface/SimpleTransmission</type>'
             '<joint name="joint1"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>'
             '</joint><actuator name="m1"><mechanicalReduction>1</mechanicalReduction></actuator></transmission>'
             '<gazebo reference="link1"><material>Gazebo/Grey</material></gazebo>')
    (tmp_path / "link.obj").write_text(CUBE)
    path = tmp_path / "ros.urdf"
    path.write_text(arm(mesh="link.obj", extra=extra))
    assert load_robot(str(path)).n_dof == 1
    assert load_robot("xarm/xarm6_robot.urdf").n_dof == 6 and load_robot("a1/a1.urdf").n_dof == 12


def test_a_variant_of_pybullets_panda_finds_the_meshes_beside_the_base_urdf(tmp_path, capsys, monkeypatch):
    """panda.urdf names its meshes package://meshes/..., found beside the URDF, not by any package
    path: a variant written elsewhere points at them by absolute path, and loads without a warning."""
    from lfpid.synthesis import read_variants, synthesize
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    synthesize("franka", 1, 0, tmp_path / "v", include_base=False)
    capsys.readouterr()
    (variant,) = read_variants(tmp_path / "v")
    load_robot(variant["urdf"])
    assert "not found" not in capsys.readouterr().err
    assert all(os.path.isabs(m.get("filename")) for m in read(variant["urdf"]).iter("mesh"))
