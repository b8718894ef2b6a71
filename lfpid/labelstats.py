"""The labels as a reader sees them: a row per label, the errors per robot, the audit's verdicts, the cost per robot.

Chapter 03's tables of what labelling (`lfpid.labelling`) produced, from each robot's labels as
`labelling.read_labels` gives them (variant id -> `labels.Label`), robots in the order given.
"""
from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

from .labelling import label_cost
from .labels import ConvergenceBand, Label, convergence_band
from .statistics import error_distribution

#: A label's fields that its table row shows.
ROW_FIELDS = ("id", "rmse", "rmse_unit", "evals", "sim_steps", "seconds", "stable")


def every_label(labels: dict[str, dict[str, Label]]) -> list[Label]:
    """Every robot's labels in one list, robot by robot."""
    return [r for name in labels for r in labels[name].values()]


def label_table(labels: dict[str, dict[str, Label]]) -> pd.DataFrame:
    """A row per label: its robot and its `ROW_FIELDS`."""
    return pd.DataFrame([dict(robot=name, **{k: getattr(r, k) for k in ROW_FIELDS})
                         for name in labels for r in labels[name].values()])


def per_robot_errors(table: pd.DataFrame) -> pd.DataFrame:
    """Per robot of `label_table`: variants, the error's unit, its mean, min and max, and the mean
    evaluations and seconds per variant."""
    return table.groupby("robot").agg(variants=("id", "size"), unit=("rmse_unit", "first"), rmse_mean=("rmse", "mean"),
                                      rmse_min=("rmse", "min"), rmse_max=("rmse", "max"),
                                      evals=("evals", "mean"), seconds=("seconds", "mean"))


def errors_by_robot(table: pd.DataFrame, robots: list[str]) -> dict[str, list[float]]:
    """Robot -> the label errors of its variants, from `label_table`."""
    return {n: table.loc[table.robot == n, "rmse"].tolist() for n in robots}


def error_summary(table: pd.DataFrame) -> dict:
    """The label errors of `label_table` over every robot: their units, mean, std (ddof 1), min and max."""
    return {"unit": sorted(set(table.rmse_unit)), **error_distribution(table.rmse)}


def convergence_bands(labels: dict[str, dict[str, Label]]) -> dict[str, ConvergenceBand]:
    """Robot -> `labels.convergence_band` of its labels' search histories."""
    return {n: convergence_band([r.history for r in labels[n].values()]) for n in labels}


def audit_table(audit: list[dict]) -> pd.DataFrame:
    """`labelling.audit_dataset`'s rows as a table, with whether each label beats the default PID and Z-N."""
    table = pd.DataFrame(audit)
    table["beats PID"] = table["label"] < table["pid"]
    table["beats Z-N"] = table["label"] < table["zn"]
    return table


@dataclass(frozen=True)
class LabelCosts:
    """What labelling cost (`labelling.label_cost`), per robot and over every label.

    :param per_robot: robot -> the `label_cost` of its labels
    :param overall: the `label_cost` of every label
    """

    per_robot: dict[str, dict]
    overall: dict

    def table(self) -> pd.DataFrame:
        """A row per robot, a column per figure."""
        return pd.DataFrame(self.per_robot).T


def label_costs(labels: dict[str, dict[str, Label]], evals: int) -> LabelCosts:
    """The `LabelCosts` of `labels`, seconds scaled to `evals` evaluations (the paper's budget)."""
    return LabelCosts({name: label_cost(list(labels[name].values()), evals) for name in labels},
                      label_cost(every_label(labels), evals))
