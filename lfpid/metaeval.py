"""The meta-learner's evaluation: NMAE per head, robot and definition, the leave-one-platform-out and ablation tables.

Chapter 05's measurements of trained networks (`lfpid.meta`), as tables and typed records: NMAE
(Table E.1) in its two definitions (`Definitions`: over the label columns that vary in the
training labels, and over all 330, the paper's), the networks' sizes and latencies, the
prediction / label pairs of the validation robots, the leave-one-platform-out table, the ablation
table with the training mean as its yardstick, and each platform's zero-shot controllers with the
stability check of their predictions. Every model is measured in the normalisation of the
random-split per-joint model, so that models trained on different data compare on one scale: a
model's own normalisation would make its errors look smaller on exactly the targets it never saw.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pandas as pd

from .baselines import ZNResult
from .controller import Controller, Theta, manual_fuzzy_theta
from .dataset import PER_JOINT, Sample, varying_columns
from .meta import ABLATIONS, MetaModel, nmae_by_robot
from .robots import Robot
from .stability import checked_or_refused
from .tracking import lfpid_or_refused

#: The two networks whose predictions a platform is tuned with: the random split's (the platform's
#: variants were in training) and the leave-one-out network's (they were not).
SPLITS = ("random split", "platform left out")
#: The ablation table's last row: no network, every value predicted at its training mean.
TRAINING_MEAN = "training mean (no network)"


def meta_row(split: str, checked: bool = False) -> str:
    """The tracking table's name of the Meta-LF-PID predicted by the network of `split`, raw or checked."""
    return f"Meta-LF-PID ({split}, checked)" if checked else f"Meta-LF-PID ({split})"


@dataclass(frozen=True)
class Definitions:
    """The two definitions of NMAE: over the label columns that vary, and over all of them.

    :param columns: the block columns (bool, (330,)) that vary in the training labels
        (`dataset.varying_columns`); a constant one normalises to 0.5, which a sigmoid head outputs
        untrained
    """

    columns: np.ndarray

    @property
    def varying(self) -> int:
        """How many columns vary."""
        return int(self.columns.sum())

    @property
    def counts(self) -> dict[str, int]:
        """The varying columns and all of them, as the claims and the summary take them."""
        return {"varying": self.varying, "total": PER_JOINT}

    @property
    def masks(self) -> dict[str, np.ndarray]:
        """Definition ("varying", "all") -> its column mask; "all" is the paper's (every column True)."""
        return {"varying": self.columns, "all": np.ones(PER_JOINT, bool)}

    @property
    def names(self) -> dict[str, str]:
        """Definition -> its name in the tables' headers."""
        return {"varying": f"varying columns ({self.varying} of {PER_JOINT})",
                "all": f"paper's definition (all {PER_JOINT} columns)"}


def definitions(model: MetaModel, samples: list[Sample]) -> Definitions:
    """The `Definitions` of `model`'s training labels (its history's train ids among `samples`)."""
    by_id = {s.id: s for s in samples}
    return Definitions(varying_columns([by_id[i] for i in model.history["train_ids"]]))


def validation_set(model: MetaModel, samples: list[Sample]) -> list[Sample]:
    """The samples `model` was validated on, in its history's order."""
    by_id = {s.id: s for s in samples}
    return [by_id[i] for i in model.history["val_ids"]]


def nmae_by_definition(models: dict[str, MetaModel], samples: list[Sample], defs: Definitions
                       ) -> dict[str, dict[str, dict[tuple[str, str], float]]]:
    """Definition -> head -> `meta.nmae_by_robot` of that head's model over the definition's columns."""
    return {d: {head: nmae_by_robot(m, samples, mask) for head, m in models.items()} for d, mask in defs.masks.items()}


def nmae_table(nmae: dict[str, dict[str, dict[tuple[str, str], float]]], defs: Definitions) -> pd.DataFrame:
    """Table E.1 from `nmae_by_definition`: a row per (head, robot), a column per (definition, split)."""
    return pd.concat({defs.names[d]: pd.Series({(h, r, sp): v for h, t in nmae[d].items() for (r, sp), v in t.items()})
                      .unstack() for d in defs.names}, axis=1).rename_axis(["head", "robot"])


def flat_nmae(nmae: dict[str, dict[str, dict[tuple[str, str], float]]]) -> dict[str, dict[str, float]]:
    """`nmae_by_definition` as JSON takes it: definition -> "head/robot/split" -> NMAE."""
    return {d: {f"{h}/{rb}/{sp}": float(v) for h, t in by.items() for (rb, sp), v in t.items()} for d, by in nmae.items()}


def model_costs(models: dict[str, MetaModel], bases: dict[str, Robot]) -> pd.DataFrame:
    """Per head (columns): trainable parameters, epochs run, best epoch, training seconds and the
    inference latency (us) on each base robot (`MetaModel.latency_us`)."""
    return pd.DataFrame({head: {"trainable parameters": m.trainable_parameters, "epochs run": m.history["epochs"],
                                "best epoch": m.history["best_epoch"], "training seconds": m.history["seconds"],
                                **{f"latency {r} (us)": m.latency_us(robot) for r, robot in bases.items()}}
                         for head, m in models.items()})


class Pairs(NamedTuple):
    """Normalised predicted and labelled values of the validation robots, and each value's base robot."""

    predicted: np.ndarray
    labelled: np.ndarray
    robots: list


def validation_pairs(model: MetaModel, val: list[Sample], columns: np.ndarray, seed: int, size: int = 4000) -> Pairs:
    """`size` values (all, if fewer) of the varying `columns` of the validation samples `val`, picked
    by `np.random.default_rng(seed)`; one dummy pair at 0 when there is no validation sample."""
    k = int(columns.sum())
    pred = (np.concatenate([model.norm.encode(model.predict_blocks(s.features, s.joints))[:, columns].ravel()
                            for s in val]) if val else np.zeros(1))
    true = np.concatenate([model.norm.encode(s.blocks)[:, columns].ravel() for s in val]) if val else np.zeros(1)
    groups = np.concatenate([[s.base] * (s.n * k) for s in val]) if val else np.array(["-"])
    pick = np.random.default_rng(seed).choice(pred.size, size=min(size, pred.size), replace=False)
    return Pairs(pred[pick], true[pick], list(groups[pick]))


def lopo_table(left_out: dict[str, MetaModel], model: MetaModel, samples: list[Sample], robots: list[str],
               defs: Definitions) -> pd.DataFrame:
    """Per robot (rows), per definition: the NMAE on all its samples of the network trained
    without it (`left_out[robot]`) and of `model`, which trained on them, both in `model`'s normalisation."""
    mine = {r: [s for s in samples if s.base == r] for r in robots}
    return pd.concat({name: pd.DataFrame({r: {"NMAE left out (%)": left_out[r].nmae(mine[r], model.norm, defs.masks[d]),
                                              "NMAE in training (%)": model.nmae(mine[r], columns=defs.masks[d])}
                                          for r in robots}).T for d, name in defs.names.items()}, axis=1)


@dataclass(frozen=True)
class Ablations:
    """Table 5 and App E.3 on the full model's validation robots, with the training mean beside them.

    :param table: a row per `meta.ABLATIONS` model and `TRAINING_MEAN`: training samples, the
        validation NMAE (%) in each definition, trainable parameters
    :param nmae: definition -> ablation name -> validation NMAE (%)
    :param at_mean: definition -> the validation NMAE (%) of predicting every value at its training mean
    """

    table: pd.DataFrame
    nmae: dict[str, dict[str, float]]
    at_mean: dict[str, float]


def ablation_table(models: dict[str, MetaModel], full: MetaModel, val: list[Sample], defs: Definitions) -> Ablations:
    """`Ablations` of the `meta.ablations` models, measured in `full`'s normalisation on `val` (NaN
    without validation samples)."""
    yardstick = full.norm
    column = {d: f"validation NMAE, {label} (%)" for d, label in defs.names.items()}
    table = pd.DataFrame({name: {"training samples": len(m.history["train_ids"]),
                                 **{column[d]: m.nmae(val, yardstick, defs.masks[d]) if val else np.nan for d in column},
                                 "trainable parameters": m.trainable_parameters}
                          for name, m in models.items()}).T
    at_mean = {d: 100 * np.mean([np.abs(yardstick.mean - yardstick.encode(s.blocks))[:, defs.masks[d]].mean()
                                 for s in val]) if val else np.nan for d in column}
    table.loc[TRAINING_MEAN] = {"training samples": len(full.history["train_ids"]), "trainable parameters": 0,
                                **{column[d]: v for d, v in at_mean.items()}}
    nmae = {d: table.loc[list(ABLATIONS), label].astype(float).to_dict() for d, label in column.items()}
    return Ablations(table, nmae, at_mean)


@dataclass(frozen=True)
class Checks:
    """The stability check (`stability.checked_or_refused`) of each platform's zero-shot predictions.

    :param results: (robot, split) -> the check's (theta or None, back-off or None, refusal or None)
    :param seconds: wall seconds per checked prediction, simulation included
    """

    results: dict[tuple[str, str], tuple]
    seconds: float

    @property
    def backoffs(self) -> list:
        """Per prediction its bandwidth back-off (1: as predicted), None where refused."""
        return [c for _, c, _ in self.results.values()]

    @property
    def refusals(self) -> list:
        """Per prediction the check's refusal, None where it let the prediction out."""
        return [why for *_, why in self.results.values()]

    def table(self) -> pd.DataFrame:
        """Robot (rows) by split: the back-off each prediction needed, or the refusal."""
        robots = list(dict.fromkeys(r for r, _ in self.results))
        return pd.DataFrame({split: {r: self.results[(r, split)][2] or self.results[(r, split)][1] for r in robots}
                             for split in SPLITS})


def check_predictions(bases: dict[str, Robot], model: MetaModel, left_out: dict[str, MetaModel]) -> Checks:
    """The stability check of both networks' predictions (`SPLITS`) on every base robot, timed."""
    t0 = time.perf_counter()
    results = {(r, split): checked_or_refused(robot, m.predict(robot))
               for r, robot in bases.items() for split, m in ((SPLITS[0], model), (SPLITS[1], left_out[r]))}
    return Checks(results, (time.perf_counter() - t0) / len(results))


def zero_shot_controllers(robot: Robot, zn: ZNResult, de: Theta, model: MetaModel, left_out: MetaModel,
                          checks: Checks) -> dict[str, Controller | None]:
    """The controllers a platform is tracked with: Z-N tuned on it, the manual fuzzy-PID, DE's label
    `de` on it, and each network's prediction raw and after the check (None where it refused)."""
    checked = {split: checks.results[(robot.name, split)][0] for split in SPLITS}
    return {"Z-N": zn.controller(robot),
            "manual fuzzy-PID": Controller.lfpid(robot, manual_fuzzy_theta(robot.n_dof)),
            "DE on the platform": Controller.lfpid(robot, de),
            meta_row(SPLITS[0]): Controller.lfpid(robot, model.predict(robot)),
            meta_row(SPLITS[0], checked=True): lfpid_or_refused(robot, checked[SPLITS[0]]),
            meta_row(SPLITS[1]): Controller.lfpid(robot, left_out.predict(robot)),
            meta_row(SPLITS[1], checked=True): lfpid_or_refused(robot, checked[SPLITS[1]])}


def zero_shot_figures(table: pd.DataFrame, robots: list[str], column: str) -> dict[str, dict[str, float]]:
    """Split ("platform left out", "random split") -> robot -> the raw prediction's `column` figure
    in `tracking.tracking_table`'s `table`."""
    return {split: {r: float(table[column][(r, meta_row(split))]) for r in robots} for split in SPLITS[::-1]}
