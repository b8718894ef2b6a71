import numpy as np
import pytest

from lfpid.labels import Label
from lfpid.labelstats import (ROW_FIELDS, audit_table, convergence_bands, error_summary, errors_by_robot, every_label,
                              label_costs, label_table, per_robot_errors)


def _label(name: str, rmse: float, seconds: float = 2.0, evals: int = 10, history=(5.0, 3.0, 1.0)) -> Label:
    return Label(id=name, params=f"{name}.json", z=[0.0] * 9, rmse=rmse, rmse_unit="deg", stable=True, evals=evals,
                 sim_steps=100 * evals, stopped=1, seconds=seconds, finished=0.0, history=list(history), n_dof=1,
                 robot="r", urdf="r.urdf")


@pytest.fixture
def labels():
    return {"kuka": {"k0": _label("k0", 1.0), "k1": _label("k1", 3.0, seconds=4.0, history=(4.0, 2.0, 2.0, 0.5))},
            "franka": {"f0": _label("f0", 2.0, evals=20)}}


def test_a_row_per_label_robot_by_robot(labels):
    table = label_table(labels)
    assert list(table.columns) == ["robot", *ROW_FIELDS] and table.id.tolist() == ["k0", "k1", "f0"]
    assert [r.id for r in every_label(labels)] == ["k0", "k1", "f0"]
    assert errors_by_robot(table, ["franka", "kuka"]) == {"franka": [2.0], "kuka": [1.0, 3.0]}
    assert error_summary(table) == {"unit": ["deg"], "mean": 2.0, "std": 1.0, "min": 1.0, "max": 3.0}


def test_the_errors_per_robot(labels):
    per = per_robot_errors(label_table(labels))
    assert per.loc["kuka", "variants"] == 2 and per.loc["kuka", "rmse_mean"] == 2.0 and per.loc["kuka", "seconds"] == 3.0
    assert per.loc["franka", "evals"] == 20 and per.loc["franka", "unit"] == "deg"


def test_the_convergence_bands_are_cut_to_the_shortest_search(labels):
    bands = convergence_bands(labels)
    assert list(bands) == ["kuka", "franka"]
    assert bands["kuka"].evaluations.tolist() == [1, 2, 3] and bands["kuka"].median.tolist() == [4.5, 2.5, 1.5]


def test_the_audit_says_whether_each_label_beats_the_baselines():
    table = audit_table([{"id": "a", "label": 1.0, "pid": 2.0, "zn": 0.5}, {"id": "b", "label": 1.0, "pid": 1.0, "zn": 9.0}])
    assert table["beats PID"].tolist() == [True, False] and table["beats Z-N"].tolist() == [False, True]


def test_the_costs_per_robot_and_overall(labels):
    cost = label_costs(labels, evals=100)
    assert list(cost.per_robot) == ["kuka", "franka"] and list(cost.table().index) == ["kuka", "franka"]
    assert cost.per_robot["kuka"]["seconds_per_variant"] == 3.0
    # scaled to 100 evaluations: 0.2, 0.4 and 0.1 s per evaluation, averaged over the three labels
    assert cost.overall["seconds_at_100_evals"] == pytest.approx(100 * np.mean([0.2, 0.4, 0.1]))
    assert cost.overall["cut_short_share"] == pytest.approx(3 / 40)
