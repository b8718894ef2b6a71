"""PPO on `lfpid/Adapt-v0` (Sec 3.2.2, App A.2): configuration, training, model selection, Table D.1.

Training is stable-baselines3's PPO with the paper's hyperparameters, plus the gradient norm
before clipping in its log (`GradNormPPO`, for Fig 5's panel h). Model selection runs the
deterministic policy on validation references only (`seeds.validation_seeds`), before every
update and at the end, and keeps a deep copy of the best policy's state. Checkpoints, the
progress bar and the monitor log are SB3's own. A finished run is stored with its key
(`lfpid.cache`) and loaded instead of re-run.
"""
from __future__ import annotations

import copy
import io
import math
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback
from stable_baselines3.common.logger import configure
from stable_baselines3.common.monitor import load_results
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

from . import seeds
from .adapt_env import EPISODE_STEPS, AdaptEnv, action_dim
from .artifacts import jsonable, write_bytes
from .cache import code_key, content_key, file_bytes, load_fresh, store
from .controller import Theta
from .errors import LfpidError
from .evaluation import run_episode
from .parallel import run_parallel, torch_threads
from .policy import numpy_policy
from .robots import Robot, load_robot
from .settings import BOOK, Setting
from .timing import fastest_per_call

#: Most checkpoints written per run.
CHECKPOINTS = 10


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
        """Of the pipeline seed whose block holds the PPO seed."""
        return seeds.validation_seeds(seeds.pipeline_of(self.seed), self.validation_episodes)


def save_model(model: PPO, path: Path) -> None:
    """`model.save` through `artifacts.write_bytes`: atomic, never through a planted file."""
    buf = io.BytesIO()
    model.save(buf)
    write_bytes(path, buf.getvalue())


def profile_config(sizes, seed: int) -> PPOConfig:
    """The main PPO runs' configuration of a profile (`lfpid.profile.PPOAdaptation` sizes) and
    pipeline seed: chapter 06's, and that of the released setting's runs paired with it."""
    return PPOConfig(total_steps=sizes.total_steps, n_steps=sizes.n_steps, episode_steps=sizes.episode_steps,
                     validation_episodes=sizes.validation_episodes, seed=seeds.ppo_seed(seed))


class GradNormPPO(PPO):
    """SB3's PPO that also logs `train/grad_norm`, the gradient norm before clipping, per update
    (post-accumulate-grad hooks sum the squares during backward, before SB3 clips)."""

    def train(self) -> None:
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


def make_vec_env(robot: Robot, theta: Theta, subset: str, config: PPOConfig, monitor: str | None = None,
                 setting: Setting = BOOK, kbar: np.ndarray | None = None):
    """config.n_envs environments in one process (DummyVecEnv: on 2 cores, subprocesses cost more
    in pickling than they gain), seeded from config.seed, with episode statistics (VecMonitor)."""
    venv = DummyVecEnv([lambda: AdaptEnv(robot, params=theta, subset=subset, episode_steps=config.episode_steps,
                                         setting=setting, kbar=kbar)
                        for _ in range(config.n_envs)])
    venv.seed(config.seed)          # environment i: seed + i (`seeds.training_seeds`)
    return VecMonitor(venv, filename=monitor, info_keywords=("diverged",))


class Validation(BaseCallback):
    """Before every rollout and at the end: the deterministic policy on the validation seeds of
    `config`. The best by validation MAE is kept (saved to out/best_model.zip and as a deep copy
    of its state); without validation seeds the final policy is kept."""

    def __init__(self, val_env: AdaptEnv, config: PPOConfig, out: Path | None):
        super().__init__()
        self.val_env, self.seeds, self.out = val_env, config.validation_seeds, out
        self.history: list[dict] = []
        self.best: dict | None = None
        self.best_state = None

    def _validate(self) -> None:
        if not self.seeds:
            return
        eps = [run_episode(self.val_env, s, self.model) for s in self.seeds]
        mae = float(np.mean([e.metrics.mae_deg if e.metrics.stable else math.inf for e in eps]))
        row = {"timesteps": int(self.num_timesteps), "mae_deg": mae, "return": float(np.mean([e.ret for e in eps]))}
        self.history.append(row)
        self.logger.record("validation/mae_deg", mae)
        self.logger.record("validation/return", row["return"])
        if self.best is None or mae < self.best["mae_deg"]:
            self.best = row
            self.best_state = copy.deepcopy(self.model.policy.state_dict())
            if self.out is not None:
                save_model(self.model, self.out / "best_model.zip")

    def _on_rollout_start(self) -> None:
        self._validate()

    def _on_training_end(self) -> None:
        self._validate()

    def _on_step(self) -> bool:
        return True


class Timing(BaseCallback):
    """Wall time spent collecting rollouts vs updating the networks."""

    def __init__(self):
        super().__init__()
        self.collect, self.update, self._mark = 0.0, 0.0, None

    def _on_rollout_start(self) -> None:
        now = time.perf_counter()
        if self._mark is not None:
            self.update += now - self._mark
        self._mark = now

    def _on_rollout_end(self) -> None:
        now = time.perf_counter()
        self.collect += now - self._mark
        self._mark = now

    def _on_training_end(self) -> None:
        if self._mark is not None:
            self.update += time.perf_counter() - self._mark

    def _on_step(self) -> bool:
        return True


def checkpoints(config: PPOConfig, out: Path) -> CheckpointCallback:
    """SB3's checkpoints, at most `CHECKPOINTS` per run, every whole number of updates."""
    updates = -(-config.total_steps // config.rollout_steps)
    return CheckpointCallback(max(1, updates // CHECKPOINTS) * config.n_steps, str(out / "checkpoints"))


@dataclass
class Adaptation:
    """A finished PPO run: the selected policy (best on validation), its record, and the folder."""

    policy: object
    record: dict
    out: Path | None


def run_key(robot: Robot, theta: Theta, subset: str, config: PPOConfig, setting: Setting = BOOK,
            kbar: np.ndarray | None = None) -> str:
    """Content key of a PPO run: the robot's URDF, theta, subset, config, setting, base gains and
    the code (`lfpid.cache`)."""
    return content_key(file_bytes(robot.urdf), np.ascontiguousarray(theta.pack()).tobytes(), subset,
                       asdict(config), setting.as_dict(), None if kbar is None else np.asarray(kbar, float).tolist(),
                       code_key("ppo"))


def train_ppo(robot: str | Robot, theta: Theta, subset: str = "scales", config: PPOConfig = PPOConfig(),
              out: str | os.PathLike | None = None, progress: bool = False, threads: int = 1,
              setting: Setting = BOOK, kbar: np.ndarray | None = None) -> Adaptation:
    """PPO on `lfpid/Adapt-v0` from `theta`, seeded by config.seed.

    Parameters
    ----------
    robot, theta, subset
        The platform, the initial LF-PID parameters and the adapted subset (`adapt_env.SUBSETS`).
    config
        The PPO configuration (the paper's by default).
    out
        A folder for progress.csv and TensorBoard events (the dashboard's source), monitor.csv
        (every training episode), checkpoints/ (at most `CHECKPOINTS`), best_model.zip (the
        selected policy) and result.json. A finished run there with the same key is loaded.
    progress
        Show SB3's progress bar.
    threads
        torch's threads for the run (`parallel.torch_threads`).
    setting, kbar
        The environments' setting and base gains (`lfpid.adapt_env.AdaptEnv`): the book's by
        default, or the released regime with its shared raw gains.

    Returns
    -------
    Adaptation
        The selected policy and the run's record (timesteps, fps, validation history, best).
    """
    robot = robot if isinstance(robot, Robot) else load_robot(robot)
    action_dim(robot.n_dof, subset)
    seeds.check_training(config.seed, config.n_envs)
    out = Path(out) if out is not None else None
    key = run_key(robot, theta, subset, config, setting, kbar)
    done = None if out is None else load_fresh(out / "result.json", key, out / "best_model.zip")
    if done is not None and "best_model.zip" in done.get("files", {}):        # its sha256 matched: safe to unpickle
        return Adaptation(GradNormPPO.load(out / "best_model.zip", device="cpu"), done, out)
    with torch_threads(threads):
        return _train_ppo(robot, theta, subset, config, out, progress, key, setting, kbar)


def _train_ppo(robot, theta, subset, config, out, progress, key, setting, kbar) -> Adaptation:
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    venv = make_vec_env(robot, theta, subset, config, str(out / "monitor.csv") if out else None, setting, kbar)
    val_env = AdaptEnv(robot, params=theta, subset=subset, episode_steps=config.episode_steps, setting=setting, kbar=kbar)
    arch = list(config.net_arch)
    model = GradNormPPO("MlpPolicy", venv, learning_rate=config.learning_rate, n_steps=config.n_steps,
                batch_size=config.batch_size, n_epochs=config.n_epochs, gamma=config.gamma,
                gae_lambda=config.gae_lambda, clip_range=config.clip_range, ent_coef=config.ent_coef,
                vf_coef=config.vf_coef, max_grad_norm=config.max_grad_norm, seed=config.seed, device="cpu",
                policy_kwargs={"net_arch": {"pi": arch, "vf": arch}})
    model.set_logger(configure(str(out) if out else None, ["csv", "tensorboard"] if out else []))
    validation, timing = Validation(val_env, config, out), Timing()
    callbacks = [validation, timing] + ([checkpoints(config, out)] if out is not None else [])
    t0 = time.perf_counter()
    try:
        model.learn(config.total_steps, callback=callbacks, progress_bar=progress)
    finally:
        venv.close()
        val_env.close()
    seconds = time.perf_counter() - t0
    if validation.best_state is not None:
        model.policy.load_state_dict(validation.best_state)
    record = jsonable({"robot": robot.name, "subset": subset, "config": asdict(config), "setting": setting.as_dict(),
                       "timesteps": int(model.num_timesteps), "seconds": seconds, "finished": time.time(),
                       "fps": model.num_timesteps / seconds,
                       "collect_seconds": timing.collect, "update_seconds": timing.update,
                       "validation": validation.history, "best": validation.best})
    if out is not None:
        save_model(model, out / "best_model.zip")
        # written last: marks the run finished, and holds the policy's sha256, checked before it is unpickled
        record = store(out / "result.json", record, key, files=[out / "best_model.zip"])
    else:
        record = {**record, "key": key}
    return Adaptation(model, record, out)


def train_runs(jobs: list[dict], workers: int = 1, scheduler: str | None = None, progress: bool = True) -> list[dict]:
    """Several `train_ppo` runs (keyword dicts, each with its own `out`) through the parallel layer,
    one torch thread each; returns their records in job order. Finished runs are not redone."""
    for job in jobs:
        if "out" not in job:
            raise LfpidError("every PPO job needs its own out folder")
    index = {str(Path(j["out"])): k for k, j in enumerate(jobs)}
    records: list[dict | None] = [None] * len(jobs)
    for rec, out in run_parallel(_train_with_out, [{"job": j} for j in jobs], workers, scheduler, progress,
                                 desc="PPO runs", names=[f"out {j['out']}" for j in jobs]):
        records[index[out]] = rec
    return records


def _train_with_out(job: dict) -> tuple[dict, str]:
    return train_ppo(**job).record, str(Path(job["out"]))


def training_divergence(out: str | os.PathLike, tail: float = 0.1, per_step_floor: float = -0.1,
                        share: float = 0.2) -> dict:
    """Whether a run diverged, on its training episodes (SB3's monitor log), over the episodes that
    end in the final `tail` of training.

    A run diverged when more than `share` of those episodes went unstable (the loop blew up):
    instability, not a low reward, since the book's reward is not the paper's. Table D.1's own
    criterion, "episode reward < -200 for > 20 % of the final 100k steps" of 1M with 2000-step
    episodes, is reported beside it, scaled to any budget and episode length: the share whose mean
    reward per step is below -0.1 (= -200 / 2000), and `low_reward`, that share above `share`.
    """
    df = load_results(str(out))
    if df.empty:                  # no training episode finished (SB3 then drops the info columns)
        return {"episodes": 0, "tail_episodes": 0, "low_reward_share": math.nan, "low_reward": False,
                "unstable_share": math.nan, "diverged": False, "unstable_episodes": 0}
    end = df["l"].cumsum()        # steps of all finished episodes, in the order they ended
    last = df[end > (1.0 - tail) * end.iloc[-1]] if len(df) else df
    low = float((last["r"] / last["l"] < per_step_floor).mean()) if len(last) else math.nan
    unstable = float(last["diverged"].astype(bool).mean()) if len(last) else math.nan
    return {"episodes": len(df), "tail_episodes": len(last), "low_reward_share": low, "low_reward": bool(low > share),
            "unstable_share": unstable, "diverged": bool(unstable > share),
            "unstable_episodes": int(df["diverged"].astype(bool).sum())}


def subset_ablation(rows: list[dict]):
    """Table D.1 from one row per run (subset, dim, seed, "test MAE (deg)", "improvement (%)" and
    `training_divergence`'s figures): per subset, the mean test MAE and improvement, the
    improvement's standard deviation over seeds, the runs the criterion calls diverged, the runs,
    and the unstable training episodes. A pandas DataFrame, one row per subset in run order."""
    import pandas as pd  # pandas: only the ablation table needs it
    return pd.DataFrame(rows).groupby(["subset", "dim"], sort=False).agg(
        **{"test MAE (deg)": ("test MAE (deg)", "mean"), "improvement (%)": ("improvement (%)", "mean"),
           "std of improvement": ("improvement (%)", "std"), "diverged runs": ("diverged", "sum"),
           "runs": ("seed", "count"), "unstable training episodes": ("unstable_episodes", "sum")}).reset_index()


def policy_latency_ms(policy, robot: Robot, theta: Theta, seed: int, episode_steps: int, calls: int = 200,
                      blocks: int = 5) -> float:
    """The policy's deterministic inference time per control step (ms), as the book's evaluation
    episodes run it (`policy.numpy_policy`: the actor's forward pass in numpy; an SB3 model is
    converted first), on an observation of the episode of `seed`: the fastest of `blocks` timed
    blocks of `calls` (`timing.fastest_per_call`)."""
    env = AdaptEnv(robot, params=theta, episode_steps=episode_steps)
    obs, _ = env.reset(seed=seed)
    env.close()
    actor = numpy_policy(policy)
    return fastest_per_call(lambda: actor.predict(obs, deterministic=True), calls, blocks) * 1e3
