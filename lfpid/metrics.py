"""Tracking metrics of Sec 3.4, with revolute joints in degrees and prismatic joints in millimetres.

For an error trace e (T, n):
- MAE  = (1/n) sum_i (1/T) sum_t |e_i(t)|       mean over joints of the per-joint time-mean |e|
- RMSE = sqrt((1/T) sum_t ||e(t)||_2^2)          over the joint-space L2 norm
- Max  = max_t ||e(t)||_2
- Std  = standard deviation over t of ||e(t)||_2
The degree figures use the revolute joints only; prismatic joints (Franka's fingers) get the same
four figures in mm, never mixed into a degree average.

`released_metrics` computes the figures the authors' released code reports instead: the same MAE
but over *every* movable joint with the error converted by 180/pi (np.degrees) whatever the joint,
so a finger's metres count as "degrees" (1 mm = 0.057 "deg"), and an "overall" figure, the
time-mean of ||e(t)||_2 x 180/pi.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .artifacts import jsonable

MM_PER_M = 1000.0


@dataclass(frozen=True)
class Metrics:
    """MAE/RMSE/Max/Std in degrees over revolute joints, the same in mm over prismatic joints."""

    mae_deg: float
    rmse_deg: float
    max_deg: float
    std_deg: float
    mae_mm: float | None
    rmse_mm: float | None
    max_mm: float | None
    std_mm: float | None
    per_joint: list[dict]
    stable: bool
    steps: int

    def as_dict(self) -> dict:
        """JSON-ready: non-finite figures (unstable runs) become None."""
        return jsonable(asdict(self))

    @property
    def mae_printed(self) -> float:
        """The MAE over every joint as the paper prints it (`printed_mae`)."""
        return printed_mae([j["mae"] for j in self.per_joint], [j["unit"] for j in self.per_joint])


def as_printed(mae: float, unit: str) -> float:
    """One joint's MAE as the paper prints it: degrees as they are, a prismatic joint's millimetres
    read as metres x 180/pi (the released code's "degrees", a finger's 10.23 in Table 4)."""
    return mae if unit == "deg" else mae / MM_PER_M * 180 / math.pi


def printed_mae(per_joint_mae, units) -> float:
    """The MAE over every joint as the paper prints it (`as_printed`), averaged. `units`: "deg" or
    "mm" per joint (`Metrics.per_joint`)."""
    values = [as_printed(m, u) for m, u in zip(per_joint_mae, units)]
    return float(np.mean(values)) if values else math.nan


def _four(e: np.ndarray) -> tuple[float, float, float, float]:
    if e.shape[1] == 0 or e.shape[0] == 0:
        return (math.nan,) * 4
    norm = np.linalg.norm(e, axis=1)
    return (float(np.mean(np.abs(e), axis=0).mean()), float(np.sqrt(np.mean(norm ** 2))),
            float(norm.max()), float(norm.std()))


def rmse_columns(revolute: np.ndarray) -> tuple[np.ndarray, float]:
    """The joints the objective's RMSE is taken over, and its unit per rad or m: the revolute
    joints in degrees, or, on a robot without any, the prismatic ones in mm."""
    revolute = np.asarray(revolute, bool)
    return (revolute, math.degrees(1.0)) if revolute.any() else (~revolute, MM_PER_M)


def rmse_unit(revolute: np.ndarray) -> str:
    """The unit of the objective's RMSE (`rmse_columns`): "deg", or "mm" on a robot without a revolute joint."""
    return "deg" if np.asarray(revolute, bool).any() else "mm"


def rmse_floor(error: np.ndarray, revolute: np.ndarray, steps: int) -> float:
    """The least RMSE (`rmse_columns`' unit) a run of `steps` periods can have whose first
    error.shape[0] periods had `error` (T, n): every period left adds a non-negative term."""
    cols, scale = rmse_columns(revolute)
    return scale * math.sqrt(float(np.sum(np.asarray(error)[:, cols] ** 2)) / steps)


def tracking_metrics(error: np.ndarray, revolute: np.ndarray, stable: bool = True,
                     joint_names: list[str] | None = None) -> Metrics:
    """Metrics of an error trace (T, n) in rad / m. An unstable run reports NaN, never a huge number."""
    error = np.asarray(error, float)
    revolute = np.asarray(revolute, bool)
    steps = error.shape[0]
    if not stable:
        error = error[:0]
    deg = np.degrees(error[:, revolute])
    mm = MM_PER_M * error[:, ~revolute]
    d = _four(deg)
    m = _four(mm) if (~revolute).any() else (None,) * 4
    per_joint = []
    for i, rev in enumerate(revolute):
        x = np.degrees(error[:, i]) if rev else MM_PER_M * error[:, i]
        a = np.abs(x)
        per_joint.append({
            "joint": joint_names[i] if joint_names else i, "unit": "deg" if rev else "mm",
            "mae": float(a.mean()) if a.size else math.nan,
            "rmse": float(np.sqrt(np.mean(x ** 2))) if a.size else math.nan,
            "max": float(a.max()) if a.size else math.nan,
            "std": float(x.std()) if a.size else math.nan,
        })
    return Metrics(*d, *m, per_joint=per_joint, stable=stable, steps=steps)


@dataclass(frozen=True)
class ReleasedMetrics:
    """The released code's figures of an error trace (see the module docstring)."""

    mae_deg: float          #: mean over all movable joints of the per-joint time-mean |e| x 180/pi
    overall_deg: float      #: time-mean of ||e(t)||_2 x 180/pi
    per_joint: list[dict]   #: joint, type, unit ("deg", or "m*180/pi" on a prismatic joint), mae
    stable: bool
    steps: int

    def as_dict(self) -> dict:
        """JSON-ready: non-finite figures (unstable runs) become None."""
        return jsonable(asdict(self))


def released_metrics(error: np.ndarray, revolute: np.ndarray, stable: bool = True,
                     joint_names: list[str] | None = None) -> ReleasedMetrics:
    """The released code's MAE and overall figure of an error trace (T, n) in rad / m; NaN when unstable.

    `revolute` (n,) only labels the per-joint units: the conversion is 180/pi on every joint.
    """
    error = np.asarray(error, float)
    revolute = np.asarray(revolute, bool)
    steps = error.shape[0]
    as_deg = np.degrees(error if stable else error[:0])
    per = np.abs(as_deg).mean(axis=0) if as_deg.shape[0] else np.full(error.shape[1], math.nan)
    overall = float(np.linalg.norm(as_deg, axis=1).mean()) if as_deg.shape[0] else math.nan
    per_joint = [{"joint": joint_names[i] if joint_names else i, "type": "revolute" if rev else "prismatic",
                  "unit": "deg" if rev else "m*180/pi", "mae": float(per[i])} for i, rev in enumerate(revolute)]
    return ReleasedMetrics(float(per.mean()), overall, per_joint, stable, steps)
