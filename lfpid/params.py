"""Params files: the JSON a stage writes for one robot, holding the named views of theta.

    {"format": "lfpid-params/2", "robot": "franka", "n_dof": 9, "joints": [...],
     "k_raw": (3, n) raw base gains theta_K (softplus^-1 of the normalised gains),
     "s": (n, 3) fuzzy input scales, "c": (3, n, R, 4) TS consequents, "source": "..."}
"""
from __future__ import annotations

import json
import os

import numpy as np

from .artifacts import write_json
from .controller import N_RULES, Theta, check_finite
from .errors import LfpidError
from .robots import Robot

FORMAT = "lfpid-params/2"
#: Earlier formats still read: lfpid-params/1 named k_raw "kbar".
RAW_GAINS_KEY = {FORMAT: "k_raw", "lfpid-params/1": "kbar"}


def save_params(path: str | os.PathLike, robot: Robot, theta: Theta, source: str = "", **extra) -> None:
    """Write theta for `robot` to `path` atomically."""
    write_params(path, robot.name, robot.urdf, [j.name for j in robot.joints], theta, source, **extra)


def write_params(path: str | os.PathLike, robot: str, urdf: str, joints: list[str], theta: Theta,
                 source: str = "", **extra) -> None:
    """`save_params` from the robot's name, URDF and joint names, without loading the robot."""
    if len(joints) != theta.n:
        raise LfpidError(f"{len(joints)} joint names for a {theta.n}-DOF parameter vector")
    write_json(path, {"format": FORMAT, "robot": robot, "urdf": urdf, "n_dof": theta.n, "joints": list(joints),
                      "k_raw": theta.k_raw, "s": theta.s, "c": theta.c, "source": source, **extra})


def params_task(path: str | os.PathLike) -> float | None:
    """The task scale a params file was checked on (`references.Task.scale`), None when it records none."""
    with open(path) as fh:
        scale = json.load(fh).get("task_scale")
    if scale is not None and not (isinstance(scale, (int, float)) and 0 < scale <= 1):
        raise LfpidError(f"params file {path}: task_scale {scale!r} is not in (0, 1]")
    return scale


def load_params(path: str | os.PathLike, robot: Robot | None = None) -> Theta:
    """Read and validate a params file; with `robot`, also check that it fits that robot's DOF count.

    Returns
    -------
    Theta
        The raw gains (3, n), scales (n, 3) and consequents (3, n, R, 4).

    Raises
    ------
    LfpidError
        A missing, malformed or non-finite file, or one for another DOF count.
    """
    try:
        with open(path) as fh:
            doc = json.load(fh)
    except FileNotFoundError:
        raise LfpidError(f"params file {path} does not exist") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise LfpidError(f"params file {path} is not valid JSON: {exc}") from None
    if not isinstance(doc, dict) or doc.get("format") not in RAW_GAINS_KEY:
        raise LfpidError(f"params file {path} is not an {FORMAT} file")
    keys = (RAW_GAINS_KEY[doc["format"]], "s", "c")
    try:
        n = int(doc["n_dof"])
        arrays = [np.asarray(doc[k], dtype=float) for k in keys]
    except (KeyError, TypeError, ValueError) as exc:
        raise LfpidError(f"params file {path} is malformed: {exc}") from None
    if robot is not None and n != robot.n_dof:
        raise LfpidError(f"params file {path} is for a {n}-DOF robot ({doc.get('robot')}), "
                         f"{robot.name} has {robot.n_dof} movable joints")
    shapes = [(3, n), (n, 3), (3, n, N_RULES, 4)]
    for key, arr, shape in zip(keys, arrays, shapes):
        if arr.shape != shape:
            raise LfpidError(f"params file {path}: '{key}' has shape {arr.shape}, expected {shape}")
    theta = Theta(*arrays)
    try:
        check_finite(theta.pack())
    except LfpidError as exc:
        raise LfpidError(f"params file {path}: {exc}") from None
    return theta
