"""What the method costs: the budget table of App C and the paper profile projected from measured speeds."""
from __future__ import annotations

import os

import numpy as np

from .config import Profile


def cores() -> int:
    """The cores of this machine, onto which the paper profile is projected."""
    return os.cpu_count() or 1


def chapter_minutes(timings: dict[str, float], skip: str = "") -> dict[str, float]:
    """Each chapter's wall minutes from the book pipeline's timings.json (seconds by stage), in
    stage order, without `skip` (the chapter asking), and their "total"."""
    out = {st: timings[st] / 60 for st in sorted(timings) if st != skip}
    return {**out, "total": sum(out.values())}


def method_costs(labels: list[dict], workers: int, train_seconds: float, latency_us: float,
                 platform_labels: dict[str, dict], zn_steps: dict[str, int]) -> list[dict]:
    """App C's budget rows: simulated control periods, objective evaluations, cores and wall time.

    Meta-LF-PID pays offline once (labelling every variant, `labels`, on `workers` cores; then
    training) and one inference per new platform (`latency_us`); DE (the platform's own label,
    `platform_labels`) and Z-N (`zn_steps` simulated) pay on every platform. The wall time of a
    parallel stage is its CPU time over its workers.
    """
    rows = [
        {"method": "Meta-LF-PID: label the dataset (offline, once)", "simulated steps": sum(x["sim_steps"] for x in labels),
         "evaluations": sum(x["evals"] for x in labels), "cores": workers,
         "wall seconds": sum(x["seconds"] for x in labels) / workers},
        {"method": "Meta-LF-PID: train the network (offline, once)", "simulated steps": 0,
         "evaluations": 0, "cores": 1, "wall seconds": train_seconds},
        {"method": "Meta-LF-PID: tune a new platform", "simulated steps": 0, "evaluations": 1, "cores": 1,
         "wall seconds": latency_us * 1e-6},
    ]
    for r, lab in platform_labels.items():
        rows.append({"method": f"DE on the platform ({r})", "simulated steps": lab["sim_steps"],
                     "evaluations": lab["evals"], "cores": 1, "wall seconds": lab["seconds"]})
        rows.append({"method": f"Z-N ({r})", "simulated steps": zn_steps[r], "evaluations": np.nan,
                     "cores": 1, "wall seconds": np.nan})
    rows.append({"method": "manual fuzzy-PID", "simulated steps": 0, "evaluations": 0, "cores": 0, "wall seconds": 0.0})
    return rows


def sweep_projection(steps: int, core_seconds: float, paper: Profile, platforms: int, scenarios: int,
                     controllers: int, on_cores: int) -> dict:
    """The robustness sweep's throughput (simulated steps per core-second, as each cell timed
    itself) and the hours the paper profile's sweep would take on `on_cores` cores."""
    rate = steps / core_seconds
    r = paper.robustness
    paper_steps = platforms * scenarios * r.seeds * r.episodes * r.steps * controllers
    return {"steps_per_second_per_core": rate, "paper_profile_steps": paper_steps,
            "paper_projected_hours": paper_steps / (rate * on_cores) / 3600}


def paper_projection(labelling: dict, ppo: dict, robustness: dict, paper_sizes: Profile, on_cores: int) -> list[dict]:
    """Hours the paper profile would take on `on_cores` cores, per long stage, from the throughputs
    measured at another profile: the summaries of chapters 03 (labelling: steps/s per worker),
    06 (PPO: environment steps/s of each platform run) and 07 (the sweep's own projection).
    Each stage splits into independent units (labels, PPO runs, sweep cells), assumed to keep
    every core busy. Returns rows {stage, size, throughput, hours}."""
    pl = paper_sizes.labelling.budget
    evals = pl.evals
    variants = len(paper_sizes.synthesis.robots) * (paper_sizes.synthesis.count + 1)
    rate = labelling["steps_per_s_per_worker"]
    pa = paper_sizes.ppo_adaptation
    fps = sum(v["fps"] for k, v in ppo["runs"].items() if k.startswith("main/")) / len(pa.robots)
    ppo_steps = len(pa.robots) * pa.total_steps + pa.scratch_steps + 3 * len(pa.ablation_seeds) * pa.ablation_steps
    rob = paper_sizes.robustness
    sweep = robustness["sweep"]
    return [
        {"stage": "labelling", "size": f"{variants} variants x {evals} evaluations x {pl.steps} steps",
         "throughput": f"{rate:.0f} steps/s per worker", "hours": variants * evals * pl.steps / rate / on_cores / 3600},
        {"stage": "PPO", "size": f"{ppo_steps:,} environment steps", "throughput": f"{fps:.0f} steps/s per run",
         "hours": ppo_steps / (fps * on_cores) / 3600},
        {"stage": "robustness sweep", "size": f"{rob.seeds} seeds x 5 scenarios x {rob.episodes} episodes x "
                                              f"{rob.steps:,} steps x 4 controllers",
         "throughput": f"{sweep['steps_per_second_per_core']:.0f} steps/s per core",
         "hours": sweep["paper_projected_hours"] * sweep["cores"] / on_cores},
    ]
