"""A variant's label as a typed record (`Label`), read from its stored record by one function,
and the figures made from many labels: how DE converged over them (`convergence_band`)."""
from __future__ import annotations

import os
from dataclasses import dataclass, fields
from typing import NamedTuple

import numpy as np

from .artifacts import read_json


@dataclass(frozen=True)
class Label:
    """One variant's stored label (labels/<id>.json, beside its params file): the variant id, the
    params file holding theta (relative to the label folder), the search point z (9,), the label's
    RMSE in `rmse_unit` (deg over the revolute joints, or mm on a robot without any:
    `metrics.rmse_columns`), whether it ran stable, the objective evaluations and simulated steps
    it cost, the runs cut short as lost (`Objective`), its wall seconds on its core and the
    time.time() it finished at, the best-so-far objective per evaluation, and the robot's n_dof,
    name and URDF. Written by `labelling` as each label finishes, read by `read_label`."""

    id: str
    params: str
    z: list[float]
    rmse: float
    rmse_unit: str
    stable: bool
    evals: int
    sim_steps: int
    stopped: int
    seconds: float
    finished: float
    history: list[float]
    n_dof: int
    robot: str
    urdf: str


#: The bookkeeping `cache.store` adds to a stored record: not the label's own fields.
_STORE_KEYS = ("key", "files")
_LABEL_FIELDS = frozenset(f.name for f in fields(Label))


def as_label(record: dict) -> Label:
    """A stored record as a `Label`; a record with other fields than a label's raises TypeError."""
    own = {k: v for k, v in record.items() if k not in _STORE_KEYS}
    if set(own) != _LABEL_FIELDS:
        raise TypeError(f"fields {sorted(set(own) ^ _LABEL_FIELDS)} do not match a label's")
    return Label(**own)


def read_label(path: str | os.PathLike) -> Label:
    """The label at `path` (labels/<id>.json)."""
    return as_label(read_json(path))


class ConvergenceBand(NamedTuple):
    """How DE converged on one robot's variants: per objective evaluation (1-based, up to the
    shortest history), the median best-so-far objective and the BAND quantiles around it."""

    evaluations: np.ndarray
    median: np.ndarray
    low: np.ndarray
    high: np.ndarray


#: The quantiles of `convergence_band`'s band over variants.
BAND = (0.1, 0.9)


def convergence_band(histories: list[list[float]]) -> ConvergenceBand:
    """The `ConvergenceBand` of one robot's labels (`Label.history` each), cut to the shortest."""
    m = min(len(h) for h in histories)
    a = np.array([h[:m] for h in histories], float)
    return ConvergenceBand(np.arange(1, m + 1), np.median(a, 0), np.quantile(a, BAND[0], 0), np.quantile(a, BAND[1], 0))
