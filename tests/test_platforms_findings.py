"""lfpid.book.findings.platforms: chapter 01's tables and findings follow the robots and runs."""
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from lfpid.book.chapter import glue_names
from lfpid.book.findings.platforms import filter_lag_deg, joint_table, platforms_findings, zn_table
from lfpid.controller import DERIVATIVE_CUTOFF_HZ, OMEGA_C, gain_units
from lfpid.rate import DT, RATE_HZ
from lfpid.robots import load_robot


@pytest.fixture(scope="module")
def kuka():
    return load_robot("kuka")


def test_joint_table_has_a_row_per_joint_with_its_kp_unit(kuka):
    t = joint_table({"kuka": kuka})
    assert list(t.joint) == [j.name for j in kuka.joints]
    assert np.array_equal(t["Kp unit"].to_numpy(), gain_units(kuka)[0])
    assert np.array_equal(t["M_ii(q_nom)"].to_numpy(), kuka.inertia)


def test_zn_table_reads_the_ultimate_gain_in_the_robots_units(kuka):
    unit = gain_units(kuka)[0]
    z = SimpleNamespace(rule="classic", integral=2.0, backoff=0.5, stable=True, ku=3 * unit, tu=np.full(kuka.n_dof, 4 * DT))
    row = zn_table({"kuka": z}, {"kuka": kuka}).loc["kuka"]
    assert row["K_u / unit (median)"] == pytest.approx(3.0) and row["T_u / dt (median)"] == pytest.approx(4.0)


def test_filter_lag_is_the_low_pass_phase_at_the_crossover():
    assert filter_lag_deg() == pytest.approx(np.degrees(np.arctan2(OMEGA_C, 2 * np.pi * DERIVATIVE_CUTOFF_HZ)))
    assert 0 < filter_lag_deg() < 90


def test_platforms_findings_name_each_robot_and_controller(kuka):
    tracking = pd.DataFrame({"MAE (deg)": [1.5, 0.25]},
                            index=pd.MultiIndex.from_tuples([("kuka", "PID"), ("kuka", "LF-PID (hand-set)")]))
    steps = pd.DataFrame({"overshoot_pct": [3.0, 7.5], "settling_time": [0.4, 0.2]})
    f = platforms_findings({"kuka": kuka}, tracking, steps)
    names = glue_names(f)
    assert names["mae-kuka-pid"] == 1.5 and names["mae-kuka-lf-pid"] == 0.25
    assert names["last-inertia-kuka"] == float(kuka.inertia[-1]) and names["rate-hz"] == RATE_HZ
    assert f.step_overshoot_max == 7.5 and f.step_settling_max == 0.4
