"""Tracking comparisons: several controllers on the same references of one robot, and their table.

The comparison tables of chapters 01 and 05: every controller runs every reference for the same
number of control periods; a run that diverges counts as unstable and is left out of the means,
and the table says how many runs stayed stable.
"""
from __future__ import annotations

import math
from collections.abc import Callable

from .controller import Controller
from .references import Reference
from .robots import Robot
from .simulation import rollout
from .trace import Trace

#: The MAE over every joint as the paper prints it, a finger's metres x 180/pi (`metrics.printed_mae`).
PRINTED = "MAE every joint (deg, as printed)"
#: The figures of a tracking row (Sec 3.4; degrees over the revolute joints, mm over the prismatic;
#: and `PRINTED`).
ROW_FIGURES = {"MAE (deg)": "mae_deg", "RMSE (deg)": "rmse_deg", "Max (deg)": "max_deg", "Std (deg)": "std_deg",
               "MAE fingers (mm)": "mae_mm", PRINTED: "mae_printed"}


def lfpid_or_refused(robot: Robot, theta) -> Controller | None:
    """The LF-PID of `theta` on `robot`, or None where the stability check refused it (theta None):
    what `tracking_runs` counts as a refused controller."""
    return None if theta is None else Controller.lfpid(robot, theta)


def tracking_runs(robot: Robot, controllers: dict[str, Controller | Callable[[], Controller] | None],
                  references: list[Reference], steps: int) -> tuple[list[dict], dict[str, Trace]]:
    """Every controller (or factory of one) on every reference for `steps` control periods.

    A controller given as None is one the stability check refused (`lfpid.stability.Refused`):
    each of its runs is a failure, unstable with no figures and marked refused, never left out.

    Returns
    -------
    rows, first
        One row per (controller, reference): robot, controller, reference, stable, refused and the
        `ROW_FIGURES`; and each run controller's trace on the first reference.
    """
    rows, first = [], {}
    for name, make in controllers.items():
        ctl = make() if callable(make) else make
        for k, ref in enumerate(references):
            if ctl is None:
                rows.append({"robot": robot.name, "controller": name, "reference": k, "stable": False, "refused": True,
                             **dict.fromkeys(ROW_FIGURES, math.nan)})
                continue
            tr = rollout(robot, ctl, ref, steps)
            m = tr.metrics()
            rows.append({"robot": robot.name, "controller": name, "reference": k, "stable": m.stable, "refused": False,
                         **{col: getattr(m, attr) for col, attr in ROW_FIGURES.items()}})
            if k == 0:
                first[name] = tr
    return rows, first


def tracking_table(rows: list[dict]):
    """Mean figures per (robot, controller) over the stable runs, with a "stable runs" column
    ("k/K", "0/K refused" for a controller the check refused). A pandas DataFrame in the order the
    rows came."""
    import pandas as pd  # pandas: only the table needs it
    df = pd.DataFrame(rows)
    if "refused" not in df:
        df["refused"] = False
    g = df.groupby(["robot", "controller"], sort=False)
    table = g.mean(numeric_only=True).drop(columns=["reference", "stable", "refused"])
    table = table.dropna(axis=1, how="all")
    refused = g["refused"].all().map({True: " refused", False: ""})
    table.insert(0, "stable runs", g["stable"].sum().astype(int).astype(str) + "/" + g.size().astype(str) + refused)
    return table
