"""PyBullet plumbing: one DIRECT client per caller, always passed explicitly, closed after use."""
from __future__ import annotations

import contextlib
import ctypes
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

from .rate import DT  # noqa: E402  (the period the client steps at: `setTimeStep(DT)`)
from .urdf import loadable  # noqa: E402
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


def load(cid: int, urdf: str, fixed_base: bool = True) -> int:
    """Load `urdf` as its own body (`LOAD_FLAGS`): its dynamics exactly as with its visual shapes,
    from the file `urdf.loadable` gives (massless links massless, `package://` meshes resolved)."""
    path = loadable(urdf)                   # before `quiet`, which would swallow its warning
    with quiet():
        return pb.loadURDF(path, useFixedBase=fixed_base, flags=LOAD_FLAGS, physicsClientId=cid)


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
