"""lfpid.ceiling: the ceiling's robots, their controllers, its sweep's cells and its points."""
import json
from types import SimpleNamespace

import numpy as np
import pytest

import lfpid.ceiling as ceiling
from lfpid.controller import Theta
from lfpid.errors import LfpidError
from lfpid.robots import load_robot
from lfpid.robustness import ControllerSpec
from lfpid.statistics import CV_BANDS, ceiling_rule

from conftest import one_joint_urdf


@pytest.fixture()
def synthesis(tmp_path):
    """Chapter 02's folder for platform "one": entry 0 the platform, then two variants."""
    folder = tmp_path / "syn" / "one"
    folder.mkdir(parents=True)
    for i in range(3):
        (folder / f"v{i}.urdf").write_text(one_joint_urdf(j=0.05 * (i + 1)))
    (folder / "variants.json").write_text(json.dumps([{"id": f"v{i}", "urdf": f"v{i}.urdf"} for i in range(3)]))
    return tmp_path / "syn"


@pytest.fixture()
def base(synthesis):
    return load_robot(str(synthesis / "one" / "v0.urdf"))


def test_the_robots_are_each_platform_then_its_first_variants_after_itself(synthesis, base):
    robots = ceiling.ceiling_robots({"one": base}, synthesis, 1)
    assert list(robots) == ["one", str(synthesis / "one" / "v1.urdf")]
    assert robots["one"] == (base, "one") and [p for _, p in robots.values()] == ["one", "one"]
    assert len(ceiling.ceiling_robots({"one": base}, synthesis, 5)) == 3        # as many as there are
    with pytest.raises(LfpidError, match=r"no variants\.json"):
        ceiling.ceiling_robots({"two": base}, synthesis, 1)


def test_a_platform_keeps_its_sweep_pair_and_a_variant_gets_its_checked_prediction(synthesis, base, monkeypatch, tmp_path):
    robots = ceiling.ceiling_robots({"one": base}, synthesis, 1)
    pair = [ControllerSpec("Meta-LF-PID", np.zeros(3)), ControllerSpec("Meta-LF-PID+RL", np.zeros(3), "p.zip"),
            ControllerSpec("Z-N", np.ones(3))]
    checked = Theta.default(1, (0.5, 0.2, 0.1))
    seen = []
    monkeypatch.setattr(ceiling, "divergence_checked", lambda rb, th: (seen.append((rb, th)) or (checked, 0.7)))
    predicted = Theta.default(1)
    specs = ceiling.ceiling_controllers(robots, {"one": pair}, SimpleNamespace(predict=lambda rb: predicted), tmp_path)
    assert specs["one"] == pair[:2] and len(seen) == 1 and seen[0][1] is predicted
    meta, rl = specs[str(synthesis / "one" / "v1.urdf")]
    assert np.array_equal(meta.theta, checked.pack()) and np.array_equal(rl.theta, checked.pack())
    assert meta.policy is None and rl.policy == str(tmp_path / "one" / "best_model.zip")


def _cell(robot, b, a, ok=True):
    """A sweep cell of `robot` with one episode per side: per-joint MAE `b` (Meta) and `a` (RL)."""
    ep = lambda m, stable=True: {"per_joint_mae": m, "stable": stable}        # noqa: E731
    return {"robot": robot, "episodes": {"Meta-LF-PID": [ep(b)], "Meta-LF-PID+RL": [ep(a, ok)]}}


def test_a_point_per_robot_in_order_with_its_band_and_none_without_figures():
    robots = {n: (SimpleNamespace(name=n, revolute=np.array([True, True])), "p") for n in ("flat", "steep", "lost")}
    records = [_cell("flat", [1.0, 1.0], [0.5, 0.5]), _cell("steep", [1.0, 3.0], [1.0, 1.0]),
               _cell("lost", [1.0, 2.0], [9.0, 9.0], ok=False)]
    points = ceiling.ceiling_points(records, robots)
    assert points.robot.tolist() == ["flat", "steep", "lost"] and points.platform.tolist() == ["p"] * 3
    assert points.loc[0, ceiling.CV] == 0.0 and points.loc[0, ceiling.GAIN] == 50.0
    assert points.loc[1, ceiling.GAIN] == 50.0 and points.loc[1, ceiling.CV] > 0.4
    assert points.band.tolist()[:2] == [CV_BANDS[0], CV_BANDS[2]] and points.band.isna().tolist() == [False, False, True]
    assert list(points.band.cat.categories) == list(CV_BANDS)


def test_the_study_sweeps_every_robot_without_disturbance_on_the_ceiling_seeds(synthesis, base, monkeypatch, tmp_path):
    called = {}

    def fake_sweep(cells, specs, out, episodes, steps, workers, scheduler, progress):
        called.update(cells=cells, specs=specs, out=out, sizes=(episodes, steps, workers), scheduler=scheduler)
        return [_cell(base.name, [1.0], [0.5])]
    monkeypatch.setattr(ceiling, "sweep", fake_sweep)
    sizes = SimpleNamespace(ceiling_variants=0, ceiling_seeds=2, episodes=3, steps=40, workers=2)
    pair = [ControllerSpec("Meta-LF-PID", np.zeros(3)), ControllerSpec("Meta-LF-PID+RL", np.zeros(3), "p.zip")]
    points = ceiling.ceiling_study({"one": base}, {"one": pair}, None, synthesis, tmp_path, tmp_path / "c", sizes,
                                   pipeline=7, scheduler="tcp://x:1")
    assert called["cells"] == [{"robot": "one", "scenario": "none", "seed": s, "pipeline": 7} for s in (0, 1)]
    assert called["specs"] == {"one": pair} and called["out"] == tmp_path / "c" and called["sizes"] == (3, 40, 2)
    assert called["scheduler"] == "tcp://x:1" and points[ceiling.GAIN].tolist() == [50.0]


def test_the_rule_is_judged_on_the_points_with_figures_and_split_by_platform():
    import pandas as pd
    points = pd.DataFrame({"platform": ["a", "b", "a", "b", "a"], ceiling.CV: [0.1, 0.5, np.nan, 0.3, 0.6],
                           ceiling.GAIN: [1.0, 9.0, 4.0, 5.0, 8.0]})
    rule = ceiling.ceiling_test(points, np.random.default_rng(0))
    kept = points.drop(index=2)
    assert rule == ceiling_rule(kept[ceiling.CV], kept[ceiling.GAIN], np.random.default_rng(0)) and rule["points"] == 4
    split = ceiling.per_platform(points, ceiling.GAIN)
    assert list(split) == ["a", "b"] and split["a"].tolist() == [1.0, 4.0, 8.0] and split["b"].tolist() == [9.0, 5.0]
