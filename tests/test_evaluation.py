"""lfpid.evaluation's summaries: diverged episodes are counted, and a comparison's means are over the
episodes stable on both sides."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from lfpid.evaluation import Episode, comparison, paired_mask, per_joint_rows, summary_row
from lfpid.metrics import Metrics


def _episode(seed, mae, stable=True, joints=(1.0, 3.0)):
    m = Metrics(mae, 2 * mae, 3 * mae, 4 * mae, None, None, None, None,
                [{"mae": j * mae} for j in joints], stable, 10)
    return Episode(seed, m, 0.0, np.zeros((10, len(joints))), theta=None)


# RL's third episode diverged: dropping it would set Meta's 1, 2 and 4 (mean 7/3) against RL's 0.5
# and 1 (mean 0.75) and report a 68 % gain that no common episode shows.
BEFORE = [_episode(s, m) for s, m in ((1, 1.0), (2, 2.0), (3, 4.0))]
AFTER = [_episode(1, 0.5), _episode(2, 1.0), _episode(3, 99.0, stable=False)]


def test_a_diverged_episode_counts_as_a_failure():
    row = summary_row(AFTER)
    assert row["diverged"] == 1 and row["episodes"] == 3
    assert row["divergence rate"] == pytest.approx(1 / 3)
    assert row["paired episodes"] == 2 and row["MAE"] == 0.75
    assert summary_row(BEFORE)["divergence rate"] == 0.0


def test_a_comparison_averages_both_sides_over_the_same_episodes():
    t = comparison(BEFORE, AFTER)
    meta, rl, imp = t["Meta-LF-PID"], t["Meta-LF-PID+RL"], t["improvement (%)"]
    assert meta["MAE"] == 1.5 and rl["MAE"] == 0.75            # not 7/3: the third episode has no pair
    assert meta["RMSE"] == 3.0 and rl["Std"] == 3.0
    assert imp["MAE"] == 50.0 and imp["paired episodes"] == 2
    assert meta["paired episodes"] == rl["paired episodes"] == 2
    assert meta["diverged"] == 0 and rl["diverged"] == 1 and rl["divergence rate"] == pytest.approx(1 / 3)
    assert math.isnan(imp["diverged"])


def test_every_episode_diverged_gives_no_mean_but_a_full_failure_count():
    failed = [_episode(s, 1.0, stable=False) for s in (1, 2, 3)]
    t = comparison(BEFORE, failed)
    assert math.isnan(t["Meta-LF-PID"]["MAE"]) and math.isnan(t["improvement (%)"]["MAE"])
    assert t["Meta-LF-PID+RL"]["divergence rate"] == 1.0 and t["Meta-LF-PID"]["paired episodes"] == 0


def test_pairing_needs_the_same_references():
    with pytest.raises(ValueError):
        paired_mask(BEFORE, [AFTER[::-1]])
    assert paired_mask(BEFORE, [AFTER]).tolist() == [True, True, False]


def test_per_joint_rows_are_over_the_paired_episodes():
    robot = SimpleNamespace(name="r", joints=[SimpleNamespace(name="j1", revolute=True),
                                              SimpleNamespace(name="j2", revolute=False)])
    rows = per_joint_rows(robot, BEFORE, AFTER)
    assert [row["Meta-LF-PID"] for row in rows] == [1.5, 4.5]
    assert [row["Meta-LF-PID+RL"] for row in rows] == [0.75, 2.25]
    assert rows[1]["unit"] == "mm" and rows[0]["improvement (%)"] == 50.0
    assert all(row["paired episodes"] == 2 for row in rows)
