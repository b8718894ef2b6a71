import pytest

from lfpid.robots import load_robot


@pytest.fixture(scope="session")
def robots():
    return {name: load_robot(name) for name in ("franka", "kuka", "laikago")}


#: One movable joint on a fixed base: a 1 kg base and a 2 kg rotor of inertia `j` (kg m^2) about
#: every axis, its centre of mass `com` (m) along x, no damping or friction.
ONE_JOINT = """<?xml version="1.0"?>
<robot name="one_{kind}">
  <link name="base">
    <inertial><origin xyz="0 0 0"/><mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="rotor">
    <inertial><origin xyz="{com} 0 0"/><mass value="2.0"/>
      <inertia ixx="{j}" ixy="0" ixz="0" iyy="{j}" iyz="0" izz="{j}"/></inertial>
  </link>
  <joint name="spin" type="{kind}">
    <parent link="base"/><child link="rotor"/>
    <origin xyz="0 0 0"/><axis xyz="{axis}"/>
    <limit lower="{lower}" upper="{upper}" effort="{effort}" velocity="1000"/>
    <dynamics damping="0" friction="0"/>
  </joint>
</robot>
"""


def one_joint_urdf(kind: str = "revolute", j: float = 0.05, com: float = 0.0, axis: str = "0 0 1",
                   lower="-3", upper="3", effort="1000000") -> str:
    """`ONE_JOINT` filled in: a revolute or prismatic joint with the given limits and effort."""
    return ONE_JOINT.format(kind=kind, j=j, com=com, axis=axis, lower=lower, upper=upper, effort=effort)


#: An upright pendulum: a 0.5 kg bob 0.3 m above a pitch hinge, on its unstable equilibrium at q = 0.
UPRIGHT = """<?xml version="1.0"?>
<robot name="upright">
  <link name="base">
    <inertial><origin xyz="0 0 0"/><mass value="1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="bob">
    <inertial><origin xyz="0 0 0.3"/><mass value="0.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="hinge" type="revolute">
    <parent link="base"/><child link="bob"/><origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="{effort}" velocity="{velocity}"/>
    <dynamics damping="0" friction="0"/>
  </joint>
</robot>
"""


def upright_urdf(effort: float = 0.001, velocity: float = 10.0) -> str:
    return UPRIGHT.format(effort=effort, velocity=velocity)
