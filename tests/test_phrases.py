"""lfpid.book.phrases: each phrase follows the rows it is given."""
import dataclasses
from types import SimpleNamespace

import numpy as np

from lfpid.book.phrases import force_effect, idle_factors, joints_phrase, spot_phrase, within_phrase
from lfpid.released import FACTORS, FORCE_STEP, METRIC_STEP, Factor


def _rows(maes):
    return [Factor(step, {}, {}, "book", m, True, 1, []) for step, m in zip(["book", *(f[0] for f in FACTORS)], maes)]


def test_joints_are_counted_in_words():
    assert joints_phrase([]) == "no joint"
    assert joints_phrase([3]) == "joint 3"
    assert joints_phrase([2, 5]) == "joints 2, 5"


def test_the_force_step_says_what_it_replaced_and_whether_the_mae_moved():
    rows = _rows([1.0, 2.0, 2.0, 3.0, 4.0, 4.0])
    assert FORCE_STEP == "force 100" and rows[5].step == FORCE_STEP
    assert force_effect(rows, [87.0, 12.0, 87.0]) == "the URDF efforts 12, 87 (N m, N) replaced by 100 changes nothing"
    rows[5] = dataclasses.replace(rows[5], mae_deg=5.5)
    assert force_effect(rows, [87.0]).endswith("moves the MAE from 4.00° to 5.50°")


def test_an_idle_factor_is_named_with_the_robots_reason():
    rows = _rows([1.0, 2.0, 2.0, 3.0, 4.0, 4.0])                 # the metric and the force steps change nothing
    arm = SimpleNamespace(revolute=np.array([True, True]), effort=np.array([100.0, 100.0]))
    assert idle_factors(rows, arm) == (f'"{METRIC_STEP}" (no prismatic joint); '
                                       f'"{FORCE_STEP}" (its URDF effort is 100 on every joint)')
    hand = SimpleNamespace(revolute=np.array([True, False]), effort=np.array([87.0, 20.0]))
    assert idle_factors(rows, hand) == f'"{METRIC_STEP}" (no measured effect); "{FORCE_STEP}" (no measured effect)'
    assert idle_factors(_rows([1.0, 2.0, 3.0, 4.0, 5.0, 6.0]), arm) == "none"


def test_within_turns_at_the_tolerance():
    assert within_phrase(15.0, 10.0, 5.0) == "within the ledger's +-5 pp of the paper's"
    assert within_phrase(15.0 + 1e-9, 10.0, 5.0).startswith("outside")


def test_the_spot_phrase_follows_the_budgets():
    assert "1,000,000 steps (the paper's budget)" in spot_phrase(163840, 1_000_000, 1_000_000)
    assert "4,096 steps (the paper's is 1,000,000)" in spot_phrase(2048, 4096, 1_000_000)
    assert "at the paper's budget of 1,000,000 steps already" in spot_phrase(1_000_000, 0, 1_000_000)
    assert spot_phrase(2048, 0, 1_000_000) == "The profile runs no spot check"
