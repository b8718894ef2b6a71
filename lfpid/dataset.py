"""The meta-learning dataset (Sec 3.2.1): labelled robots as features, joint descriptors and targets.

A labelled variant becomes a `Sample`: its 10-D features f, the per-joint descriptors the
per-joint head reads, and its label theta as per-joint blocks (n, 330): each joint's 3 raw base
gains, 3 scales and 3 x R x 4 consequents, the layout both heads predict.

The labels come from a 9-D search space (`lfpid.labelling`), so most of those 330 columns are the
same in every label: `varying_columns` finds the ones that carry information.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import seeds
from .controller import N_RULES, Theta, param_dim
from .errors import LfpidError
from .paramfile import load_params
from .robots import Robot, load_robot
from .synthesis import read_variants

PER_JOINT = param_dim(1)    # 330 values per joint
#: The head of a joint's block: its 3 base gains and its 3 input scales; the consequents follow.
GAINS_SCALES = 6
#: A block column whose label values spread by no more than this (peak to peak, in the label's
#: own units) is constant; measured on the smoke and default labels, a column varies by 0.3 or more or not at all.
CONSTANT_PTP = 1e-12
#: Per-joint descriptors of the "joint" head (robot-independent units).
JOINT_DESCRIPTORS = ("revolute", "log10_inertia", "log10_effort", "damping", "friction", "chain_position",
                     "log10_range")
#: The range (rad or m) a locked joint's (lower = upper) "log10_range" reads: log10 of 0 is no input.
LOCKED_RANGE = 1e-3


def joint_descriptors(robot: Robot) -> np.ndarray:
    """(n, 7) per-joint descriptors in the order of `JOINT_DESCRIPTORS`."""
    n = robot.n_dof
    spans = np.array([j.span() for j in robot.joints])
    return np.stack([robot.revolute.astype(float), np.log10(robot.inertia), np.log10(robot.effort),
                     robot.damping, robot.friction, np.arange(n) / max(n - 1, 1),
                     np.log10(np.maximum(spans[:, 1] - spans[:, 0], LOCKED_RANGE))], axis=1)


def to_blocks(theta: np.ndarray, n: int) -> np.ndarray:
    """theta (330n,) -> per-joint blocks (n, 330): [kbar_p, kbar_i, kbar_d, s_e, s_de, s_I, c (3 x R x 4)]."""
    th = Theta.unpack(theta, n)
    return np.concatenate([th.k_raw.T, th.s, th.c.transpose(1, 0, 2, 3).reshape(n, -1)], axis=1)


def from_blocks(blocks: np.ndarray) -> Theta:
    """Inverse of `to_blocks`."""
    n = blocks.shape[0]
    return Theta(blocks[:, :3].T.copy(), blocks[:, 3:GAINS_SCALES].copy(),
                 blocks[:, GAINS_SCALES:].reshape(n, 3, N_RULES, 4).transpose(1, 0, 2, 3).copy())


@dataclass
class Sample:
    """One labelled robot: features (10,), joint descriptors (n, 7), target blocks (n, 330), label error (deg)."""

    id: str
    base: str
    features: np.ndarray
    joints: np.ndarray
    blocks: np.ndarray
    error: float

    @property
    def n(self) -> int:
        return self.blocks.shape[0]


def load_dataset(folders: list[str | os.PathLike], variant_folders: list[str | os.PathLike] | None = None,
                 ids: set[str] | None = None) -> list[Sample]:
    """The labelled variants of `folders` (each written by `lfpid label`), optionally only `ids`.

    `variant_folders` names where each folder's variants.json lies when the labels were written
    elsewhere (`label_dataset(..., out=...)`, as the book does); by default, the folder itself.

    Returns
    -------
    list of Sample
        Features (10,), joint descriptors (n, 7), target blocks (n, 330) and the label error (deg).

    Raises
    ------
    LfpidError
        A variant without a label, or no labelled variant at all.
    """
    from .labelling import read_labels  # scipy (labelling): the predictor, which reads this module, needs none
    samples = []
    for folder, vfolder in zip(folders, variant_folders or folders):
        folder = Path(folder)
        labels = read_labels(folder)
        for v in read_variants(vfolder):
            if ids is not None and v["id"] not in ids:
                continue
            if v["id"] not in labels:
                raise LfpidError(f"{folder}: variant {v['id']} has no label")
            robot = load_robot(v["urdf"])
            theta = load_params(folder / labels[v["id"]].params, robot)
            samples.append(Sample(v["id"], v.get("base", robot.name), robot.feature_vector(),
                                  joint_descriptors(robot), to_blocks(theta.pack(), robot.n_dof),
                                  float(labels[v["id"]].rmse)))
    if not samples:
        raise LfpidError("no labelled variants found in " + ", ".join(map(str, folders)))
    return samples


def varying_columns(samples: list[Sample], tol: float = CONSTANT_PTP) -> np.ndarray:
    """The block columns (bool, (330,)) whose label value varies over the joints of `samples`:
    peak to peak above `tol`, in the label's units. A constant column normalises to the constant
    0.5 (`predictor.Normaliser`), which any sigmoid head outputs untrained."""
    if not samples:
        raise LfpidError("varying_columns needs at least one sample")
    return np.ptp(np.concatenate([s.blocks for s in samples]), axis=0) > tol


def split(samples: list[Sample], fraction: float, seed: int) -> tuple[list[Sample], list[Sample]]:
    """A random train/validation split (the paper's: 20 %) from pipeline seed `seed`'s stream."""
    order = seeds.meta_split(seed).permutation(len(samples))
    n_val = round(fraction * len(samples)) if len(samples) > 1 else 0
    val = set(order[:n_val].tolist())
    return [s for i, s in enumerate(samples) if i not in val], [s for i, s in enumerate(samples) if i in val]
