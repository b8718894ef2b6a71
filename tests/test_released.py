"""lfpid.released: the shared-gain labelling and the decomposition of the gap, on short Franka runs."""
import itertools
import math

import numpy as np
import pytest

from lfpid import seeds
from lfpid.controller import DEFAULT_GAINS
from lfpid.errors import LfpidError
from lfpid.released import (FACTORS, GAIN_BOUNDS, decomposition, joint_rows, largest_step, leaves_limits, shared_objective,
                            tune_shared_gains)
from lfpid.settings import SETTINGS
from lfpid.simulation import released_rollout

STEPS = 240                      #: a 1 s objective: fast, and the start transient still dominates it
BUDGET = {"population": 6, "generations": 2, "polish_evals": 6, "steps": STEPS}


@pytest.fixture(scope="module")
def tuned(robots):
    return tune_shared_gains(robots["franka"], seed=0, **BUDGET)


def test_de_stays_in_bounds_and_beats_the_bounds_midpoint(robots, tuned):
    lo, hi = GAIN_BOUNDS
    assert lo <= tuned["kp"] <= hi and lo <= tuned["kd"] <= hi
    mid = math.sqrt(lo * hi)                    # the log-space midpoint DE searches around
    assert tuned["objective"] < shared_objective(robots["franka"], mid, mid, STEPS)
    # the reported objective is the one of the reported gains
    assert tuned["objective"] == pytest.approx(shared_objective(robots["franka"], tuned["kp"], tuned["kd"], STEPS))


def test_the_polish_never_worsens_de_and_keeps_its_budget(robots, tuned):
    assert tuned["objective"] <= tuned["de_objective"]
    assert tuned["evaluations"] <= BUDGET["population"] * (BUDGET["generations"] + 1) + BUDGET["polish_evals"]
    # a polish with no budget returns DE's point
    none = tune_shared_gains(robots["franka"], seed=0, **{**BUDGET, "polish_evals": 0})
    assert (none["kp"], none["kd"], none["objective"]) == (none["de_kp"], none["de_kd"], none["de_objective"])
    assert (none["de_kp"], none["de_objective"]) == (tuned["de_kp"], tuned["de_objective"])       # same seed, same DE


def test_the_labelling_refuses_what_it_cannot_tune(robots):
    with pytest.raises(LfpidError, match="shared raw"):
        tune_shared_gains(robots["franka"], setting=SETTINGS["book"], **BUDGET)
    with pytest.raises(LfpidError, match="at least 5"):
        tune_shared_gains(robots["franka"], **{**BUDGET, "population": 4})


@pytest.fixture(scope="module")
def rows(robots):
    return decomposition(robots["franka"], 0.3, 1.0, steps=480, seed=2)


def test_decomposition_runs_from_the_book_setting_to_the_released_one(robots, rows):
    franka = robots["franka"]
    g = DEFAULT_GAINS
    book = released_rollout(franka, g[0], g[2], ki=g[1], steps=480, setting=SETTINGS["book"], rng=seeds.evaluation(2))
    released = released_rollout(franka, 0.3, 1.0, steps=480)
    assert rows[0]["step"] == "book" and rows[0]["setting"] == SETTINGS["book"].as_dict()
    assert rows[0]["mae_deg"] == book.mae_deg and rows[0]["metric"] == "book"
    assert rows[-1]["setting"] == SETTINGS["released"].as_dict()
    assert rows[-1]["mae_deg"] == released.mae_deg and rows[-1]["metric"] == "released"
    assert [r["step"] for r in rows if r["step"] != "no divergence test"] == ["book"] + [f for f, _ in FACTORS]


def test_every_factor_acts(rows):
    for before, after in itertools.pairwise(rows):
        same = before["mae_deg"] == after["mae_deg"] or (math.isnan(before["mae_deg"]) and math.isnan(after["mae_deg"]))
        assert not same, f"{after['step']} changed nothing"
    # the divergence test is a row of its own exactly after the first row it stopped
    stopped = [k for k, r in enumerate(rows) if not r["stable"]]
    if stopped:
        assert rows[stopped[0] + 1]["step"] == "no divergence test" and rows[stopped[0] + 1]["stable"]
    else:
        assert rows[-1]["changed"]["divergence"] == "nonfinite"
    assert np.isfinite(rows[-1]["mae_deg"])


def test_the_joints_the_released_reference_drives_outside_their_limits(robots):
    # Franka: joint 4 spans [-3.07, -0.07] and joint 6 [-0.02, 3.75] rad, the fingers 0-0.04 m, all
    # against 0 +- 0.3; Laikago's and KUKA's ranges hold the reference
    assert np.flatnonzero(leaves_limits(robots["franka"])).tolist() == [3, 5, 7, 8]
    assert not leaves_limits(robots["laikago"]).any()


def test_joint_rows_set_each_joint_beside_the_paper_and_the_book(robots):
    franka = robots["franka"]
    run = released_rollout(franka, 0.3, 1.0, steps=60)
    book = [{"Meta-LF-PID": 0.1 * k, "unit": "deg" if k < 8 else "mm"} for k in range(9)]
    table = joint_rows(franka, run, [[float(k), 0.0] for k in range(9)], book)
    assert [r["joint"] for r in table] == list(range(1, 10)) and table[7]["unit"] == "m*180/pi"
    assert table[3]["released - paper"] == pytest.approx(run.released.per_joint[3]["mae"] - 3.0)
    assert table[8]["book"] == pytest.approx(0.8) and table[8]["book unit"] == "mm" and table[3]["leaves limits"]
    with pytest.raises(LfpidError, match="different joints"):
        joint_rows(franka, run, [[1.0, 0.0]] * 8, book)


def test_largest_step_skips_stopped_runs_and_reads_ratios_both_ways():
    rows = [{"step": s, "mae_deg": m} for s, m in (("book", 0.2), ("a", 2.0), ("b", float("nan")), ("c", 14.0),
                                                   ("d", 0.5))]
    assert largest_step(rows) == {"step": "d", "before": 14.0, "after": 0.5, "ratio": 0.5 / 14.0}
    with pytest.raises(LfpidError):
        largest_step(rows[:1])
