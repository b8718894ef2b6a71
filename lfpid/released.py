"""The authors' released regime: its shared-gain labelling, and the gap to the book taken apart.

The released code tunes one positionGain Kp and one velocityGain Kd shared by every joint of a
platform (DE, then an L-BFGS-B polish, on the mean L2 norm of the error over 720 steps) and
reports the MAE of a 2000-step run in `SETTINGS["released"]`. `tune_shared_gains` is that
labelling, `decomposition` walks from the book's setting to the released one, one factor at a time,
and `adaptation_jobs` / `adaptation_rows` run the paper's PPO in the released setting from those
labels, paired with the book setting's runs (same PPO configuration and seeds).

Bounds. DE searches log10 Kp and log10 Kd over [0.1, 500], the gain bounds of the paper's
Table A.3: the released objective reads them as PyBullet's raw motor gains. The search runs in
log space because the range spans 3.7 decades, over which the objective varies on a log scale
(measured on Franka at 720 steps: 19.1-150 deg, minima near Kp 0.3 and Kp 500 alike); uniform
draws would put four in five members above Kp = 100.
"""
from __future__ import annotations

import dataclasses
import itertools
import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import differential_evolution, minimize
from scipy.stats import qmc

from . import bullet, seeds
from .adapt_env import AdaptEnv, action_dim
from .controller import DEFAULT_GAINS, Theta
from .errors import LfpidError, unmasked
from .evaluation import improvement, run_episode
from .references import released_reference
from .robots import Robot
from .settings import SETTINGS, Setting
from .simulation import Plant, SettingRun, released_rollout

#: Shared-gain bounds (PyBullet positionGain and velocityGain), the paper's Table A.3.
GAIN_BOUNDS = (0.1, 500.0)
#: The released labelling objective's episode (control periods at 240 Hz).
OBJECTIVE_STEPS = 720
#: DE's mutation and crossover (Table A.3: F = 0.8, CR = 0.7).
MUTATION, CROSSOVER = 0.8, 0.7
#: Objective of a run that ends non-finite (deg): worse than any finite run measured (under 500 deg).
DIVERGED_OBJECTIVE = 1e4

#: The factors from the book's setting to the released one, in the order `decomposition` applies
#: them: (step, the Setting fields it changes). Position actuation comes before the shared raw
#: gains because raw PyBullet motor gains have no meaning under torque actuation (0.1 "N m/rad"
#: would drop the arm).
FACTORS: tuple[tuple[str, dict], ...] = (
    ("reference outside the limits", {"reference": "released", "start": "zero"}),
    (METRIC_STEP := "fingers counted as degrees", {"metric": "released"}),
    ("position actuation", {"actuation": "position", "velocity_target": "zero"}),
    ("shared raw gains", {"gains": "shared", "units": "raw"}),
    (FORCE_STEP := f"force {SETTINGS['released'].force:g}", {"force": SETTINGS["released"].force}),
)
#: A joint's released MAE "matches" Table 4 within MATCH_DEG; a printed figure within STILL_DEG of
#: what a joint that never moves reads says the joint barely moved in the paper's runs (deg).
MATCH_DEG, STILL_DEG = 0.3, 1.0
#: The released loop has no divergence test: a factor where the book's test fires (see `decomposition`).
NO_DIVERGENCE_TEST = ("no divergence test", {"divergence": "nonfinite"})


class _Spent(Exception):
    """The polish's evaluation budget is spent."""


def shared_objective(robot: Robot, kp: float, kd: float, steps: int = OBJECTIVE_STEPS,
                     setting: Setting = SETTINGS["released"], plant: Plant | None = None) -> float:
    """The released labelling objective (deg): the time-mean of ||e(t)||_2 x 180/pi of a `steps`
    run with shared gains (kp, kd); `DIVERGED_OBJECTIVE` when the run ends non-finite."""
    run = released_rollout(robot, kp, kd, steps=steps, setting=setting, plant=plant)
    value = run.overall_deg
    return value if run.trace.stable and math.isfinite(value) else DIVERGED_OBJECTIVE


def tune_shared_gains(robot: Robot, setting: Setting = SETTINGS["released"], seed: int = 0,
                      population: int = 8, generations: int = 15, polish_evals: int = 20,
                      steps: int = OBJECTIVE_STEPS) -> dict:
    """The released labelling of one platform: DE over the shared (Kp, Kd), then L-BFGS-B.

    Parameters
    ----------
    robot
        The platform.
    setting
        A setting with shared raw gains (the released one by default).
    seed
        Pipeline seed of the `seeds.released_search` stream (DE's Latin-hypercube population and updates).
    population, generations
        DE members (at least 5) and generations after the initial population.
    polish_evals
        L-BFGS-B's objective evaluations at most (finite-difference gradients included).
    steps
        Control periods of the objective's run (the released code: 720).

    Returns
    -------
    dict
        kp, kd (the polished shared gains), objective (deg), de_kp, de_kd, de_objective (DE's
        best before the polish), bounds, evaluations (both stages) and seconds (wall).
    """
    if setting.gains != "shared" or setting.units != "raw":
        raise LfpidError("the released labelling tunes shared raw gains: give a setting with gains='shared', units='raw'")
    if population < 5:
        raise LfpidError(f"DE needs a population of at least 5, not {population}")
    rng = seeds.released_search(seed, robot.name)
    lo, hi = np.log10(GAIN_BOUNDS)
    bounds = [(lo, hi), (lo, hi)]
    t0 = time.perf_counter()
    with bullet.client() as cid:
        plant = Plant(robot, cid)

        def objective(x: np.ndarray) -> float:
            return shared_objective(robot, 10.0 ** x[0], 10.0 ** x[1], steps, setting, plant)

        init = qmc.scale(qmc.LatinHypercube(d=2, rng=rng).random(population), [lo, lo], [hi, hi])
        # tol=0: every generation of the budget runs (no early stop), as the profiles' budgets assume
        de = differential_evolution(unmasked(objective, f"the released objective on {robot.name}"), bounds,
                                    init=init, maxiter=generations, mutation=MUTATION, recombination=CROSSOVER,
                                    polish=False, tol=0.0, rng=rng)
        # L-BFGS-B's maxfun is checked between iterations only (its line search and finite-difference
        # gradients overrun it), so the budget is enforced here, keeping the best point seen from DE's on
        best, polish = [np.asarray(de.x, float), float(de.fun)], 0

        def budgeted(x: np.ndarray) -> float:
            nonlocal polish
            if polish >= polish_evals:
                raise _Spent
            polish += 1
            fx = objective(x)
            if fx < best[1]:
                best[:] = [np.array(x, float), fx]
            return fx

        try:
            minimize(budgeted, de.x, method="L-BFGS-B", bounds=bounds)
        except _Spent:
            pass
    x, fx = best
    return {"kp": float(10.0 ** x[0]), "kd": float(10.0 ** x[1]), "objective": fx,
            "de_kp": float(10.0 ** de.x[0]), "de_kd": float(10.0 ** de.x[1]), "de_objective": float(de.fun),
            "bounds": list(GAIN_BOUNDS), "evaluations": int(de.nfev) + polish, "seconds": time.perf_counter() - t0}


def _run(robot: Robot, setting: Setting, kp: float, kd: float, steps: int, seed: int, plant: Plant) -> SettingRun:
    """One row's run: the book's default PID in book units, the released PD (kp, kd) in raw ones."""
    if setting.units == "book":
        g = DEFAULT_GAINS
        return released_rollout(robot, g[0], g[2], ki=g[1], steps=steps, setting=setting,
                                rng=seeds.evaluation(seed), plant=plant)
    return released_rollout(robot, kp, kd, steps=steps, setting=setting, rng=seeds.evaluation(seed), plant=plant)


@dataclass(frozen=True)
class Factor:
    """One row of a `decomposition`: the factor turned on (`step`: "book" for the first row), the
    fields it changed, the whole setting after it, the row's metric ("book" or "released"), its MAE
    (deg in that metric; NaN where the book's divergence test stopped the run), whether the run
    stayed stable, its control periods and the per-joint MAE in the row's metric (deg, mm or
    m x 180/pi)."""

    step: str
    changed: dict
    setting: dict
    metric: str
    mae_deg: float
    stable: bool
    steps: int
    per_joint: list[float]

    @classmethod
    def from_dict(cls, d: dict) -> Factor:
        """The row as written to a summary.json (`dataclasses.asdict`, NaN stored as null)."""
        return cls(**{**d, "mae_deg": math.nan if d["mae_deg"] is None else d["mae_deg"]})


def _row(step: str, changed: dict, setting: Setting, run: SettingRun) -> Factor:
    return Factor(step, changed, setting.as_dict(), setting.metric, float(run.mae_deg), bool(run.trace.stable),
                  int(run.trace.steps),
                  [float(j["mae"]) for j in (run.released if setting.metric == "released" else run.book).per_joint])


def decomposition(robot: Robot, kp: float, kd: float, steps: int = 2000, seed: int = 0) -> list[Factor]:
    """The gap from the book's setting to the released one, one factor of `FACTORS` at a time.

    Row 0 is the book's setting, each later row turns one more factor on (cumulatively), and the
    last row is `SETTINGS["released"]`.

    Gains. Every row with book units runs the book's hand-set PID, `DEFAULT_GAINS` (normalised
    per joint: critically damped at the gain units' bandwidth), the controller the book reports as
    "PID"; from the "shared raw gains" row on, the released PD with the shared raw gains (kp, kd),
    Ki = 0, as the released code runs it. Expressing (kp, kd) per joint in book units instead
    (Kp_i = kp J_i / dt^2, the inverse of the position motor's mapping) would make the gain step
    change nothing under position actuation and hand the torque rows gains 10-100x stiffer than
    any the book uses.

    Reference. The book rows track the reference of `seeds.evaluation(seed)` (that of
    `lfpid evaluate --seed`), the released rows the released one.

    Divergence. The book's divergence test stops a run whose error or speed leaves its bounds; the
    released loop has none. "No divergence test" is a row of its own right after the first row
    the test stopped (that row's MAE is NaN: the book calls the run diverged). Where the test
    never fires the trace without it is the same, so the factor joins the last row instead of a
    row that changes nothing.

    Parameters
    ----------
    robot
        The platform.
    kp, kd
        The shared raw gains of the released rows (PyBullet positionGain, velocityGain).
    steps
        Control periods of every run (the released episode: 2000).
    seed
        Seed of the book rows' reference.

    Returns
    -------
    list of Factor
        One per row, in order: the book's metric until "fingers counted as degrees", the released
        one after.
    """
    setting = SETTINGS["book"]
    with bullet.client() as cid:
        plant = Plant(robot, cid)
        rows = [_row("book", {}, setting, _run(robot, setting, kp, kd, steps, seed, plant))]
        for step, changed in FACTORS:
            setting = dataclasses.replace(setting, **changed)
            rows.append(_row(step, dict(changed), setting, _run(robot, setting, kp, kd, steps, seed, plant)))
            if not rows[-1].stable and setting.divergence == "book":
                step, changed = NO_DIVERGENCE_TEST
                setting = dataclasses.replace(setting, **changed)
                rows.append(_row(step, dict(changed), setting, _run(robot, setting, kp, kd, steps, seed, plant)))
    if setting.divergence == "book":
        setting = dataclasses.replace(setting, **NO_DIVERGENCE_TEST[1])
        rows[-1] = dataclasses.replace(rows[-1], changed={**rows[-1].changed, **NO_DIVERGENCE_TEST[1]},
                                       setting=setting.as_dict())
    if setting != SETTINGS["released"]:
        raise LfpidError("the factors do not add up to the released setting")       # FACTORS edited out of step
    return rows


def leaves_limits(robot: Robot) -> np.ndarray:
    """Which joints (n,) the released reference drives outside their limits at some time."""
    ref = released_reference(robot)
    lo, hi = np.array([j.span() for j in robot.joints]).T
    return (ref.offset - ref.amplitude < lo) | (ref.offset + ref.amplitude > hi)


def joint_rows(robot: Robot, run: SettingRun, paper: list[list[float]], book: list[dict]) -> list[dict]:
    """The per-joint table of one platform: the released run's MAE beside the paper's Table 4
    (its Meta-LF-PID column, `paper` as C25 stores it: [before, after] per joint) and the book
    setting's Meta-LF-PID per joint (`book`: chapter 06's per_joint rows of this platform).

    Returns one dict per joint: joint (1-based), name, "leaves limits" (`leaves_limits`), unit of
    the released figure ("deg" or "m*180/pi"), released, paper, "released - paper", book (in the
    book's unit: deg or mm), book unit.
    """
    if not (len(paper) == len(book) == len(run.released.per_joint) == robot.n_dof):
        raise LfpidError("the released run, the paper's Table 4 and the book's per-joint rows name different joints")
    out = []
    outside = leaves_limits(robot)
    for k, (mine, printed, theirs) in enumerate(zip(run.released.per_joint, paper, book), start=1):
        out.append({"joint": k, "name": mine["joint"], "leaves limits": bool(outside[k - 1]), "unit": mine["unit"],
                    "released": mine["mae"], "paper": printed[0], "released - paper": mine["mae"] - printed[0],
                    "book": theirs["Meta-LF-PID"], "book unit": theirs["unit"]})
    return out


def largest_step(rows: list[Factor]) -> dict:
    """The factor of a `decomposition` that moves the MAE most, by its ratio to the row before
    (rows whose MAE or predecessor's is NaN skipped): step, before, after (deg), ratio."""
    best = None
    for before, after in itertools.pairwise(rows):
        a, b = before.mae_deg, after.mae_deg
        if math.isfinite(a) and math.isfinite(b) and a > 0 and b > 0:
            ratio = b / a
            if best is None or abs(math.log(ratio)) > abs(math.log(best["ratio"])):
                best = {"step": after.step, "before": a, "after": b, "ratio": ratio}
    if best is None:
        raise LfpidError("no two successive finite rows to compare")
    return best


# ---- RL in the released setting ---------------------------------------------------------------
#: What PPO adapts in the released setting (`lfpid.adapt_env`): the released code's shared PD gains,
#: and the paper's LF-PID scales.
ADAPTED = ("gains", "scales")


def adaptation_start(robot: Robot, subset: str, tuned: dict, lfpid_theta: Theta) -> dict:
    """Where a released-setting PPO run starts: {"theta", "kbar"} for `lfpid.adapt_env.AdaptEnv`.

    Both start from the released labels `tuned` (kp, kd: `tune_shared_gains`) as base gains, Ki = 0.
    "gains" runs them as the plain PD of the released code (zero consequents, so the controller is
    exactly that PD); "scales" schedules them with `lfpid_theta`'s scales and rules (the book's
    checked Meta-LF-PID, whose scales PPO adapts in the book setting), so that the two settings
    adapt the same fuzzy system.
    """
    if subset not in ADAPTED:
        raise LfpidError(f"the released setting adapts one of {', '.join(ADAPTED)}, not {subset!r}")
    kbar = SETTINGS["released"].pid_gains(robot, tuned["kp"], tuned["kd"])
    theta = Theta.default(robot.n_dof) if subset == "gains" else lfpid_theta
    return {"theta": theta, "kbar": kbar}


def adaptation_jobs(robot: Robot, tuned: dict, lfpid_theta: Theta, config, out) -> dict[str, dict]:
    """The released setting's PPO runs on one platform, one per subset of `ADAPTED`: keyword dicts
    for `lfpid.ppo.train_ppo` / `train_runs`, with `config` (a `PPOConfig`: pass the book setting's
    for a paired comparison) and each run in out/<subset>."""
    return {sub: {"robot": robot, "subset": sub, "config": config, "out": out / sub, "setting": SETTINGS["released"],
                  **adaptation_start(robot, sub, tuned, lfpid_theta)} for sub in ADAPTED}


def adaptation_rows(jobs: dict[str, dict], policies: dict, seed: int) -> dict[str, dict]:
    """Each released-setting run of `adaptation_jobs` evaluated: the episode of `seed` with the start
    held fixed and adapted online by the run's policy (`policies[subset]`, deterministic).

    The released episode has one reference and one start, and a deterministic policy, so one
    episode is the whole test set. Returns per subset: subset, dim (action), start MAE (deg, the
    released metric), adapted MAE, improvement (%), stable (both runs), per_joint ([start, adapted]
    per joint, deg or a finger's m x 180/pi).
    """
    rows = {}
    for sub, job in jobs.items():
        env = AdaptEnv(job["robot"], params=job["theta"], subset=sub, episode_steps=job["config"].episode_steps,
                       setting=job["setting"], kbar=job["kbar"])
        try:                                          # one body for both episodes
            before, after = (run_episode(env, seed, policy).metrics for policy in (None, policies[sub]))
        finally:
            env.close()
        rows[sub] = {"subset": sub, "dim": action_dim(job["robot"].n_dof, sub), "start MAE (deg)": before.mae_deg,
                     "adapted MAE (deg)": after.mae_deg, "improvement (%)": improvement(before.mae_deg, after.mae_deg),
                     "stable": bool(before.stable and after.stable),
                     "per_joint": [[b["mae"], a["mae"]] for b, a in zip(before.per_joint, after.per_joint)]}
    return rows


def rl_comparison(rl_rows: dict[str, dict[str, dict]], book_tables: dict[str, dict],
                  paper: dict[str, list[float]]) -> list[dict]:
    """The RL improvement per platform in each setting beside the paper's: one row per (platform,
    setting, adapted subset) with MAE before and after RL (deg, each setting's own metric) and the
    improvement (%). `rl_rows`: `adaptation_rows` per platform; `book_tables`: chapter 06's
    `evaluation.comparison` per platform (the scales, test episodes stable on both sides);
    `paper`: per platform Table 2/3's MAE row [before, after, improvement %]."""
    out = []
    for r, rows in rl_rows.items():
        out.append({"platform": r, "setting": "paper", "adapted": "scales", "before (deg)": paper[r][0],
                    "after (deg)": paper[r][1], "improvement (%)": paper[r][2]})
        t = book_tables[r]
        out.append({"platform": r, "setting": "book", "adapted": "scales", "before (deg)": t["Meta-LF-PID"]["MAE"],
                    "after (deg)": t["Meta-LF-PID+RL"]["MAE"], "improvement (%)": t["improvement (%)"]["MAE"]})
        out += [{"platform": r, "setting": "released", "adapted": x["subset"], "before (deg)": x["start MAE (deg)"],
                 "after (deg)": x["adapted MAE (deg)"], "improvement (%)": x["improvement (%)"]} for x in rows.values()]
    return out
