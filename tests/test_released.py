"""lfpid.released: the shared-gain labelling and the decomposition of the gap, on short Franka runs."""
import itertools
import math

import numpy as np
import pytest

from lfpid import seeds
from lfpid.controller import DEFAULT_GAINS
from lfpid.errors import LfpidError
from lfpid.released import FACTORS, GAIN_BOUNDS, decomposition, shared_objective, tune_shared_gains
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
