"""`lfpid bench`: closed-loop throughput of PID and LF-PID measured side by side in one process."""
from __future__ import annotations

import time

import numpy as np

from . import bullet
from .controller import Controller, manual_fuzzy_theta
from .robots import load_robot
from .simulation import random_reference, rollout


def _eval_us(ctl: Controller, n: int, repeats: int = 20000) -> float:
    rng = np.random.default_rng(0)
    e, de = rng.normal(0, 0.05, n), rng.normal(0, 0.5, n)
    ctl.step(e, de)
    t = time.perf_counter()
    for _ in range(repeats):
        ctl.step(e, de)
    return (time.perf_counter() - t) / repeats * 1e6


def bench(robot: str = "franka", steps: int = 2400, rounds: int = 5, seed: int = 0) -> dict:
    """PID and LF-PID loops on the same robot and reference, interleaved `rounds` times; medians.

    The LF-PID runs the manual fuzzy rule table (all 27 rules active), so the fuzzy inference is
    really evaluated at every step.
    """
    r = load_robot(robot)
    ref = random_reference(r, np.random.default_rng(seed))
    make = {"pid": lambda: Controller.pid(r), "lfpid": lambda: Controller.lfpid(r, manual_fuzzy_theta(r.n_dof))}
    rates: dict[str, list[float]] = {k: [] for k in make}
    with bullet.client() as cid:
        for k in make:                      # warm-up: compile kernels, load meshes
            rollout(r, make[k](), ref, 10, cid=cid)
        for _ in range(rounds):
            for k in make:
                ctl = make[k]()
                t = time.perf_counter()
                trace = rollout(r, ctl, ref, steps, cid=cid)
                rates[k].append(trace.steps / (time.perf_counter() - t))
    pid, lf = float(np.median(rates["pid"])), float(np.median(rates["lfpid"]))
    return {
        "robot": r.name, "n_dof": r.n_dof, "steps": steps, "rounds": rounds,
        "pid_loop_steps_per_s": pid, "lfpid_loop_steps_per_s": lf, "ratio": lf / pid,
        "pid_eval_us": _eval_us(make["pid"](), r.n_dof), "lfpid_eval_us": _eval_us(make["lfpid"](), r.n_dof),
    }
