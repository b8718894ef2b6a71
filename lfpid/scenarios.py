"""Disturbance scenarios of Sec 4.4.2, each drawn afresh per episode from the episode's random stream.

A `Scenario` draws an `EpisodeDisturbance` (a `lfpid.simulation.Disturbance`, the hook of the
closed loop) from a Generator:

- none;
- random force: every `FORCE_EVERY` = 50 control periods a push of 50-150 N, in a direction
  uniform on the sphere, at the centre of mass of the end-effector link (`Robot.ee_link`:
  Franka's hand, KUKA's last link; on Laikago, whose base is fixed, the deepest link, a toe),
  lasting one control period;
- payload: 0.5-2.0 kg added as a point mass at the centre of mass of `Robot.payload_link`, the
  end effector of an arm; on a branched robot without a hand (the quadruped) the trunk, the base
  link. With Laikago's base fixed, a
  trunk payload loads no joint, and PyBullet frees a fixed base that is given mass, so the payload
  is then recorded but not applied: the scenario measures nothing there, and the book says so;
- parameter uncertainty: every link's mass and inertia scaled by its own factor in [0.8, 1.2], and
  every joint's friction and damping by one in [0.5, 1.5]; a joint whose URDF gives no friction
  (or damping) gets one drawn from the variants' range instead (`ABSENT_FRICTION`,
  `ABSENT_DAMPING`, as `synthesis.RANGES`), since a factor on 0 would change nothing. Damping stays
  under the stability cap (`linearised.stable_damping`). Only the simulated body changes: the
  controller keeps the nominal model (its gain units come from the `Robot`, never from the body);
- mixed: payload and parameter uncertainty together.

A disturbance changes the simulated body in `setup` and puts it back in `restore`, which the caller
runs after the episode (the RL environment at its next reset), so nothing accumulates across
episodes on a body that is kept loaded.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import bullet
from .bullet import pb
from .errors import LfpidError
from .linearised import stable_damping
from .robots import Robot

SCENARIOS = ("none", "random_force", "payload", "param_uncertainty", "mixed")
FORCE_RANGE, FORCE_EVERY = (50.0, 150.0), 50
PAYLOAD_RANGE = (0.5, 2.0)
MASS_INERTIA_SPREAD, FRICTION_SPREAD = 0.2, 0.5
#: Joint friction (N m) and damping (N m s/rad) drawn for a joint whose URDF gives none: the
#: variants' ranges of Algorithm 1.
ABSENT_FRICTION, ABSENT_DAMPING = (0.05, 0.15), (0.05, 0.2)


@dataclass
class EpisodeDisturbance:
    """One episode's disturbance: a payload (kg), parameter-uncertainty factors drawn at setup from
    `uncertainty_seed` (one per link, base first, and joint friction and damping), and pushes
    `forces[k]` (N, world frame) on `force_link` every `FORCE_EVERY` steps. Links are PyBullet link
    indices (-1: the base). `setup` changes the body, `restore` puts it back."""

    scenario: str
    payload: float = 0.0
    uncertainty_seed: int | None = None
    force_link: int = -1
    forces: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    payload_at: int | None = None                          #: link the payload went on (set up)
    mass_scale: np.ndarray | None = None                   #: (links + 1,) as set up
    inertia_scale: np.ndarray | None = None
    friction_scale: np.ndarray | None = None               #: (n,)
    friction: np.ndarray | None = None                     #: (n,) joint friction as simulated, N m
    damping: np.ndarray | None = None                      #: (n,) joint damping as simulated, N m s/rad
    _saved: dict = field(default_factory=dict, repr=False)
    _robot: Robot | None = field(default=None, repr=False)

    def setup(self, cid: int, body: int, robot: Robot) -> None:
        self.restore(cid, body)
        links = list(range(-1, pb.getNumJoints(body, physicsClientId=cid)))
        self._saved = {k: pb.getDynamicsInfo(body, k, physicsClientId=cid) for k in links}
        mass = {k: v[0] for k, v in self._saved.items()}
        inertia = {k: np.asarray(v[2], float) for k, v in self._saved.items()}
        if self.uncertainty_seed is not None:
            rng = np.random.default_rng(self.uncertainty_seed)
            s = MASS_INERTIA_SPREAD
            self.mass_scale = rng.uniform(1 - s, 1 + s, len(links))
            self.inertia_scale = rng.uniform(1 - s, 1 + s, len(links))
            n, f = robot.n_dof, FRICTION_SPREAD
            self.friction_scale = rng.uniform(1 - f, 1 + f, n)
            absent_f, damping_scale, absent_d = rng.uniform(*ABSENT_FRICTION, n), rng.uniform(1 - f, 1 + f, n), \
                rng.uniform(*ABSENT_DAMPING, n)
            self.friction = np.where(robot.friction > 0, robot.friction * self.friction_scale, absent_f)
            self.damping = stable_damping(np.where(robot.damping > 0, robot.damping * damping_scale, absent_d),
                                          robot.inertia, robot.rate)
            for j, k in enumerate(links):
                mass[k] *= self.mass_scale[j]
                inertia[k] = inertia[k] * self.inertia_scale[j]
        if self.payload:
            self.payload_at = robot.payload_link
            mass[self.payload_at] += self.payload
        changed = [k for k in links if mass[k] != self._saved[k][0] or not np.array_equal(inertia[k], self._saved[k][2])]
        # A fixed base has mass 0 in PyBullet, and giving it any mass frees it (measured: Laikago's
        # trunk then moves and stays moved). A payload on a fixed trunk loads no joint: leave it out.
        self._saved = {k: self._saved[k] for k in changed if self._saved[k][0] > 0}
        for k in self._saved:
            pb.changeDynamics(body, k, mass=float(mass[k]), localInertiaDiagonal=inertia[k].tolist(),
                              physicsClientId=cid)
        if self.friction is not None:
            self._robot = robot
            self._joint_dynamics(cid, body, self.friction, self.damping)

    def apply(self, cid: int, body: int, step: int) -> None:
        if len(self.forces) and step % FORCE_EVERY == 0:
            f = self.forces[(step // FORCE_EVERY) % len(self.forces)]
            pos = pb.getLinkState(body, self.force_link, physicsClientId=cid)[0]
            pb.applyExternalForce(body, self.force_link, f.tolist(), pos, pb.WORLD_FRAME, physicsClientId=cid)

    def restore(self, cid: int, body: int) -> None:
        """Put the body's masses, inertias and friction back as they were before `setup`."""
        for k, info in self._saved.items():
            pb.changeDynamics(body, k, mass=info[0], localInertiaDiagonal=list(info[2]), physicsClientId=cid)
        if self._robot is not None:
            self._joint_dynamics(cid, body, self._robot.friction, self._robot.damping)
        self._saved, self._robot = {}, None

    def _joint_dynamics(self, cid: int, body: int, friction: np.ndarray, damping: np.ndarray) -> None:
        """Simulate the joints with `friction` (the capped zero-speed motor) and `damping`."""
        joints = self._robot.joint_indices
        bullet.release_motors(cid, body, joints, friction=friction.tolist())
        for j, b in zip(joints, damping):
            pb.changeDynamics(body, j, jointDamping=float(b), physicsClientId=cid)


def describe() -> dict[str, str]:
    """What each scenario of `SCENARIOS` does, in words built from the module's constants."""
    return {
        "none": "nominal robot",
        "random_force": f"every {FORCE_EVERY} steps a {FORCE_RANGE[0]:.0f}-{FORCE_RANGE[1]:.0f} N push for one control "
                        "period, random direction, at the end-effector link's centre of mass",
        "payload": f"{PAYLOAD_RANGE[0]}-{PAYLOAD_RANGE[1]} kg point mass on the hand (quadruped: the trunk)",
        "param_uncertainty": f"each link's mass and inertia x U(1 +- {MASS_INERTIA_SPREAD}), each joint's friction and "
                             f"damping x U(1 +- {FRICTION_SPREAD}) (absent in the URDF: U{ABSENT_FRICTION} N m and "
                             f"U{ABSENT_DAMPING} N m s/rad), simulated robot only",
        "mixed": "payload and parameter uncertainty",
    }


@dataclass(frozen=True)
class Scenario:
    """A named scenario of `SCENARIOS`; `draw` makes one episode's disturbance from `rng`."""

    name: str

    def __post_init__(self):
        if self.name not in SCENARIOS:
            raise LfpidError(f"unknown scenario {self.name!r}: expected one of {', '.join(SCENARIOS)}")

    def draw(self, robot: Robot, rng: np.random.Generator, steps: int = 10_000) -> EpisodeDisturbance | None:
        """The disturbance of one episode of `steps` control periods (None for "none")."""
        if self.name == "none":
            return None
        d = EpisodeDisturbance(self.name)
        if self.name == "random_force":
            k = max(1, -(-steps // FORCE_EVERY))
            v = rng.normal(size=(k, 3))
            d.forces = v / np.linalg.norm(v, axis=1, keepdims=True) * rng.uniform(*FORCE_RANGE, size=(k, 1))
            d.force_link = robot.ee_link
        if self.name in ("payload", "mixed"):
            d.payload = float(rng.uniform(*PAYLOAD_RANGE))
        if self.name in ("param_uncertainty", "mixed"):
            d.uncertainty_seed = int(rng.integers(2 ** 63))
        return d
