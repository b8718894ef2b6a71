"""Tracking comparisons: several controllers on the same references of one robot, and their table.

The comparison tables of chapters 01 and 05: every controller runs every reference for the same
number of control periods; a run that diverges counts as unstable and is left out of the means,
and the table says how many runs stayed stable.
"""
from __future__ import annotations

from collections.abc import Callable

from .controller import Controller
from .robots import Robot
from .simulation import Trace, rollout
from .references import Reference

#: The figures of a tracking row (Sec 3.4; degrees over the revolute joints, mm over the prismatic).
ROW_FIGURES = {"MAE (deg)": "mae_deg", "RMSE (deg)": "rmse_deg", "Max (deg)": "max_deg", "Std (deg)": "std_deg",
               "MAE fingers (mm)": "mae_mm"}


def tracking_runs(robot: Robot, controllers: dict[str, Controller | Callable[[], Controller]],
                  references: list[Reference], steps: int) -> tuple[list[dict], dict[str, Trace]]:
    """Every controller (or factory of one) on every reference for `steps` control periods.

    Returns
    -------
    rows, first
        One row per (controller, reference): robot, controller, reference, stable and the
        `ROW_FIGURES`; and each controller's trace on the first reference.
    """
    rows, first = [], {}
    for name, make in controllers.items():
        ctl = make() if callable(make) else make
        for k, ref in enumerate(references):
            tr = rollout(robot, ctl, ref, steps)
            m = tr.metrics()
            rows.append({"robot": robot.name, "controller": name, "reference": k, "stable": m.stable,
                         **{col: getattr(m, attr) for col, attr in ROW_FIGURES.items()}})
            if k == 0:
                first[name] = tr
    return rows, first


def tracking_table(rows: list[dict]):
    """Mean figures per (robot, controller) over the stable runs, with a "stable runs" column
    ("k/K"). A pandas DataFrame in the order the rows came."""
    import pandas as pd
    df = pd.DataFrame(rows)
    g = df.groupby(["robot", "controller"], sort=False)
    table = g.mean(numeric_only=True).drop(columns=["reference", "stable"])
    table = table.dropna(axis=1, how="all")
    table.insert(0, "stable runs", g["stable"].sum().astype(int).astype(str) + "/" + g.size().astype(str))
    return table
