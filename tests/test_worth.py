"""Search curves from four starts (chapter 11): what a warm start saves, failures kept in."""
import math

import numpy as np
import pytest
from conftest import one_joint_urdf

from lfpid import worth
from lfpid.controller import Theta
from lfpid.tuning import STARTS

EVALS = 24


@pytest.fixture(scope="module")
def pendulum(tmp_path_factory):
    path = tmp_path_factory.mktemp("worth") / "one.urdf"
    path.write_text(one_joint_urdf(com=0.1, axis="0 1 0"))
    return str(path)


def test_the_checkpoints_hold_the_budgets_within_the_search():
    assert worth.mae_checkpoints(232, (148, 232)) == [8, 24, 64, 148, 232]
    assert worth.mae_checkpoints(26, (148, 26)) == [8, 24, 26]


def test_a_curve_row_reads_every_evaluation_and_resumes(pendulum, tmp_path, monkeypatch):
    predict = lambda robot: Theta.default(robot.n_dof)      # noqa: E731
    rows = worth.study([pendulum], predict, tmp_path, EVALS, (EVALS,), 0, references=4, steps=240, progress=False)
    row = rows[0]
    assert row["checkpoints"] == [8, EVALS] and set(STARTS) <= set(row)
    for s in STARTS:
        assert len(row[s]["scores"]) == EVALS and len(row[s]["mae_deg"]) == 2
        assert np.all(np.diff(row[s]["scores"]) <= 0) and np.all(np.diff(row[s]["seconds"]) >= 0)
    # warm at the prediction (here the default PID) starts where the zero-shot scores
    assert row[STARTS[0]]["scores"][0] == pytest.approx(row[worth.ZERO_SHOT]["score"], rel=1e-9)
    monkeypatch.setattr(worth, "curve_row", lambda **task: pytest.fail("redone"))
    assert worth.study([pendulum], predict, tmp_path, EVALS, (EVALS,), 0, references=4, steps=240,
                       progress=False) == rows


def _row(scratch, warm, other=None, zero=1.0, maes=(1.0, 0.5)):
    return {"robot": "r", "evaluations": len(scratch), "checkpoints": [1, len(scratch)],
            worth.ZERO_SHOT: {"score": zero, "mae_deg": None},
            STARTS[0]: {"scores": warm, "seconds": list(range(len(warm))), "spent": len(warm), "mae_deg": [None, 0.6]},
            STARTS[1]: {"scores": other or warm, "seconds": [0.0] * len(warm), "spent": len(warm),
                        "mae_deg": [2.0, 0.5]},
            STARTS[2]: {"scores": scratch, "seconds": [0.0] * len(scratch), "spent": len(scratch),
                        "mae_deg": list(maes)}}


def test_evaluations_saved_count_against_des_own_and_a_start_that_never_reaches_spent_them_all():
    scratch = [10.0, 5.0, 2.0, 1.3, 1.0]        # within 1.2 x 1.0 at evaluation 5 (1.3 is just outside)
    warm = [3.0, 1.2, 1.2, 1.1, 1.1]            # exactly at 1.2 at evaluation 2
    assert worth.saved(_row(scratch, warm), STARTS[0]) == (5, 2)
    never = [3.0, 2.0, 1.5, 1.21, 1.21]         # just outside, to the end
    s = worth.summary([_row(scratch, warm, never), _row(scratch, warm, never)])
    assert s[STARTS[0]] == {"median saved": 3.0, "reached": 2, "robots": 2}
    assert s[STARTS[1]] == {"median saved": 0.0, "reached": 0, "robots": 2}


def test_ratios_keep_a_failed_run_as_infinite_and_a_failed_reference_as_unknown():
    row = _row([4.0, 2.0], [3.0, 1.0], zero=6.0)
    r, zero, marks = worth.ratios([row])
    np.testing.assert_array_equal(r[STARTS[0]], [[1.5, 0.5]])
    np.testing.assert_array_equal(zero, [3.0])
    assert marks == [1, 2]
    m, zero_m, marks_m = worth.ratios([row], "mae_deg")
    assert math.isinf(m[STARTS[0]][0, 0]) and m[STARTS[1]][0, 0] == 4.0 and math.isinf(zero_m[0])     # the zero-shot diverged
    m, _, _ = worth.ratios([_row([4.0, 2.0], [3.0, 1.0], maes=(1.0, None))], "mae_deg")
    assert np.isnan(m[STARTS[0]]).all() and marks_m == [1, 2]


def test_the_quartile_band_leaves_out_what_was_not_measured_and_keeps_a_failure():
    from lfpid.worth import quartile_band
    b = quartile_band(np.array([[1.0, 2.0], [3.0, np.nan], [5.0, np.inf]]))
    assert b.median.tolist() == [3.0, np.inf] and b.low[0] == 2.0 and b.high[0] == 4.0
    one = quartile_band([1.0, 2.0, np.nan, 3.0])
    assert (float(one.low), float(one.median), float(one.high)) == (1.5, 2.0, 2.5)
