"""Commissioning: a controller brought inside the engineer's acceptance test (`lfpid.acceptance`)
before `lfpid tune --accept` hands it out.

A controller (a prediction, a search's best, the default PID) keeps its fuzzy schedule and its
input scales; its base gains are re-designed joint by joint in the terms an engineer
commissioning a decentralised PID uses, on the joint's inertia J = M_ii at the nominal pose: a
frequency omega_i and a damping ratio zeta_i, Kp = J omega^2 and Kd = 2 zeta J omega, and an
integral whose corner lies `ratio_i` times below omega_i, Ki = Kp omega / ratio.

The design is searched on the loop linearised at the acceptance poses (`lfpid.linearised`: the
joints coupled through the full mass matrix, at the robot's rate, with the test's delay) by
differential evolution, its first members the commissioned controller's own design and the
default PID's. A design is admissible (`Problem.violation` is 0) when at every pose the loop is
stable with `RADIUS_MARGIN` to spare, at the hold's gains and (for a fuzzy schedule) at its stiff
end (`acceptance.schedule_top`), every dominant pole is damped to the test's threshold plus `DAMPING_MARGIN`,
and each joint's step on the linear loop, from rest under gravity's load (`linear_steps`), keeps
`STEP_MARGIN_PCT` inside the test's overshoot and steady-state thresholds. Among admissible
designs tracking decides: the least mean log sum_j |S_ij| at the task's fastest frequency, each
joint's sensitivity to the references (`Problem.tracking`). Joints that do not move one another
(a legged robot's legs, `groups`) are designed apart. The winner then goes
through the whole test (`acceptance.accept`: the disk margins, the nonlinear steps and hold); a
criterion the linear problem cannot see raises the damping margin and the search runs again, at
most `ATTEMPTS` times, before the controller is refused (`NotAccepted`) with the failure.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .acceptance import DEFAULT, Acceptance, Criteria, accept, acceptance_poses, hold_gains, schedule_top
from .controller import Controller, Theta, inv_softplus
from .errors import LfpidError
from .linearised import (LinearPlant, LoopGains, closed_loop, controller_matrices, coupled_groups, least_damped,
                         plant_matrices)
from .rate import Rate
from .references import FREQUENCY
from .response import STEP_STEPS, step_size

#: Spectral radius at most 1 - RADIUS_MARGIN; damping at least the test's plus DAMPING_MARGIN (and
#: that much more at each new attempt); the linear steps' overshoot and steady-state error
#: STEP_MARGIN_PCT inside the test's (friction and the effort clamp are not in the linear model).
RADIUS_MARGIN, DAMPING_MARGIN, STEP_MARGIN_PCT = 1e-3, 0.05, 2.5
#: The search's ranges: omega dt (the fastest loop a sample can carry), zeta, the integral's ratio.
OMEGA_DT, ZETA_RANGE, RATIO_RANGE = (1e-3, 0.5), (0.3, 2.0), (2.0, 50.0)
#: Differential evolution's members per design variable, and its default evaluations.
POPULATION, EVALUATIONS = 8, 16000
#: Structured first members: each joint's derivative loop at rho = Kd dt / J_free (with a sample
#: of delay a derivative rings above rho ~ 0.25, and J_free, not J, is what it meets at the
#: frequencies where it acts), its omega so set, one zeta and one ratio for every joint.
RHOS, ZETAS, RATIOS = (0.05, 0.1, 0.15, 0.2), (0.6, 0.8, 1.0), (5.0, 15.0, 45.0)
#: Designs put through the whole test before the controller is refused.
ATTEMPTS = 2


class NotAccepted(LfpidError):
    """No design brings the controller inside the acceptance test."""


class Design(NamedTuple):
    """A joint-by-joint PID design: frequency omega (rad/s), damping ratio zeta and the integral's
    ratio, each (n,)."""

    omega: np.ndarray
    zeta: np.ndarray
    ratio: np.ndarray


class Commissioned(NamedTuple):
    """A commissioned controller: its theta, the gains it holds at rest (3, n: Kp, Ki, Kd), the
    acceptance test it passed, and the designs the search evaluated."""

    theta: Theta
    gains: np.ndarray
    acceptance: Acceptance
    evaluations: int


class Plants(NamedTuple):
    """The robot linearised at each acceptance pose (the nominal one first), the gravity torque at
    the nominal pose (n,), and each joint's step (`response.step_size`, n)."""

    plants: tuple[LinearPlant, ...]
    load: np.ndarray
    steps: np.ndarray

    @property
    def inertia(self) -> np.ndarray:
        """J = M_ii, the largest over the poses: the inertia the design is written on, so that its
        damping ratio is the least any pose sees (an arm's first joint carries far more stretched
        out than folded)."""
        return np.max([np.diag(p.mass) for p in self.plants], axis=0)

    def part(self, idx: np.ndarray) -> Plants:
        """The joints `idx` alone (a group the others do not move)."""
        sub = np.ix_(idx, idx)
        return Plants(tuple(LinearPlant(p.pose[idx], p.mass[sub], p.damping[idx], p.stiffness[sub]) for p in self.plants),
                      self.load[idx], self.steps[idx])

    @property
    def free(self) -> np.ndarray:
        """J_free = 1 / (M^-1)_ii, the least inertia a joint's torque meets (the others giving way),
        the smallest over the poses."""
        return np.min([1.0 / np.diag(np.linalg.inv(p.mass)) for p in self.plants], axis=0)


def groups(plants: Plants) -> list[np.ndarray]:
    """The joints in groups that move one another at some pose (`linearised.coupled_groups` of
    the poses' |M| and |G| summed): a legged robot's legs are designed apart."""
    first = plants.plants[0]
    summed = first._replace(mass=sum(np.abs(p.mass) for p in plants.plants),
                            stiffness=sum(np.abs(p.stiffness) for p in plants.plants))
    return coupled_groups(summed)


def linearised_poses(robot) -> Plants:
    """The robot linearised at `acceptance.acceptance_poses` (one PyBullet client)."""
    from . import bullet  # PyBullet: the records and the algebra load without it
    from .bullet import pb
    from .linearised import linearise
    with bullet.client() as cid:
        body = robot.load(cid)
        plants = tuple(linearise(body, cid, q, robot.damping) for q in acceptance_poses(robot))
        zeros = [0.0] * robot.n_dof
        load = np.array(pb.calculateInverseDynamics(body, [float(q) for q in robot.nominal], zeros, zeros,
                                                    physicsClientId=cid))
    steps = np.array([step_size(j, float(q)) for j, q in zip(robot.joints, robot.nominal)])
    return Plants(plants, load, steps)


def linear_steps(a: np.ndarray, b: np.ndarray, plant: LinearPlant, load: np.ndarray, steps: np.ndarray,
                 periods: int) -> tuple[np.ndarray, np.ndarray]:
    """Each joint's step on a stable linear loop (closed-loop matrix `a`, the plant's torque input
    `b` padded to its states), all n at once, as `response.step_responses` takes them: the loop
    settled at the pose under gravity's torque `load` (its integral holding it), then joint i's
    reference moved by steps[i]. Returns (overshoot %, steady-state error % at the end) per joint.

    In the error's coordinates the reference is a constant torque w = -load - G r, so
    x_k = x* + A^k (x_0 - x*) with x* = (I - A)^-1 B w, and x_0 the settled hold's x* at r = 0,
    moved by -r: the whole run from one eigendecomposition, by the recursion where the
    eigenvectors are ill-conditioned."""
    n = len(steps)
    size = len(a)
    r = np.diag(steps)
    push = b @ (-load[:, None] - plant.stiffness @ r)              # (size, n)
    x0 = np.repeat(np.linalg.solve(np.eye(size) - a, b @ -load)[:, None], n, axis=1)
    x0[:n] -= r
    fixed = np.linalg.solve(np.eye(size) - a, push)
    lam, vec = np.linalg.eig(a)
    if np.linalg.cond(vec) < 1e8:
        coef = np.linalg.solve(vec, x0 - fixed)                    # (size, n)
        powers = np.empty((periods, size), complex)                 # lam^k, k = 0..T-1 (a product: pow costs 10x)
        powers[0] = 1.0
        powers[1:] = lam
        np.cumprod(powers, axis=0, out=powers)
        q = (powers @ (vec[:n].T * coef)).real + np.diag(fixed[:n])  # (T, n): joint i's own coordinate
    else:
        x, rows = x0.copy(), []
        for _ in range(periods):
            rows.append(np.diag(x[:n]))
            x = a @ x + push
        q = np.array(rows)
    q = q / steps
    return 100.0 * np.maximum(q.max(axis=0), 0.0), 100.0 * np.abs(q[-1])


def designed(theta: Theta, hold: np.ndarray, gains: np.ndarray) -> Theta:
    """`theta` with its base gains scaled so that the gains it holds at rest become `gains` (3, n)
    (the schedule's relative moves kept)."""
    factor = np.divide(gains, hold, out=np.ones_like(gains), where=hold > 0)
    base = np.where(hold > 0, theta.gains * factor, theta.gains)
    return Theta(inv_softplus(np.maximum(base, 1e-300)), theta.s, theta.c)


class Loop(NamedTuple):
    """What the design keeps of the controller commissioned: the loop's rate, its derivative filter,
    the gains it holds at rest and those at its schedule's stiff end (each (3, n))."""

    rate: Rate
    alpha: float
    hold: np.ndarray
    top: np.ndarray

    def part(self, idx: np.ndarray) -> Loop:
        return Loop(self.rate, self.alpha, self.hold[:, idx], self.top[:, idx])


class Problem:
    """The design problem of the module docstring, for one group of coupled joints.

    :param loop: the controller commissioned (`Loop`), on those joints
    :param plants: those joints linearised at the acceptance poses
    :param criteria: the acceptance test
    :param damping: the damping ratio every dominant pole must reach
    :param fixed: joints (indices) whose design stays the controller's own
    :param frequency_hz: the task's fastest frequency, where tracking is scored
    """

    def __init__(self, loop: Loop, plants: Plants, criteria: Criteria, damping: float, fixed: tuple[int, ...] = (),
                 frequency_hz: float = FREQUENCY[1]):
        self.rate, self.alpha, self.plants, self.criteria, self.damping = loop.rate, loop.alpha, plants, criteria, damping
        self.frequency_hz = frequency_hz
        self.hold, self.top = loop.hold, loop.top
        self.fuzzy = not np.array_equal(self.top, self.hold)
        self.inertia = plants.inertia
        self.periods = self.rate.periods(STEP_STEPS)
        n = len(self.inertia)
        size = len(closed_loop(plants.plants[0], LoopGains(*self.hold), self.rate, self.alpha, criteria.delay))
        self.b = np.zeros((size, n))
        self.b[:2 * n] = plant_matrices(plants.plants[0], self.rate, 0)[1]
        dt = self.rate.dt
        self.bounds = ([(math.log(OMEGA_DT[0] / dt), math.log(OMEGA_DT[1] / dt))] * n + [ZETA_RANGE] * n
                       + [tuple(map(math.log, RATIO_RANGE))] * n)
        own = self.vector(self.hold, clip=False)
        for i in fixed:                            # a bound of one value holds the joint's own design
            for k in (i, n + i, 2 * n + i):
                self.bounds[k] = (own[k], own[k] + 1e-12)
        self.evaluated = 0

    def design_of(self, x: np.ndarray) -> Design:
        n = len(self.inertia)
        return Design(np.exp(x[:n]), np.asarray(x[n:2 * n], float), np.exp(x[2 * n:]))

    def vector(self, gains: np.ndarray, clip: bool = True) -> np.ndarray:
        """The design vector (log omega, zeta, log ratio) of hold gains (3, n), inside the bounds
        unless `clip` is False."""
        kp, ki, kd = (np.maximum(g, 1e-300) for g in gains)
        omega = np.sqrt(kp / self.inertia)
        x = np.r_[np.log(omega), kd / (2 * self.inertia * omega), np.log(kp * omega / ki)]
        lo, hi = np.array(self.bounds).T
        return np.clip(x, lo, hi) if clip else x

    def gains(self, d: Design) -> np.ndarray:
        """The hold's gains (3, n) of design `d`."""
        kp = self.inertia * d.omega ** 2
        return np.stack([kp, kp * d.omega / d.ratio, 2.0 * d.zeta * self.inertia * d.omega])

    def violation(self, d: Design) -> float:
        """How far design `d` lies outside the linear criteria of the module docstring: 0 inside,
        else in tiers: a design whose loop is unstable at some pose (by its radius x100, beyond the
        poses' count) ranks below one that is lightly damped (by its damping's shortfall, summed over
        the poses, beyond 2n), which ranks below one whose steps miss (by their misses in units of
        100 %, each at most 1)."""
        self.evaluated += 1
        g = self.gains(d)
        hold, crit, n = LoopGains(*g), self.criteria, len(g[0])
        unstable, light, nominal = 0.0, 0.0, None
        for plant in self.plants.plants:
            a = closed_loop(plant, hold, self.rate, self.alpha, crit.delay)
            poles = np.linalg.eigvals(a)
            nominal = a if nominal is None else nominal
            unstable += max(0.0, np.max(np.abs(poles)) - 1.0 + RADIUS_MARGIN) * 100
            light += max(0.0, self.damping - least_damped(poles, self.rate.dt)[0])
            if self.fuzzy:    # the schedule's stiff end (`acceptance.schedule_top`), moved as the hold is
                stiff = LoopGains(*(self.top * np.divide(g, self.hold, out=np.ones_like(g), where=self.hold > 0)))
                poles = np.linalg.eigvals(closed_loop(plant, stiff, self.rate, self.alpha, crit.delay))
                unstable += max(0.0, np.max(np.abs(poles)) - 1.0 + RADIUS_MARGIN) * 100
        if unstable > 0 or light > 0:        # in tiers: stable first, then damped, then the steps (at most 2n)
            return 2.0 * n + light + (len(self.plants.plants) + unstable if unstable > 0 else 0.0)
        over, sse = linear_steps(nominal, self.b, self.plants.plants[0], self.plants.load, self.plants.steps,
                                 self.periods)
        over_by = np.clip(over - crit.overshoot_pct + STEP_MARGIN_PCT, 0, 100)
        sse_by = np.clip(sse - crit.steady_state_pct + STEP_MARGIN_PCT / 2, 0, 100)
        return float(np.sum(over_by) + np.sum(sse_by)) / 100

    def miss(self, d: Design, names: list[str]) -> str:
        """What keeps design `d` out, in words: the first tier of `violation` it fails, with the
        pose or the joint (`names`: the group's) and the figure against its bound."""
        hold, crit = LoopGains(*self.gains(d)), self.criteria
        worst = (math.inf, "")
        for k, plant in enumerate(self.plants.plants):
            a = closed_loop(plant, hold, self.rate, self.alpha, crit.delay)
            poles = np.linalg.eigvals(a)
            where = "the nominal pose" if k == 0 else f"test pose {k}"
            if np.max(np.abs(poles)) >= 1.0 - RADIUS_MARGIN:
                return f"unstable at {where}: spectral radius {np.max(np.abs(poles)):.4f}"
            zeta, hz = least_damped(poles, self.rate.dt)
            worst = min(worst, (zeta, f"lightly damped at {where}: a pole at {hz:.2f} Hz has damping ratio "
                                      f"{zeta:.2f} < {self.damping:g}"), key=lambda t: t[0])
        if worst[0] < self.damping:
            return worst[1]
        a = closed_loop(self.plants.plants[0], hold, self.rate, self.alpha, crit.delay)
        over, sse = linear_steps(a, self.b, self.plants.plants[0], self.plants.load, self.plants.steps, self.periods)
        i, j = int(np.argmax(over - crit.overshoot_pct)), int(np.argmax(sse - crit.steady_state_pct))
        if over[i] - crit.overshoot_pct >= sse[j] - crit.steady_state_pct:
            return (f"joint {names[i]!r} overshoots its step by {over[i]:.1f} % "
                    f"(> {crit.overshoot_pct - STEP_MARGIN_PCT:g} %, the test's less the model's margin)")
        return (f"joint {names[j]!r} ends its step {sse[j]:.1f} % off target "
                f"(> {crit.steady_state_pct - STEP_MARGIN_PCT / 2:g} %, the test's less the model's margin)")

    def tracking(self, d: Design) -> float:
        """The mean over the joints of log sum_j |S_ij|, the sensitivity of each joint's error to
        every joint's reference at the task's fastest frequency `frequency_hz` (the references
        and their speeds fed as the controller reads them; every joint moves at once, so the
        others' references count too), on the loop at the nominal pose: lower tracks better."""
        hold, n = LoopGains(*self.gains(d)), len(self.inertia)
        plant = self.plants.plants[0]
        a = closed_loop(plant, hold, self.rate, self.alpha, self.criteria.delay)
        bp = plant_matrices(plant, self.rate, self.criteria.delay)[1]
        _, bk, _, dk = controller_matrices(hold, self.rate.dt, self.alpha)
        w = 2 * math.pi * self.frequency_hz
        b_ref = -np.vstack([bp @ dk, bk]) @ np.vstack([np.eye(n), 1j * w * np.eye(n)])    # e = r - q: y - r
        z = np.exp(1j * w * self.rate.dt)
        t = np.linalg.solve(z * np.eye(len(a)) - a, b_ref)[:n]                          # r -> q
        return float(np.mean(np.log(np.abs(np.eye(n) - t).sum(axis=1))))

    def objective(self, x: np.ndarray) -> float:
        """The violation when the design is not admissible (above 0), else a tracking score in
        (-1, 0): the logistic of minus `tracking`, negated (among accepted designs tracking decides)."""
        d = self.design_of(x)
        v = self.violation(d)
        if v > 0:
            return v
        return -1.0 / (1.0 + math.exp(self.tracking(d)))

    def structured(self) -> list[np.ndarray]:
        """The design vectors of `RHOS` x `ZETAS` x `RATIOS`, inside the bounds."""
        lo, hi = np.array(self.bounds).T
        dt = self.rate.dt
        n = len(self.inertia)
        return [np.clip(np.r_[np.log(rho * self.plants.free / (2 * zeta * self.inertia * dt)), np.full(n, zeta),
                              np.full(n, math.log(ratio))], lo, hi)
                for rho in RHOS for zeta in ZETAS for ratio in RATIOS]

    def search(self, starts: list[np.ndarray], evaluations: int, seed: int) -> tuple[Design, float]:
        """Differential evolution from `starts` (design vectors) and members drawn from `seed`:
        the best design and its objective (> 0: none admissible)."""
        from scipy.optimize import differential_evolution  # scipy.optimize: only commissioning needs it here
        rng = np.random.default_rng(seed)
        lo, hi = np.array(self.bounds).T
        members = max(POPULATION * len(lo), len(starts) + len(lo))
        init = np.vstack([*starts, lo + (hi - lo) * rng.random((members - len(starts), len(lo)))])
        res = differential_evolution(self.objective, self.bounds, init=init, popsize=POPULATION,
                                     maxiter=max(1, evaluations // members - 1), tol=0.0, polish=False,
                                     rng=rng, updating="deferred")
        return self.design_of(res.x), float(res.fun)


def commission(robot, theta: Theta, criteria: Criteria = DEFAULT, evaluations: int = EVALUATIONS,
               seed: int = 0, plants: Plants | None = None, fixed: tuple[int, ...] = (),
               frequency_hz: float = FREQUENCY[1]) -> Commissioned:
    """`theta` brought inside the acceptance test of `criteria` (the module docstring).

    :param robot: the robot, at the rate the controller runs
    :param theta: the controller to commission (a prediction, a search's best, the default PID)
    :param criteria: the acceptance test's thresholds
    :param evaluations: linear designs each search may evaluate
    :param seed: the search's seed
    :param plants: the robot linearised at the acceptance poses (computed when None)
    :param fixed: joints (indices) whose gains stay as they are (held by the default PID)
    :param frequency_hz: the task's fastest frequency, where the designs' tracking is scored
    :return: the commissioned controller (`Commissioned`)
    :raises NotAccepted: when no design passes the test, with the failure that stopped the last
    """
    plants = plants or linearised_poses(robot)
    ctl = Controller.lfpid(robot, theta)
    loop = Loop(robot.rate, ctl.alpha, np.array(hold_gains(ctl)), schedule_top(ctl))
    default = np.array(hold_gains(Controller.pid(robot)))
    parts = groups(plants)
    why, spent = None, 0
    for attempt in range(ATTEMPTS):
        damping = criteria.damping + DAMPING_MARGIN * (attempt + 1)
        gains, miss = loop.hold.copy(), None
        for idx in parts:
            problem = Problem(loop.part(idx), plants.part(idx), criteria, damping,
                              tuple(k for k, i in enumerate(idx) if i in fixed), frequency_hz)
            starts = [problem.vector(problem.hold), problem.vector(default[:, idx]), *problem.structured()]
            d, score = problem.search(starts, max(1, evaluations * len(idx) // robot.n_dof), seed + attempt)
            spent += problem.evaluated
            gains[:, idx] = problem.gains(d)
            if score > 0 and miss is None:
                miss = problem.miss(d, [robot.joints[i].name for i in idx])
        if miss is not None:
            why = (f"the best of {spent} PID designs, on the loop linearised at {robot.rate.text()} with "
                   f"{criteria.delay} sample(s) of delay, falls short: {miss}")
            break
        candidate = designed(theta, loop.hold, gains)
        result = accept(robot, Controller.lfpid(robot, candidate), criteria)
        if result.accepted:
            return Commissioned(candidate, gains, result, spent)
        why = result.failures[0]
    raise NotAccepted(f"{robot.name}: no controller passes the acceptance test: {why}")
