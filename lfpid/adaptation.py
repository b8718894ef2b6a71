"""The RL adaptation study as the book runs it (Sec 3.2.2, Tables 2-4, D.1): its PPO jobs, their test runs, PPO from scratch.

PPO starts on each platform from the checked zero-shot prediction (`zero_shot_starts`). Every
run of the study is one `ppo.train_ppo` keyword dict (`ppo_jobs`): the main runs, the spot check
at the paper's budget, the run from the manual fuzzy-PID and the subset ablation's runs. The
chapter trains them all with `ppo.train_runs`; the functions here load the finished runs (a job
keys its stored run, so nothing is trained twice) and run their policies on the held-out test
references beside the zero-shot Meta-LF-PID (`on_test`, `subset_ablation_runs`, `from_scratch`).
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import NamedTuple

import pandas as pd

from . import seeds
from .adapt_env import ALPHA, SUBSETS, action_dim, initial_theta, observation_dim
from .controller import Theta
from .evaluation import Episode, comparison, evaluate, mean_terms, per_joint_rows, summary_row
from .ppo import Adaptation, PPOConfig, subset_ablation, train_ppo, training_divergence
from .robots import Robot
from .stability import divergence_checked

#: The reward's three penalties of Sec 3.2.2, with their weights, as the reward-terms table names them.
PENALTIES = (f"{ALPHA[0]:g} ||e|| / sqrt(n)", f"{ALPHA[1]:g} ||qd|| / sqrt(n)", f"{ALPHA[2]:g} ||a||")


class Start(NamedTuple):
    """Where PPO starts on one platform.

    :param theta: the zero-shot prediction after the stability check without its tracking bound
    :param backoff: the check's back-off of the prediction (1: used unchanged)
    """

    theta: Theta
    backoff: float


def zero_shot_starts(meta, bases: dict[str, Robot]) -> dict[str, Start]:
    """Per platform, `meta`'s prediction (a `meta.MetaModel`) through `stability.divergence_checked`."""
    return {r: Start(*divergence_checked(b, meta.predict(b))) for r, b in bases.items()}


def platform_table(bases: dict[str, Robot], starts: dict[str, Start]) -> pd.DataFrame:
    """One row per platform: its DOF, the start's back-off, the observation size and the action
    size of each subset of Table D.1."""
    return pd.DataFrame({r: {"DOF": b.n_dof, "stability back-off of the prediction": starts[r].backoff,
                             "observation (5n + d)": observation_dim(b.n_dof, "scales"),
                             **{f"action dim, {s}": action_dim(b.n_dof, s) for s in SUBSETS}}
                         for r, b in bases.items()}).T


def ppo_jobs(bases: dict[str, Robot], init: dict[str, Theta], config: PPOConfig, sizes, seed: int,
             out: Path) -> dict[tuple, dict]:
    """Every PPO run of the study, keyed by what it is, as `train_ppo` keywords with a folder under `out`.

    ("main", platform): the scales from `init` at `config`; ("spot", platform): the same at
    `sizes.spot_steps` (none when 0); ("scratch", first): the first platform's scales from the manual
    fuzzy-PID at `sizes.scratch_steps`; ("ablation", subset, s): the first platform's `subset` from
    `init` at `sizes.ablation_steps`, PPO seed `seeds.ppo_seed(seed, s)` for each of
    `sizes.ablation_seeds` (the paper's). `sizes` are chapter 06's (`profile.PPOAdaptation`); the
    ablations' platform is the first of `bases` (the paper: Franka).
    """
    first = next(iter(bases))
    jobs = {("main", r): {"robot": r, "theta": init[r], "subset": "scales", "config": config, "out": out / r}
            for r in bases}
    if sizes.spot_steps:
        jobs.update({("spot", r): {**jobs[("main", r)], "config": replace(config, total_steps=sizes.spot_steps),
                                   "out": out / f"spot-{r}"} for r in bases})
    jobs[("scratch", first)] = {"robot": first, "theta": initial_theta(bases[first]), "subset": "scales",
                                "config": replace(config, total_steps=sizes.scratch_steps),
                                "out": out / f"scratch-{first}"}
    for sub in SUBSETS:
        for s in sizes.ablation_seeds:
            jobs[("ablation", sub, s)] = {"robot": first, "theta": init[first], "subset": sub,
                                          "config": replace(config, total_steps=sizes.ablation_steps,
                                                            seed=seeds.ppo_seed(seed, s)),
                                          "out": out / f"ablation-{sub}-{s}"}
    return jobs


def finished(jobs: dict[tuple, dict], kind: str) -> dict[str, Adaptation]:
    """The finished runs of one kind of `ppo_jobs` ("main" or "spot"), by platform."""
    return {key[1]: train_ppo(**job) for key, job in jobs.items() if key[0] == kind}


def run_table(records: dict[tuple, dict]) -> pd.DataFrame:
    """The main runs' records (`ppo_jobs` key -> `train_runs` record), one row per platform: steps,
    time, speed, its split into collecting and updating, and the selected policy."""
    return pd.DataFrame({r: {"timesteps": rec["timesteps"], "minutes": rec["seconds"] / 60, "env steps/s": rec["fps"],
                             "collecting (s)": rec["collect_seconds"],
                             "updating (s)": rec["update_seconds"], "best at timestep": rec["best"]["timesteps"],
                             "best validation MAE (deg)": rec["best"]["mae_deg"]}
                         for (kind, r, *_), rec in records.items() if kind == "main"}).T


class OnTest(NamedTuple):
    """PPO's policies against the zero-shot Meta-LF-PID on the same test references.

    :param before: per platform the Meta-LF-PID episodes (theta fixed at the start)
    :param after: per platform the Meta-LF-PID+RL episodes (the policy adapting the scales)
    :param tables: per platform Tables 2 / 3 (`evaluation.comparison`)
    :param per_joint: Table 4's rows of every platform (`evaluation.per_joint_rows`)
    """

    before: dict[str, list[Episode]]
    after: dict[str, list[Episode]]
    tables: dict[str, dict]
    per_joint: list[dict]


def on_test(runs: dict[str, Adaptation], bases: dict[str, Robot], init: dict[str, Theta], test: list[int],
            episode_steps: int, before: dict[str, list[Episode]] | None = None) -> OnTest:
    """The `runs`' policies (by platform) and the fixed `init` on the `test` seeds' references;
    `before`: the fixed runs already evaluated there, reused."""
    if before is None:
        before = {r: evaluate(bases[r], init[r], test, episode_steps) for r in runs}
    after = {r: evaluate(bases[r], init[r], test, episode_steps, policy=runs[r].policy) for r in runs}
    return OnTest(before, after, {r: comparison(before[r], after[r]) for r in runs},
                  [row for r in runs for row in per_joint_rows(bases[r], before[r], after[r])])


def penalty_table(before: dict[str, list[Episode]], after: dict[str, list[Episode]]) -> pd.DataFrame:
    """The mean of each reward penalty per step (`PENALTIES`) over the test episodes, one row per
    platform and controller."""
    return pd.DataFrame([{"platform": r, "controller": name, **dict(zip(PENALTIES, mean_terms(eps)))}
                         for r in before for name, eps in (("Meta-LF-PID", before[r]), ("Meta-LF-PID+RL", after[r]))])


class SubsetAblation(NamedTuple):
    """Table D.1 as the book runs it.

    :param runs: one row per run: subset, its action dim, seed, test MAE and improvement over the
        test episodes stable for it and for Meta-LF-PID, its test divergence rate, those paired
        episodes, and `ppo.training_divergence`'s figures
    :param table: `ppo.subset_ablation` of those rows, one row per subset
    """

    runs: pd.DataFrame
    table: pd.DataFrame


def subset_ablation_runs(jobs: dict[tuple, dict], robot: Robot, test: list[int], before: list[Episode],
                         episode_steps: int) -> SubsetAblation:
    """The ("ablation", subset, seed) runs of `jobs`, in job order, on `robot` (the ablations'
    platform) and the `test` seeds, each paired with Meta-LF-PID's episodes there (`before`)."""
    rows = []
    for (kind, *rest), job in jobs.items():
        if kind != "ablation":
            continue
        run = train_ppo(**job)
        t = comparison(before, evaluate(robot, job["theta"], test, episode_steps, subset=job["subset"],
                                        policy=run.policy))
        rows.append({"subset": job["subset"], "dim": action_dim(robot.n_dof, job["subset"]), "seed": rest[1],
                     "test MAE (deg)": t["Meta-LF-PID+RL"]["MAE"], "improvement (%)": t["improvement (%)"]["MAE"],
                     "test divergence rate": t["Meta-LF-PID+RL"]["divergence rate"],
                     "paired test episodes": t["improvement (%)"]["paired episodes"], **training_divergence(run.out)})
    return SubsetAblation(pd.DataFrame(rows), subset_ablation(rows))


#: The rows of `from_scratch`'s table, in order: both starts and what PPO made of each.
SCRATCH_ROWS = ("manual fuzzy-PID (start)", "PPO from scratch", "Meta-LF-PID (start)", "Meta-LF-PID+RL")


class FromScratch(NamedTuple):
    """PPO without the meta initialisation (Sec 5.4.3).

    :param table: one row per `SCRATCH_ROWS` controller: `evaluation.summary_row` over the test
        episodes all four ran stable
    :param record: the from-scratch run's record (its validation curve under "validation")
    """

    table: pd.DataFrame
    record: dict


def from_scratch(job: dict, robot: Robot, test: list[int], episode_steps: int, meta: list[Episode],
                 meta_rl: list[Episode]) -> FromScratch:
    """The ("scratch", platform) run of `ppo_jobs` on `robot` and the `test` seeds, beside its start
    and the meta-initialised start and run there (`meta`, `meta_rl`)."""
    run = train_ppo(**job)
    runs = dict(zip(SCRATCH_ROWS, (evaluate(robot, job["theta"], test, episode_steps),
                                   evaluate(robot, job["theta"], test, episode_steps, policy=run.policy), meta, meta_rl)))
    return FromScratch(pd.DataFrame([{"controller": name, **summary_row(eps, [o for o in runs.values() if o is not eps])}
                                     for name, eps in runs.items()]), run.record)


def unstable_episodes(jobs: dict[tuple, dict]) -> int:
    """The training episodes that went unstable, over every run of `jobs`."""
    return sum(training_divergence(job["out"])["unstable_episodes"] for job in jobs.values())
