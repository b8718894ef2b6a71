"""Loading URDFs into PyBullet as URDF means them."""
from lfpid.bullet import client, load, pb
from lfpid.urdf import MASSLESS_KG, loadable

TOOL = """<robot name="tool">
  <link name="base"><inertial><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="arm"><inertial><origin xyz="0 0 0.1"/><mass value="0.5"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <link name="tool0"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
  <joint name="tip" type="fixed"><parent link="arm"/><child link="tool0"/><origin xyz="0 0 0.2"/></joint>
</robot>"""


def test_a_link_without_an_inertial_is_massless_not_pybullets_1_kg(tmp_path):
    urdf = tmp_path / "tool.urdf"
    urdf.write_text(TOOL)
    with client() as cid:
        body = load(cid, str(urdf))
        assert pb.getDynamicsInfo(body, 0, physicsClientId=cid)[0] == 0.5
        assert pb.getDynamicsInfo(body, 1, physicsClientId=cid)[0] == MASSLESS_KG
    # the mass matrix sees the same tip as the simulation (it ignores changeDynamics)
    path = tmp_path / "with.urdf"
    explicit = (f'<link name="tool0"><inertial><mass value="{MASSLESS_KG}"/>'
                '<inertia ixx="1e-12" ixy="0" ixz="0" iyy="1e-12" iyz="0" izz="1e-12"/></inertial></link>')
    path.write_text(TOOL.replace('<link name="tool0"/>', explicit))
    with client() as cid:
        m_copy = pb.calculateMassMatrix(load(cid, str(urdf)), [0.3], physicsClientId=cid)
        m_true = pb.calculateMassMatrix(load(cid, str(path)), [0.3], physicsClientId=cid)
    assert m_copy == m_true and loadable(str(path)) == str(path)
