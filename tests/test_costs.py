"""lfpid.book.costs: the robustness sweep's cost record and the loop speeds chapter 07 glues."""
import pytest

from lfpid.book.chapter import glue_names
from lfpid.book.costs import BENCH_KEYS, cores, loop_speeds, sweep_cost, sweep_projection
from lfpid.profile import load_profile

BENCH = {"sweep_robot": "panda", "sweep_ratio": 0.5, "pid_to_raw_ratio": 0.4, "pid_to_floor": 0.8, "sweep_to_floor": 0.3,
         "pid_loop_steps_per_s": 900.0, "raw_step_per_s": 2000.0, "floor_steps_per_s": 1100.0, "sweep_steps": 7,
         "sweep_breakdown": {"simulation": 0.4, "state read": 0.1, "controller": 0.2, "policy": 0.1, "disturbance": 0.05,
                             "bookkeeping": 0.1, "cell setup": 0.05}}


def test_the_sweep_cost_sums_the_cells_seconds_and_projects_at_the_measured_speedup():
    # four cells of 5 s on two cores from t=100 to t=110: a speedup of 2
    records = [{"seconds": 5.0, "finished": f} for f in (105.0, 105.0, 110.0, 110.0)]
    cost = sweep_cost(records, 1000, 12.0, 2, 5, 4, workers=2)
    assert cost.core_seconds == 20.0 and cost.wall_seconds == 12.0 and cost.steps == 1000 and cost.cores == cores()
    assert cost.projection == sweep_projection(1000, 20.0, load_profile("paper"), 2, 5, 4, cores(), 2.0)
    row = cost.table().iloc[0]
    assert row["steps / s / core"] == 50.0 and row[f"speedup on {cores()} cores"] == pytest.approx(2.0)
    assert row[f"paper profile, projected hours on {cores()} cores"] == cost.projection["paper_projected_hours"]
    assert sweep_cost(records[:2], 1000, 12.0, 2, 5, 4, workers=2).projection["speedup"] is None


def test_the_sweep_summary_keeps_what_chapter_10_projects_from():
    cost = sweep_cost([{"seconds": 4.0}], 100, 4.0, 1, 5, 4, workers=1)
    s = cost.summary(BENCH)
    assert list(s)[:4] == ["steps", "wall_seconds", "core_seconds", "cores"]
    assert s["steps_per_second_per_core"] == 25.0 and s["speedup"] is None
    assert {k: s[k] for k in BENCH_KEYS} == {k: BENCH[k] for k in BENCH_KEYS} and "sweep_steps" not in s


def test_the_loop_speeds_glue_under_the_chapters_names():
    names = glue_names(loop_speeds(BENCH))
    assert names == {"bench-robot": "panda", "sweep-ratio": 0.5, "pid-to-raw": 0.4, "pid-to-floor": 0.8,
                     "sweep-to-floor": 0.3, "share-simulation": 0.4, "share-state": 0.1, "share-controller": 0.2,
                     "share-policy": 0.1, "share-disturbance": 0.05, "share-rest": pytest.approx(0.15)}
    with pytest.raises(KeyError):
        loop_speeds({**BENCH, "sweep_breakdown": {"simulation": 1.0}})
