"""The widened training set of chapter 11: training that covers real robots.

The paper's variants draw joint friction and damping from narrow ranges, which real URDFs leave
far behind, and its three platforms are all the robots it trains on. `training_set` adds platform
variants whose joint friction and damping range from none to what real URDFs carry
(`synthesis.WIDE_RANGES`) and robots of a training zoo (`seeds.train_zoo_seed`, apart from every
test and validation zoo) of chapter 11's mix of kinds (`transfer.ZOO_KINDS`), labelled by the
labelling optimiser; `controllable` keeps those the controllability filter of chapter 04 keeps.
"""
from __future__ import annotations

import os
from pathlib import Path

from . import seeds
from .profile import Budget
from .statistics import below_threshold
from .synthesis import PAPER_CHECKS, read_variants, synthesize
from .transfer import ZOO_KINDS
from .zoo import generate


def training_set(out: str | os.PathLike, platforms: list[str], wide_variants: int, train_robots: int,
                         budget: Budget, seed: int, workers: int = 1, scheduler: str | None = None,
                         progress: bool = True, kinds: tuple[str, ...] | None = ZOO_KINDS) -> list[Path]:
    """Write and label the widened training set under `out`: `wide_variants` wide variants of each
    of `platforms` (out/wide/<platform>, `synthesis.synthesize(wide=True)`) and `train_robots`
    robots of the training zoo (out/train_zoo, `seeds.train_zoo_seed`, of `kinds`). Labels resume like the
    book's (`labelling.label_dataset`, with its progress bar if `progress`). Returns the folders,
    each a labelled variant folder."""
    from .labelling import label_dataset  # scipy.optimize: loaded only when a stage runs, not on import
    out = Path(out)
    folders = []
    for name in platforms:
        folder = out / "wide" / name
        synthesize(name, wide_variants, seed, folder, include_base=False, wide=True)
        folders.append(folder)
    if train_robots:
        generate(train_robots, seeds.train_zoo_seed(seed), out / "train_zoo", kinds)
        folders.append(out / "train_zoo")
    for folder in folders:
        label_dataset(folder, budget, seed, workers, scheduler, progress=progress)
    return folders


def controllable(folders: list[Path], threshold_deg: float) -> set[str]:
    """The ids of `folders`' variants that pass the paper's validity checks (`synthesis.PAPER_CHECKS`:
    Franka's slow shoulder fails the book's velocity check on every variant) and whose stable label's
    error is below the controllability threshold (the filter of chapter 04, without its minimum per robot)."""
    from .labelling import read_labels  # scipy.optimize: loaded only when a stage runs, not on import
    keep = set()
    for folder in folders:
        labels = read_labels(folder)
        for v in read_variants(folder):
            checks_ok = all(v["checks"][c]["passed"] for c in PAPER_CHECKS)
            label = labels[v["id"]]
            if checks_ok and label.stable and below_threshold(label.rmse, label.rmse_unit, threshold_deg,
                                                                 v["id"]):
                keep.add(v["id"])
    return keep
