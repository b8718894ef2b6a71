import math

import numpy as np
import pytest

from lfpid.metrics import tracking_metrics


def test_metrics_match_hand_computed_values():
    # two revolute joints (rad) and one prismatic joint (m), four time steps
    d = np.radians
    e = np.array([[d(1.0), d(-3.0), 0.001],
                  [d(-1.0), d(4.0), -0.002],
                  [d(3.0), d(0.0), 0.000],
                  [d(-3.0), d(0.0), 0.003]])
    m = tracking_metrics(e, np.array([True, True, False]))
    # MAE: joint means |e| = 2.0 and 1.75 deg -> 1.875
    assert math.isclose(m.mae_deg, 1.875)
    norms = np.array([math.sqrt(10), math.sqrt(17), 3.0, 3.0])
    assert math.isclose(m.rmse_deg, math.sqrt((10 + 17 + 9 + 9) / 4))
    assert math.isclose(m.max_deg, math.sqrt(17))
    assert math.isclose(m.std_deg, float(np.std(norms)))
    assert math.isclose(m.mae_mm, 1.5)                                  # prismatic in mm, apart
    assert math.isclose(m.max_mm, 3.0)
    assert [p["unit"] for p in m.per_joint] == ["deg", "deg", "mm"]
    assert math.isclose(m.per_joint[1]["max"], 4.0)


def test_unstable_run_reports_nan_not_a_huge_number():
    m = tracking_metrics(np.full((10, 2), 1e9), np.array([True, True]), stable=False)
    assert not m.stable and math.isnan(m.mae_deg) and math.isnan(m.rmse_deg)
    assert m.as_dict()["mae_deg"] is None


def test_no_prismatic_joints_gives_no_mm_figures():
    m = tracking_metrics(np.zeros((5, 3)), np.array([True] * 3))
    assert m.mae_mm is None and m.mae_deg == 0.0


def test_the_papers_mae_counts_a_fingers_metres_as_degrees_beside_the_books_revolute_mae():
    from lfpid.metrics import printed_mae, tracking_metrics
    e = np.zeros((10, 3))
    e[:, 0] = np.radians(2.0)                  # a revolute joint 2 deg off
    e[:, 2] = 0.01                             # a finger 10 mm off: 0.01 x 180/pi = 0.573 "deg"
    m = tracking_metrics(e, np.array([True, True, False]))
    assert m.mae_deg == pytest.approx(1.0)                                  # the book: revolute joints only
    assert m.mae_printed == pytest.approx((2.0 + 0.0 + 0.01 * 180 / np.pi) / 3)
    assert printed_mae([10.23, 2.0], ["deg", "mm"]) == pytest.approx((10.23 + 0.002 * 180 / np.pi) / 2)
