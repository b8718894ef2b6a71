"""`lfpid bench`: closed-loop throughput of PID and LF-PID measured side by side in one process."""
from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from . import bullet, seeds
from .controller import Controller, manual_fuzzy_theta, step_latency_us
from .robots import load_robot
from .simulation import Plant, rollout
from .references import random_reference


def bench(robot: str = "franka", steps: int = 1200, rounds: int = 21, seed: int = 0) -> dict:
    """PID and LF-PID loops on the same robot, plant and reference, in adjacent pairs, `rounds` times.

    The machine is shared and its speed drifts by tens of percent within seconds, so the ratio is the
    median of the per-pair ratios (each pair run back to back, in alternating order), not a ratio of
    separate medians. The LF-PID runs the manual fuzzy rule table (all 27 rules active), so the
    fuzzy inference is really evaluated at every step.
    """
    r = load_robot(robot)
    ref = random_reference(r, seeds.evaluation(seed))
    make = {"pid": lambda: Controller.pid(r), "lfpid": lambda: Controller.lfpid(r, manual_fuzzy_theta(r.n_dof))}
    rates: dict[str, list[float]] = {k: [] for k in make}
    with bullet.client() as cid:
        plant = Plant(r, cid)               # loaded once: a URDF load costs more than the loop
        for k in make:                      # warm-up: compile kernels
            rollout(r, make[k](), ref, 10, plant=plant)
        for i in range(rounds):
            for k in (("pid", "lfpid") if i % 2 == 0 else ("lfpid", "pid")):
                ctl = make[k]()
                t = time.perf_counter()
                trace = rollout(r, ctl, ref, steps, plant=plant)
                rates[k].append(trace.steps / (time.perf_counter() - t))
    pid, lf = float(np.median(rates["pid"])), float(np.median(rates["lfpid"]))
    return {
        "robot": r.name, "n_dof": r.n_dof, "steps": steps, "rounds": rounds,
        "pid_loop_steps_per_s": pid, "lfpid_loop_steps_per_s": lf,
        "ratio": float(np.median(np.array(rates["lfpid"]) / np.array(rates["pid"]))),
        "pid_eval_us": step_latency_us(make["pid"]()), "lfpid_eval_us": step_latency_us(make["lfpid"]()),
    }


def labelling_speedup(robot: str = "kuka", variants: int = 4, seed: int = 0, budget=None) -> dict:
    """Label the same `variants` variants with 1 and with 2 workers (joblib), timing both.

    Returns simulated steps per second per worker (1-worker run), the 2-worker speedup, the
    seconds per variant at this budget, and how much longer each variant takes when two run at once.
    """
    import tempfile

    from .config import Budget
    from .labelling import label_dataset
    from .synthesis import synthesize
    budget = budget or Budget(population=6, generations=3, polish_evals=6, steps=1000)
    with tempfile.TemporaryDirectory() as tmp:
        synthesize(robot, variants, seed, tmp, include_base=False)
        times, cpu = {}, {}
        for workers in (1, 2):
            out = f"{tmp}/w{workers}"
            label_dataset(tmp, budget, seed=seed, workers=workers, progress=False, out=out)   # warm-up pool
            for path in Path(out, "labels").glob("*.json"):
                path.unlink()
            t = time.perf_counter()
            labels = label_dataset(tmp, budget, seed=seed, workers=workers, progress=False, out=out)
            times[workers] = time.perf_counter() - t
            cpu[workers] = sum(v["seconds"] for v in labels.values())   # as each worker measured it
        steps = sum(v["sim_steps"] for v in labels.values())
    return {"labelling_robot": robot, "labelling_variants": variants,
            "labelling_steps_per_s_per_worker": steps / times[1], "labelling_speedup_2_workers": times[1] / times[2],
            "labelling_seconds_per_variant": times[1] / variants,
            "labelling_per_variant_slowdown_2_workers": cpu[2] / cpu[1]}


def meta_cost(datasets: list[str], variants: list[str] | None = None,
              robots: tuple[str, ...] = ("franka", "kuka", "laikago"), seed: int = 0) -> dict:
    """Train the per-joint meta-network on `datasets` (as `lfpid meta-train`, 500 epochs at most with
    early stopping) and time it, then the inference latency per robot (`MetaModel.latency_us`).
    `variants` names each dataset's variants folder when the labels were written elsewhere."""
    from .dataset import load_dataset
    from .meta import TrainConfig, train
    samples = load_dataset(datasets, variants)
    t = time.perf_counter()
    model = train(samples, TrainConfig(seed=seed))
    seconds = time.perf_counter() - t
    return {"meta_samples": len(samples), "meta_epochs": model.history["epochs"], "meta_train_seconds": seconds,
            **{f"meta_latency_us_{r}": model.latency_us(load_robot(r)) for r in robots}}


def ppo_fps(robot: str = "franka", rollouts: int = 2, seed: int = 0) -> dict:
    """PPO with the paper's configuration (8 environments x 2048 steps, batch 256, 10 epochs,
    [256, 256] networks) on `robot` for `rollouts` updates, without validation episodes: environment
    steps per second, and the wall time split between collecting rollouts and updating."""
    from .adapt_env import initial_theta
    from .ppo import PPOConfig, train_ppo
    r = load_robot(robot)
    config = PPOConfig(validation_episodes=0, seed=seed)
    config = replace(config, total_steps=rollouts * config.rollout_steps)
    rec = train_ppo(r, initial_theta(r), "scales", config).record
    return {"ppo_robot": r.name, "ppo_steps": rec["timesteps"], "ppo_fps": rec["fps"],
            "ppo_collect_seconds": rec["collect_seconds"], "ppo_update_seconds": rec["update_seconds"]}
