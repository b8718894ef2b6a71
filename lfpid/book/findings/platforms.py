"""Chapter 01: the platforms as loaded, the Z-N baseline's tuning, and what the untuned loops found."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ...controller import DERIVATIVE_CUTOFF_HZ, OMEGA_C, gain_units
from ...rate import DT, RATE_HZ


def joint_table(robots: dict) -> pd.DataFrame:
    """One row per joint of each robot (name -> `robots.Robot`): its URDF limits and damping, the
    simulated damping, its effective inertia at the nominal pose and the unit of its Kp."""
    return pd.DataFrame([{"robot": name, "joint": j.name, "type": j.type, "lower": j.lower, "upper": j.upper,
                          "effort": j.effort, "damping (URDF)": j.damping_urdf, "damping (sim)": j.damping,
                          "M_ii(q_nom)": inertia, "Kp unit": kp}
                         for name, r in robots.items() for j, inertia, kp in zip(r.joints, r.inertia, gain_units(r)[0])])


def zn_table(zn: dict, robots: dict) -> pd.DataFrame:
    """Per robot, how `baselines.ziegler_nichols` tuned it: its rule, Ki factor, back-off and
    checks, and the median ultimate gain and period in the robot's own units."""
    return pd.DataFrame({name: {"rule": z.rule, "Ki factor": z.integral, "bandwidth back-off": z.backoff,
                                "stable on its checks": z.stable,
                                "K_u / unit (median)": float(np.median(z.ku / gain_units(robots[name])[0])),
                                "T_u / dt (median)": float(np.median(z.tu / DT))} for name, z in zn.items()}).T


def filter_lag_deg() -> float:
    """The phase lag (degrees) of the derivative's first-order low-pass at the crossover `OMEGA_C`."""
    return float(np.degrees(np.arctan(OMEGA_C / (2 * np.pi * DERIVATIVE_CUTOFF_HZ))))


@dataclass(frozen=True)
class PlatformsFindings:
    """Chapter 01's findings.

    :param last_inertia: per robot, its last joint's effective inertia (kg m^2)
    :param mass: per robot, its total mass (kg)
    :param min_effort: per robot, its smallest joint effort limit (N m, or N for a prismatic joint)
    :param rate_hz: the loop's rate; cutoff_hz the derivative filter's; filter_lag its lag (deg) at OMEGA_C
    :param mae: per "<robot>-<controller>" ("franka-z-n"), the tracking MAE (deg) of chapter 01's loops
    :param step_overshoot_max: the largest overshoot (%) of the step responses; step_settling_max
        the slowest joint's 2 % settling time (s)
    """

    last_inertia: dict
    mass: dict
    min_effort: dict
    rate_hz: float
    cutoff_hz: float
    filter_lag: float
    mae: dict
    step_overshoot_max: float
    step_settling_max: float


def platforms_findings(robots: dict, tracking: pd.DataFrame, steps: pd.DataFrame) -> PlatformsFindings:
    """Chapter 01's `PlatformsFindings`. tracking: `tracking.tracking_table` of its loops, indexed
    (robot, controller); steps: the step responses' table (overshoot_pct, settling_time per joint)."""
    return PlatformsFindings(
        last_inertia={name: float(r.inertia[-1]) for name, r in robots.items()},
        mass={name: r.features["m_total"] for name, r in robots.items()},
        min_effort={name: float(min(r.effort)) for name, r in robots.items()},
        rate_hz=RATE_HZ, cutoff_hz=DERIVATIVE_CUTOFF_HZ, filter_lag=filter_lag_deg(),
        mae={f"{rb}-{c.split()[0].lower()}": float(v) for (rb, c), v in tracking["MAE (deg)"].items()},
        step_overshoot_max=float(steps["overshoot_pct"].max()), step_settling_max=float(steps["settling_time"].max()))
