"""The closed loop: PyBullet DIRECT at the robot's `Rate` (240 Hz in the book), torque control,
the references of `lfpid.references`. `ClosedLoop` steps a loaded `Plant` one control period at a
time; `rollout` runs it over a whole reference and the RL environment one step per action, so
every stage simulates through the same loop, in a `Setting` (`lfpid.settings`): the book's by
default, or the released code's regime, which `released_rollout` measures with both metrics.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numba import njit

from . import bullet
from .bullet import pb
from .controller import Controller
from .errors import LfpidError
from .metrics import Metrics, ReleasedMetrics, released_metrics, rmse_columns, tracking_metrics
from .references import Reference, reference_for
from .robots import Robot
from .settings import BOOK, RELEASED_STEPS, SETTINGS, Setting
from .trace import Failure, Trace

#: A rollout is declared unstable once an error exceeds DIVERGED_* (rad, or m for prismatic
#: joints), a speed exceeds DIVERGED_SPEED_* (rad/s, m/s), or a state is not finite. PyBullet clamps
#: joint speeds at 100 rad/s, so a discrete-time blow-up shows as bounded chatter at that clamp.
DIVERGED_RAD, DIVERGED_M = math.pi, 0.5
DIVERGED_SPEED_RAD, DIVERGED_SPEED_M = 50.0, 5.0


class Disturbance(Protocol):
    """Hook for the disturbance scenarios: prepared once per episode, applied before every physics step."""

    def setup(self, cid: int, body: int, robot: Robot) -> None: ...

    def apply(self, cid: int, body: int, step: int) -> None: ...


class Plant:
    """A robot loaded once into a client (25-150 ms, more than a 2000-step rollout): rollouts reset
    the joint states of a kept body instead of reloading it."""

    def __init__(self, robot: Robot, cid: int):
        self.robot, self.cid = robot, cid
        self.body = robot.load(cid)
        self.position_motors = False        #: True once a POSITION_CONTROL command replaced the friction motors

    def reset(self, q: np.ndarray, qd: np.ndarray) -> None:
        for k, j in enumerate(self.robot.joint_indices):
            pb.resetJointState(self.body, j, float(q[k]), float(qd[k]), physicsClientId=self.cid)

    def torque_ready(self) -> None:
        """Give a body that ran under position actuation back to torque control: PyBullet keeps the
        last position motors active (holding every joint), so they are replaced by the friction motors."""
        if self.position_motors:
            bullet.release_motors(self.cid, self.body, self.robot.joint_indices, friction=self.robot.friction.tolist())
            self.position_motors = False

    def close(self) -> None:
        pb.removeBody(self.body, physicsClientId=self.cid)


@njit(f"boolean({', '.join(['float64[::1]'] * 6 + ['float64[:, ::1]'] * 2)}, float64[::1])", cache=True)
def _errors(q, qd, q_ref, qd_ref, limit, speed_limit, e, de, q_row) -> bool:
    """e = q_ref - q, de = qd_ref - qd into (1, n) buffers, q into its log row; False once diverged.

    One compiled call instead of a dozen small numpy operations per control period (profiled: they
    cost as much as the controller), for one signature, as `controller._step` (tuples compiled an
    entry per joint count, and parallel workers raced to write them to the cache)."""
    ok = True
    for i in range(len(q)):
        q_row[i] = q[i]
        e[0, i] = q_ref[i] - q[i]
        de[0, i] = qd_ref[i] - qd[i]
        if not (abs(e[0, i]) < limit[i] and abs(qd[i]) < speed_limit[i]):   # NaN fails too
            ok = False
    return ok


class ClosedLoop:
    """The closed loop on a loaded plant, one control period at a time.

    `rollout` and the RL environment (`lfpid.adapt_env`) both drive the plant through it, so the
    loop is written once: `start` puts the plant on the reference's initial state, `sense(t)`
    reads the joint states and forms the errors against the reference at step t, and `act(ctl, t)`
    applies the controller's torque (or position command), the disturbance, and one control period
    of the robot's `Rate`: its physics sub-steps, the torque and the disturbance re-sent at each
    (PyBullet keeps a TORQUE_CONTROL torque and an external force for one step only).

    The `setting` decides how (`lfpid.settings`). Actuation "torque" applies Eq. 1 as joint torque
    (TORQUE_CONTROL), saturated at the effort limit. "position" hands POSITION_CONTROL the scheduled
    gains, the integral folded into the target (the paper's appendix), with the setting's `effort`:
    in book units normalised by the joint inertia (positionGain = Kp h^2 / J, velocityGain =
    Kd h / J at the physics step h, clipped to [0, 1]), in raw units as the released code passes
    them; the target velocity q_dot_ref, or 0 (PyBullet's default) when the setting says "zero"."""

    def __init__(self, plant: Plant, setting: Setting = BOOK):
        self.plant, self.setting = plant, setting
        robot = plant.robot
        n = robot.n_dof
        self._joints = robot.joint_indices
        if setting.divergence == "book":
            self.limit = np.where(robot.revolute, DIVERGED_RAD, DIVERGED_M)
            self.speed_limit = np.where(robot.revolute, DIVERGED_SPEED_RAD, DIVERGED_SPEED_M)
        else:                                       # |x| < inf fails only for inf and NaN
            self.limit = self.speed_limit = np.full(n, math.inf)
        self.e, self.de = np.empty((1, n)), np.empty((1, n))       #: errors at the last `sense`, rad or m
        self._q_row = np.empty(n)
        self._forces = setting.effort(robot).tolist()
        self._zeros = [0.0] * n
        self.q, self.qd = np.zeros(n), np.zeros(n)                  #: joint positions and speeds at the last `sense`
        counts = setting.encoder_counts
        self._resolution = np.where(robot.revolute, 2 * math.pi / counts, 0.0) if counts else None
        self._reading: np.ndarray | None = None                     #: the encoders' last reading
        self.disturbance: Disturbance | None = None

    def start(self, q_ref: np.ndarray, qd_ref: np.ndarray, disturbance: Disturbance | None = None,
              q0: np.ndarray | None = None) -> None:
        """Follow the reference samples q_ref, qd_ref (T, n) from their first state (from rest at
        `q0` when given, or at q = 0 when the setting's start is "zero"), with `disturbance` set up
        on the body (the caller undoes it)."""
        self.q_ref, self.qd_ref = q_ref, qd_ref
        if self.setting.actuation == "torque":
            self.plant.torque_ready()
        if q0 is not None:
            self.plant.reset(np.asarray(q0, float), np.zeros_like(qd_ref[0]))
        elif self.setting.start == "zero":
            self.plant.reset(np.zeros_like(q_ref[0]), np.zeros_like(qd_ref[0]))
        else:
            self.plant.reset(q_ref[0], qd_ref[0])
        self.disturbance = disturbance
        self._in_flight = [np.zeros_like(qd_ref[0])] * self.setting.latency     # torques computed, not yet applied
        self._reading = None
        if disturbance is not None:
            disturbance.setup(self.plant.cid, self.plant.body, self.plant.robot)

    def sense(self, t: int, q_row: np.ndarray | None = None) -> bool:
        """Read the joint states and the errors against step t of the reference (q into `q_row` if
        given). False once the run has diverged (see DIVERGED_*; `failure(t)` says why)."""
        st = pb.getJointStates(self.plant.body, self._joints, physicsClientId=self.plant.cid)
        self.q[:], self.qd[:], *_ = zip(*st)
        row = self._q_row if q_row is None else q_row
        if self._resolution is None:
            return _errors(self.q, self.qd, self.q_ref[t], self.qd_ref[t], self.limit, self.speed_limit,
                           self.e, self.de, row)
        res = self._resolution
        read = np.where(res > 0, np.round(self.q / np.where(res > 0, res, 1.0)) * res, self.q)
        speed = self.qd if self._reading is None else np.where(
            res > 0, (read - self._reading) / self.plant.robot.rate.dt, self.qd)
        self._reading = read
        ok = _errors(read, speed, self.q_ref[t], self.qd_ref[t], self.limit, self.speed_limit, self.e, self.de, row)
        row[:] = self.q                             # the log keeps where the joints are, not what was read
        return ok

    def failure(self, t: int) -> Failure:
        """Why the last `sense` (at step t) failed: the first joint over a bound, non-finite first."""
        e, qd, joints, dt = self.e[0], self.qd, self.plant.robot.joints, self.plant.robot.rate.dt
        for i in range(len(e)):
            if not (math.isfinite(e[i]) and math.isfinite(qd[i])):
                return Failure(t, i, joints[i].name, "non-finite", math.nan, math.nan, dt)
        for i in range(len(e)):
            if not abs(e[i]) < self.limit[i]:
                return Failure(t, i, joints[i].name, "error", float(e[i]), float(self.limit[i]), dt)
            if not abs(qd[i]) < self.speed_limit[i]:
                return Failure(t, i, joints[i].name, "speed", float(qd[i]), float(self.speed_limit[i]), dt)
        raise LfpidError("the last sense did not fail")

    def act(self, controller: Controller, t: int) -> np.ndarray:
        """One control period: the controller's torque on the last sensed errors, applied (the one
        computed `Setting.latency` periods before), then the disturbance of step t and the period's
        physics steps. Returns the torques computed (n,)."""
        cid, body = self.plant.cid, self.plant.body
        tau = controller.step_into(self.e, self.de)
        setting = self.setting
        if setting.latency:
            self._in_flight.append(tau.copy())
            applied = self._in_flight.pop(0)
        else:
            applied = tau
        torque = setting.actuation == "torque"
        if not torque:
            g = controller.current_gains()
            target = self.q_ref[t] + g[1] * controller.integ.reshape(-1) / np.maximum(g[0], 1e-9)
            if setting.units == "book":
                inertia = self.plant.robot.inertia
                h = self.plant.robot.rate.physics_dt
                kp = np.clip(g[0] * h ** 2 / inertia, 0, 1).tolist()
                kd = np.clip(g[2] * h / inertia, 0, 1).tolist()
            else:
                kp, kd = g[0].tolist(), g[2].tolist()
            qd_target = self._zeros if setting.velocity_target == "zero" else self.qd_ref[t].tolist()
            self.plant.position_motors = True
            pb.setJointMotorControlArray(
                body, self._joints, pb.POSITION_CONTROL, targetPositions=target.tolist(),
                targetVelocities=qd_target, forces=self._forces, positionGains=kp, velocityGains=kd,
                physicsClientId=cid)
        for _ in range(self.plant.robot.rate.substeps):
            if torque:
                pb.setJointMotorControlArray(body, self._joints, pb.TORQUE_CONTROL, forces=applied.tolist(),
                                             physicsClientId=cid)
            if self.disturbance is not None:
                self.disturbance.apply(cid, body, t)
            pb.stepSimulation(physicsClientId=cid)
        return tau


def rollout(robot: Robot, controller: Controller, reference: Reference, steps: int,
            setting: Setting = BOOK, disturbance: Disturbance | None = None,
            record_gains: bool = False, cid: int | None = None, plant: Plant | None = None,
            stop_rmse: float = math.inf, q0: np.ndarray | None = None) -> Trace:
    """Run the closed loop for `steps` control periods from the reference's initial state.

    Parameters
    ----------
    robot, controller, reference
        The plant's model, the controller (reset here) and the reference to track.
    steps
        Control periods at the robot's rate (`Robot.rate`).
    setting
        The loop's regime (`lfpid.settings`; the book's by default), see `ClosedLoop`; the
        reference and the controller are the caller's (`reference_for`, `Setting.controller`).
    disturbance
        Set up before the first step and applied before every step; the caller undoes it.
    record_gains
        Keep the scheduled gains (steps, 3, n) in the trace.
    cid, plant
        Give `plant` to reuse a loaded body, or `cid` to load one into that client for this run
        only; with neither, the run gets a client of its own.
    stop_rmse
        Stop a stable run, `stopped`, as soon as its RMSE over all `steps` (deg over the revolute
        joints, mm when it has none: the `Metrics` figure) is certain to exceed this: the squared
        error already summed, over `steps`, is checked every STOP_EVERY periods. A search that
        only needs to know "worse than x" saves the rest of the run.
    q0
        Start at rest at this pose (n,) instead of the reference's initial state: a kick the loop
        must recover from.

    Returns
    -------
    Trace
        q_ref, q, tau as (T, n) arrays; T < `steps` when the run diverged or was stopped.
    """
    if plant is None:
        args = (robot, controller, reference, steps, setting, disturbance, record_gains)
        if cid is None:
            with bullet.client() as own:
                return rollout(*args, own, stop_rmse=stop_rmse, q0=q0)
        plant = Plant(robot, cid)
        try:
            return rollout(*args, plant=plant, stop_rmse=stop_rmse, q0=q0)
        finally:
            plant.close()
    n = robot.n_dof
    loop = ClosedLoop(plant, setting)
    q_ref, qd_ref = reference.at(np.arange(steps) * robot.rate.dt)
    loop.start(q_ref, qd_ref, disturbance, q0)
    controller.reset()
    q_log = np.empty((steps, n))
    tau_log = np.empty((steps, n))
    gain_log = np.empty((steps, 3, n)) if record_gains else None
    stable, done, failure, stopped = True, steps, None, False
    watch = _RmseFloor(robot.revolute, steps, stop_rmse) if math.isfinite(stop_rmse) else None
    for t in range(steps):
        if not loop.sense(t, q_log[t]):
            stable, done, failure = False, t, loop.failure(t)
            break
        tau_log[t] = loop.act(controller, t)
        if gain_log is not None:
            gain_log[t] = controller.current_gains()
        if watch is not None and (t + 1) % STOP_EVERY == 0 and watch.exceeded(q_ref, q_log, t + 1):
            stopped, done = True, t + 1
            break
    return Trace(q_ref[:done], q_log[:done], tau_log[:done], None if gain_log is None else gain_log[:done],
                 stable, done, robot.revolute, failure, stopped, robot.rate.dt)


#: How often (control periods) `rollout` checks its stop_rmse.
STOP_EVERY = 120


class _RmseFloor:
    """The squared tracking error summed so far, against what a run whose RMSE is `bound` sums
    over all its `steps` (`metrics.rmse_floor`, kept up to date block by block)."""

    def __init__(self, revolute: np.ndarray, steps: int, bound: float):
        self.cols, scale = rmse_columns(revolute)
        # a relative margin far above the rounding of the two ways of summing
        self.limit = (bound / scale) ** 2 * steps * (1.0 + 1e-9)
        self.total, self.upto = 0.0, 0

    def exceeded(self, q_ref: np.ndarray, q_log: np.ndarray, t: int) -> bool:
        e = q_ref[self.upto:t, self.cols] - q_log[self.upto:t, self.cols]
        self.total += float(np.sum(e * e))
        self.upto = t
        return self.total > self.limit


@dataclass
class SettingRun:
    """A PD run in a setting, measured both ways on the same error trace.

    `released` holds the released code's figures (every movable joint, a prismatic joint's metres
    x 180/pi counted as degrees), `book` the book's (revolute joints in degrees, prismatic in mm,
    kept apart).
    """

    setting: Setting
    trace: Trace
    released: ReleasedMetrics
    book: Metrics

    @property
    def mae_deg(self) -> float:
        """The MAE of the setting's own metric: the released code's, or the book's (revolute joints)."""
        return self.released.mae_deg if self.setting.metric == "released" else self.book.mae_deg

    @property
    def overall_deg(self) -> float:
        """The released code's "overall" figure: the time-mean of ||e(t)||_2 x 180/pi."""
        return self.released.overall_deg


def released_rollout(robot: Robot, kp, kd, steps: int = RELEASED_STEPS, setting: Setting = SETTINGS["released"],
                     ki=0.0, rng: np.random.Generator | None = None,
                     cid: int | None = None, plant: Plant | None = None) -> SettingRun:
    """The released code's experiment: a PD (Ki = 0) with gains kp, kd in `setting`, on its reference.

    Parameters
    ----------
    robot, kp, kd, ki
        The plant, and gains in the setting's sharing and units (`Setting.pid_gains`); in the
        released setting one raw PyBullet positionGain and velocityGain for every joint.
    steps
        Control periods at 240 Hz (the released episode: 2000).
    setting
        Any setting, the released one by default; one with the book's reference draws it from `rng`.
    cid, plant
        As in `rollout`.

    Returns
    -------
    SettingRun
        The trace (T, n) and its figures by both metrics.

    Notes
    -----
    Error timing: the released evaluation scripts log q_ref(t_k+1) - q(t_k+1) after step k, the
    loop here q_ref(t_k) - q(t_k) before it: the logs differ by their first and last samples
    (under 0.01 deg on the MAE at T = 2000). The released RL environment's reward uses
    q_ref(t_k) - q(t_k+1), about 0.14 deg lower per joint at the released reference's speed.
    """
    if steps < 1:
        raise LfpidError("steps must be at least 1")
    ctl = setting.controller(robot, kp, kd, ki)
    trace = rollout(robot, ctl, reference_for(setting, robot, rng), steps, setting, cid=cid, plant=plant)
    names = [j.name for j in robot.joints]
    error = trace.error
    return SettingRun(setting, trace, released_metrics(error, robot.revolute, trace.stable, names),
                      tracking_metrics(error, robot.revolute, trace.stable, names))
