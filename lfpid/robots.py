"""Robot platforms: joint discovery, limits, effort limits and the paper's 10-D physical features.

A `Robot` is everything later stages need to know about one URDF, read from the model itself
by PyBullet: the movable joints (revolute and prismatic), their limits and effort limits, the
effective joint inertia at a nominal pose (used to normalise the controller gains, see
`lfpid.controller`), and the feature vector f of Sec 3.2.1.
"""
from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field

import numpy as np
import pybullet_data

from . import bullet, seeds
from .bullet import pb
from .errors import LfpidError
from .linearised import PlantDamping, plant_damping, stable_damping
from .rate import PAPER, Rate
from .references import peak_motion
from .urdf import check, read

#: The paper's three base platforms, by name, as paths inside pybullet_data.
BASE_ROBOTS: dict[str, str] = {
    "franka": "franka_panda/panda.urdf",
    "kuka": "kuka_iiwa/model.urdf",
    "laikago": "laikago/laikago_toes_zup.urdf",
}

#: Names of the 10 components of the feature vector f = [n_dof, m_total, I, L, r_com, mu].
FEATURE_NAMES: tuple[str, ...] = (
    "n_dof",        # number of movable (revolute + prismatic) joints
    "m_total",      # kg, total mass of all links including the base
    "I_xx",         # kg m^2, sum over links of the principal inertia about the link's local x axis
    "I_yy",         # kg m^2, same about y
    "I_zz",         # kg m^2, same about z
    "L_chain",      # m, sum of the joint-origin offsets along the kinematic tree (total link length)
    "L_reach",      # m, largest distance of a link frame from the base at the nominal pose
    "r_com",        # m, distance of the whole robot's centre of mass from the base at the nominal pose
    "mu_friction",  # N m (or N), mean joint friction from the URDF <dynamics friction>
    "mu_damping",   # N m s/rad (or N s/m), mean joint damping from the URDF <dynamics damping>
)

_MOVABLE = {pb.JOINT_REVOLUTE: "revolute", pb.JOINT_PRISMATIC: "prismatic"}
#: Half-range (rad) used for joints the URDF leaves unlimited (lower > upper, or continuous).
UNLIMITED_HALF_RANGE = math.pi


@dataclass(frozen=True)
class Joint:
    """One movable joint. Angles in rad, prismatic positions in m, efforts in N m or N."""

    index: int            #: PyBullet joint index
    name: str
    type: str             #: "revolute" or "prismatic"
    lower: float          #: -inf when the URDF gives no limit
    upper: float          #: +inf when the URDF gives no limit
    effort: float         #: torque/force limit used for saturation
    effort_from_urdf: bool  #: False when the URDF gave 0 or none and the fallback was used
    damping: float        #: joint damping as simulated (see `Robot` on the stability cap)
    damping_urdf: float   #: joint damping as written in the URDF
    friction: float       #: joint (Coulomb) friction from the URDF, applied as in `bullet.release_motors`
    link: str             #: child link name
    velocity: float = math.inf  #: the URDF's velocity limit (rad/s or m/s), inf when it gives 0 or none

    @property
    def limited(self) -> bool:
        return math.isfinite(self.lower) and math.isfinite(self.upper)

    @property
    def locked(self) -> bool:
        """Limits of one value: PyBullet holds the joint there, whatever its torque."""
        return self.lower == self.upper

    @property
    def revolute(self) -> bool:
        return self.type == "revolute"

    def span(self) -> tuple[float, float]:
        """The range references may use: the URDF limits, or +-pi for an unlimited joint."""
        if self.limited:
            return self.lower, self.upper
        return -UNLIMITED_HALF_RANGE, UNLIMITED_HALF_RANGE


@dataclass(frozen=True)
class Robot:
    """A robot model as read from its URDF (fixed base)."""

    name: str
    urdf: str
    joints: tuple[Joint, ...]
    nominal: np.ndarray = field(repr=False)     #: (n,) nominal pose q_nom
    inertia: np.ndarray = field(repr=False)     #: (n,) effective inertia at q_nom (`effective_inertia`), kg m^2 or kg
    features: dict[str, float] = field(repr=False)
    ee_link: int = -1                            #: hand/flange link index (pushes act here), see `end_effector`
    payload_link: int = -1                       #: link a payload goes on (-1: the base)
    plant: PlantDamping | None = field(default=None, repr=False)   #: the explicit damping's figure (`plant_damping`)
    rate: Rate = PAPER                           #: the loop's rate and physics sub-steps, the damping capped for them

    @property
    def n_dof(self) -> int:
        return len(self.joints)

    @property
    def param_dim(self) -> int:
        from .controller import param_dim  # numba: `lfpid info` reads a robot without the controller's JIT
        return param_dim(self.n_dof)

    @property
    def joint_indices(self) -> list[int]:
        return [j.index for j in self.joints]

    @property
    def effort(self) -> np.ndarray:
        return np.array([j.effort for j in self.joints])

    @property
    def damping(self) -> np.ndarray:
        return np.array([j.damping for j in self.joints])

    @property
    def friction(self) -> np.ndarray:
        return np.array([j.friction for j in self.joints])

    @property
    def revolute(self) -> np.ndarray:
        return np.array([j.revolute for j in self.joints])

    def feature_vector(self) -> np.ndarray:
        """f in the order of `FEATURE_NAMES`, shape (10,)."""
        return np.array([self.features[k] for k in FEATURE_NAMES])

    def load(self, cid: int) -> int:
        """Load this robot as its own body into client `cid`, ready for torque control; the client
        then steps at the robot's physics step (`Rate.physics_dt`)."""
        body = bullet.load(cid, self.urdf, fixed_base=True)
        pb.setPhysicsEngineParameter(fixedTimeStep=self.rate.physics_dt, physicsClientId=cid)
        for j in self.joints:
            if j.damping != j.damping_urdf:
                pb.changeDynamics(body, j.index, jointDamping=j.damping, physicsClientId=cid)
        bullet.release_motors(cid, body, self.joint_indices, friction=self.friction.tolist())
        return body

    def info(self) -> dict:
        """The JSON-ready description printed by `lfpid info`."""
        return {
            "name": self.name,
            "urdf": self.urdf,
            "n_dof": self.n_dof,
            "rate": self.rate.text(),
            "joints": [
                {"name": j.name, "type": j.type,
                 "lower": j.lower if j.limited else None, "upper": j.upper if j.limited else None, "locked": j.locked,
                 "effort": j.effort, "effort_from_urdf": j.effort_from_urdf,
                 "velocity": j.velocity if math.isfinite(j.velocity) else None,
                 "damping": j.damping, "damping_urdf": j.damping_urdf, "friction": j.friction}
                for j in self.joints
            ],
            "plant": None if self.plant is None else self.plant.as_dict(),

            "features": dict(self.features),
            "param_dim": self.param_dim,
        }


def resolve_urdf(spec: str) -> tuple[str, str]:
    """(name, absolute URDF path) for a base-robot name, a path, or a path inside pybullet_data."""
    if spec in BASE_ROBOTS:
        return spec, os.path.join(pybullet_data.getDataPath(), BASE_ROBOTS[spec])
    for candidate in (spec, os.path.join(pybullet_data.getDataPath(), spec)):
        if os.path.isfile(candidate):
            return os.path.splitext(os.path.basename(candidate))[0], os.path.abspath(candidate)
    raise LfpidError(f"unknown robot '{spec}': give one of {', '.join(BASE_ROBOTS)} or a URDF file path")


def _nominal(lo: float, hi: float) -> float:
    """Zero if it lies well inside the limits, else the point 10 % of the range inside the nearest limit."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return 0.0
    margin = 0.1 * (hi - lo)
    return float(np.clip(0.0, lo + margin, hi - margin))


#: The effort fallback (`effort_fallback`): this many times the largest torque the task asks of a
#: joint, and at least EFFORT_FLOOR N m, as an actuator would be sized.
EFFORT_MARGIN, EFFORT_FLOOR = 2.0, 1.0


def effort_fallback(cid: int, body: int, joints: list[int], spans: list[tuple[float, float]],
                    rng: np.random.Generator, samples: int = 32, friction=None, damping=None) -> np.ndarray:
    """The effort limit (n,) of a joint whose URDF gives 0 or none, N m (N if prismatic):
    EFFORT_MARGIN times the largest torque the task asks of it, at least EFFORT_FLOOR, as an
    actuator would be sized.

    The torque is the inverse dynamics over `samples` random poses, each with every joint at the
    fastest reference of Sec 3.4 (amplitude 0.8 rad at 0.5 Hz: velocity and acceleration at
    their peaks, signs drawn), plus the joint's viscous damping at that speed and its friction
    (`friction`, `damping`: (n,), zero if None). Gravity alone would leave a light joint unable
    to hold against the reaction of its heavy neighbours accelerating."""
    speed, accel = peak_motion()
    n = len(joints)
    friction = np.zeros(n) if friction is None else np.asarray(friction, float)
    damping = np.zeros(n) if damping is None else np.asarray(damping, float)
    worst = np.zeros(n)
    for _ in range(samples):
        q = [float(rng.uniform(lo, hi)) for lo, hi in spans]
        qd, qdd = speed * rng.choice((-1.0, 1.0), n), accel * rng.choice((-1.0, 1.0), n)
        tau = pb.calculateInverseDynamics(body, q, qd.tolist(), qdd.tolist(), physicsClientId=cid)
        worst = np.maximum(worst, np.abs(tau) + damping * speed + friction)
    return np.maximum(EFFORT_FLOOR, EFFORT_MARGIN * worst)


#: The most a joint's effective inertia may exceed its apparent inertia (see `effective_inertia`):
#: above every joint of the three platforms and their variants (at most 8.7, on Franka's elbow).
COUPLING_CAP = 10.0


#: The effective inertia (kg m^2 or kg) of a joint that moves no inertia at all, whose loop would
#: be normalised by 0: a point-mass link (zero inertia tensor, a quirk of real URDFs) on its own
#: joint's axis makes M singular. Such a robot fails the mass-matrix check (`synthesis.PD_EPS`,
#: 1e-6, far above this); the floor only lets `load_robot` read it, so that the check can say so.
SINGULAR_FLOOR = 1e-9


def effective_inertia(mass_matrix: np.ndarray) -> np.ndarray:
    """The inertia (n,) each joint's loop is normalised by: M_ii, the inertia with the other joints
    locked, capped at `COUPLING_CAP` times the apparent inertia 1 / (M^-1)_ii, the inertia with
    the others free. On a chain of light links the two part by up to 100x, and a loop tuned on
    M_ii is then that much too stiff for the motion the coupled joints allow: it diverges at 240 Hz
    whatever a uniform back-off does. kg m^2 (kg on a prismatic joint). A singular M (a joint that
    moves nothing, or that others can follow at no cost) has no inverse: its apparent inertia is
    then the Schur complement, 0 for such a joint, and the result at least `SINGULAR_FLOOR`."""
    m = np.asarray(mass_matrix, float)
    try:
        inertia = np.minimum(np.diag(m), COUPLING_CAP / np.diag(np.linalg.inv(m)))
    except np.linalg.LinAlgError:
        inertia = None
    if inertia is None or not np.all(inertia > SINGULAR_FLOOR):      # singular, or but for round-off
        inertia = np.maximum(np.minimum(np.diag(m), COUPLING_CAP * _apparent_inertia(m)), SINGULAR_FLOOR)
    return inertia


def _apparent_inertia(m: np.ndarray) -> np.ndarray:
    """1 / (M^-1)_ii where M may be singular: the Schur complement M_ii - b^T A^+ b of joint i,
    A and b the other joints' block and coupling (A^+ its pseudo-inverse), the least inertia joint
    i shows when the others are free; (n,), at least 0."""
    n = len(m)
    out = np.diag(m).copy()
    for i in range(n):
        rest = [k for k in range(n) if k != i]
        if rest:
            b = m[rest, i]
            out[i] -= b @ np.linalg.pinv(m[np.ix_(rest, rest)], hermitian=True) @ b
    return np.maximum(out, 0.0)


#: Link-name keys of a hand or flange (a finger never is one).
HAND_NAMES = ("hand", "flange", "ee", "end_effector", "tool")


def end_effector(names: list[str], parents: list[int]) -> tuple[int, int]:
    """(ee_link, payload_link) from the links' names and parent indices (-1: the base).

    The end effector is the first link named like a hand or flange (a word of its name starting
    with one of `HAND_NAMES`, in that order; never a finger),
    else the deepest link that is no finger: external pushes act there. A payload goes on the
    end effector of an arm, i.e. when it is named or the links form one chain; a branched robot
    without a hand (a quadruped) carries it on its trunk, the base (-1).
    """
    if not names:
        return -1, -1
    for key in HAND_NAMES:
        for i, nm in enumerate(names):
            low = nm.lower()
            # a word of the name starts with the key: "panda_hand", "tool0", "ee_link", not "knee"
            words = re.split(r"[^a-z0-9]+", low)
            if (key in low if "_" in key else any(w.startswith(key) for w in words)) and "finger" not in low:
                return i, i
    depth = []
    for i in range(len(names)):
        d, parent = 0, parents[i]
        while parent >= 0:
            d, parent = d + 1, parents[parent]
        depth.append(-1 if "finger" in names[i].lower() else d)
    ee = int(np.argmax(depth))
    chain = all(parents.count(k) <= 1 for k in range(-1, len(names)))
    return ee, ee if chain else -1


def load_robot(spec: str, rate: Rate = PAPER) -> Robot:
    """Read a robot from a base-robot name or URDF path.

    Parameters
    ----------
    spec
        "franka", "kuka", "laikago", a URDF path, or a path inside pybullet_data.
    rate
        The loop's rate and physics sub-steps: the joint damping is capped for its physics step
        (`stable_damping`), and `Robot.plant` is figured at it.

    Returns
    -------
    Robot
        Its movable joints, limits, efforts, nominal pose, effective inertias and features.

    Raises
    ------
    LfpidError
        An unknown name, a file that is no URDF, a URDF without movable joints, one that
        `urdf.check` refuses (naming the link or joint), or a joint that moves no inertia.

    Examples
    --------
    >>> franka = load_robot("franka")
    >>> franka.n_dof, franka.param_dim, franka.joints[7].type
    (9, 2970, 'prismatic')
    """
    name, path = resolve_urdf(spec)
    check(read(path), path)
    rng = seeds.effort_fallback()
    with bullet.client() as cid:
        try:
            body = bullet.load(cid, path, fixed_base=True)
        except pb.error:
            raise LfpidError(f"{path}: PyBullet cannot load this URDF") from None
        infos = [pb.getJointInfo(body, j, physicsClientId=cid) for j in range(pb.getNumJoints(body, physicsClientId=cid))]
        movable = [i for i in infos if i[2] in _MOVABLE]
        if not movable:
            raise LfpidError(f"{path}: the URDF has no movable (revolute or prismatic) joints")
        idx = [i[0] for i in movable]
        spans, raw = [], []
        for i in movable:
            lo, hi = float(i[8]), float(i[9])
            # none (lower > upper), or infinite: unlimited; lower = upper locks it (PyBullet holds it there)
            if not lo <= hi or not (math.isfinite(lo) and math.isfinite(hi)):
                lo, hi = -math.inf, math.inf
            raw.append((lo, hi))
            spans.append((lo, hi) if math.isfinite(lo) else (-UNLIMITED_HALF_RANGE, UNLIMITED_HALF_RANGE))
        nominal = np.array([_nominal(lo, hi) for lo, hi in raw])
        inertia = effective_inertia(np.array(pb.calculateMassMatrix(body, nominal.tolist(), physicsClientId=cid)))
        if (still := np.flatnonzero(inertia <= SINGULAR_FLOOR)).size:
            raise LfpidError(f"{path}: joint {movable[still[0]][1].decode()!r} moves no inertia at the nominal pose "
                             "(the mass matrix is singular): the links it carries need mass off its axis or "
                             "inertia about it")
        fallback = effort_fallback(cid, body, idx, spans, rng, friction=[float(i[7]) for i in movable],
                                   damping=[float(i[6]) for i in movable])
        joints = []
        for k, i in enumerate(movable):
            effort = float(i[10])
            damping = float(i[6])
            joints.append(Joint(
                index=i[0], name=i[1].decode(), type=_MOVABLE[i[2]], lower=raw[k][0], upper=raw[k][1],
                effort=effort if effort > 0 else float(fallback[k]), effort_from_urdf=effort > 0,
                damping=float(stable_damping(damping, inertia[k], rate)), damping_urdf=damping, friction=float(i[7]),
                link=i[12].decode(), velocity=float(i[11]) if i[11] > 0 else math.inf))
        ee, payload = end_effector([i[12].decode() for i in infos], [i[16] for i in infos])
        features = _features(cid, path, body, idx, nominal, joints, infos)
        plant = plant_damping(pb.calculateMassMatrix(body, nominal.tolist(), physicsClientId=cid),
                              [j.damping for j in joints], [j.name for j in joints], rate)
    return Robot(name=name, urdf=path, joints=tuple(joints), nominal=nominal, inertia=inertia,
                 features=features, ee_link=ee, payload_link=payload, plant=plant, rate=rate)


def _features(cid: int, path: str, body: int, idx: list[int], nominal: np.ndarray,
              joints: list[Joint], infos: list) -> dict[str, float]:
    """The 10-D feature vector of Sec 3.2.1 (see `FEATURE_NAMES` for each component's definition)."""
    # With a fixed base PyBullet reports the base mass as 0: read it from a free-floating copy.
    free = bullet.load(cid, path, fixed_base=False)
    links = range(-1, pb.getNumJoints(free, physicsClientId=cid))
    dyn = [pb.getDynamicsInfo(free, li, physicsClientId=cid) for li in links]
    masses = np.array([d[0] for d in dyn])
    inertias = np.array([d[2] for d in dyn])
    pb.removeBody(free, physicsClientId=cid)
    for j, q in zip(idx, nominal):
        pb.resetJointState(body, j, float(q), physicsClientId=cid)
    base_pos = np.array(pb.getBasePositionAndOrientation(body, physicsClientId=cid)[0])
    frames, coms = [], [base_pos]
    for li in range(len(infos)):
        st = pb.getLinkState(body, li, computeForwardKinematics=True, physicsClientId=cid)
        coms.append(np.array(st[0]))
        frames.append(np.array(st[4]))
    com = (masses[:, None] * np.array(coms)).sum(0) / max(masses.sum(), 1e-12)
    chain = sum(float(np.linalg.norm(i[14])) for i in infos)
    reach = max((float(np.linalg.norm(f - base_pos)) for f in frames), default=0.0)
    return {
        "n_dof": float(len(joints)),
        "m_total": float(masses.sum()),
        "I_xx": float(inertias[:, 0].sum()),
        "I_yy": float(inertias[:, 1].sum()),
        "I_zz": float(inertias[:, 2].sum()),
        "L_chain": chain,
        "L_reach": reach,
        "r_com": float(np.linalg.norm(com - base_pos)),
        "mu_friction": float(np.mean([j.friction for j in joints])),
        "mu_damping": float(np.mean([j.damping_urdf for j in joints])),
    }
