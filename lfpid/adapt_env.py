"""The RL environment of Sec 3.2.2, `lfpid/Adapt-v0`: PPO adapts a meta-initialised LF-PID online.

One environment step is one 240 Hz control period of the LF-PID:

    s_t = [q_t, qd_t, e_t, theta_t, q_ref,t, qd_ref,t]        (5n + d,) float32
    a_t in [-0.2, 0.2]^d                                         relative adjustments of theta_t
    r_t = -10 ||e_t+1|| / sqrt(n) - 0.1 ||qd_t+1|| / sqrt(n) - 0.1 ||a_t||,  clipped to [-100, 10]

with theta_t the adapted subset (`SUBSETS`):
- "scales" (d = 3n, the paper's choice): s <- clip(s (1 + a), 0.1, 10), ordered
  [s_e,1, s_de,1, s_I,1, s_e,2, ...];
- "consequents" (d = 9n, App D: 81 on Franka): the biases b of Kp, Ki, Kd in rules 1, 5 and 27 of
  every joint, updated additively, b <- clip(b + a, -3, 3), because a multiplicative update cannot
  move a bias that starts at zero (3 is where tanh saturates);
- "both" (d = 12n): the scales, then the biases;
- "gains" (d = 2, the authors' released code): Kp <- Kbar_p (1 + a_0) and Kd <- Kbar_d (1 + a_1)
  on every joint, not accumulated (each step's gains are the base gains times that step's
  action), with the observation [q_t, qd_t, e_t, t/T] (3n + 1,). The released code names the
  action [dKp, dKd] without a scale; it is read here relative to the base gains with the paper's
  bound 0.2, so that it means the same at any gain magnitude.
Errors are in rad (m for prismatic joints), speeds in rad/s (m/s). theta returns to its initial
value at every reset; each episode draws its reference from the episode's seed.

The environment runs in a `Setting` (`lfpid.settings`), the book's by default. In the released
setting the reference and the start are the same in every episode (the seed then only seeds the
policy's exploration), the divergence test only catches a non-finite state, the metrics are the
released code's (`lfpid.metrics.released_metrics`), and `kbar` gives the base gains in its raw
units: PyBullet's positionGain and velocityGain, shared by every joint.

Every penalty is non-negative, so the reward never exceeds 0 and only the lower clip binds.

A diverged run is not cut short. Every reward is negative, so ending the episode early would
reward the agent for diverging; instead the simulation stops and every remaining step of the
episode earns the floor, -100, as the clipped formula would give a run that stays diverged.
"""
from __future__ import annotations

import contextlib
import math
import os
from typing import ClassVar

import gymnasium as gym
import numpy as np

from . import EPISODE_STEPS, bullet  # EPISODE_STEPS: defined with the env's registration
from .controller import S_MAX, S_MIN, Controller, Theta, input_refs, manual_fuzzy_theta
from .errors import LfpidError
from .metrics import Metrics, ReleasedMetrics, released_metrics, tracking_metrics
from .paramfile import load_params
from .references import reference_for
from .robots import Robot, load_robot
from .scenarios import Scenario
from .settings import BOOK, Setting
from .simulation import ClosedLoop, Plant

#: The LF-PID subsets of Table D.1, and the released code's shared PD gains.
SUBSETS = ("scales", "consequents", "both")
GAINS = "gains"
#: Bound of every action component (Sec 3.2.2).
ACTION_LIMIT = 0.2
#: Reward weights alpha_1..3 and clip range (Sec 3.2.2).
ALPHA = (10.0, 0.1, 0.1)
REWARD_RANGE = (-100.0, 10.0)
#: App D's consequent subset: rules 1, 5 and 27 (0-based 0, 4, 26) of each gain and joint.
CONSEQUENT_RULES = (0, 4, 26)
#: Bound of an adapted consequent bias (tanh argument units).
BIAS_LIMIT = 3.0


def action_dim(n: int, subset: str) -> int:
    """d = 3n (scales), 9n (consequents), 12n (both) or 2 (gains) for an n-DOF robot."""
    if subset not in (*SUBSETS, GAINS):
        raise LfpidError(f"subset must be one of {', '.join((*SUBSETS, GAINS))}, not {subset!r}")
    return {"scales": 3 * n, "consequents": 9 * n, "both": 12 * n, GAINS: 2}[subset]


def observation_dim(n: int, subset: str) -> int:
    """5n + d for the LF-PID subsets, 3n + 1 for the released code's "gains"."""
    return 3 * n + 1 if subset == GAINS else 5 * n + action_dim(n, subset)


def reward_terms(e: np.ndarray, qd: np.ndarray, a: np.ndarray) -> tuple[float, float, float]:
    """The three penalties of the reward, before clipping: alpha_1 ||e|| / sqrt(n),
    alpha_2 ||qd|| / sqrt(n), alpha_3 ||a|| (math.sqrt of ndarray.dot, the cheapest exact norm of a
    short vector: np.linalg.norm costs 6 us, the @ operator twice what .dot does)."""
    root_n = math.sqrt(len(e))
    return (ALPHA[0] * math.sqrt(e.dot(e)) / root_n, ALPHA[1] * math.sqrt(qd.dot(qd)) / root_n,
            ALPHA[2] * math.sqrt(a.dot(a)))


def reward(e: np.ndarray, qd: np.ndarray, a: np.ndarray) -> float:
    """r = -alpha_1 ||e|| / sqrt(n) - alpha_2 ||qd|| / sqrt(n) - alpha_3 ||a||, at least REWARD_RANGE[0].

    Parameters
    ----------
    e, qd
        Errors (n,) in rad or m and joint speeds (n,) in rad/s or m/s after the action.
    a
        The action (d,).
    """
    return clipped_reward(reward_terms(e, qd, a))


def clipped_reward(terms: tuple[float, float, float]) -> float:
    """The reward of the penalties `terms` (`reward_terms`): minus their sum, at least REWARD_RANGE[0]."""
    return max(-sum(terms), REWARD_RANGE[0])


def initial_theta(robot: Robot, params: Theta | str | os.PathLike | None = None, model=None) -> Theta:
    """The theta an episode starts from: `params` (Theta or params file), else the prediction of
    `model` (a MetaModel or its file), else the documented default, the manual fuzzy-PID table
    (unit scales; with zero consequents the scales would have nothing to act on)."""
    if params is not None:
        return params if isinstance(params, Theta) else load_params(params, robot)
    if model is not None:
        from .meta import MetaModel  # torch: only starting from a meta-model needs it
        return (model if isinstance(model, MetaModel) else MetaModel.load(model)).predict(robot)
    return manual_fuzzy_theta(robot.n_dof)


class AdaptEnv(gym.Env):
    """`lfpid/Adapt-v0`: PPO adapts a subset of an LF-PID's parameters online (module docstring).

    Parameters
    ----------
    robot
        Name or URDF, or a loaded `Robot`.
    params, model
        The initial theta (`initial_theta`).
    subset
        "scales" | "consequents" | "both" | "gains".
    episode_steps
        Control periods per episode.
    scenario
        An optional `lfpid.scenarios.Scenario`, whose disturbance is drawn afresh at every reset
        from the episode's seed (after the reference) and undone at the next reset.
    setting
        The loop's regime (module docstring), the book's by default.
    kbar
        Base gains (3, n) in the setting's units, replacing theta's (`Controller.lfpid`); with
        theta's consequents zero the controller is exactly the PD/PID of these gains.

    `theta0` is the theta every episode starts from; replacing it takes effect at the next reset.
    """

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(self, robot: str | Robot = "franka", params: Theta | str | None = None, model=None,
                 subset: str = "scales", episode_steps: int = EPISODE_STEPS, scenario: Scenario | None = None,
                 setting: Setting = BOOK, kbar: np.ndarray | None = None):
        super().__init__()
        self.robot = robot if isinstance(robot, Robot) else load_robot(robot)
        n = self.robot.n_dof
        self.subset, self.episode_steps, self.scenario = subset, int(episode_steps), scenario
        self.setting, self.kbar = setting, None if kbar is None else np.array(kbar, float)
        self.disturbance = None
        if self.episode_steps < 1:
            raise LfpidError("episode_steps must be at least 1")
        self.theta0 = initial_theta(self.robot, params, model)
        d = action_dim(n, subset)
        self.action_space = gym.spaces.Box(-ACTION_LIMIT, ACTION_LIMIT, (d,), np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (observation_dim(n, subset),), np.float32)
        self._obs = np.empty(observation_dim(n, subset), np.float32)
        self.terms: tuple[float, float, float] | None = None    #: the last step's reward penalties
        self._effort = setting.effort(self.robot)
        self._stack = contextlib.ExitStack()
        self.cid = self._stack.enter_context(bullet.client())
        self.plant = Plant(self.robot, self.cid)
        self.loop = ClosedLoop(self.plant, setting)
        self._refs = input_refs(self.robot)
        self.errors = np.empty((self.episode_steps, n))     # e_t before each step's control action
        self.t = 0

    # ---- the adapted subset -------------------------------------------------------------------
    @property
    def theta(self) -> Theta:
        """The current full theta (scales and biases as adapted so far)."""
        th = Theta(self.theta0.k_raw.copy(), self.scales.copy(), self.theta0.c.copy())
        for k, r in enumerate(CONSEQUENT_RULES):
            th.c[:, :, r, 3] = self.biases[:, :, k]
        return th

    def _subset_values(self) -> np.ndarray:
        if self.subset == "scales":
            return self.scales.ravel()
        if self.subset == "consequents":
            return self.biases.ravel()
        return np.concatenate([self.scales.ravel(), self.biases.ravel()])

    def _apply(self, a: np.ndarray) -> None:
        if self.subset == GAINS:                    # not accumulated: this step's gains only
            self.ctl.kbar[0, 0] = self._kbar0[0] * (1.0 + a[0])
            self.ctl.kbar[0, 2] = self._kbar0[2] * (1.0 + a[1])
            return
        if self.subset == "scales" and not a.any():
            return      # the scales were clipped at reset: a zero action leaves them exactly as they are
        k = 0
        if self.subset in ("scales", "both"):
            m = self.scales.size
            self.scales = np.minimum(np.maximum(self.scales * (1.0 + a[:m].reshape(self.scales.shape)), S_MIN), S_MAX)
            self.ctl.scales[0] = self.scales / self._refs
            k = m
        if self.subset in ("consequents", "both"):
            self.biases = np.minimum(np.maximum(self.biases + a[k:].reshape(self.biases.shape), -BIAS_LIMIT), BIAS_LIMIT)
            # the kernel's table (1, n, R, 12): the bias of gain g is coefficient 4 g + 3
            for gi in range(3):
                self.ctl._table[0][:, CONSEQUENT_RULES, 4 * gi + 3] = self.biases[gi]

    # ---- gymnasium API ------------------------------------------------------------------------
    @property
    def e(self) -> np.ndarray:
        """The errors e_t (n,) at the current step, rad or m."""
        return self.loop.e[0]

    @property
    def qd(self) -> np.ndarray:
        """The joint speeds (n,) at the current step, rad/s or m/s."""
        return self._qd

    def _observe(self) -> np.ndarray:
        n, obs = self.robot.n_dof, self._obs
        obs[:n], obs[n:2 * n], obs[2 * n:3 * n] = self.loop.q, self._qd, self.loop.e[0]
        if self.subset == GAINS:
            obs[3 * n] = self.t / self.episode_steps
        else:
            values = self._subset_values()
            obs[3 * n:-2 * n], obs[-2 * n:-n], obs[-n:] = values, self.q_ref[self.t], self.qd_ref[self.t]
        return obs.copy()        # the caller may keep it (SB3's buffers do)

    def _sense(self) -> bool:
        """Read the joint states at step t into the errors (and the log); False once diverged."""
        ok = self.loop.sense(self.t)
        self._qd = self.loop.qd.copy()
        if self.t < self.episode_steps:
            self.errors[self.t] = self.loop.e[0]
        return ok

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.reference = reference_for(self.setting, self.robot, self.np_random)
        # one step beyond the episode: the state after the last action is scored against it
        self.q_ref, self.qd_ref = self.reference.at(np.arange(self.episode_steps + 1) * self.robot.rate.dt)
        if self.disturbance is not None:
            self.disturbance.restore(self.cid, self.plant.body)
        self.disturbance = None if self.scenario is None else self.scenario.draw(self.robot, self.np_random,
                                                                                  self.episode_steps)
        self.loop.start(self.q_ref, self.qd_ref, self.disturbance)
        self.ctl = Controller.lfpid(self.robot, self.theta0, kbar=self.kbar, effort=self._effort)
        self._kbar0 = self.ctl.kbar[0].copy()
        self.scales = np.clip(self.theta0.s, S_MIN, S_MAX).copy()
        self.biases = self.theta0.c[:, :, CONSEQUENT_RULES, 3].copy()      # (3, n, 3)
        self.t, self.diverged_at = 0, None
        self._sense()
        return self._observe(), {}

    def step(self, action):
        if self.t >= self.episode_steps:
            raise LfpidError(f"the episode ended after {self.episode_steps} steps: call reset() before stepping again")
        # np.clip costs several microseconds on arrays this small; minimum/maximum do the same
        a = np.minimum(np.maximum(np.asarray(action, float).reshape(-1), -ACTION_LIMIT), ACTION_LIMIT)
        self._apply(a)
        r = self._advance(a)
        truncated = self.t >= self.episode_steps
        info = {"diverged": self.diverged_at is not None}
        if truncated:
            info["metrics"] = self.metrics()
        return self._observe(), r, False, truncated, info

    def _advance(self, a: np.ndarray) -> float:
        """One control period under the applied action `a`: act, sense and reward it; once the run
        has diverged, the absorbing failed state's floor until the end."""
        self.terms = None
        if self.diverged_at is None:
            self.loop.act(self.ctl, self.t)
            self.t += 1
            if self._sense():
                self.terms = reward_terms(self.loop.e[0], self._qd, a)
                return clipped_reward(self.terms)
            self.diverged_at = self.t
        else:
            self.t += 1
        return REWARD_RANGE[0]

    def run_fixed(self) -> tuple[float, np.ndarray]:
        """The rest of the episode with zero actions, exactly as `step` with a zero action until the
        end would run it, without the observations a fixed theta never reads: (the return, the
        summed penalties (3,) of the steps that stayed stable). Evaluation episodes of a fixed theta
        run at the speed of the plain closed loop this way."""
        zero = np.zeros(self.action_space.shape)
        ret, t1, t2, t3 = 0.0, 0.0, 0.0, 0.0     # float adds, as numpy's elementwise ones: the same bits
        self._apply(zero)           # what every zero step applies: idempotent after the first
        while self.t < self.episode_steps:
            ret += self._advance(zero)
            if self.terms is not None:
                p1, p2, p3 = self.terms
                t1, t2, t3 = t1 + p1, t2 + p2, t3 + p3
        return ret, np.array([t1, t2, t3])

    def metrics(self) -> Metrics | ReleasedMetrics:
        """Tracking metrics of the episode so far, over the errors e_0 .. e_t-1: the book's (Sec 3.4),
        or the released code's in a setting with the released metric."""
        steps = self.t if self.diverged_at is None else self.diverged_at
        measure = released_metrics if self.setting.metric == "released" else tracking_metrics
        return measure(self.errors[:steps], self.robot.revolute, self.diverged_at is None,
                       [j.name for j in self.robot.joints])

    def close(self) -> None:
        self._stack.close()
