"""The transfer study's row as typed records: one robot, and every controller on it
(`transfer.robot_row`), as written to out/rows/<robot>.json and read back.

A row is stored as its fields (`RobotRow.as_record`, JSON's null where a figure is None) and read
back by `RobotRow.from_record`, which refuses a record of other fields: a row written by another
version, or damaged, is then recomputed rather than read wrong (`parallel.resume`).
"""
from __future__ import annotations

import os
from dataclasses import dataclass, fields

from .artifacts import jsonable, read_json

#: The bookkeeping `cache.store` adds to a stored record: not the row's own fields.
STORE_KEYS = ("key", "files")


@dataclass(frozen=True)
class AcceptanceFigures:
    """A checked controller's engineer's acceptance test (`lfpid.acceptance`) in a few figures: the
    verdict, the worst spectral radius and the least dominant damping ratio of the linearised loop
    over the test's poses (with its delay), the least multiloop disk phase margin (deg; 0 where
    the loop is unstable), the largest step overshoot over joints (%, None where a step
    diverged), the largest share of the hold at an effort limit, and the first failure's line."""

    accepted: bool
    spectral_radius: float
    damping: float
    phase_margin_deg: float
    overshoot_pct: float | None
    clamp_share: float
    failure: str | None


@dataclass(frozen=True)
class ControllerRun:
    """One controller on one robot: the check's bandwidth back-off (None when refused), the
    refusal's line (None when it passed), the check's wall seconds, the fresh runs, those that
    diverged after passing the check and why each failed run failed, the MAE (deg) per reference
    (None where the run failed), and their mean (None unless every run stayed stable: a failure is
    never averaged away)."""

    backoff: float | None
    refused: str | None
    check_seconds: float
    runs: int
    diverged: int
    failures: list[str]
    mae_deg: list[float | None]
    mae_deg_mean: float | None
    acceptance: AcceptanceFigures | None = None     #: None when the check refused it


@dataclass(frozen=True)
class Tuning:
    """What the baselines and DE cost to tune on a robot (`transfer.controller_thetas`): the rule
    Z-N's experiment settled on, DE's label RMSE in `de_rmse_unit`, and its objective evaluations."""

    zn_rule: str
    de_rmse: float
    de_rmse_unit: str
    de_evals: int


@dataclass(frozen=True)
class RobotRow:
    """Every controller on one robot: the robot's name, DOF, URDF and mass (kg); why its limits
    cannot do the task (`transfer.infeasible_because`; None when they can); the largest joint
    friction and damping from the URDF; the joints without a URDF effort limit; the tuning's cost
    (None for a study without the baselines); the row's wall seconds; and each controller's
    `ControllerRun`, by name, in the study's order."""

    robot: str
    n_dof: int
    urdf: str
    mass_kg: float
    infeasible: str | None
    friction_max: float
    damping_max: float
    effort_fallback: int
    tuning: Tuning | None
    seconds: float
    controllers: dict[str, ControllerRun]

    def as_record(self) -> dict:
        """The row as stored: its fields, plain JSON values (`artifacts.jsonable`)."""
        return jsonable(self)

    @classmethod
    def from_record(cls, record: dict) -> RobotRow:
        """A stored row (`cache.store`'s key and files aside); a record whose fields, or whose
        tuning's or any controller's, are not the record's raises TypeError."""
        own = _fields(cls, {k: v for k, v in _mapping(record, "transfer row").items() if k not in STORE_KEYS})
        tuning = None if own["tuning"] is None else Tuning(**_fields(Tuning, own["tuning"]))
        runs = {}
        for name, run in _mapping(own["controllers"], "controllers").items():
            run = _fields(ControllerRun, run)
            figures = run["acceptance"] and AcceptanceFigures(**_fields(AcceptanceFigures, run["acceptance"]))
            runs[name] = ControllerRun(**{**run, "acceptance": figures})
        return cls(**{**own, "tuning": tuning, "controllers": runs})


def read_row(path: str | os.PathLike) -> RobotRow:
    """The row stored at `path` (out/rows/<robot>.json)."""
    return RobotRow.from_record(read_json(path))


def _mapping(value, what: str) -> dict:
    if not isinstance(value, dict):
        raise TypeError(f"{what}: {type(value).__name__}, not a record")
    return value


def _fields(cls: type, record: dict) -> dict:
    """`record`, whose keys must be the fields of `cls`; else TypeError."""
    names = {f.name for f in fields(cls)}
    own = set(_mapping(record, cls.__name__))
    if own != names:
        raise TypeError(f"fields {sorted(own ^ names)} do not match a {cls.__name__}'s")
    return record
