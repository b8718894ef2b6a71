"""lfpid.robustness.sweep: cells stored with their key, never recomputed while it holds."""
import dataclasses
import shutil

import numpy as np
import pytest

import lfpid.robustness as robustness
from lfpid import parallel, seeds
from lfpid.artifacts import read_json
from lfpid.controller import Theta, manual_fuzzy_theta
from lfpid.robustness import EPISODE_FIGURES, ControllerSpec, cell_key, cell_path, sweep

STEPS, EPISODES = 60, 1
CELLS = [{"robot": "franka", "scenario": "none", "seed": 0, "pipeline": 0},
         {"robot": "franka", "scenario": "random_force", "seed": 0, "pipeline": 0}]


@pytest.fixture(scope="module")
def controllers(robots):
    n = robots["franka"].n_dof
    return {"franka": [ControllerSpec("PID", Theta.default(n).pack()),
                       ControllerSpec("manual fuzzy-PID", manual_fuzzy_theta(n).pack())]}


class Spy:
    """Records the tasks the sweep hands to the (real) parallel layer."""

    def __init__(self):
        self.tasks = []
        self.real = parallel.run_parallel

    def __call__(self, func, tasks, *args, **kw):
        tasks = list(tasks)
        self.tasks.append(tasks)
        return self.real(func, tasks, *args, **kw)


@pytest.fixture(scope="module")
def swept(tmp_path_factory, controllers):
    out = tmp_path_factory.mktemp("sweep")
    records = sweep(CELLS, controllers, out, EPISODES, STEPS, workers=1, progress=False)
    return out, records


def _mtimes(out):
    return {p.name: p.stat().st_mtime_ns for p in (out / "cells").iterdir()}


def test_a_sweep_stores_one_record_per_cell(swept, controllers):
    out, records = swept
    assert [(r["robot"], r["scenario"], r["seed"]) for r in records] == [("franka", c["scenario"], 0) for c in CELLS]
    assert sorted(p.name for p in (out / "cells").iterdir()) == ["franka-none-0.json", "franka-random_force-0.json"]
    for cell, rec in zip(CELLS, records):
        assert read_json(cell_path(out, cell)) == rec
        assert rec["key"] == cell_key(cell, controllers["franka"], EPISODES, STEPS)
        assert rec["seconds"] > 0
        assert set(rec["episodes"]) == {"PID", "manual fuzzy-PID"}
        for eps in rec["episodes"].values():
            assert len(eps) == EPISODES
            # every controller and every scenario of a seed meets the same episode seeds
            assert [e["seed"] for e in eps] == seeds.sweep_episode_seeds(0, cell["seed"], EPISODES)
            assert set(EPISODE_FIGURES) <= set(eps[0]) and len(eps[0]["per_joint_mae"]) == 9
            assert eps[0]["stable"] and eps[0]["mae_deg"] > 0


def test_a_second_sweep_recomputes_no_cell(swept, controllers, monkeypatch):
    out, records = swept
    before = _mtimes(out)
    spy = Spy()
    monkeypatch.setattr(parallel, "run_parallel", spy)

    def never(*a, **k):
        raise AssertionError("a finished cell was computed again")
    monkeypatch.setattr(robustness, "sweep_cell", never)
    again = sweep(CELLS, controllers, out, EPISODES, STEPS, workers=1, progress=False)
    assert spy.tasks == [[]]                                  # nothing reached the parallel layer
    assert again == records                                   # the same records, their `seconds` included
    assert _mtimes(out) == before                             # and no file was rewritten


def test_a_corrupt_cell_is_recomputed_and_only_it(swept, controllers, tmp_path, monkeypatch):
    src, records = swept
    out = tmp_path / "sweep"
    shutil.copytree(src, out)                                 # keeps the files' times
    before = _mtimes(out)
    cell_path(out, CELLS[1]).write_text('{"robot": "franka", "episo')
    spy = Spy()
    monkeypatch.setattr(parallel, "run_parallel", spy)
    again = sweep(CELLS, controllers, out, EPISODES, STEPS, workers=1, progress=False)
    assert [[t["index"] for t in tasks] for tasks in spy.tasks] == [[1]]
    assert again[0] == records[0]                             # the intact cell was loaded
    assert read_json(cell_path(out, CELLS[1])) == again[1]    # the other one written anew...
    assert again[1]["seconds"] != records[1]["seconds"]       # ...from a new computation,
    assert again[1]["episodes"] == records[1]["episodes"]     # which gives the same episodes
    after = _mtimes(out)
    assert after["franka-none-0.json"] == before["franka-none-0.json"]


def test_a_stale_cell_is_recomputed(swept, controllers, tmp_path, monkeypatch):
    src, records = swept
    out = tmp_path / "sweep"
    shutil.copytree(src, out)
    spy = Spy()
    monkeypatch.setattr(parallel, "run_parallel", spy)
    changed = {"franka": [controllers["franka"][0]]}          # one controller fewer: another key
    again = sweep(CELLS[:1], changed, out, EPISODES, STEPS, workers=1, progress=False)
    assert [[t["index"] for t in tasks] for tasks in spy.tasks] == [[0]]
    assert set(again[0]["episodes"]) == {"PID"}
    assert again[0]["episodes"]["PID"] == records[0]["episodes"]["PID"]   # controllers do not affect each other


def test_cell_key_changes_with_what_the_cell_depends_on_and_only_with_it(controllers, tmp_path):
    cell = CELLS[0]
    specs = controllers["franka"]
    base = cell_key(cell, specs, EPISODES, STEPS)
    # the same content: equal copies of the arrays, a new cell dict
    copies = [ControllerSpec(s.name, np.array(s.theta, copy=True)) for s in specs]
    assert cell_key(dict(cell), copies, EPISODES, STEPS) == base
    assert cell_key(cell, specs, EPISODES, STEPS) == base

    theta = np.array(specs[1].theta, copy=True)
    theta[-1] += 1e-12                                        # one consequent, barely
    variants = {
        "steps": cell_key(cell, specs, EPISODES, STEPS + 1),
        "episodes": cell_key(cell, specs, EPISODES + 1, STEPS),
        "theta": cell_key(cell, [specs[0], dataclasses.replace(specs[1], theta=theta)], EPISODES, STEPS),
        "name": cell_key(cell, [dataclasses.replace(specs[0], name="hand-set PID"), specs[1]], EPISODES, STEPS),
        "order": cell_key(cell, specs[::-1], EPISODES, STEPS),
        "fewer": cell_key(cell, specs[:1], EPISODES, STEPS),
        "scenario": cell_key({**cell, "scenario": "payload"}, specs, EPISODES, STEPS),
        "seed": cell_key({**cell, "seed": 1}, specs, EPISODES, STEPS),
        "pipeline": cell_key({**cell, "pipeline": 1}, specs, EPISODES, STEPS),
        "robot": cell_key({**cell, "robot": "laikago"}, specs, EPISODES, STEPS),
    }
    assert base not in variants.values()
    assert len(set(variants.values())) == len(variants)

    # a policy enters by its file's content, not its path
    a, b = tmp_path / "a.zip", tmp_path / "b.zip"
    a.write_bytes(b"policy one")
    b.write_bytes(b"policy one")
    with_a = cell_key(cell, [dataclasses.replace(specs[0], policy=str(a))], EPISODES, STEPS)
    assert with_a == cell_key(cell, [dataclasses.replace(specs[0], policy=str(b))], EPISODES, STEPS)
    assert with_a != cell_key(cell, specs[:1], EPISODES, STEPS)
    b.write_bytes(b"policy two")
    assert with_a != cell_key(cell, [dataclasses.replace(specs[0], policy=str(b))], EPISODES, STEPS)


# ---- the sweep's tables: failures counted, the compared pair averaged over the same episodes ----
def _records():
    """One scenario, three seeds of two episodes. Seed 0: RL's second episode diverged (dropping it
    would average Meta's 2 and 4 against RL's 1); seed 2: every RL episode diverged. Z-N, not
    compared, diverges on each seed's second episode."""
    def ep(m, ok=True):
        return {"mae_deg": m, "mae_printed": 10 * m, "rmse_deg": m, "max_deg": m, "std_deg": 0.0, "stable": ok,
                "per_joint_mae": [m, 3 * m]}
    rl = {0: [ep(1.0), ep(99.0, False)], 1: [ep(1.0), ep(1.0)], 2: [ep(99.0, False), ep(99.0, False)]}
    return [{"robot": "r", "scenario": "none", "seed": s,
             "episodes": {"Meta-LF-PID": [ep(2.0), ep(4.0 if s == 0 else 2.0)], "Meta-LF-PID+RL": rl[s],
                          "Z-N": [ep(5.0), ep(99.0, False)]}} for s in (0, 1, 2)]


@pytest.fixture()
def frame():
    return robustness.episode_frame(_records())


def test_the_pair_is_averaged_over_the_episodes_both_ran_stable(frame):
    per_seed = robustness.per_seed_mae(frame)
    assert per_seed.loc[("r", "none", "Meta-LF-PID")].tolist()[:2] == [2.0, 2.0]    # not 3.0 on seed 0
    assert per_seed.loc[("r", "none", "Meta-LF-PID+RL")].tolist()[:2] == [1.0, 1.0]
    # seed 2 has no paired episode: no figure on either side, rather than Meta's alone
    assert np.isnan(per_seed.loc[("r", "none", "Meta-LF-PID"), 2])
    assert np.isnan(per_seed.loc[("r", "none", "Meta-LF-PID+RL"), 2])
    assert per_seed.loc[("r", "none", "Z-N")].tolist() == [5.0, 5.0, 5.0]           # its own stable episodes


def test_the_printed_figure_is_averaged_over_the_same_episodes(frame):
    printed = robustness.per_seed_mae(frame, figure="mae_printed")
    assert printed.loc[("r", "none", "Meta-LF-PID")].tolist()[:2] == [20.0, 20.0]   # the pair's episodes, not 30
    assert np.isnan(printed.loc[("r", "none", "Meta-LF-PID+RL"), 2])


def test_across_seeds_counts_failed_seeds_and_diverged_episodes(frame):
    per_seed = robustness.per_seed_mae(frame)
    order = [("r", "none", c) for c in ("Meta-LF-PID", "Meta-LF-PID+RL", "Z-N")]
    t = robustness.across_seeds(frame, per_seed, np.random.default_rng(0), order)
    assert t["mean MAE (deg)"].tolist() == [2.0, 1.0, 5.0] and t["IQM (deg)"].tolist() == [2.0, 1.0, 5.0]
    assert t["failed seeds"].tolist() == [1, 1, 0]
    assert t["divergence rate"].tolist() == [0.0, 0.5, 0.5] and t["unstable episodes"].tolist() == [0, 3, 3]
    assert t["paired episodes"].tolist() == [3, 3, 3]


def test_paired_by_scenario_puts_a_failed_seed_on_the_side_that_diverged(frame):
    per_seed = robustness.per_seed_mae(frame)
    row = robustness.paired_by_scenario(per_seed, ["r"], ("none",), rng=np.random.default_rng(0),
                                        episodes=frame).loc[("r", "none")]
    assert row["pairs"] == 2 and row["diverged_before"] == 0 and row["diverged_after"] == 1
    assert row["improvement_pct"] == 50.0 and row["ci"] == [50.0, 50.0] and row["share_helps"] == 1.0
    assert row["paired episodes"] == 3
    assert row["Meta-LF-PID divergence rate"] == 0.0 and row["Meta-LF-PID+RL divergence rate"] == 0.5
    blind = robustness.paired_by_scenario(per_seed, ["r"], ("none",)).loc[("r", "none")]
    assert blind["diverged_before"] == blind["diverged_after"] == 1 and np.isnan(blind["ci"]).all()


def test_table6_and_the_improvement_iqm_show_the_failures(frame):
    per_seed = robustness.per_seed_mae(frame)
    t = robustness.scenario_table(per_seed, "r", [0, 1, 2], ("none",), episodes=frame)
    for row in ("none", "average"):
        assert t.loc[row, ["Meta-LF-PID", "Meta-LF-PID+RL", "improvement (%)"]].tolist() == [2.0, 1.0, 50.0]
        assert t.loc[row, "failed seeds"] == 1 and t.loc[row, "paired episodes"] == 3
        assert t.loc[row, "Meta-LF-PID+RL divergence rate"] == 0.5 and t.loc[row, "Meta-LF-PID divergence rate"] == 0.0
    imp = robustness.improvement_by_seed(per_seed, "r", ("none",))
    out = robustness.improvement_iqm(imp, np.random.default_rng(0))
    assert out["IQM (%)"] == 50.0 and out["runs"] == 2 and out["failed runs"] == 1


def test_a_ceiling_point_pairs_the_episodes():
    from types import SimpleNamespace
    p = robustness.ceiling_point(_records(), SimpleNamespace(name="r", revolute=np.array([True, False])))
    assert p["mean per-joint MAE (deg)"] == 2.0                      # dropping RL's failures would give 7/3
    assert p["RL improvement (%)"] == 50.0 and p["paired episodes"] == 3
    assert p["Meta-LF-PID+RL divergence rate"] == 0.5 and p["Meta-LF-PID divergence rate"] == 0.0
    none = robustness.ceiling_point(_records()[2:], SimpleNamespace(name="r", revolute=np.array([True, False])))
    assert none["paired episodes"] == 0 and np.isnan(none["RL improvement (%)"])


def test_divergence_summary_and_the_worded_conclusions(frame):
    d = robustness.divergence_summary(frame, "r")
    assert d == {"Meta-LF-PID": 0.0, "Meta-LF-PID+RL": 0.5, "paired_episodes": 3, "episodes": 6}
    rule = {"spearman_ci": [0.1, 0.9], "high_cv_points": 2, "high_cv_large_share": 1.0, "low_cv_points": 0,
            "low_cv_minimal_share": None}
    assert robustness.ceiling_reading(rule).startswith("is supported")
    assert robustness.ceiling_reading({**rule, "spearman_ci": [-0.1, 0.9]}).startswith("is not supported")
    assert robustness.ceiling_reading({**rule, "spearman_ci": [-0.9, -0.1]}).startswith("is contradicted")
    assert robustness.ceiling_reading({**rule, "spearman_ci": [np.nan, np.nan]}).startswith("cannot be judged")
    assert robustness.band_shares_text(rule) == "Of the high-CV points, 100% gain more than the median point"
    assert robustness.band_shares_text({**rule, "high_cv_points": 0}) == "No point falls in either band"
    effects = {"none": {"ci": [0.5, 1.0]}, "payload": {"ci": [-1.0, 1.0]}}
    assert robustness.scenarios_with(effects, lambda c: c[0] > 0) == "1 of the 2 scenarios (none)"
    assert robustness.scenarios_with(effects, lambda c: c[1] < 0) == "0 of the 2 scenarios"
