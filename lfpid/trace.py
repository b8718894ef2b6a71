"""The records of a closed-loop run (`simulation.rollout`): what it measured (`Trace`) and, when it
was declared diverged, why (`Failure`)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .metrics import Metrics, tracking_metrics
from .rate import DT


@dataclass(frozen=True)
class Failure:
    """Why a run was declared diverged: the first joint over a bound at the step it was sensed.

    `criterion` is "error" (|q_ref - q| over DIVERGED_RAD / DIVERGED_M), "speed" (|qd| over
    DIVERGED_SPEED_*) or "non-finite" (or, from `lfpid.stability`, "held error": a stable run's
    error over what the check allows, and "tracking": a joint's mean |error| over its share of the
    reference's swing, `step` then the run's length); `value` and `limit` are in rad, m, rad/s or m/s."""

    step: int
    joint: int
    name: str
    criterion: str
    value: float
    limit: float
    dt: float = DT      #: the control period (s)

    def text(self) -> str:
        """One line: which joint, which criterion, at which step."""
        if self.criterion == "non-finite":
            what = "a non-finite state"
        elif self.criterion == "held error":
            what = f"|error| {abs(self.value):.3g} over the {self.limit:.3g} the check allows"
        elif self.criterion == "tracking":
            return (f"joint {self.joint + 1} ({self.name}): mean |error| {self.value:.3g} over the {self.limit:.3g} "
                    f"a joint that follows this reference shows, over {self.step * self.dt:.3f} s")
        else:
            what = f"|{self.criterion}| {abs(self.value):.3g} over {self.limit:.3g}"
        return f"joint {self.joint + 1} ({self.name}): {what} at step {self.step} ({self.step * self.dt:.3f} s)"


@dataclass
class Trace:
    """What a rollout measured. Arrays (T, n) in rad or m; `steps` < requested when it diverged,
    and `failure` says why."""

    q_ref: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    gains: np.ndarray | None
    stable: bool
    steps: int
    revolute: np.ndarray = field(repr=False)
    failure: Failure | None = None
    stopped: bool = False   #: cut short by `rollout`'s stop_rmse: its RMSE over all steps exceeds that
    dt: float = DT          #: the control period (s)

    @property
    def error(self) -> np.ndarray:
        return self.q_ref - self.q

    @property
    def t(self) -> np.ndarray:
        return np.arange(self.steps) * self.dt

    def metrics(self) -> Metrics:
        return tracking_metrics(self.error, self.revolute, stable=self.stable)
