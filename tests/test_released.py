"""lfpid.released: the shared-gain labelling and the decomposition of the gap, on short Franka runs."""
import dataclasses
import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

from lfpid import seeds
from lfpid.artifacts import jsonable
from lfpid.controller import DEFAULT_GAINS
from lfpid.errors import LfpidError
from lfpid.released import (FACTORS, GAIN_BOUNDS, Factor, decomposition, joint_rows, largest_step, leaves_limits,
                            shared_objective, tune_shared_gains)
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
    assert rows[0].step == "book" and rows[0].setting == SETTINGS["book"].as_dict()
    assert rows[0].mae_deg == book.mae_deg and rows[0].metric == "book"
    assert rows[-1].setting == SETTINGS["released"].as_dict()
    assert rows[-1].mae_deg == released.mae_deg and rows[-1].metric == "released"
    assert [r.step for r in rows if r.step != "no divergence test"] == ["book"] + [f for f, _ in FACTORS]


def test_every_factor_acts(rows):
    for before, after in itertools.pairwise(rows):
        same = before.mae_deg == after.mae_deg or (math.isnan(before.mae_deg) and math.isnan(after.mae_deg))
        assert not same, f"{after.step} changed nothing"
    # the divergence test is a row of its own exactly after the first row it stopped
    stopped = [k for k, r in enumerate(rows) if not r.stable]
    if stopped:
        assert rows[stopped[0] + 1].step == "no divergence test" and rows[stopped[0] + 1].stable
    else:
        assert rows[-1].changed["divergence"] == "nonfinite"
    assert np.isfinite(rows[-1].mae_deg)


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


def test_a_factor_row_is_written_and_read_back_whole(rows):
    stopped = Factor("s", {"units": "raw"}, {"units": "raw"}, "book", float("nan"), False, 3, [1.0, 2.0])
    for row in (*rows, stopped):
        back = Factor.from_dict(json.loads(json.dumps(jsonable(row))))
        assert back == row or (math.isnan(back.mae_deg) and back == dataclasses.replace(row, mae_deg=back.mae_deg))


def test_largest_step_skips_stopped_runs_and_reads_ratios_both_ways():
    rows = [Factor(s, {}, {}, "book", m, True, 1, []) for s, m in (("book", 0.2), ("a", 2.0), ("b", float("nan")),
                                                                   ("c", 14.0), ("d", 0.5))]
    assert largest_step(rows) == {"step": "d", "before": 14.0, "after": 0.5, "ratio": 0.5 / 14.0}
    with pytest.raises(LfpidError):
        largest_step(rows[:1])


def test_released_adaptation_starts_from_the_labels_as_plain_pd_or_scheduled_by_the_lfpid(robots):
    from lfpid.controller import Theta, manual_fuzzy_theta
    from lfpid.ppo import PPOConfig
    from lfpid.released import adaptation_jobs, adaptation_start
    franka, tuned = robots["franka"], {"kp": 0.4, "kd": 1.2}
    fuzzy = manual_fuzzy_theta(franka.n_dof)
    gains = adaptation_start(franka, "gains", tuned, fuzzy)
    assert np.array_equal(gains["kbar"], SETTINGS["released"].pid_gains(franka, 0.4, 1.2))
    assert np.all(gains["theta"].c == 0) and gains["theta"].pack().tolist() == Theta.default(9).pack().tolist()
    assert adaptation_start(franka, "scales", tuned, fuzzy)["theta"] is fuzzy
    with pytest.raises(LfpidError, match="adapts one of"):
        adaptation_start(franka, "both", tuned, fuzzy)
    jobs = adaptation_jobs(franka, tuned, fuzzy, PPOConfig(seed=3), Path("/nonexistent"))
    assert list(jobs) == ["gains", "scales"] and {j["config"].seed for j in jobs.values()} == {3}
    assert all(j["setting"] == SETTINGS["released"] and j["out"].name == s for s, j in jobs.items())


class _Constant:
    """A stand-in policy with SB3's predict signature: the same action at every step."""

    def __init__(self, action):
        self.action = np.asarray(action, np.float32)

    def predict(self, obs, deterministic=True):
        return self.action, None


def test_adaptation_rows_measure_each_policy_against_its_own_start(robots):
    from lfpid.controller import manual_fuzzy_theta
    from lfpid.ppo import PPOConfig
    from lfpid.released import adaptation_jobs, adaptation_rows, rl_comparison
    franka = robots["franka"]
    jobs = adaptation_jobs(franka, {"kp": 0.4, "kd": 1.2}, manual_fuzzy_theta(9), PPOConfig(episode_steps=120),
                           Path("/nonexistent"))
    stiffer = {"gains": _Constant([0.2, 0.0]), "scales": _Constant(np.zeros(27))}
    rows = adaptation_rows(jobs, stiffer, seed=seeds.test_seeds(0, 1)[0])
    start = released_rollout(franka, 0.4, 1.2, steps=120).mae_deg
    g = rows["gains"]
    assert g["start MAE (deg)"] == start and g["adapted MAE (deg)"] == released_rollout(franka, 0.48, 1.2, steps=120).mae_deg
    assert g["improvement (%)"] == pytest.approx(100 * (start - g["adapted MAE (deg)"]) / start) and g["stable"]
    assert rows["scales"]["improvement (%)"] == 0.0 and rows["scales"]["dim"] == 27 and len(g["per_joint"]) == 9
    book = {"franka": {"Meta-LF-PID": {"MAE": 0.2}, "Meta-LF-PID+RL": {"MAE": 0.19}, "improvement (%)": {"MAE": 5.0}}}
    table = rl_comparison({"franka": rows}, book, {"franka": [7.51, 6.26, 16.6]})
    assert [(x["setting"], x["adapted"]) for x in table] == [("paper", "scales"), ("book", "scales"),
                                                              ("released", "gains"), ("released", "scales")]
    assert table[0]["improvement (%)"] == 16.6 and table[1]["improvement (%)"] == 5.0
