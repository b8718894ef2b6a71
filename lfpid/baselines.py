"""Ziegler-Nichols tuning per joint by the ultimate-gain experiment in simulation.

For each joint in turn, with the other joints held by the default PID, the joint runs under
P-only control from a small initial displacement, and the proportional gain is raised
(bisection on a log scale) until the oscillation stops decaying: that gain is K_u, the period of
the oscillation there is T_u. Gravity is switched off for the experiment: it is a static load the
integrator removes, and with it a weak P loop sags instead of oscillating. The classic table then
gives Kp = 0.6 K_u, Ki = 1.2 K_u / T_u, Kd = 0.075 K_u T_u.

On a rigid joint sampled at 240 Hz the ultimate gain is set by the sampling, not by the plant
(the P loop of an undamped inertia only loses stability when Kp dt^2 / J reaches 4), so T_u comes
out near two control periods and the table lands close to the discrete stability limit. The tuned
gains are therefore checked in closed-loop tracking runs, falling back to the standard more
conservative rules (`RULES`), then to less integral action, and finally to a slower loop; what was
used is reported. A joint whose P loop never visibly oscillates (heavy damping or friction) has no
measured period: T_u is then the natural period 2 pi sqrt(J / K_u) of its inertia on that spring.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import bullet, seeds
from .bullet import pb
from .controller import Controller, bandwidth_scaled, gain_units
from .references import random_reference
from .robots import Robot
from .simulation import Plant, rollout

#: Duration of one P-only probe (control periods) and the search range of the normalised gain.
PROBE_STEPS = 180
GAIN_RANGE = (1e-2, 1e6)
BISECTIONS = 12
#: Halvings of Ki tried on the last rule before its bandwidth is backed off: an integrator that
#: outruns the loop is the first thing an engineer takes out, and the slower loop costs tracking.
INTEGRAL_BACKOFFS = 4


@dataclass
class ZNResult:
    """Gains (3, n) in physical units, K_u (n,), T_u (n,) in s, the rule used, the bandwidth
    back-off c and the factor on the rule's Ki."""

    gains: np.ndarray
    ku: np.ndarray
    tu: np.ndarray
    rule: str
    backoff: float
    stable: bool
    sim_steps: int = 0      #: control periods simulated by the experiment and the checks
    integral: float = 1.0   #: the factor on the rule's Ki (1: as the rule gives it)

    def controller(self, robot: Robot) -> Controller:
        return Controller(self.gains, robot.effort, dt=robot.rate.dt)


def _probe(plant: Plant, k: int, kp: float, counter: list[int]) -> tuple[bool, float]:
    """P-only run of joint k with gain kp (physical). Returns (sustained-or-growing, period in s);
    adds the steps it simulated to counter[0]."""
    robot, cid, body = plant.robot, plant.cid, plant.body
    joints = robot.joint_indices
    hold = Controller.pid(robot)
    hold.kbar[0, :, k] = (kp, 0.0, 0.0)
    hold.effort[0, k] = np.inf       # the linear loop: saturation would cap any growth
    q0 = robot.nominal.copy()
    lo, hi = robot.joints[k].span()
    step = 0.002 * (hi - lo)
    q0[k] = np.clip(q0[k] + step, lo, hi)
    plant.reset(q0, np.zeros_like(q0))
    probe_steps = robot.rate.periods(PROBE_STEPS)
    err = np.empty(probe_steps)
    diverged = False
    for t in range(probe_steps):
        counter[0] += 1
        st = pb.getJointStates(body, joints, physicsClientId=cid)
        q = np.array([s[0] for s in st])
        qd = np.array([s[1] for s in st])
        e = robot.nominal - q
        err[t] = e[k]
        if not np.isfinite(e[k]) or abs(e[k]) > 10 * step:
            diverged = True
            break
        tau = hold.step(e, -qd)
        for _ in range(robot.rate.substeps):     # a TORQUE_CONTROL torque lasts one physics step
            pb.setJointMotorControlArray(body, joints, pb.TORQUE_CONTROL, forces=tau.tolist(), physicsClientId=cid)
            pb.stepSimulation(physicsClientId=cid)
    if diverged:
        return True, 2 * robot.rate.dt
    third = probe_steps // 3
    x = err - err[third:].mean()
    early, late = np.abs(x[:third]).max(), np.abs(x[-third:]).max()
    crossings = np.flatnonzero(np.diff(np.signbit(x[third:])))
    period = 2 * np.mean(np.diff(crossings)) * robot.rate.dt if crossings.size > 2 else np.inf
    return bool(late >= 1.02 * early), float(period)


def ultimate_gain(plant: Plant, k: int, counter: list[int] | None = None) -> tuple[float, float]:
    """(K_u, T_u) of joint k: the smallest proportional gain at which the P loop stops decaying,
    and the period there (the natural period 2 pi sqrt(J / K_u) when the loop showed none)."""
    counter = counter if counter is not None else [0]
    unit = gain_units(plant.robot)[0, k]
    lo, hi = np.log(GAIN_RANGE[0]), np.log(GAIN_RANGE[1])
    growing, period = _probe(plant, k, unit * np.exp(hi), counter)
    if not growing:
        return _with_period(plant, k, unit * np.exp(hi), period)
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        g, p = _probe(plant, k, unit * np.exp(mid), counter)
        if g:
            hi, period = mid, p
        else:
            lo = mid
    ku = unit * np.exp(hi)
    # The period at the boundary itself: probe just below it, where the oscillation is clean.
    _, p = _probe(plant, k, unit * np.exp(lo), counter)
    return _with_period(plant, k, ku, p if np.isfinite(p) else period)


def _with_period(plant: Plant, k: int, ku: float, period: float) -> tuple[float, float]:
    """(K_u, T_u), T_u the measured period or, when there is none, the natural one of joint k."""
    natural = 2 * np.pi * np.sqrt(plant.robot.inertia[k] / ku)
    return float(ku), float(period if np.isfinite(period) and period > 0 else natural)


#: Tuning rules tried in order, as (Kp / K_u, Ti / T_u, Td / T_u): classic Z-N first, then the
#: standard more conservative variants.
RULES: dict[str, tuple[float, float, float]] = {
    "classic": (0.6, 0.5, 0.125),
    "some-overshoot": (0.33, 0.5, 0.33),
    "no-overshoot": (0.2, 0.5, 0.33),
    "tyreus-luyben": (1 / 2.2, 2.2, 1 / 6.3),
}


def ziegler_nichols(robot: Robot, seed: int = 0, check_steps: int = 2400, checks: int = 3) -> ZNResult:
    """Z-N gains for every joint of `robot` from K_u and T_u, checked on `checks` tracking runs of
    `check_steps` on references drawn from `seed`.

    The first rule of `RULES` whose gains keep every check run stable is taken. If none does, the
    last rule's Ki is halved up to `INTEGRAL_BACKOFFS` times (`integral`), and then that loop is
    slowed down: its bandwidth is scaled by c = 1/2, 1/4, ... (`controller.bandwidth_scaled`) until
    the runs are stable (`backoff` = c). The check references
    come from their own stream (`seeds.zn_check`), so no evaluation reuses them.

    Parameters
    ----------
    robot
        The robot to tune.
    seed
        The pipeline seed of the check references.
    check_steps, checks
        Control periods per check run and the number of check runs.

    Returns
    -------
    ZNResult
        Physical gains (3, n), K_u (n,), T_u (n,) in s, the rule used, the bandwidth back-off,
        whether the checks passed, the control periods simulated and the factor on Ki.
    """
    n = robot.n_dof
    ku, tu = np.empty(n), np.empty(n)
    with bullet.client() as cid:
        pb.setGravity(0, 0, 0, physicsClientId=cid)
        plant = Plant(robot, cid)
        counter = [0]
        for k in range(n):
            ku[k], tu[k] = ultimate_gain(plant, k, counter)
    rng = seeds.zn_check(seed)
    refs = [random_reference(robot, rng) for _ in range(checks)]

    def stable(gains: np.ndarray) -> bool:
        ctl = Controller(gains, robot.effort, dt=robot.rate.dt)
        for ref in refs:
            tr = rollout(robot, ctl, ref, check_steps, plant=plant)
            counter[0] += tr.steps
            if not tr.stable:
                return False
        return True

    with bullet.client() as cid:
        plant = Plant(robot, cid)
        for rule, (a, ti, td) in RULES.items():
            kp = a * ku
            gains = np.stack([kp, kp / (ti * tu), kp * td * tu])
            if stable(gains):
                return ZNResult(gains, ku, tu, rule, 1.0, True, counter[0])
        integral = 1.0
        for _ in range(INTEGRAL_BACKOFFS):
            integral *= 0.5
            gains[1] *= 0.5
            if stable(gains):
                return ZNResult(gains, ku, tu, rule, 1.0, True, counter[0], integral)
        backoff = 1.0
        for _ in range(12):
            backoff *= 0.5
            trial = bandwidth_scaled(gains, backoff)
            if stable(trial):
                return ZNResult(trial, ku, tu, rule, backoff, True, counter[0], integral)
    return ZNResult(trial, ku, tu, rule, backoff, False, counter[0], integral)
