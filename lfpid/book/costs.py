"""What the method costs: the budget table of App C and the paper profile projected from measured speeds."""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from ..bench import GOALS
from ..profile import Profile, load_profile

if TYPE_CHECKING:
    from ..labels import Label


#: The cores the project's wall-time goals are set on.
GOAL_CORES = 2
#: The wall-time goals, each an upper bound: the default book built from scratch on GOAL_CORES
#: cores (min), and the paper profile projected onto them (h, C39's measured field).
WALL_GOALS = {"default_build_minutes": 15.0, "paper_hours_2_cores": 6.0}


def throughput_goals(labelling: dict, ppo: dict, robustness: dict, build_minutes: float | None = None,
                     paper_hours: float | None = None) -> list[dict]:
    """The goals of `GOALS` (at least) against what chapters 03, 06 and 07 measured (their
    summaries), then those of `WALL_GOALS` (at most) that are given: the default build's wall
    minutes and the paper profile's projected hours on 2 cores. Rows {stage, figure, measured,
    goal, met}. A figure a summary lacks is measured NaN, not met."""
    main = [v["fps"] for k, v in ppo["runs"].items() if k.startswith("main/")]
    measured = {"labelling_ratio": labelling.get("labelling_ratio", math.nan),
                "sweep_ratio": robustness["sweep"].get("sweep_ratio", math.nan),
                "ppo_fps": float(np.mean(main)) if main else math.nan}
    what = {"labelling_ratio": ("labelling", "an evaluation's steps/s over the PID loop's"),
            "sweep_ratio": ("robustness sweep", "a cell's steps/s over the PID loop's"),
            "ppo_fps": ("PPO", "environment steps/s of a platform run"),
            "default_build_minutes": ("the default book", "wall minutes from scratch, at most"),
            "paper_hours_2_cores": ("the paper profile", "projected hours on 2 cores, at most")}
    rows = [{"stage": what[k][0], "figure": what[k][1], "measured": measured[k], "goal": g,
             "met": bool(measured[k] >= g)} for k, g in GOALS.items()]
    for k, value in (("default_build_minutes", build_minutes), ("paper_hours_2_cores", paper_hours)):
        if value is not None:
            rows.append({"stage": what[k][0], "figure": what[k][1], "measured": value, "goal": WALL_GOALS[k],
                         "met": bool(value <= WALL_GOALS[k])})
    return rows


def cores() -> int:
    """The cores of this machine, onto which the paper profile is projected."""
    return os.cpu_count() or 1


def chapter_minutes(timings: dict[str, float], skip: str = "") -> dict[str, float]:
    """Each chapter's wall minutes from the book pipeline's timings.json (seconds by stage), in
    stage order, without `skip` (the chapter asking), and their "total"."""
    out = {st: timings[st] / 60 for st in sorted(timings) if st != skip}
    return {**out, "total": sum(out.values())}


def method_costs(labels: list[Label], workers: int, train_seconds: float, latency_us: float,
                 platform_labels: dict[str, Label], zn_steps: dict[str, int]) -> list[dict]:
    """App C's budget rows: simulated control periods, objective evaluations, cores and wall time.

    Meta-LF-PID pays offline once (labelling every variant, `labels`, on `workers` cores; then
    training) and one inference per new platform (`latency_us`); DE (the platform's own label,
    `platform_labels`) and Z-N (`zn_steps` simulated) pay on every platform. The wall time of a
    parallel stage is its CPU time over its workers.
    """
    rows = [
        {"method": "Meta-LF-PID: label the dataset (offline, once)", "simulated steps": sum(x.sim_steps for x in labels),
         "evaluations": sum(x.evals for x in labels), "cores": workers,
         "wall seconds": sum(x.seconds for x in labels) / workers},
        {"method": "Meta-LF-PID: train the network (offline, once)", "simulated steps": 0,
         "evaluations": 0, "cores": 1, "wall seconds": train_seconds},
        {"method": "Meta-LF-PID: tune a new platform", "simulated steps": 0, "evaluations": 1, "cores": 1,
         "wall seconds": latency_us * 1e-6},
    ]
    for r, lab in platform_labels.items():
        rows.append({"method": f"DE on the platform ({r})", "simulated steps": lab.sim_steps,
                     "evaluations": lab.evals, "cores": 1, "wall seconds": lab.seconds})
        rows.append({"method": f"Z-N ({r})", "simulated steps": zn_steps[r], "evaluations": np.nan,
                     "cores": 1, "wall seconds": np.nan})
    rows.append({"method": "manual fuzzy-PID", "simulated steps": 0, "evaluations": 0, "cores": 0, "wall seconds": 0.0})
    return rows


def sweep_projection(steps: int, core_seconds: float, paper: Profile, platforms: int, scenarios: int,
                     controllers: int, on_cores: int, speedup: float | None = None) -> dict:
    """The robustness sweep's throughput (simulated steps per core-second, as each cell timed
    itself) and the hours the paper profile's sweep would take on `on_cores` cores: at the
    `speedup` measured on them (`measured_speedup`), or, not measured, with every core busy."""
    rate = steps / core_seconds
    r = paper.robustness
    paper_steps = platforms * scenarios * r.seeds * r.episodes * r.steps * controllers
    return {"steps_per_second_per_core": rate, "paper_profile_steps": paper_steps, "speedup": speedup,
            "paper_projected_hours": paper_steps / (rate * (speedup or on_cores)) / 3600}


@dataclass(frozen=True)
class SweepCost:
    """What chapter 07's robustness sweep cost, and what it projects for the paper profile.

    :param steps: the control periods the sweep simulated, over every episode
    :param core_seconds: the cells' summed seconds, each as its cell timed itself on its core
    :param wall_seconds: the sweep's wall time in this execution (cells read from disk cost none)
    :param cores: this machine's cores (`cores`), onto which the paper profile is projected
    :param projection: `sweep_projection`: the throughput, the measured speedup (None when too few
        cells ran) and the paper profile's steps and projected hours
    """

    steps: int
    core_seconds: float
    wall_seconds: float
    cores: int
    projection: dict

    def table(self) -> pd.DataFrame:
        """The one-row table the chapter shows."""
        p, n = self.projection, self.cores
        return pd.DataFrame([{"simulated steps": self.steps, "core-seconds": self.core_seconds,
                              "wall (s), this execution": self.wall_seconds,
                              "steps / s / core": p["steps_per_second_per_core"], f"speedup on {n} cores": p["speedup"],
                              "paper profile steps": p["paper_profile_steps"],
                              f"paper profile, projected hours on {n} cores": p["paper_projected_hours"]}])

    def summary(self, bench: dict) -> dict:
        """The chapter summary's "sweep" figures (what chapter 10 projects from), with those of
        `bench.sweep_bench`'s result `bench` that `throughput_goals` and `paper_projection` read."""
        return {"steps": self.steps, "wall_seconds": self.wall_seconds, "core_seconds": self.core_seconds,
                "cores": self.cores, **self.projection, **{k: bench[k] for k in BENCH_KEYS}}


#: The figures of `bench.sweep_bench` a sweep's summary keeps.
BENCH_KEYS = ("sweep_ratio", "pid_loop_steps_per_s", "raw_step_per_s", "floor_steps_per_s", "sweep_to_floor",
              "pid_to_floor", "sweep_breakdown")


def sweep_cost(records: list[dict], steps: int, wall_seconds: float, platforms: int, scenarios: int, controllers: int,
               workers: int) -> SweepCost:
    """The `SweepCost` of a sweep whose cell `records` simulated `steps` control periods in
    `wall_seconds`, `platforms` x `scenarios` x `controllers` as the paper profile's is, projected
    onto this machine's cores at the speedup the cells reached on `workers` (`measured_speedup`)."""
    core_seconds = sum(rec["seconds"] for rec in records)     # each cell runs on one core
    projection = sweep_projection(steps, core_seconds, load_profile("paper"), platforms, scenarios, controllers,
                                  cores(), measured_speedup(records, workers))
    return SweepCost(steps, core_seconds, wall_seconds, cores(), projection)


@dataclass(frozen=True)
class LoopSpeeds:
    """A sweep cell's speed beside the plain PID loop (`bench.sweep_bench`), as chapter 07's prose
    says it, glued whole (`Chapter.glue_record`).

    :param bench_robot: the robot timed
    :param sweep_ratio: a cell's steps per second over the PID loop's
    :param pid_to_raw: the PID loop's steps per second over the bare simulation step's
    :param pid_to_floor: the PID loop's over the floor loop's (`bench.floor_loop`: the simulator calls alone)
    :param sweep_to_floor: a cell's over the floor loop's
    :param share: a cell's time by part (`bench.PARTS`): simulation, state (read), controller,
        policy, disturbance, and the rest (the episode's bookkeeping and the cell's setup)
    """

    bench_robot: str
    sweep_ratio: float
    pid_to_raw: float
    pid_to_floor: float
    sweep_to_floor: float
    share: dict[str, float]


def loop_speeds(bench: dict) -> LoopSpeeds:
    """`LoopSpeeds` from `bench.sweep_bench`'s result `bench`."""
    parts = bench["sweep_breakdown"]
    return LoopSpeeds(bench["sweep_robot"], bench["sweep_ratio"], bench["pid_to_raw_ratio"], bench["pid_to_floor"],
                      bench["sweep_to_floor"],
                      {"simulation": parts["simulation"], "state": parts["state read"], "controller": parts["controller"],
                       "policy": parts["policy"], "disturbance": parts["disturbance"],
                       "rest": parts["bookkeeping"] + parts["cell setup"]})


def measured_speedup(records: list[dict | Label], workers: int) -> float | None:
    """How many cores a parallel stage kept busy, measured on its units (labels, and the records of
    PPO runs and sweep cells, each with its own `seconds` and the `finished` time.time() it ended at):
    their summed seconds over the time in which at least one of them ran (the union of their
    intervals). A gap in which none ran (between the execution that ran some units and the one that
    resumed the rest) does not count, so a stage read back from disk reports the figure it was
    measured at. None if no more than `workers` units ran: too few to fill the cores even once."""
    ends = [(r["seconds"], r["finished"]) if isinstance(r, dict) else (r.seconds, r.finished)
            for r in records if not isinstance(r, dict) or "finished" in r]
    timed = sorted((f - s, f) for s, f in ends)
    if len(timed) <= workers:
        return None
    busy, (start, end) = 0.0, timed[0]
    for s, f in timed[1:]:
        if s > end:                                   # nothing ran in between: a new busy period
            busy, start = busy + end - start, s
        end = max(end, f)
    busy += end - start
    return sum(f - s for s, f in timed) / busy if busy > 0 else None


def amdahl(speedup: float, workers: int, cores: int) -> float:
    """The speedup on `cores` of a stage measured at `speedup` on `workers`, by Amdahl's law: the
    serial share s that the measurement implies, s = (workers / speedup - 1) / (workers - 1) in
    [0, 1], gives 1 / (s + (1 - s) / cores). At `cores` == `workers` it returns the measurement
    (capped at `workers`)."""
    s = min(max((workers / speedup - 1) / (workers - 1), 0.0), 1.0)
    return 1.0 / (s + (1.0 - s) / cores)


def paper_projection(labelling: dict, ppo: dict, robustness: dict, paper_sizes: Profile, workers: int,
                     on_cores: tuple[int, ...] = (2, 8)) -> list[dict]:
    """Hours the paper profile would take on each of `on_cores` cores, per long stage, from what
    was measured at another profile: the throughput of one unit (chapter 03: simulated steps per
    second per worker, and the share of a run's steps its evaluations simulated; chapter 06: each
    platform run's environment steps per second; chapter 07: the sweep's steps per second per
    core), and the speedup each stage reached on `workers` cores (`measured_speedup`, "speedup" in
    each summary), carried to other core counts by `amdahl`. A stage whose speedup was not
    measured (its units were read from disk) is projected as if it kept every core busy, and its
    row says so (NaN speedup).

    The floor: a simulating stage's unit runs at a share of the simulator floor (`bench.floor_loop`,
    timed beside the PID loop in chapter 07's `sweep_bench`): the sweep at its `sweep_to_floor`,
    labelling at its `labelling_ratio` (over the PID loop) times the loop's `pid_to_floor`. Its hours
    at the floor are its hours times that share: what it would take if every control period cost
    only the simulator calls. PPO is bound by the network's training, not the simulator: its floor
    hours are its hours (NaN share).

    Returns rows {stage, size, throughput, core hours, speedup on `workers` (measured), "hours on N
    cores" for each N, "share of the floor", and "hours on N cores at the floor" for the first N}."""
    pl = paper_sizes.labelling.budget
    variants = len(paper_sizes.synthesis.robots) * (paper_sizes.synthesis.count + 1)
    # the share of its steps an evaluation simulated: runs stop at divergence, or once lost
    share = labelling["sim_steps_per_variant"] / (labelling["evals_per_variant"] * labelling["budget"]["steps"])
    pa = paper_sizes.ppo_adaptation
    fps = sum(v["fps"] for k, v in ppo["runs"].items() if k.startswith("main/")) / len(pa.robots)
    ppo_steps = (len(pa.robots) * (pa.total_steps + pa.spot_steps) + pa.scratch_steps
                 + 3 * len(pa.ablation_seeds) * pa.ablation_steps)
    rob, sweep = paper_sizes.robustness, robustness["sweep"]
    stages = [
        ("labelling", f"{variants} variants x {pl.evals} evaluations x {pl.steps} steps x {share:.2f} simulated",
         f"{labelling['steps_per_s_per_worker']:.0f} steps/s per worker",
         variants * pl.evals * pl.steps * share / labelling["steps_per_s_per_worker"], labelling.get("speedup")),
        ("PPO", f"{ppo_steps:,} environment steps", f"{fps:.0f} steps/s per run", ppo_steps / fps, ppo.get("speedup")),
        ("robustness sweep", f"{rob.seeds} seeds x 5 scenarios x {rob.episodes} episodes x {rob.steps:,} steps x "
                             "4 controllers", f"{sweep['steps_per_second_per_core']:.0f} steps/s per core",
         sweep["paper_profile_steps"] / sweep["steps_per_second_per_core"], sweep.get("speedup")),
    ]
    floor = {"labelling": labelling.get("labelling_ratio", math.nan) * sweep.get("pid_to_floor", math.nan),
             "PPO": math.nan, "robustness sweep": sweep.get("sweep_to_floor", math.nan)}
    rows = []
    for stage, size, throughput, core_seconds, speedup in stages:
        row = {"stage": stage, "size": size, "throughput": throughput, "core hours": core_seconds / 3600,
               f"speedup on {workers} (measured)": math.nan if speedup is None else speedup}
        for n in on_cores:
            row[f"hours on {n} cores"] = core_seconds / (n if speedup is None else amdahl(speedup, workers, n)) / 3600
        row["share of the floor"] = floor[stage]
        row[f"hours on {on_cores[0]} cores at the floor"] = row[f"hours on {on_cores[0]} cores"] * (
            1.0 if stage == "PPO" else floor[stage])
        rows.append(row)
    return rows
