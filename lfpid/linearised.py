"""The loop linearised about a hold, for the acceptance test (`lfpid.acceptance`): the simulated loop
in discrete time at the rate it runs at, with samples of actuation delay.

The plant is the robot about a pose q0 at rest, as PyBullet steps it: semi-implicit Euler, joint
damping applied explicitly with the speed of the step before, gravity linearised,

    v+ = v + h M^-1 (tau - (D + c M) v - G q),      q+ = q + h v+,

at the physics step h, `Rate.substeps` of them per control period with the torque held,

with M the full mass matrix at q0 (the joints coupled), D the simulated (capped) joint damping, c M
the damping Bullet's multibody puts on every link's speed (`LINK_DAMPING`), and G = dg/dq the
gravity torque's gradient (central differences of inverse dynamics). Coulomb friction is left out:
it only dissipates. The controller is `lfpid.controller`'s PID on the regulation error
(e = -q, de = -v, the derivative low-passed by `alpha`, the integral by forward Euler), with the
gains it holds at a zero error state. With `delay` samples the torque applied is the one computed
that many periods before.

From that loop come the figures an engineer checks before deploying (`LoopFigures`): the spectral
radius of the closed loop, the damping ratio of its least damped dominant pole, and python-control's
disk margins at the plant input, loop at a time (each joint's loop broken with the others closed)
and multiloop (every joint's loop perturbed at once, independently).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .rate import DT, PAPER, Rate

#: A closed-loop pole is dominant when its mode's time constant exceeds two samples of the paper's
#: 240 Hz (|z| > e^-1/2 there, e^(-dt / DOMINANT_SECONDS) at any rate): a faster one is gone before
#: it can ring. Written in seconds, so that one continuous loop is judged alike at every rate.
DOMINANT_SECONDS = 2.0 * DT
#: Points of the frequency grid of the disk margins, log-spaced up to the Nyquist frequency.
FREQUENCIES = 400
#: Lowest frequency of that grid, as a share of the Nyquist frequency.
LOWEST_FREQUENCY = 1e-5
#: Bullet's multibody damps every link's linear and angular speed at this rate (1/s, its default
#: linearDamping and angularDamping, which lfpid leaves): in joint space c M. Measured here: with it
#: the model follows PyBullet's loop to 3e-6 of the motion over 120 steps, without it to 2e-3.
LINK_DAMPING = 0.04
#: Two joints are coupled when M_ij exceeds this share of sqrt(M_ii M_jj), or G_ij this share of
#: the largest |G|: below it PyBullet's zeros and round-off.
COUPLED = 1e-9
#: Central-difference step of the gravity gradient (rad, or m on a prismatic joint).
GRADIENT_STEP = 1e-5


#: Share of the explicit-damping stability limit J/dt that simulated joint damping may use.
DAMPING_CAP = 0.9


def stable_damping(damping, inertia, rate: Rate = PAPER):
    """Joint damping (N m s/rad) as simulated: PyBullet applies it explicitly, and above J/h (h the
    physics step of `rate`) it flips the joint speed's sign every step, so the joint diverges
    whatever the controller does; it is capped at `DAMPING_CAP` J/h. Arrays or floats."""
    return np.minimum(damping, DAMPING_CAP * np.asarray(inertia) / rate.physics_dt)


class PlantDamping(NamedTuple):
    """The simulated plant's own damping at the nominal pose: PyBullet applies joint damping D
    explicitly, v+ = ((1 - c h) I - h M^-1 D) v at the physics step h, which is unstable, whatever
    the controller, once h times an eigenvalue of M^-1 D exceeds 2 - c h (c = `LINK_DAMPING`). The
    joint cap of `stable_damping` keeps each joint alone below it; coupled joints can still pass
    it. A finer physics step (`Rate.substeps`) cures it: `cure` says how many sub-steps."""

    eig: float          #: the largest eigenvalue of M^-1 D (1/s)
    joint: str          #: the joint that moves most in that mode
    rate: Rate          #: the loop's rate and physics sub-steps the figure is for

    @property
    def eig_dt(self) -> float:
        """The largest eigenvalue times the physics step."""
        return self.eig * self.rate.physics_dt

    @property
    def limit(self) -> float:
        """The stability limit 2 - c h of `eig_dt`."""
        return 2.0 - LINK_DAMPING * self.rate.physics_dt

    @property
    def stable(self) -> bool:
        return self.eig_dt < self.limit

    @property
    def cure(self) -> int:
        """The fewest physics steps per control period at which the plant is stable:
        eig h < 2 - c h with h = dt / k, that is k > (eig + c) dt / 2."""
        return math.floor((self.eig + LINK_DAMPING) * self.rate.dt / 2.0) + 1

    def text(self) -> str:
        """One line: the figure against its limit, and, when unstable, whose fault and what cures it."""
        head = (f"explicit joint damping: eig(M^-1 D) h = {self.eig_dt:.3g} at a physics step of "
                f"1/{self.rate.hz * self.rate.substeps:g} s (unstable above {self.limit:.3g})")
        if self.stable:
            return head
        return (f"{head}: the simulated plant itself diverges whatever the controller, joint {self.joint!r} "
                f"moving most; --substeps {self.cure} cures it, or lower its URDF <dynamics damping>")

    def as_dict(self) -> dict:
        """The JSON form `lfpid info` prints."""
        return {"eig_per_s": self.eig, "eig_dt": self.eig_dt, "limit": self.limit, "stable": self.stable,
                "joint": self.joint, "rate_hz": self.rate.hz, "substeps": self.rate.substeps, "cure_substeps": self.cure}

    @classmethod
    def from_dict(cls, d: dict) -> PlantDamping:
        """The inverse of `as_dict`."""
        return cls(float(d["eig_per_s"]), d["joint"], Rate(float(d["rate_hz"]), int(d["substeps"])))


def plant_damping(mass: np.ndarray, damping: np.ndarray, names: list[str], rate: Rate = PAPER) -> PlantDamping:
    """`PlantDamping` of a mass matrix (n, n) and the simulated joint damping (n,)."""
    lam, vec = np.linalg.eig(np.linalg.solve(np.asarray(mass, float), np.diag(np.asarray(damping, float))))
    k = int(np.argmax(lam.real))
    return PlantDamping(float(lam.real[k]), names[int(np.argmax(np.abs(vec[:, k])))], rate)


class LinearPlant(NamedTuple):
    """A robot linearised at rest about `pose`: M (n, n), joint damping D (n,) and gravity stiffness G (n, n)."""

    pose: np.ndarray
    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray


class LoopGains(NamedTuple):
    """Per-joint PID gains (n,) each: N m/rad, N m/(rad s), N m s/rad (N/m ... on a prismatic joint)."""

    kp: np.ndarray
    ki: np.ndarray
    kd: np.ndarray

    def scaled(self, c: float) -> LoopGains:
        """Every gain times c (the gain schedule at one of its ends)."""
        return LoopGains(c * self.kp, c * self.ki, c * self.kd)


class LoopFigures(NamedTuple):
    """What the linearised loop shows (`loop_figures`).

    spectral_radius: max |z| of the closed loop's poles (>= 1: unstable);
    damping, frequency_hz: the damping ratio and natural frequency of its least damped dominant
    pole (`DOMINANT_SECONDS`), 1 and 0 where none oscillates;
    gain_margin, phase_margin_deg: the multiloop disk margins (gain as a factor >= 1);
    joint_gain_margin, joint_phase_margin_deg: the loop-at-a-time disk margins (n,).
    The margins are 0 (gain 1) on an unstable loop."""

    spectral_radius: float
    damping: float
    frequency_hz: float
    gain_margin: float
    phase_margin_deg: float
    joint_gain_margin: np.ndarray
    joint_phase_margin_deg: np.ndarray

    @property
    def stable(self) -> bool:
        return self.spectral_radius < 1.0


def linearise(body: int, cid: int, pose: np.ndarray, damping: np.ndarray) -> LinearPlant:
    """The robot loaded as `body` in client `cid`, linearised about `pose` at rest: its mass matrix
    and gravity gradient from PyBullet (the body must be the robot's own, not one changed by
    `changeDynamics`, which these queries ignore), with the simulated joint `damping`."""
    from .bullet import pb  # PyBullet: the loop's algebra needs none
    pose = np.asarray(pose, float)
    n = len(pose)
    zeros = [0.0] * n

    def gravity(q: np.ndarray) -> np.ndarray:
        return np.array(pb.calculateInverseDynamics(body, q.tolist(), zeros, zeros, physicsClientId=cid))

    stiffness = np.empty((n, n))
    for k in range(n):
        step = np.zeros(n)
        step[k] = GRADIENT_STEP
        stiffness[:, k] = (gravity(pose + step) - gravity(pose - step)) / (2 * GRADIENT_STEP)
    mass = np.array(pb.calculateMassMatrix(body, pose.tolist(), physicsClientId=cid))
    return LinearPlant(pose, mass, np.asarray(damping, float), stiffness)


def plant_matrices(plant: LinearPlant, rate: Rate, delay: int) -> tuple[np.ndarray, ...]:
    """(A, B, C) of the discrete plant over one control period of `rate`, from the torque command
    to y = [q, v]: states q, v and the `delay` torques in flight. The period is `rate.substeps`
    physics steps with the torque held."""
    n = len(plant.pose)
    h = rate.physics_dt
    minv = np.linalg.inv(plant.mass)
    eye = np.eye(n)
    av = np.hstack([-h * minv @ plant.stiffness, (1 - h * LINK_DAMPING) * eye - h * minv * plant.damping])
    step = np.vstack([np.hstack([eye, np.zeros((n, n))]) + h * av, av])   # (2n, 2n): q, v over one physics step
    b_step = np.vstack([h * h * minv, h * minv])                         # (2n, n): the torque held over it
    core, b_core = np.eye(2 * n), np.zeros((2 * n, n))
    for _ in range(rate.substeps):
        core, b_core = step @ core, step @ b_core + b_step
    size = 2 * n + delay * n
    a = np.zeros((size, size))
    a[:2 * n, :2 * n] = core
    b = np.zeros((size, n))
    if delay:
        a[:2 * n, 2 * n:3 * n] = b_core             # the oldest torque in flight is applied
        for k in range(delay - 1):                 # each torque moves one place closer
            a[2 * n + k * n:3 * n + k * n, 3 * n + k * n:4 * n + k * n] = eye
        b[size - n:, :] = eye                       # the command enters at the back of the queue
    else:
        b[:2 * n] = b_core
    c = np.zeros((2 * n, size))
    c[:, :2 * n] = np.eye(2 * n)
    return a, b, c


def controller_matrices(gains: LoopGains, dt: float, alpha: float) -> tuple[np.ndarray, ...]:
    """(A, B, C, D) of the discrete PID from y = [q, v] to the torque command: states the integral
    of each joint with Ki != 0 (one with Ki = 0 would only add an unobservable pole at 1) and the
    filtered derivatives, as `controller._step` updates them (u = Kp e + Ki I + Kd d with e = -q,
    d = (1 - alpha) d_prev + alpha (-v), I+ = I + dt e)."""
    kp, ki, kd = (np.asarray(g, float) for g in gains)
    n = len(kp)
    sel = np.eye(n)[ki != 0]                        # (m, n): the joints that integrate
    m = len(sel)
    a = np.block([[np.eye(m), np.zeros((m, n))], [np.zeros((n, m)), (1 - alpha) * np.eye(n)]])
    b = np.block([[-dt * sel, np.zeros((m, n))], [np.zeros((n, n)), -alpha * np.eye(n)]])
    c = np.hstack([np.diag(ki) @ sel.T, np.diag(kd * (1 - alpha))])
    d = np.hstack([-np.diag(kp), -np.diag(kd * alpha)])
    return a, b, c, d


def closed_loop(plant: LinearPlant, gains: LoopGains, rate: Rate, alpha: float = 1.0, delay: int = 1) -> np.ndarray:
    """The closed loop's state matrix at `rate`: plant states, then the controller's."""
    ap, bp, cp = plant_matrices(plant, rate, delay)
    ak, bk, ck, dk = controller_matrices(gains, rate.dt, alpha)
    return np.block([[ap + bp @ dk @ cp, bp @ ck], [bk @ cp, ak]])


def least_damped(poles: np.ndarray, dt: float) -> tuple[float, float]:
    """(damping ratio, natural frequency in Hz) of the least damped dominant pole of a discrete
    loop (`DOMINANT_SECONDS`): s = ln(z) / dt, zeta = -Re(s) / |s|. (1, 0) where none oscillates."""
    dominant = poles[np.abs(poles) > math.exp(-dt / DOMINANT_SECONDS)]
    oscillating = dominant[np.abs(np.angle(dominant)) > 1e-9]
    if not oscillating.size:
        return 1.0, 0.0
    s = np.log(oscillating.astype(complex)) / dt
    zeta = -s.real / np.abs(s)
    k = int(np.argmin(zeta))
    return float(zeta[k]), float(np.abs(s[k]) / (2 * math.pi))


def loop_transfer(plant: LinearPlant, gains: LoopGains, rate: Rate, alpha: float = 1.0, delay: int = 1):
    """The loop broken at the plant input, L = -K P, as python-control's discrete state space
    (negative feedback: the closed loop is (I + L)^-1)."""
    import control  # python-control: only the margins need it

    dt = rate.dt
    ap, bp, cp = plant_matrices(plant, rate, delay)
    ak, bk, ck, dk = controller_matrices(gains, dt, alpha)
    p = control.ss(ap, bp, cp, np.zeros((cp.shape[0], bp.shape[1])), dt)
    k = control.ss(ak, bk, ck, dk, dt)
    return -(k * p)


def _margins(loop, omega: np.ndarray) -> tuple[float, float]:
    """python-control's balanced disk margins (gain factor, phase deg) of a stable loop over the
    frequencies `omega`. On a MIMO loop only those frequencies are handed on at which the
    structured singular value of S - I/2 could reach its largest value: mu lies between the
    spectral radius and the largest singular value, so a frequency whose singular value is below
    the largest spectral radius cannot hold the worst margin (each mu costs python-control a
    slycot call: 30 ms at 12 joints, 400 frequencies a loop)."""
    import control  # python-control: only the margins need it

    if not loop.issiso():
        mag, phase, _ = loop.frequency_response(omega)
        lf = np.moveaxis(mag * np.exp(1j * phase), -1, 0)                    # (F, n, n)
        eye = np.eye(lf.shape[1])
        m = np.linalg.inv(eye + lf) - eye / 2
        upper = np.linalg.svd(m, compute_uv=False)[:, 0]
        lower = np.abs(np.linalg.eigvals(m)).max(axis=1)
        omega = omega[upper >= lower.max()]
    _, gain_db, phase = control.disk_margins(loop, omega)
    return float(10 ** (gain_db / 20)), float(phase)


def coupled_groups(plant: LinearPlant) -> list[np.ndarray]:
    """The joints in groups that move one another (through M or G), each an index array: a
    legged robot's legs are independent loops, and a multiloop margin is the least of theirs
    (slycot's mu routine also stalls on such a block-diagonal matrix)."""
    n = len(plant.pose)
    scale = np.sqrt(np.outer(np.diag(plant.mass), np.diag(plant.mass)))
    stiff = np.abs(plant.stiffness)
    linked = (np.abs(plant.mass) > COUPLED * scale) | (stiff > COUPLED * max(stiff.max(), 1e-300))
    group, groups = -np.ones(n, int), []
    for start in range(n):
        if group[start] >= 0:
            continue
        members, todo = [], [start]
        group[start] = len(groups)
        while todo:
            i = todo.pop()
            members.append(i)
            for j in np.flatnonzero((linked[i] | linked[:, i]) & (group < 0)):
                group[j] = len(groups)
                todo.append(j)
        groups.append(np.array(sorted(members)))
    return groups


def _part(plant: LinearPlant, gains: LoopGains, idx: np.ndarray) -> tuple[LinearPlant, LoopGains]:
    sub = np.ix_(idx, idx)
    return (LinearPlant(plant.pose[idx], plant.mass[sub], plant.damping[idx], plant.stiffness[sub]),
            LoopGains(*(np.asarray(g, float)[idx] for g in gains)))


def loop_figures(plant: LinearPlant, gains: LoopGains, rate: Rate, alpha: float = 1.0, delay: int = 1) -> LoopFigures:
    """The figures of the linearised loop (`LoopFigures`): poles, damping and disk margins, the
    margins of each group of coupled joints (`coupled_groups`) on its own."""
    import control  # python-control: only the margins need it

    n = len(plant.pose)
    dt = rate.dt
    poles = np.linalg.eigvals(closed_loop(plant, gains, rate, alpha, delay))
    radius = float(np.max(np.abs(poles)))
    zeta, freq = least_damped(poles, dt)
    if radius >= 1.0:
        return LoopFigures(radius, zeta, freq, 1.0, 0.0, np.ones(n), np.zeros(n))
    omega = np.logspace(math.log10(LOWEST_FREQUENCY), 0.0, FREQUENCIES) * math.pi / dt * (1 - 1e-9)
    gm, pm = math.inf, 180.0
    joint_gm, joint_pm = np.empty(n), np.empty(n)
    for idx in coupled_groups(plant):
        loop = loop_transfer(*_part(plant, gains, idx), rate, alpha, delay)
        g, p = _margins(loop, omega)
        gm, pm = min(gm, g), min(pm, p)
        for k, i in enumerate(idx):
            if len(idx) == 1:
                joint_gm[i], joint_pm[i] = g, p
                continue
            others = np.eye(len(idx))
            others[k, k] = 0.0
            closed = control.feedback(loop, control.ss([], [], [], others, dt))     # the other loops closed
            joint_gm[i], joint_pm[i] = _margins(closed[k, k], omega)
    return LoopFigures(radius, zeta, freq, gm, pm, joint_gm, joint_pm)
