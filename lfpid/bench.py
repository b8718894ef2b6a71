"""`lfpid bench`: closed-loop throughput of PID and LF-PID measured side by side in one process."""
from __future__ import annotations

import cProfile
import pstats
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from . import bullet, seeds
from .adapt_env import AdaptEnv, initial_theta
from .baselines import ziegler_nichols
from .cache import store
from .profile import Budget
from .controller import Controller, manual_fuzzy_theta, step_latency_us
from .dataset import load_dataset
from .robots import load_robot
from .simulation import Plant, rollout
from .references import random_reference
from .robustness import book_controllers, sweep_cell
from .scenarios import SCENARIOS
from .synthesis import synthesize

#: The project's throughput goals (`lfpid bench`, chapter 10's table): a labelling evaluation and a
#: sweep cell as shares of the plain PID loop timed beside them, and PPO's environment steps/s.
GOALS = {"labelling_ratio": 0.6, "sweep_ratio": 0.5, "ppo_fps": 1300.0}


def bench(spec: str = "franka", steps: int = 1200, rounds: int = 21, seed: int = 0) -> dict:
    """PID and LF-PID loops on the same robot, plant and reference, in adjacent pairs, `rounds` times.

    The machine is shared and its speed drifts by tens of percent within seconds, so the ratio is the
    median of the per-pair ratios (each pair run back to back, in alternating order), not a ratio of
    separate medians. The LF-PID runs the manual fuzzy rule table (all 27 rules active), so the
    fuzzy inference is really evaluated at every step.
    """
    robot = load_robot(spec)
    ref = random_reference(robot, seeds.evaluation(seed))
    make = {"pid": lambda: Controller.pid(robot), "lfpid": lambda: Controller.lfpid(robot, manual_fuzzy_theta(robot.n_dof))}
    rates: dict[str, list[float]] = {k: [] for k in make}
    with bullet.client() as cid:
        plant = Plant(robot, cid)               # loaded once: a URDF load costs more than the loop
        for k in make:                      # warm-up: compile kernels
            rollout(robot, make[k](), ref, 10, plant=plant)
        for i in range(rounds):
            for k in (("pid", "lfpid") if i % 2 == 0 else ("lfpid", "pid")):
                ctl = make[k]()
                t = time.perf_counter()
                trace = rollout(robot, ctl, ref, steps, plant=plant)
                rates[k].append(trace.steps / (time.perf_counter() - t))
    pid, lf = float(np.median(rates["pid"])), float(np.median(rates["lfpid"]))
    return {
        "robot": robot.name, "n_dof": robot.n_dof, "steps": steps, "rounds": rounds,
        "pid_loop_steps_per_s": pid, "lfpid_loop_steps_per_s": lf,
        "ratio": float(np.median(np.array(rates["lfpid"]) / np.array(rates["pid"]))),
        "pid_eval_us": step_latency_us(make["pid"]()), "lfpid_eval_us": step_latency_us(make["lfpid"]()),
    }


def labelling_bench(spec: str = "kuka", steps: int = 2000, rounds: int = 9, seed: int = 0) -> dict:
    """One evaluation of the labelling's objective (`labelling.Objective.score`: the controller
    built from a theta, the run on the variant's labelling reference, its RMSE) against the plain
    PID loop on the same plant and reference, in adjacent pairs in alternating order, `rounds`
    times; the ratio is the median of the per-pair ratios, as in `bench`. The theta is the manual
    fuzzy-PID's, so every rule of the table is evaluated at every step."""
    from .labelling import Objective, labelling_reference  # scipy.optimize: only the labelling benches need it
    robot = load_robot(spec)
    ref = labelling_reference(robot, seed, robot.name)
    theta = manual_fuzzy_theta(robot.n_dof)
    rates: dict[str, list[float]] = {"labelling": [], "pid": []}
    with bullet.client() as cid:
        plant = Plant(robot, cid)
        obj = Objective(robot, ref, steps, plant)

        def label() -> float:
            before, t = obj.sim_steps, time.perf_counter()
            obj.score(theta)
            return (obj.sim_steps - before) / (time.perf_counter() - t)

        def pid() -> float:
            ctl = Controller.pid(robot)                 # the loop alone, as in `bench`
            t = time.perf_counter()
            return rollout(robot, ctl, ref, steps, plant=plant).steps / (time.perf_counter() - t)
        label(), pid()                                              # warm-up
        for i in range(rounds):
            for k in (("labelling", "pid") if i % 2 == 0 else ("pid", "labelling")):
                rates[k].append(label() if k == "labelling" else pid())
    lab, pid_rate = np.array(rates["labelling"]), np.array(rates["pid"])
    return {"labelling_bench_robot": robot.name, "labelling_eval_steps_per_s": float(np.median(lab)),
            "labelling_pid_loop_steps_per_s": float(np.median(pid_rate)),
            "labelling_ratio": float(np.median(lab / pid_rate))}


def labelling_speedup(spec: str = "kuka", variants: int = 4, seed: int = 0, budget=None) -> dict:
    """Label the same `variants` variants with 1 and with 2 workers (joblib), timing both.

    Returns simulated steps per second per worker (1-worker run), the 2-worker speedup, the
    seconds per variant at this budget, and how much longer each variant takes when two run at once.
    """
    from .labelling import label_dataset  # scipy.optimize: only the labelling benches need it
    budget = budget or Budget(population=6, generations=3, polish_evals=6, steps=1000)
    with tempfile.TemporaryDirectory() as tmp:
        synthesize(spec, variants, seed, tmp, include_base=False)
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
    return {"labelling_robot": spec, "labelling_variants": variants,
            "labelling_steps_per_s_per_worker": steps / times[1], "labelling_speedup_2_workers": times[1] / times[2],
            "labelling_seconds_per_variant": times[1] / variants,
            "labelling_per_variant_slowdown_2_workers": cpu[2] / cpu[1]}


def meta_cost(datasets: list[str], variants: list[str] | None = None,
              robots: tuple[str, ...] = ("franka", "kuka", "laikago"), seed: int = 0) -> dict:
    """Train the per-joint meta-network on `datasets` (as `lfpid meta-train`, 500 epochs at most with
    early stopping) and time it, then the inference latency per robot (`MetaModel.latency_us`).
    `variants` names each dataset's variants folder when the labels were written elsewhere."""
    from .meta import TrainConfig, train  # torch: only this bench needs it
    samples = load_dataset(datasets, variants)
    t = time.perf_counter()
    model = train(samples, TrainConfig(seed=seed))
    seconds = time.perf_counter() - t
    return {"meta_samples": len(samples), "meta_epochs": model.history["epochs"], "meta_train_seconds": seconds,
            **{f"meta_latency_us_{r}": model.latency_us(load_robot(r)) for r in robots}}


def ppo_fps(spec: str = "franka", rollouts: int = 2, seed: int = 0) -> dict:
    """PPO with the paper's configuration (8 environments x 2048 steps, batch 256, 10 epochs,
    [256, 256] networks) on `robot` for `rollouts` updates, without validation episodes: environment
    steps per second, and the wall time split between collecting rollouts and updating."""
    from .ppo import PPOConfig, train_ppo  # torch, stable_baselines3: only the PPO bench needs them
    robot = load_robot(spec)
    config = PPOConfig(validation_episodes=0, seed=seed)
    config = replace(config, total_steps=rollouts * config.rollout_steps)
    rec = train_ppo(robot, initial_theta(robot), "scales", config).record
    return {"ppo_robot": robot.name, "ppo_steps": rec["timesteps"], "ppo_fps": rec["fps"],
            "ppo_collect_seconds": rec["collect_seconds"], "ppo_update_seconds": rec["update_seconds"]}


#: What a sweep cell spends its time on, by the function that spends it (`sweep_breakdown`): the
#: parts of a step, and the cell's setup (robot load, policy load), first match wins.
PARTS = {
    "cell setup": ("loadURDF", "calculateInverseDynamics", "calculateMassMatrix", "getJointInfo", "getDynamicsInfo",
                   "save_util", "zipfile", "serialization", "_load_from_file"),
    "simulation": ("stepSimulation", "setJointMotorControlArray"),
    "state read": ("getJointStates", "_errors", "sense"),
    "controller": ("controller.py",),
    "policy": ("policy.py", "torch", "stable_baselines3"),
    "disturbance": ("scenarios.py", "applyExternalForce", "changeDynamics"),
}


def _part(func: tuple[str, int, str]) -> str:
    path, _, name = func
    for part, keys in PARTS.items():
        if any(k in name or k in path for k in keys):
            return part
    return "bookkeeping"


def _sweep_controllers(robot, tmp: str, seed: int):
    """The book's four sweep controllers on `robot`, with an untrained policy of the paper's network
    size saved to `tmp` (inference costs the same as a trained one's)."""
    from stable_baselines3 import PPO  # stable_baselines3: only the sweep bench needs it

    from .ppo import PPOConfig  # torch, stable_baselines3: only the sweep bench needs them
    theta = manual_fuzzy_theta(robot.n_dof)
    env = AdaptEnv(robot, params=theta, episode_steps=10)
    arch = list(PPOConfig().net_arch)
    from .ppo import save_model  # torch, stable_baselines3: only the sweep bench needs them
    save_model(PPO("MlpPolicy", env, device="cpu", seed=seed, policy_kwargs={"net_arch": {"pi": arch, "vf": arch}}),
               Path(tmp) / "best_model.zip")
    store(Path(tmp) / "result.json", {}, "bench", files=[Path(tmp) / "best_model.zip"])   # as a training run records it
    env.close()
    return book_controllers(robot, theta.pack(), f"{tmp}/best_model.zip", ziegler_nichols(robot, seed=seed).gains)


def sweep_breakdown(cell, steps: int) -> dict[str, float]:
    """The share of a sweep cell's time in each part of `PARTS` (and "bookkeeping": the rest), from
    cProfile's own time per function; a builtin no part names (numpy's) counts to its callers' parts.
    The profiler slows every call alike, so shares, not times."""
    prof = cProfile.Profile()
    prof.runcall(cell, steps)
    share: dict[str, float] = dict.fromkeys([*PARTS, "bookkeeping"], 0.0)
    for func, (_, _, tottime, _, callers) in pstats.Stats(prof).stats.items():
        part = _part(func)
        if part == "bookkeeping" and func[0] == "~" and callers:     # a numpy builtin: its caller's part
            for caller, (_, _, tt, _) in callers.items():
                share[_part(caller)] += tt
        else:
            share[part] += tottime
    total = sum(share.values())
    return {k: v / total for k, v in share.items()}


def sweep_bench(spec: str = "franka", steps: int = 2400, rounds: int = 10, seed: int = 0, episodes: int = 2) -> dict:
    """The robustness sweep's throughput against the plain PID loop and the bare simulation step, in
    adjacent pairs, `rounds` times (ratios: medians of per-pair ratios, as `bench`).

    A sweep cell runs the book's four controllers (Meta-LF-PID, Meta-LF-PID+RL with a policy of
    the paper's size, Z-N, manual fuzzy-PID) for `episodes` episodes of `steps` (the default
    profile's cell) through `robustness.sweep_cell`, setup included, under each disturbance
    scenario in turn, round by round, as the sweep runs them all: its steps per second are per
    core, as the sweep's cells run one per core. The floor (`floor_loop`) is the fastest any
    Python loop through PyBullet can sense and act. The breakdown is `sweep_breakdown`'s, on a cell
    of the last scenario (mixed: every disturbance at once).
    """
    robot = load_robot(spec)
    ref = random_reference(robot, seeds.evaluation(seed))
    with tempfile.TemporaryDirectory() as tmp:
        specs = _sweep_controllers(robot, tmp, seed)

        def cell(n: int, scenario: str = SCENARIOS[-1]) -> float:
            t = time.perf_counter()
            sweep_cell(robot.urdf, specs, scenario, seed, episodes, n, pipeline=0)
            return len(specs) * episodes * n / (time.perf_counter() - t)
        rates: dict[str, list[float]] = {"sweep": [], "pid": [], "raw": [], "floor": []}
        with bullet.client() as cid:
            plant = Plant(robot, cid)

            def pid() -> float:
                t = time.perf_counter()
                trace = rollout(robot, Controller.pid(robot), ref, steps, plant=plant)
                return trace.steps / (time.perf_counter() - t)

            def raw() -> float:
                plant.reset(robot.nominal, np.zeros(robot.n_dof))
                t = time.perf_counter()
                for _ in range(steps):
                    bullet.pb.stepSimulation(physicsClientId=cid)
                return steps / (time.perf_counter() - t)

            def floor() -> float:
                return floor_loop(plant, steps)
            cell(10), pid(), raw(), floor()                          # warm-up
            for i in range(rounds):
                order = (("sweep", cell), ("pid", pid), ("raw", raw), ("floor", floor))
                for k, f in order if i % 2 == 0 else order[::-1]:
                    rates[k].append(f(steps, SCENARIOS[i % len(SCENARIOS)]) if k == "sweep" else f())
        breakdown = sweep_breakdown(cell, steps)
    sweep, pid_rate, raw_rate, floor_rate = (np.array(rates[k]) for k in ("sweep", "pid", "raw", "floor"))
    return {"sweep_robot": robot.name, "sweep_scenarios": list(SCENARIOS), "sweep_steps": steps, "sweep_episodes": episodes,
            "sweep_rounds": rounds,
            "sweep_steps_per_s_per_core": float(np.median(sweep)), "pid_loop_steps_per_s": float(np.median(pid_rate)),
            "raw_step_per_s": float(np.median(raw_rate)), "floor_steps_per_s": float(np.median(floor_rate)),
            "sweep_ratio": float(np.median(sweep / pid_rate)), "pid_to_raw_ratio": float(np.median(pid_rate / raw_rate)),
            "sweep_to_floor": float(np.median(sweep / floor_rate)), "pid_to_floor": float(np.median(pid_rate / floor_rate)),
            "sweep_breakdown": breakdown}


def floor_loop(plant: Plant, steps: int) -> float:
    """Control periods per second of the simulator calls no Python control loop can avoid, with
    nothing between them: command the joint torques, step, read the joint states. Any loop that
    senses and acts every period through PyBullet's API runs at most this fast (steps/s)."""
    r, cid, body = plant.robot, plant.cid, plant.body
    joints, zeros, pb = r.joint_indices, [0.0] * r.n_dof, bullet.pb
    plant.torque_ready()
    plant.reset(r.nominal, np.zeros(r.n_dof))
    t = time.perf_counter()
    for _ in range(steps):
        pb.setJointMotorControlArray(body, joints, pb.TORQUE_CONTROL, forces=zeros, physicsClientId=cid)
        pb.stepSimulation(physicsClientId=cid)
        pb.getJointStates(body, joints, physicsClientId=cid)
    return steps / (time.perf_counter() - t)
