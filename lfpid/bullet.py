"""PyBullet plumbing: one DIRECT client per caller, always passed explicitly, closed after use."""
from __future__ import annotations

import contextlib
import ctypes
import functools
import os
import sys
from collections.abc import Iterator


@contextlib.contextmanager
def quiet() -> Iterator[None]:
    """Silence PyBullet's C-level prints (banner, URDF importer warnings) on stdout and stderr,
    so that `--json` output stays JSON and an error stays one line."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)
    try:
        yield
    finally:
        _libc.fflush(None)
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)


_libc = ctypes.CDLL(None)
with quiet():
    import pybullet as pb
import pybullet_data  # noqa: E402

#: Control period of every closed loop in this project (s): PyBullet's default step, 240 Hz.
DT = 1.0 / 240.0
GRAVITY = -9.81


@contextlib.contextmanager
def client() -> Iterator[int]:
    """A fresh PyBullet DIRECT client with gravity and the 240 Hz step."""
    cid = pb.connect(pb.DIRECT)
    try:
        pb.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=cid)
        pb.setGravity(0, 0, GRAVITY, physicsClientId=cid)
        pb.setPhysicsEngineParameter(fixedTimeStep=DT, physicsClientId=cid)
        yield cid
    finally:
        pb.disconnect(cid)


#: Inertia tensors as written in the file (not PyBullet's guess), and no visual meshes: nothing here
#: renders, and Laikago's meshes alone took 190 MB per client (14 MB without) and 80 % of a load.
LOAD_FLAGS = pb.URDF_USE_INERTIA_FROM_FILE | pb.URDF_IGNORE_VISUAL_SHAPES


#: What a link without <inertial> weighs here. URDF makes it massless (a tool or sensor frame);
#: PyBullet gives it 1 kg and a unit inertia, a phantom load at the tip of many ROS arms. Bullet's
#: multibody needs a mass above 0 on a child link, so it gets this, and inertia to match.
MASSLESS_KG, MASSLESS_INERTIA = 1e-6, 1e-12


def load(cid: int, urdf: str, fixed_base: bool = True) -> int:
    """Load `urdf` as its own body (`LOAD_FLAGS`): its dynamics exactly as with its visual shapes,
    and every link without <inertial> at `MASSLESS_KG` (`as_loaded`)."""
    with quiet():
        return pb.loadURDF(as_loaded(urdf), useFixedBase=fixed_base, flags=LOAD_FLAGS, physicsClientId=cid)


def massless_links(urdf: str) -> frozenset[str]:
    """The names of the links of `urdf` that have no <inertial> element."""
    root = _root(urdf)
    return frozenset() if root is None else frozenset(
        link.get("name") for link in root.iter("link") if link.find("inertial") is None)


def as_loaded(urdf: str) -> str:
    """The file PyBullet loads for `urdf`: the file itself, or, when some link has no <inertial>, a
    copy (in this process's temporary folder, removed at exit) where each such link has an
    explicit `MASSLESS_KG` inertial and relative mesh paths point at the original's folder. A
    rewritten file, not `changeDynamics`, since `calculateMassMatrix` and
    `calculateInverseDynamics` ignore the latter (bullet3 issue 4809)."""
    try:
        return _as_loaded(urdf, os.stat(urdf).st_mtime_ns)
    except OSError:                 # a name on PyBullet's search path: pybullet_data's robots have inertials
        return urdf


def _root(urdf: str):
    import xml.etree.ElementTree as ET
    try:
        return ET.parse(urdf).getroot()
    except (ET.ParseError, OSError):
        return None                 # not ours to judge here: PyBullet says whether it loads


@functools.lru_cache(maxsize=256)
def _as_loaded(urdf: str, mtime_ns: int) -> str:
    import tempfile
    import xml.etree.ElementTree as ET
    root = _root(urdf)
    if root is None or not (massless := massless_links(urdf)):
        return urdf
    for link in root.iter("link"):
        if link.get("name") in massless:
            el = ET.SubElement(link, "inertial")
            ET.SubElement(el, "mass", value=repr(MASSLESS_KG))
            ET.SubElement(el, "inertia", ixx=repr(MASSLESS_INERTIA), iyy=repr(MASSLESS_INERTIA),
                          izz=repr(MASSLESS_INERTIA), ixy="0", ixz="0", iyz="0")
    folder = os.path.dirname(os.path.abspath(urdf))
    for mesh in root.iter("mesh"):
        name = mesh.get("filename", "")
        if name and "://" not in name and not os.path.isabs(name):
            mesh.set("filename", os.path.join(folder, name))
    fd, path = tempfile.mkstemp(suffix=".urdf", prefix="massless-", dir=_scratch())
    with os.fdopen(fd, "wb") as f:
        f.write(ET.tostring(root))
    return path


@functools.lru_cache(maxsize=1)
def _scratch() -> str:
    import atexit
    import shutil
    import tempfile
    folder = tempfile.mkdtemp(prefix="lfpid-")
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    return folder


def release_motors(cid: int, body: int, joints: list[int], friction: list[float] | None = None) -> None:
    """Replace PyBullet's default velocity motors (which would hold every joint) by joint friction.

    PyBullet ignores a URDF's <dynamics friction> in multibodies (measured: a spinning joint decays
    the same with friction 0 and 0.5 N m). Coulomb friction is emulated the standard way, by a
    velocity motor with target 0 whose force is capped at the friction torque; with friction 0 the
    motor is off and TORQUE_CONTROL applies pure torques.
    """
    forces = [0.0] * len(joints) if friction is None else [float(f) for f in friction]
    pb.setJointMotorControlArray(body, joints, pb.VELOCITY_CONTROL, targetVelocities=[0.0] * len(joints),
                                 forces=forces, physicsClientId=cid)
