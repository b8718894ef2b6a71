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
#: Table A.3: 100 virtual variants per base robot, of three, and the 3 real robots themselves.
TABLE_A3_PER_ROBOT, BASE_ROBOTS = 100, 3
#: The inertia perturbation: +-10 % in Table A.3, U(0.85, 1.15) in Algorithm 1 (and the abstract).
TABLE_A3_INERTIA, ALGORITHM1_INERTIA = 0.10, 0.15
#: The meta-network's training time (min): Table C.1's "meta net training", Sec 4.3's "~5 minutes",
#: Table A.1's "total time ~8 minutes".
META_MINUTES = {"Table C.1": 3, "Sec 4.3": 5, "Table A.1": 8}
#: Labelling's wall time: Table A.3's "~3 min per sample (23 cores)" and "total ~5 min", Table A.5's
#: "LF-PID optimisation ~5 min"; the per-variant 30-60 s of Sec 3.3.2 is C13's.
TABLE_A3_LABEL = {"minutes_per_sample": 3, "cores": 23, "total_minutes": 5}
#: Table 4's printed improvement of Laikago's J1 and J8 (%), and Sec 5.1.2's for the same joints.
TABLE4_LAIKAGO_PCT = {"J1": -9.6, "J8": -9.6}
SEC512_LAIKAGO_PCT = {"J1": -10.1, "J8": -9.5}
#: Sec 6.2.3: a per-joint error CV above CV_LARGE gains most from RL; C37's "below 5 deg per joint".
CV_LARGE, LOW_ERROR_DEG = 0.4, 5.0
#: Times agree when within this factor of each other.
TIME_FACTOR = 1.5
#: "Near-median" read as inside the middle half of a normal spread: |z| <= the quartile 0.674.
NEAR_MEDIAN_Z = 0.674


@dataclass(frozen=True)
class Arithmetic:
    """The outcome of checking printed numbers against each other: `consistent`, and `text`, the
    arithmetic in a sentence a referee can redo by hand."""
    consistent: bool
    text: str


def variant_counts(claims: dict) -> Arithmetic:
    """C04: the split of the virtual variants between the base robots, Sec 4.2.2's against Table
    A.3's. Both give 300 virtual variants, which with the 3 real robots make C01's total; Sec
    4.2.2 puts them all on Franka and KUKA, Table A.3 (and Table E.1's Laikago row) 100 on each."""
    total, per = claims["C01"]["paper"], claims["C04"]["paper"]
    virtual = total - BASE_ROBOTS
    laikago = virtual - per["franka"] - per["kuka"]
    table = {"franka": TABLE_A3_PER_ROBOT, "kuka": TABLE_A3_PER_ROBOT, "laikago": TABLE_A3_PER_ROBOT}
    ok = (per["franka"], per["kuka"], laikago) == tuple(table.values()) and BASE_ROBOTS * TABLE_A3_PER_ROBOT == virtual
    return Arithmetic(ok, f"Sec 4.2.2: {per['franka']} Franka + {per['kuka']} KUKA variants, so of the {total} "
                          f"({virtual} virtual + {BASE_ROBOTS} real) {laikago} are Laikago's; Table A.3: "
                          f"{BASE_ROBOTS} x {TABLE_A3_PER_ROBOT} = {BASE_ROBOTS * TABLE_A3_PER_ROBOT} virtual + "
                          f"{BASE_ROBOTS} real = {BASE_ROBOTS * TABLE_A3_PER_ROBOT + BASE_ROBOTS}, "
                          f"{TABLE_A3_PER_ROBOT} of them Laikago's, as Table E.1's Laikago row needs")


def inertia_range(claims: dict) -> Arithmetic:
    """C06: the inertia perturbation of Table A.3 against Algorithm 1's, and the printed pre-filter
    std, which a uniform draw of either half-width a gives as a / sqrt(3)."""
    std = claims["C06"]["paper"]["pre"][1]
    reads = {a: a / np.sqrt(3) for a in (TABLE_A3_INERTIA, ALGORITHM1_INERTIA)}
    return Arithmetic(TABLE_A3_INERTIA == ALGORITHM1_INERTIA,
                      f"Table A.3 perturbs inertia by +-{TABLE_A3_INERTIA:.0%}, Algorithm 1 by U(0.85, 1.15) = "
                      f"+-{ALGORITHM1_INERTIA:.0%}; a uniform draw's std is {reads[TABLE_A3_INERTIA]:.4f} or "
                      f"{reads[ALGORITHM1_INERTIA]:.4f}, and the printed pre-filter std {std} is the second's")


def meta_minutes(claims: dict) -> Arithmetic:
    """C20: the meta-network's training time as Table C.1, Sec 4.3 and Table A.1 print it."""
    lo, hi = min(META_MINUTES.values()), max(META_MINUTES.values())
    return Arithmetic(hi <= TIME_FACTOR * lo, ", ".join(f"{k}: {v} min" for k, v in META_MINUTES.items())
                      + f" ({hi / lo:.1f}x between them)")


def labelling_time(claims: dict) -> Arithmetic:
    """C13's wall time: 303 variants at Sec 3.3.2's 30-60 s each, and at Table A.3's 3 min each on
    23 cores, against Table A.3's and Table A.5's total of about 5 min."""
    n, (s_lo, s_hi) = claims["C01"]["paper"], claims["C13"]["paper"]["seconds"]
    a3 = TABLE_A3_LABEL
    serial = (n * s_lo / 3600, n * s_hi / 3600)
    parallel = (n * s_lo / 60 / a3["cores"], n * s_hi / 60 / a3["cores"])
    per_sample = n * a3["minutes_per_sample"] / a3["cores"]
    ok = all(x <= TIME_FACTOR * a3["total_minutes"] for x in (parallel[0], per_sample))
    return Arithmetic(ok, f"{n} variants x {s_lo}-{s_hi} s = {serial[0]:.1f}-{serial[1]:.1f} h on one core, "
                          f"{parallel[0]:.1f}-{parallel[1]:.1f} min on {a3['cores']}; at Table A.3's "
                          f"{a3['minutes_per_sample']} min per sample on {a3['cores']} cores, {per_sample:.1f} min; "
                          f"Tables A.3 and A.5 print about {a3['total_minutes']} min in all")


def laikago_joint_row(claims: dict) -> Arithmetic:
    """C26: Table 4's printed improvement of Laikago's J1 and J8 against its own columns and Sec 5.1.2's."""
    rows = dict(zip(("J1", "J8"), (claims["C25"]["paper"]["laikago"][0], claims["C25"]["paper"]["laikago"][7])))
    own = {j: 100 * (b - a) / b for j, (b, a) in rows.items()}
    ok = all(abs(own[j] - TABLE4_LAIKAGO_PCT[j]) <= PCT_PRECISION and abs(own[j] - SEC512_LAIKAGO_PCT[j]) <= PCT_PRECISION
             for j in own)
    return Arithmetic(ok, "; ".join(f"Laikago {j}: {rows[j][0]} -> {rows[j][1]} deg is {own[j]:.1f} %, Table 4 prints "
                                    f"{TABLE4_LAIKAGO_PCT[j]} %, Sec 5.1.2 {SEC512_LAIKAGO_PCT[j]} %" for j in own))


def _cv(values) -> float:
    v = np.asarray(values, float)
    return float(v.std() / v.mean())


def cv_gain_order(claims: dict) -> Arithmetic:
    """C36: each platform's per-joint error CV before RL (Table 4) against its RL gain (Tables 2-3):
    the claim has the larger CV gain more, and a CV above CV_LARGE gain much."""
    cv = {p: _cv([r[0] for r in claims["C25"]["paper"][p]]) for p in ("franka", "laikago")}
    gain = {"franka": claims["C22"]["paper"]["MAE"][2], "laikago": claims["C23"]["paper"]["MAE"][2]}
    ordered = (cv["franka"] - cv["laikago"]) * (gain["franka"] - gain["laikago"]) >= 0
    return Arithmetic(ordered, f"per-joint CV before RL: Franka {cv['franka']:.2f}, Laikago {cv['laikago']:.2f} (both "
                               f"above {CV_LARGE}); RL gains Franka {gain['franka']} %, Laikago {gain['laikago']} %: the "
                               f"{'larger' if ordered else 'smaller'} gain goes with the larger CV")


def low_error_platforms(claims: dict) -> Arithmetic:
    """C37: whether any platform of the paper sits below LOW_ERROR_DEG on every joint before RL
    (Table 4): without one, the paper has no case of what it claims."""
    worst = {p: max(r[0] for r in claims["C25"]["paper"][p]) for p in ("franka", "laikago")}
    low = [p for p, w in worst.items() if w < LOW_ERROR_DEG]
    return Arithmetic(bool(low), ", ".join(f"{p}'s worst joint before RL {w} deg" for p, w in worst.items())
                      + (f": {', '.join(low)} below {LOW_ERROR_DEG:g} deg per joint" if low else
                         f": no platform of the paper is below {LOW_ERROR_DEG:g} deg per joint"))


def every(*checks):
    """One check of several on the same claim: consistent when each is; the text of each that is not."""
    def check(claims: dict) -> Arithmetic:
        found = [f(claims) for f in checks]
        bad = [a.text for a in found if not a.consistent]
        return Arithmetic(not bad, "; ".join(bad) or "; ".join(a.text for a in found))
    check.__name__ = "+".join(f.__name__ for f in checks)
    return check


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
    """C39: Table A.5's stage times against its total of about 3 h, in both readings: RL once (as
    the table lists it) and RL once per adaptation platform. The first agrees; the real conflict is
    RL's 2.5 h against the 10 min of Sec 3.2.2 (C28)."""
    m = TABLE_A5_MINUTES
    rest = m["data augmentation"] + m["LF-PID optimisation"] + m["meta-learning"]
    once, per_platform = (rest + m["RL per robot"]) / 60, (rest + ADAPTATION_PLATFORMS * m["RL per robot"]) / 60
    printed = claims["C39"]["paper"]["hours"]
    return Arithmetic(abs(once - printed) <= 0.1 * printed,
                      f"{m['data augmentation']} + {m['LF-PID optimisation']} + {m['meta-learning']} min + "
                      f"{m['RL per robot'] / 60} h = {once:.1f} h with RL once, {per_platform:.1f} h with RL on each of "
                      f"the {ADAPTATION_PLATFORMS} platforms; the table prints about {printed} h")
