import numpy as np
import pytest
from conftest import upright_urdf

from lfpid.controller import Theta
from lfpid.errors import LfpidError
from lfpid.leaks import INFEASIBLE, LET_OUT, LeakRow, leak_rates, robot_leaks


def _row(kind, runs, diverged, outcome=LET_OUT, robot="r"):
    return LeakRow(robot, kind, 2, "c", outcome, None, None, runs, diverged, 0, [], 0.0)


def test_a_diverged_run_is_counted_and_the_bound_is_exact():
    from scipy.stats import beta
    rows = [_row("arm", 50, 0, robot="a"), _row("arm", 50, 1, robot="b"), _row("chain", 0, 0, "refused", robot="c")]
    arm, chain, total = leak_rates(rows)
    assert (arm.kind, arm.robots, arm.let_out, arm.runs, arm.diverged) == ("arm", 2, 2, 100, 1)
    assert arm.rate == pytest.approx(0.01)
    assert arm.rate_upper95 == pytest.approx(beta.ppf(0.975, 2, 99))       # Clopper-Pearson, two-sided 95 %
    assert chain.refused == 1 and chain.runs == 0 and np.isnan(chain.rate)
    assert total.kind == "all" and total.robots == 3 and total.runs == 100
    with pytest.raises(LfpidError):
        leak_rates([])


def test_an_infeasible_robot_lets_nothing_out(tmp_path):
    path = tmp_path / "upright.urdf"
    path.write_text(upright_urdf(effort=0.001))
    rows = robot_leaks(str(path), "tiny", {}, 1, 2, 240)
    assert [r["outcome"] for r in rows] == [INFEASIBLE, INFEASIBLE] and all(r["runs"] == 0 for r in rows)
    assert "needs" in rows[0]["why"] and "effort limit of 0.001 N m" in rows[0]["why"]


def test_the_study_catches_a_leak_when_the_check_lets_one_through(monkeypatch):
    """With a check that lets everything out, a controller that diverges shows as leaked runs."""
    import lfpid.stability as stability
    monkeypatch.setattr(stability, "checked_prediction", lambda robot, theta, **kw: (theta, 1.0))
    stiff = Theta.default(7, gains=(1.0, 0.05, 300.0))        # Kd dt / J >> 2
    rows = {r["controller"]: r for r in robot_leaks("kuka", "platform", {"stiff": stiff.pack().tolist()}, 0, 2, 240)}
    assert rows["stiff"]["outcome"] == LET_OUT and rows["stiff"]["diverged"] == 2 == rows["stiff"]["runs"]
    assert rows["default PID"]["diverged"] == 0 and len(rows["stiff"]["failures"]) == 2
