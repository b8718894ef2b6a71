"""RL adaptation of Sec 3.2.2: the `lfpid/Adapt-v0` environment and its PPO training.

One environment step is one 240 Hz control period of the meta-initialised LF-PID:

    s_t = [q_t, qd_t, e_t, theta_t, q_ref,t, qd_ref,t]        (5n + d,) float32
    a_t in [-0.2, 0.2]^d                                         relative adjustments of theta_t
    r_t = -10 ||e_t+1|| / sqrt(n) - 0.1 ||qd_t+1|| / sqrt(n) - 0.1 ||a_t||,  clipped to [-100, 10]

with theta_t the adapted subset (`SUBSETS`):
- "scales" (d = 3n, the paper's choice): s <- clip(s (1 + a), 0.1, 10), ordered
  [s_e,1, s_de,1, s_I,1, s_e,2, ...];
- "consequents" (d = 9n, App D: 81 on Franka): the biases b of Kp, Ki, Kd in rules 1, 5 and 27 of
  every joint, updated additively, b <- clip(b + a, -3, 3), because a multiplicative update cannot
  move a bias that starts at zero (3 is where tanh saturates);
- "both" (d = 12n): the scales, then the biases.
Errors are in rad (m for prismatic joints), speeds in rad/s (m/s). theta returns to its initial
value at every reset; each episode draws its reference from the episode's seed.

A diverged run is not cut short. Every reward is negative, so ending the episode early would
reward the agent for diverging; instead the simulation stops and every remaining step of the
episode earns the floor, -100, as the clipped formula would give a run that stays diverged.
"""
from __future__ import annotations

import contextlib
import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np

from . import bullet
from .artifacts import jsonable, read_json, write_json
from .bullet import pb
from .controller import S_MAX, S_MIN, Controller, Theta, input_refs, manual_fuzzy_theta
from .errors import LfpidError
from .metrics import Metrics, tracking_metrics
from .parallel import torch_threads
from .robots import Robot, load_robot
from .scenarios import Scenario
from .simulation import (DIVERGED_M, DIVERGED_RAD, DIVERGED_SPEED_M, DIVERGED_SPEED_RAD, Plant, _errors,
                         random_reference)

ENV_ID = "lfpid/Adapt-v0"
SUBSETS = ("scales", "consequents", "both")
#: Bound of every action component (Sec 3.2.2).
ACTION_LIMIT = 0.2
#: Reward weights alpha_1..3 and clip range (Sec 3.2.2).
ALPHA = (10.0, 0.1, 0.1)
REWARD_RANGE = (-100.0, 10.0)
#: App D's consequent subset: rules 1, 5 and 27 (0-based 0, 4, 26) of each gain and joint.
CONSEQUENT_RULES = (0, 4, 26)
#: Bound of an adapted consequent bias (tanh argument units).
BIAS_LIMIT = 3.0
#: Episode length of App A.4 (control periods).
EPISODE_STEPS = 2000


def action_dim(n: int, subset: str) -> int:
    """d = 3n (scales), 9n (consequents) or 12n (both)."""
    if subset not in SUBSETS:
        raise LfpidError(f"subset must be one of {', '.join(SUBSETS)}, not {subset!r}")
    return {"scales": 3 * n, "consequents": 9 * n, "both": 12 * n}[subset]


def reward_terms(e: np.ndarray, qd: np.ndarray, a: np.ndarray) -> tuple[float, float, float]:
    """The three penalties of the reward, before clipping: alpha_1 ||e|| / sqrt(n),
    alpha_2 ||qd|| / sqrt(n), alpha_3 ||a|| (math.sqrt of dot products: np.linalg.norm costs 6 us)."""
    root_n = math.sqrt(len(e))
    return (ALPHA[0] * math.sqrt(e @ e) / root_n, ALPHA[1] * math.sqrt(qd @ qd) / root_n, ALPHA[2] * math.sqrt(a @ a))


def reward(e: np.ndarray, qd: np.ndarray, a: np.ndarray) -> float:
    """r = -alpha_1 ||e|| / sqrt(n) - alpha_2 ||qd|| / sqrt(n) - alpha_3 ||a||, clipped to REWARD_RANGE."""
    r = -sum(reward_terms(e, qd, a))
    return float(min(max(r, REWARD_RANGE[0]), REWARD_RANGE[1]))


def initial_theta(robot: Robot, params: Theta | str | os.PathLike | None = None, model=None) -> Theta:
    """The theta an episode starts from: `params` (Theta or params file), else the prediction of
    `model` (a MetaModel or its file), else the documented default, the manual fuzzy-PID table
    (unit scales; with zero consequents the scales would have nothing to act on)."""
    from .params import load_params
    if params is not None:
        return params if isinstance(params, Theta) else load_params(params, robot)
    if model is not None:
        from .meta import MetaModel
        return (model if isinstance(model, MetaModel) else MetaModel.load(model)).predict(robot)
    return manual_fuzzy_theta(robot.n_dof)


class AdaptEnv(gym.Env):
    """`lfpid/Adapt-v0`: PPO adapts a subset of an LF-PID's parameters online (module docstring).

    robot: name or URDF (or a loaded Robot); params / model: the initial theta (`initial_theta`);
    subset: "scales" | "consequents" | "both"; episode_steps: control periods per episode;
    scenario: an optional `lfpid.scenarios.Scenario`, whose disturbance is drawn afresh at every
    reset from the episode's seed (after the reference) and undone at the next reset.
    `theta0` is the theta every episode starts from; replacing it takes effect at the next reset.
    """

    metadata = {"render_modes": []}

    def __init__(self, robot: str | Robot = "franka", params: Theta | str | None = None, model=None,
                 subset: str = "scales", episode_steps: int = EPISODE_STEPS, scenario: Scenario | None = None):
        super().__init__()
        self.robot = robot if isinstance(robot, Robot) else load_robot(robot)
        n = self.robot.n_dof
        self.subset, self.episode_steps, self.scenario = subset, int(episode_steps), scenario
        self.disturbance = None
        if self.episode_steps < 1:
            raise LfpidError("episode_steps must be at least 1")
        self.theta0 = initial_theta(self.robot, params, model)
        d = action_dim(n, subset)
        self.action_space = gym.spaces.Box(-ACTION_LIMIT, ACTION_LIMIT, (d,), np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (5 * n + d,), np.float32)
        self._stack = contextlib.ExitStack()
        self.cid = self._stack.enter_context(bullet.client())
        self.plant = Plant(self.robot, self.cid)
        self._limit = np.where(self.robot.revolute, DIVERGED_RAD, DIVERGED_M)
        self._speed_limit = np.where(self.robot.revolute, DIVERGED_SPEED_RAD, DIVERGED_SPEED_M)
        self._refs = input_refs(self.robot)
        self._e, self._de, self._qrow = np.empty((1, n)), np.empty((1, n)), np.empty(n)
        self.errors = np.empty((self.episode_steps, n))     # e_t before each step's control action
        self.t = 0

    # ---- the adapted subset -------------------------------------------------------------------
    @property
    def theta(self) -> Theta:
        """The current full theta (scales and biases as adapted so far)."""
        th = Theta(self.theta0.kbar.copy(), self.scales.copy(), self.theta0.c.copy())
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
        k = 0
        if self.subset in ("scales", "both"):
            m = self.scales.size
            self.scales = np.clip(self.scales * (1.0 + a[:m].reshape(self.scales.shape)), S_MIN, S_MAX)
            self.ctl.scales[0] = self.scales / self._refs
            k = m
        if self.subset in ("consequents", "both"):
            self.biases = np.clip(self.biases + a[k:].reshape(self.biases.shape), -BIAS_LIMIT, BIAS_LIMIT)
            # the kernel's table (1, n, R, 12): the bias of gain g is coefficient 4 g + 3
            for gi in range(3):
                self.ctl._table[0][:, CONSEQUENT_RULES, 4 * gi + 3] = self.biases[gi]

    # ---- gymnasium API ------------------------------------------------------------------------
    def _observe(self) -> np.ndarray:
        return np.concatenate([self._q, self._qd, self._e[0], self._subset_values(),
                               self.q_ref[self.t], self.qd_ref[self.t]]).astype(np.float32)

    def _read(self) -> bool:
        """Read the joint states at step t into the error buffers (and the log); False once diverged."""
        q, qd, *_ = zip(*pb.getJointStates(self.plant.body, self.robot.joint_indices, physicsClientId=self.cid))
        self._q, self._qd = np.asarray(q), np.asarray(qd)
        ok = _errors(q, qd, self.q_ref[self.t], self.qd_ref[self.t], self._limit, self._speed_limit,
                     self._e, self._de, self._qrow)
        if self.t < self.episode_steps:
            self.errors[self.t] = self._e[0]
        return ok

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.reference = random_reference(self.robot, self.np_random)
        # one step beyond the episode: the state after the last action is scored against it
        self.q_ref, self.qd_ref = self.reference.at(np.arange(self.episode_steps + 1) * bullet.DT)
        self.plant.reset(self.q_ref[0], self.qd_ref[0])
        if self.disturbance is not None:
            self.disturbance.restore(self.cid, self.plant.body)
        if self.scenario is not None:
            self.disturbance = self.scenario.draw(self.robot, self.np_random, self.episode_steps)
            if self.disturbance is not None:
                self.disturbance.setup(self.cid, self.plant.body, self.robot)
        self.ctl = Controller.lfpid(self.robot, self.theta0)
        self.scales = np.clip(self.theta0.s, S_MIN, S_MAX).copy()
        self.biases = self.theta0.c[:, :, CONSEQUENT_RULES, 3].copy()      # (3, n, 3)
        self.t, self.diverged_at = 0, None
        self._read()
        return self._observe(), {}

    def step(self, action):
        a = np.clip(np.asarray(action, float).reshape(-1), -ACTION_LIMIT, ACTION_LIMIT)
        self._apply(a)
        if self.diverged_at is None:
            tau = self.ctl.step_into(self._e, self._de)
            pb.setJointMotorControlArray(self.plant.body, self.robot.joint_indices, pb.TORQUE_CONTROL,
                                         forces=tau.tolist(), physicsClientId=self.cid)
            if self.disturbance is not None:
                self.disturbance.apply(self.cid, self.plant.body, self.t)
            pb.stepSimulation(physicsClientId=self.cid)
            self.t += 1
            if self._read():
                r = reward(self._e[0], self._qd, a)
            else:
                self.diverged_at, r = self.t, REWARD_RANGE[0]
        else:                                           # absorbing failed state: the floor until the end
            self.t += 1
            r = REWARD_RANGE[0]
        truncated = self.t >= self.episode_steps
        info = {"diverged": self.diverged_at is not None}
        if truncated:
            info["metrics"] = self.metrics()
        return self._observe(), r, False, truncated, info

    def metrics(self) -> Metrics:
        """Tracking metrics (Sec 3.4) of the episode so far, over the errors e_0 .. e_t-1."""
        steps = self.t if self.diverged_at is None else self.diverged_at
        return tracking_metrics(self.errors[:steps], self.robot.revolute, stable=self.diverged_at is None)

    def close(self) -> None:
        self._stack.close()


# ---- episodes ---------------------------------------------------------------------------------
@dataclass
class Episode:
    """One evaluated episode: tracking metrics, return, the error trace (T, n) and the final theta."""

    seed: int
    metrics: Metrics
    ret: float
    errors: np.ndarray = field(repr=False)
    theta: Theta = field(repr=False)
    terms: tuple[float, float, float] = (math.nan,) * 3     #: mean reward penalties while stable

    @property
    def diverged(self) -> bool:
        return not self.metrics.stable


def run_episode(env: AdaptEnv, seed: int, policy=None) -> Episode:
    """One episode on the reference drawn from `seed`. `policy` is an SB3 model acting
    deterministically; None keeps theta fixed (zero actions): the Meta-LF-PID without RL."""
    with torch_threads(1):
        return _run_episode(env, seed, policy)


def _run_episode(env: AdaptEnv, seed: int, policy) -> Episode:
    obs, _ = env.reset(seed=seed)
    zero = np.zeros(env.action_space.shape, np.float32)
    ret, truncated, terms = 0.0, False, np.zeros(3)
    while not truncated:
        a = zero if policy is None else policy.predict(obs, deterministic=True)[0]
        obs, r, _, truncated, _ = env.step(a)
        ret += r
        if env.diverged_at is None:
            terms += reward_terms(env._e[0], env._qd, np.clip(np.asarray(a, float), -ACTION_LIMIT, ACTION_LIMIT))
    m = env.metrics()
    steps = m.steps if m.stable else env.diverged_at
    return Episode(seed, m, ret, env.errors[:steps].copy(), env.theta, tuple(terms / max(steps, 1)))


# ---- PPO --------------------------------------------------------------------------------------
#: Reference seeds of validation (model selection) and test (reported numbers): disjoint ranges,
#: and neither is a training seed (training references come from the PPO seed's stream).
VALIDATION_SEED0, TEST_SEED0 = 20_000, 10_000


@dataclass(frozen=True)
class PPOConfig:
    """PPO as App A.2 (Table A.2): the defaults are the paper's configuration."""

    total_steps: int = 1_000_000
    n_envs: int = 8
    n_steps: int = 2048
    batch_size: int = 256
    n_epochs: int = 10
    learning_rate: float = 1e-4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    ent_coef: float = 0.02
    clip_range: float = 0.2
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    net_arch: tuple[int, ...] = (256, 256)
    episode_steps: int = EPISODE_STEPS
    validation_episodes: int = 2        #: 0: no model selection, the final policy is kept
    seed: int = 0

    @property
    def rollout_steps(self) -> int:
        """Environment steps per PPO update: n_envs x n_steps."""
        return self.n_envs * self.n_steps

    @property
    def validation_seeds(self) -> list[int]:
        return [VALIDATION_SEED0 + k for k in range(self.validation_episodes)]


def _ppo_class():
    from stable_baselines3 import PPO

    class GradNormPPO(PPO):
        """SB3's PPO that also logs `train/grad_norm`, the gradient norm before clipping, per update
        (post-accumulate-grad hooks sum the squares during backward, before SB3 clips)."""

        def train(self) -> None:
            import torch
            params = [p for p in self.policy.parameters() if p.requires_grad]
            acc, norms = [0.0], []

            def on_grad(p):
                acc[0] += float(torch.sum(p.grad.detach() ** 2))

            def on_step(*_):
                norms.append(math.sqrt(acc[0]))
                acc[0] = 0.0

            hooks = [p.register_post_accumulate_grad_hook(on_grad) for p in params]
            hooks.append(self.policy.optimizer.register_step_pre_hook(on_step))
            try:
                super().train()
            finally:
                for h in hooks:
                    h.remove()
            if norms:
                self.logger.record("train/grad_norm", float(np.mean(norms)))

    return GradNormPPO


def make_vec_env(robot: Robot, theta: Theta, subset: str, config: PPOConfig, monitor: str | None = None):
    """config.n_envs environments in one process (DummyVecEnv: on 2 cores, subprocesses cost more
    in pickling than they gain), seeded from config.seed, with episode statistics (VecMonitor)."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor
    venv = DummyVecEnv([lambda: AdaptEnv(robot, params=theta, subset=subset, episode_steps=config.episode_steps)
                        for _ in range(config.n_envs)])
    venv.seed(config.seed)
    return VecMonitor(venv, filename=monitor, info_keywords=("diverged",))


def _callbacks(val_env: AdaptEnv, config: PPOConfig, out: Path | None, progress: bool):
    from stable_baselines3.common.callbacks import BaseCallback

    # a checkpoint every `every` updates, at most 10 per run
    every = max(1, -(-config.total_steps // config.rollout_steps) // 10)

    class Validation(BaseCallback):
        """Before every rollout and at the end: the deterministic policy on the validation seeds.
        The best by validation MAE is kept (saved to best_model.zip and as a state copy); every
        `every` updates the current policy is saved to checkpoints/."""

        def __init__(self):
            super().__init__()
            self.history: list[dict] = []
            self.best: dict | None = None
            self.best_state = None

        def _validate(self) -> None:
            import copy
            if not config.validation_seeds:           # no model selection: the final policy is kept
                return
            eps = [run_episode(val_env, s, self.model) for s in config.validation_seeds]
            mae = float(np.mean([e.metrics.mae_deg if e.metrics.stable else math.inf for e in eps]))
            row = {"timesteps": int(self.num_timesteps), "mae_deg": mae, "return": float(np.mean([e.ret for e in eps]))}
            self.history.append(row)
            self.logger.record("validation/mae_deg", mae)
            self.logger.record("validation/return", row["return"])
            if self.best is None or mae < self.best["mae_deg"]:
                self.best = row
                self.best_state = copy.deepcopy(self.model.policy.state_dict())
                if out is not None:
                    self.model.save(out / "best_model.zip")

        def _on_rollout_start(self) -> None:
            self._validate()
            if out is not None and self.num_timesteps > 0 and (self.num_timesteps // config.rollout_steps) % every == 0:
                self.model.save(out / "checkpoints" / f"step-{self.num_timesteps}.zip")

        def _on_training_end(self) -> None:
            self._validate()

        def _on_step(self) -> bool:
            return True

    class Progress(BaseCallback):
        def _on_training_start(self) -> None:
            from tqdm import tqdm
            self.bar = tqdm(total=self.locals["total_timesteps"], desc="PPO", unit="step", disable=not progress)

        def _on_step(self) -> bool:
            self.bar.update(self.training_env.num_envs)
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    class Timing(BaseCallback):
        """Wall time spent collecting rollouts vs updating the networks."""

        def __init__(self):
            import time
            super().__init__()
            self.clock, self.collect, self.update = time.perf_counter, 0.0, 0.0
            self._mark = None

        def _on_rollout_start(self) -> None:
            now = self.clock()
            if self._mark is not None:
                self.update += now - self._mark
            self._mark = now

        def _on_rollout_end(self) -> None:
            now = self.clock()
            self.collect += now - self._mark
            self._mark = now

        def _on_training_end(self) -> None:
            if self._mark is not None:
                self.update += self.clock() - self._mark

        def _on_step(self) -> bool:
            return True

    return Validation(), Progress(), Timing()


@dataclass
class Adaptation:
    """A finished PPO run: the selected policy (best on validation), its record, and the folder."""

    policy: object
    record: dict
    out: Path | None

    def episode(self, env: AdaptEnv, seed: int) -> Episode:
        return run_episode(env, seed, self.policy)


def train_ppo(robot: str | Robot, theta: Theta, subset: str = "scales", config: PPOConfig = PPOConfig(),
              out: str | os.PathLike | None = None, progress: bool = False, threads: int = 1) -> Adaptation:
    """PPO on `lfpid/Adapt-v0` from `theta`, seeded by config.seed; model selection on the
    validation seeds only. With `out`, writes progress.csv and TensorBoard events (the dashboard's
    source), monitor.csv (every training episode), checkpoints/ (at most 10 per run),
    best_model.zip (the selected policy) and result.json, and a finished run with the same key is loaded instead of re-run.

    torch runs on `threads` threads for the run (`torch_threads`).
    """
    robot = robot if isinstance(robot, Robot) else load_robot(robot)
    action_dim(robot.n_dof, subset)
    out = Path(out) if out is not None else None
    key = run_key(robot, theta, subset, config)
    PPO = _ppo_class()
    if out is not None and (done := _finished_run(out, key)) is not None:
        return Adaptation(PPO.load(out / "best_model.zip", device="cpu"), done, out)
    with torch_threads(threads):
        return _train_ppo(robot, theta, subset, config, out, progress, key, PPO)


def _train_ppo(robot, theta, subset, config, out, progress, key, PPO) -> Adaptation:
    import time

    from stable_baselines3.common.logger import configure
    if out is not None:
        (out / "checkpoints").mkdir(parents=True, exist_ok=True)
    venv = make_vec_env(robot, theta, subset, config, monitor=str(out / "monitor.csv") if out else None)
    val_env = AdaptEnv(robot, params=theta, subset=subset, episode_steps=config.episode_steps)
    arch = list(config.net_arch)
    model = PPO("MlpPolicy", venv, learning_rate=config.learning_rate, n_steps=config.n_steps,
                batch_size=config.batch_size, n_epochs=config.n_epochs, gamma=config.gamma,
                gae_lambda=config.gae_lambda, clip_range=config.clip_range, ent_coef=config.ent_coef,
                vf_coef=config.vf_coef, max_grad_norm=config.max_grad_norm, seed=config.seed, device="cpu",
                policy_kwargs={"net_arch": {"pi": arch, "vf": arch}})
    model.set_logger(configure(str(out) if out else None, ["csv", "tensorboard"] if out else []))
    validation, bar, timing = _callbacks(val_env, config, out, progress)
    t0 = time.perf_counter()
    try:
        model.learn(config.total_steps, callback=[validation, bar, timing])
    finally:
        venv.close()
        val_env.close()
    seconds = time.perf_counter() - t0
    if validation.best_state is not None:
        model.policy.load_state_dict(validation.best_state)
    record = {"key": key, "robot": robot.name, "subset": subset, "config": asdict(config),
              "timesteps": int(model.num_timesteps), "seconds": seconds, "fps": model.num_timesteps / seconds,
              "collect_seconds": timing.collect, "update_seconds": timing.update,
              "validation": validation.history, "best": validation.best}
    record = jsonable(record)                       # as result.json will hold it
    if out is not None:
        model.save(out / "best_model.zip")
        write_json(out / "result.json", record)      # written last: marks the run finished
    return Adaptation(model, record, out)


def run_key(robot: Robot, theta: Theta, subset: str, config: PPOConfig) -> str:
    """Content hash of what a PPO run depends on: the robot, theta, subset, config and the code."""
    import hashlib
    h = hashlib.sha256(Path(robot.urdf).read_bytes() if os.path.isfile(robot.urdf) else robot.urdf.encode())
    h.update(np.ascontiguousarray(theta.pack()).tobytes())
    h.update(repr((subset, asdict(config))).encode())
    here = Path(__file__).resolve().parent
    for m in ("adaptation", "controller", "simulation", "robots", "metrics"):
        h.update((here / f"{m}.py").read_bytes())
    return h.hexdigest()


def _finished_run(out: Path, key: str) -> dict | None:
    try:
        rec = read_json(out / "result.json")
    except (FileNotFoundError, ValueError):
        return None
    return rec if rec.get("key") == key and (out / "best_model.zip").is_file() else None


def train_runs(jobs: list[dict], workers: int = 1, scheduler: str | None = None, progress: bool = True) -> list[dict]:
    """Several `train_ppo` runs (keyword dicts, each with its own `out`) through the parallel layer,
    one torch thread each; returns their records in job order. Finished runs are not redone."""
    from .parallel import run_parallel
    for job in jobs:
        if "out" not in job:
            raise LfpidError("every PPO job needs its own out folder")
    index = {str(Path(j["out"])): k for k, j in enumerate(jobs)}
    records: list[dict | None] = [None] * len(jobs)
    for rec, out in run_parallel(_train_with_out, [{"job": j} for j in jobs], workers, scheduler, progress,
                                 desc="PPO runs"):
        records[index[out]] = rec
    return records


def _train_with_out(job: dict) -> tuple[dict, str]:
    return train_ppo(**job).record, str(Path(job["out"]))


def training_divergence(out: str | os.PathLike, tail: float = 0.1, per_step_floor: float = -0.1,
                        share: float = 0.2) -> dict:
    """The divergence criterion of Table D.1 on a run's training episodes (monitor.csv).

    The paper: "episode reward < -200 for > 20 % of the final 100k steps" of 1M, with 2000-step
    episodes. Scaled to any budget and episode length: over the episodes that end in the final
    `tail` of training, the share whose mean reward per step is below -0.1 (= -200 / 2000); the run
    diverged if that share exceeds `share`. Also counts episodes that went unstable.
    """
    import pandas as pd
    df = pd.read_csv(Path(out) / "monitor.csv", skiprows=1)
    end = df["l"].cumsum()        # steps of all finished episodes, in the order they ended
    last = df[end > (1.0 - tail) * end.iloc[-1]] if len(df) else df
    low = float((last["r"] / last["l"] < per_step_floor).mean()) if len(last) else math.nan
    return {"episodes": len(df), "tail_episodes": len(last), "low_reward_share": low,
            "diverged": bool(low > share), "unstable_episodes": int(df["diverged"].astype(bool).sum())}


def evaluate(robot: str | Robot, theta: Theta, seeds: list[int], episode_steps: int, subset: str = "scales",
             policy=None, scenario: Scenario | None = None) -> list[Episode]:
    """Episodes on the reference (and disturbance) of each seed: fixed theta (policy None) or
    adapted online by `policy`."""
    env = AdaptEnv(robot, params=theta, subset=subset, episode_steps=episode_steps, scenario=scenario)
    try:
        return [run_episode(env, s, policy) for s in seeds]
    finally:
        env.close()


def held_out_seeds(episodes: int) -> list[int]:
    """Reference seeds of the reported test episodes (never used in training or model selection)."""
    return [TEST_SEED0 + k for k in range(episodes)]


def summary_row(episodes: list[Episode]) -> dict:
    """Tables 2-3's figures over episodes: MAE, RMSE, Max, Std (deg, revolute joints), each the mean
    over the stable episodes, and how many of them diverged."""
    ok = [e.metrics for e in episodes if e.metrics.stable]
    row = {k: float(np.mean([getattr(m, f"{k.lower()}_deg") for m in ok])) if ok else math.nan
           for k in ("MAE", "RMSE", "Max", "Std")}
    return {**row, "diverged": len(episodes) - len(ok)}


def per_joint_mae(episodes: list[Episode]) -> np.ndarray:
    """Per-joint MAE (n,) over the stable episodes, in each joint's unit (deg, or mm if prismatic)."""
    ok = [e.metrics for e in episodes if e.metrics.stable]
    if not ok:
        return np.full(len(episodes[0].metrics.per_joint), math.nan)
    return np.mean([[pj["mae"] for pj in m.per_joint] for m in ok], axis=0)
