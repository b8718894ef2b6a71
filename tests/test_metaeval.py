import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from lfpid import metaeval
from lfpid.controller import Controller, manual_fuzzy_theta
from lfpid.dataset import PER_JOINT, Sample
from lfpid.meta import ABLATIONS
from lfpid.metaeval import (SPLITS, TRAINING_MEAN, Checks, Definitions, ablation_table, check_predictions, definitions,
                            flat_nmae, lopo_table, meta_row, nmae_table, validation_pairs, validation_set,
                            zero_shot_controllers, zero_shot_figures)
from lfpid.predictor import Normaliser

IDENTITY = Normaliser(np.zeros(10), np.ones(10), np.zeros(7), np.ones(7), np.zeros(PER_JOINT), np.ones(PER_JOINT),
                      np.full(PER_JOINT, 0.5))      # encode is the identity; the training mean 0.5 everywhere


def _sample(name: str, base: str, value: float, n: int = 1) -> Sample:
    return Sample(name, base, np.zeros(10), np.zeros((n, 7)), np.full((n, PER_JOINT), value), 0.1)


def _mask(*true: int) -> np.ndarray:
    mask = np.zeros(PER_JOINT, bool)
    mask[list(true)] = True
    return mask


def test_the_definitions_name_count_and_mask_the_varying_columns_and_all_of_them():
    defs = Definitions(_mask(0, 5, 7))
    assert defs.varying == 3 and defs.counts == {"varying": 3, "total": PER_JOINT}
    assert list(defs.masks) == ["varying", "all"] and defs.masks["all"].all() and defs.masks["varying"].sum() == 3
    assert defs.names == {"varying": f"varying columns (3 of {PER_JOINT})",
                          "all": f"paper's definition (all {PER_JOINT} columns)"}


def test_the_varying_columns_are_those_of_the_training_labels_only():
    train = [_sample("a", "franka", 0.2), _sample("b", "franka", 0.2)]
    train[1].blocks[:, 4] = 0.9                                       # varies within the training set
    val = _sample("c", "franka", 0.7)                                 # differs everywhere, but is not trained on
    model = SimpleNamespace(history={"train_ids": ["a", "b"], "val_ids": ["c"]})
    defs = definitions(model, [*train, val])
    assert np.flatnonzero(defs.columns).tolist() == [4]
    assert validation_set(model, [*train, val]) == [val]


def test_the_nmae_table_has_a_row_per_head_and_robot_and_flattens_for_json():
    nmae = {d: {"joint": {("franka", "train"): 1.0 + k, ("franka", "val"): math.nan}, "dof": {("franka", "train"): 3.0 + k}}
            for k, d in enumerate(("varying", "all"))}
    defs = Definitions(_mask(1))
    table = nmae_table(nmae, defs)
    assert table.index.names == ["head", "robot"] and list(table.index) == [("dof", "franka"), ("joint", "franka")]
    assert table.loc[("joint", "franka"), (defs.names["all"], "train")] == 2.0
    assert math.isnan(table.loc[("dof", "franka"), (defs.names["varying"], "val")])       # no such sample: NaN
    assert flat_nmae(nmae)["varying"] == {"joint/franka/train": 1.0, "joint/franka/val": pytest.approx(math.nan, nan_ok=True),
                                          "dof/franka/train": 3.0}


def test_the_scatter_pairs_are_the_varying_values_picked_by_the_seed():
    val = [_sample("a", "franka", 0.25), _sample("b", "kuka", 0.75, n=2)]
    model = SimpleNamespace(norm=IDENTITY, predict_blocks=lambda f, j: np.full((len(j), PER_JOINT), 0.5))
    columns = _mask(3, 9)
    every = validation_pairs(model, val, columns, seed=0)          # 6 values, fewer than the size: all of them
    assert sorted(every.labelled) == [0.25] * 2 + [0.75] * 4 and sorted(every.robots) == ["franka"] * 2 + ["kuka"] * 4
    assert np.all(every.predicted == 0.5)
    some = validation_pairs(model, val, columns, seed=3, size=4)
    pick = np.random.default_rng(3).choice(6, size=4, replace=False)
    assert some.labelled.tolist() == np.array([0.25, 0.25, 0.75, 0.75, 0.75, 0.75])[pick].tolist()
    assert some.robots == [["franka", "franka", "kuka", "kuka", "kuka", "kuka"][i] for i in pick]
    assert validation_pairs(model, [], columns, seed=0).robots == ["-"]       # no validation robot: one dummy point


class _Model:
    """A stand-in network whose NMAE tells what it was asked: the samples' label, the normaliser, the columns."""

    def __init__(self, train_ids, parameters=7, norm=IDENTITY):
        self.history, self.trainable_parameters, self.norm = {"train_ids": train_ids}, parameters, norm

    def nmae(self, samples, norm=None, columns=None):
        assert norm is None or norm is IDENTITY, "measured in the full model's normalisation"
        return 100 * float(np.mean([s.blocks[0, 0] for s in samples])) + int(columns.sum())


def test_leave_one_platform_out_measures_each_platform_on_all_its_samples():
    samples = [_sample("f1", "franka", 0.1), _sample("f2", "franka", 0.3), _sample("k1", "kuka", 0.5)]
    defs = Definitions(_mask(0, 1))
    models = {"franka": _Model([]), "kuka": _Model([])}
    table = lopo_table(models, _Model(["f1"]), samples, ["franka", "kuka"], defs)
    assert table.loc["franka", (defs.names["varying"], "NMAE left out (%)")] == pytest.approx(20 + 2)
    assert table.loc["kuka", (defs.names["all"], "NMAE in training (%)")] == pytest.approx(50 + PER_JOINT)


def test_the_ablation_table_ends_with_the_training_mean_as_its_yardstick():
    val = [_sample("v1", "franka", 0.5), _sample("v2", "kuka", 0.9)]
    full = _Model(["t1", "t2", "t3"], parameters=100)
    models = {name: full if k == 0 else _Model(["t1"], parameters=k) for k, name in enumerate(ABLATIONS)}
    defs = Definitions(_mask(0))
    out = ablation_table(models, full, val, defs)
    assert list(out.table.index) == [*ABLATIONS, TRAINING_MEAN]
    # every value at the training mean 0.5: no error on v1, 0.4 on v2
    assert out.at_mean == {"varying": pytest.approx(20.0), "all": pytest.approx(20.0)}
    assert out.table.loc[TRAINING_MEAN, "training samples"] == 3 and out.table.loc[TRAINING_MEAN, "trainable parameters"] == 0
    assert out.nmae["varying"] == {name: pytest.approx(70 + 1) for name in ABLATIONS}
    assert out.nmae["all"][ABLATIONS[0]] == pytest.approx(70 + PER_JOINT) and TRAINING_MEAN not in out.nmae["all"]
    empty = ablation_table(models, full, [], defs)          # no validation robot: NaN, not an error
    assert math.isnan(empty.at_mean["varying"]) and all(math.isnan(v) for v in empty.nmae["all"].values())


def test_the_checks_table_shows_the_back_off_or_the_refusal():
    checks = Checks({("franka", SPLITS[0]): ("theta", 1.0, None), ("franka", SPLITS[1]): (None, None, "diverged"),
                     ("kuka", SPLITS[0]): ("theta", 0.5, None), ("kuka", SPLITS[1]): ("theta", 1.0, None)}, 2.0)
    assert checks.backoffs == [1.0, None, 0.5, 1.0] and checks.refusals == [None, "diverged", None, None]
    assert checks.table().to_dict() == {SPLITS[0]: {"franka": 1.0, "kuka": 0.5},
                                        SPLITS[1]: {"franka": "diverged", "kuka": 1.0}}


def test_every_base_robot_is_checked_with_both_networks_in_order(monkeypatch):
    asked = []
    monkeypatch.setattr(metaeval, "checked_or_refused",
                        lambda robot, theta: asked.append((robot, theta)) or (theta, 1.0, None))
    net = lambda tag: SimpleNamespace(predict=lambda robot: f"{tag}:{robot}")       # noqa: E731
    checks = check_predictions({"franka": "F", "kuka": "K"}, net("random"), {"franka": net("no F"), "kuka": net("no K")})
    assert list(checks.results) == [("franka", SPLITS[0]), ("franka", SPLITS[1]), ("kuka", SPLITS[0]), ("kuka", SPLITS[1])]
    assert asked == [("F", "random:F"), ("F", "no F:F"), ("K", "random:K"), ("K", "no K:K")] and checks.seconds >= 0


def test_a_platform_is_tracked_with_the_baselines_and_each_network_raw_and_checked(robots):
    robot = robots["kuka"]
    theta = manual_fuzzy_theta(robot.n_dof)
    zn = SimpleNamespace(controller=lambda r: f"Z-N of {r.name}")
    net = SimpleNamespace(predict=lambda r: theta)
    checks = Checks({("kuka", SPLITS[0]): (theta, 1.0, None), ("kuka", SPLITS[1]): (None, None, "refused")}, 0.0)
    ctl = zero_shot_controllers(robot, zn, theta, net, net, checks)
    assert list(ctl) == ["Z-N", "manual fuzzy-PID", "DE on the platform", meta_row(SPLITS[0]),
                         meta_row(SPLITS[0], checked=True), meta_row(SPLITS[1]), meta_row(SPLITS[1], checked=True)]
    assert ctl["Z-N"] == "Z-N of kuka" and ctl[meta_row(SPLITS[1], checked=True)] is None    # refused
    assert isinstance(ctl[meta_row(SPLITS[0], checked=True)], Controller)


def test_the_zero_shot_figures_are_the_raw_predictions_rows():
    table = pd.DataFrame({"MAE (deg)": [1.0, 2.0, 3.0]},
                         index=pd.MultiIndex.from_tuples([("franka", meta_row(SPLITS[0])), ("franka", meta_row(SPLITS[1])),
                                                          ("franka", meta_row(SPLITS[1], checked=True))]))
    assert zero_shot_figures(table, ["franka"], "MAE (deg)") == {SPLITS[1]: {"franka": 2.0}, SPLITS[0]: {"franka": 1.0}}
