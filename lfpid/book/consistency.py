"""The paper checked against itself: arithmetic on its own printed numbers.

Several claims cannot all be true as printed, whatever any reproduction measures. Each function
here takes the paper's values (`lfpid.book.claims.paper_claims`, plus the few printed figures that no
claim holds, quoted below with their source), does the arithmetic, and returns an `Arithmetic`:
whether the printed numbers agree within their printing precision, and the sum that shows it.
The ledger (`lfpid.book.rules`) calls the check of a claim before its verdict, and still judges the
measured side.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Printing precision: degrees and ratios are printed to 2 decimals, percentages to 1. A value
#: derived from rounded inputs may differ from the printed one by up to about this much.
DEG_PRECISION, PCT_PRECISION = 0.01, 0.15
#: Printed figures that no claim holds: Table C.1's per-platform DE row (steps, evaluations,
#: minutes), its per-variant row (seconds), the 2000-step episode of Sec 4.4 / Table A.2, Table
#: A.5's training times (minutes; RL per robot 2.5 h), the Fig 4 caption's "+13.2 %" for no
#: disturbance, and Table A.3's variants per base robot.
TABLE_C1_DE_PLATFORM = {"steps": 2_000_000, "evals": 128, "minutes": (30, 60)}
TABLE_C1_DE_VARIANT = {"steps": 2_000_000, "evals": 128, "seconds": (30, 60)}
EPISODE_STEPS = 2000
TABLE_A5_MINUTES = {"data augmentation": 5, "LF-PID optimisation": 5, "meta-learning": 8, "RL per robot": 150}
ADAPTATION_PLATFORMS = 2
FIG4_NO_DISTURBANCE_PCT = 13.2
#: Table A.3: 100 variants per base robot, of three.
TABLE_A3_PER_ROBOT, BASE_ROBOTS = 100, 3
#: "Near-median" read as inside the middle half of a normal spread: |z| <= the quartile 0.674.
NEAR_MEDIAN_Z = 0.674


@dataclass(frozen=True)
class Arithmetic:
    """The outcome of checking printed numbers against each other: `consistent`, and `text`, the
    arithmetic in a sentence a referee can redo by hand."""
    consistent: bool
    text: str


def variant_counts(claims: dict) -> Arithmetic:
    """C04: the per-robot counts of Sec 4.2.2 against Table A.3's and C01's total."""
    total, per = claims["C01"]["paper"], claims["C04"]["paper"]
    named = per["franka"] + per["kuka"]
    ok = per["franka"] == per["kuka"] == TABLE_A3_PER_ROBOT and BASE_ROBOTS * TABLE_A3_PER_ROBOT == total
    return Arithmetic(ok, f"Sec 4.2.2: {per['franka']} + {per['kuka']} = {named} Franka and KUKA variants leave "
                          f"{total - named} of {total} for Laikago; Table A.3: {BASE_ROBOTS} x {TABLE_A3_PER_ROBOT} = "
                          f"{BASE_ROBOTS * TABLE_A3_PER_ROBOT}, not {total}")


def frequency_spread(claims: dict) -> Arithmetic:
    """C12: the natural-frequency spread that Algorithm 1's perturbation ranges allow, against the
    printed 0.8-1.3 (`synthesis.natural_frequency_bound`)."""
    from ..synthesis import RANGES, natural_frequency_bound  # PyBullet: the paper's arithmetic needs no simulator otherwise
    lo, hi = natural_frequency_bound(RANGES)
    plo, phi = claims["C12"]["paper"]["range"]
    ok = plo >= lo - DEG_PRECISION and phi <= hi + DEG_PRECISION
    return Arithmetic(ok, f"mass x{RANGES['mass']}, length x{RANGES['length']}, inertia x{RANGES['inertia']} scale an "
                          f"effective inertia by {1 / hi ** 2:.3f}-{1 / lo ** 2:.3f}, so omega_n by {lo:.3f}-{hi:.3f}, "
                          f"not {plo}-{phi}")


def labelling_steps(claims: dict) -> Arithmetic:
    """C13: evaluations x episode length against the printed simulation steps per variant."""
    p = claims["C13"]["paper"]
    steps = p["evals"] * EPISODE_STEPS
    return Arithmetic(steps == p["sim_steps"], f"{p['evals']} evaluations x {EPISODE_STEPS} steps = {steps:,} steps, "
                                               f"not {p['sim_steps']:,}")


def augmented_nmae(claims: dict) -> Arithmetic:
    """C15: Table 5's NMAE of the filtered, augmented model against Sec 6.2.2's for the same model."""
    p = claims["C15"]["paper"]
    return Arithmetic(abs(p["augmented"] - p["also_reported"]) <= PCT_PRECISION,
                      f"the filtered augmented model's NMAE is {p['augmented']} % in Table 5 and {p['also_reported']} % "
                      f"in Sec 6.2.2 ({p['also_reported'] / p['augmented']:.1f}x)")


def parameter_count(claims: dict) -> Arithmetic:
    """C18: the two printed parameter counts of one network."""
    p = claims["C18"]["paper"]
    return Arithmetic(p["count"] == p["also_reported"], f"Fig 1 gives {p['count']:,} parameters, App E.1 about "
                                                        f"{p['also_reported']:,} ({p['also_reported'] / p['count']:.1f}x)")


def _table_vs_joints(claims: dict, table: str, platform: str) -> Arithmetic:
    """Table 2/3's MAE row against the mean of the platform's Table 4 rows."""
    mae = claims[table]["paper"]["MAE"]
    rows = np.array(claims["C25"]["paper"][platform], float)
    before, after = rows.mean(axis=0)
    imp = 100 * (before - after) / before
    ok = (abs(before - mae[0]) <= DEG_PRECISION and abs(after - mae[1]) <= DEG_PRECISION
          and abs(imp - mae[2]) <= PCT_PRECISION)
    return Arithmetic(ok, f"Table 4's {len(rows)} {platform} rows average {before:.3f} -> {after:.3f} deg "
                          f"({imp:.1f} %), Table {2 if table == 'C22' else 3} prints {mae[0]} -> {mae[1]} ({mae[2]} %)")


def franka_table(claims: dict) -> Arithmetic:
    """C22: Table 2 against Table 4's Franka rows."""
    return _table_vs_joints(claims, "C22", "franka")


def laikago_table(claims: dict) -> Arithmetic:
    """C23: Table 3 against Table 4's Laikago rows."""
    return _table_vs_joints(claims, "C23", "laikago")


def weighted_improvement(claims: dict) -> Arithmetic:
    """C27: the DOF-weighted mean of Tables 2 and 3's MAE improvements (9 and 12 DOF)."""
    fr, lk = claims["C22"]["paper"]["MAE"][2], claims["C23"]["paper"]["MAE"][2]
    dof = {"franka": len(claims["C25"]["paper"]["franka"]), "laikago": len(claims["C25"]["paper"]["laikago"])}
    mean = (fr * dof["franka"] + lk * dof["laikago"]) / sum(dof.values())
    printed = claims["C27"]["paper"]["percent"]
    return Arithmetic(abs(mean - printed) <= PCT_PRECISION,
                      f"({fr} x {dof['franka']} + {lk} x {dof['laikago']}) / {sum(dof.values())} = {mean:.2f} %, "
                      f"not {printed} %")


def ppo_minutes(claims: dict) -> Arithmetic:
    """C28: the PPO wall time of Sec 3.2.2 / Table A.2 against Table A.5's."""
    p = claims["C28"]["paper"]
    return Arithmetic(abs(p["minutes"] - 60 * p["also_reported_hours"]) <= 1,
                      f"{p['steps']:,} steps take about {p['minutes']} min in Sec 3.2.2 and Table A.2, "
                      f"{p['also_reported_hours']} h = {60 * p['also_reported_hours']:.0f} min in Table A.5; at the "
                      f"printed {p['fps']} fps they take {p['steps'] / p['fps'] / 60:.1f} min")


def robustness_table(claims: dict) -> Arithmetic:
    """C32: Table 6's "average" row against the mean of its scenario rows, and its no-disturbance
    improvement against the Fig 4 caption's."""
    t = {k: np.array(v, float) for k, v in claims["C32"]["paper"].items()}
    rows = np.stack([v for k, v in t.items() if k != "average"])
    mean = rows.mean(axis=0)
    ok = (np.all(np.abs(mean[:2] - t["average"][:2]) <= DEG_PRECISION) and abs(mean[2] - t["average"][2]) <= PCT_PRECISION
          and abs(t["none"][2] - FIG4_NO_DISTURBANCE_PCT) <= PCT_PRECISION)
    return Arithmetic(ok, f"the {len(rows)} scenario rows average {mean[0]:.2f} -> {mean[1]:.2f} deg and {mean[2]:.2f} %, "
                          f"the average row prints {t['average'][0]} -> {t['average'][1]} and {t['average'][2]} %; "
                          f"no disturbance gains {t['none'][2]} % in Table 6 and {FIG4_NO_DISTURBANCE_PCT} % in Fig 4")


def representative_seed(claims: dict) -> Arithmetic:
    """C34: seed 51's average improvement (Table 6) against the 100 seeds' mean and std (Fig 4)."""
    seed51 = claims["C32"]["paper"]["average"][2]
    mean, std = claims["C33"]["paper"]["percent"]
    z = (seed51 - mean) / std
    return Arithmetic(abs(z) <= NEAR_MEDIAN_Z, f"seed 51 averages {seed51} % (Table 6), the 100 seeds {mean} +- {std} %: "
                                               f"z = ({seed51} - {mean}) / {std} = {z:.2f}, outside the middle half "
                                               f"(|z| <= {NEAR_MEDIAN_Z})" if abs(z) > NEAR_MEDIAN_Z else
                      f"z = {z:.2f}, inside the middle half")


def de_cost(claims: dict) -> Arithmetic:
    """C38: Table C.1's DE per variant and DE per platform: the same steps and evaluations, priced
    at seconds and at minutes."""
    v, p = TABLE_C1_DE_VARIANT, TABLE_C1_DE_PLATFORM
    same = v["steps"] == p["steps"] and v["evals"] == p["evals"]
    ratio = 60 * p["minutes"][0] / v["seconds"][0]
    return Arithmetic(not same or ratio <= 1.5,
                      f"Table C.1 gives DE per variant and DE per platform the same {v['steps']:,} steps and {v['evals']} "
                      f"evaluations, at {v['seconds'][0]}-{v['seconds'][1]} s and at {p['minutes'][0]}-{p['minutes'][1]} "
                      f"min ({ratio:.0f}x)")


def pipeline_hours(claims: dict) -> Arithmetic:
    """C39: Table A.5's stage times, RL once per adaptation platform, against its 3 h total."""
    m = TABLE_A5_MINUTES
    total = (m["data augmentation"] + m["LF-PID optimisation"] + m["meta-learning"]
             + ADAPTATION_PLATFORMS * m["RL per robot"]) / 60
    printed = claims["C39"]["paper"]["hours"]
    return Arithmetic(total <= printed * 1.1, f"{m['data augmentation']} + {m['LF-PID optimisation']} + {m['meta-learning']} "
                                              f"min + {ADAPTATION_PLATFORMS} x {m['RL per robot'] / 60} h = {total:.1f} h, "
                                              f"not about {printed} h")
