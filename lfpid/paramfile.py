"""Params files: the JSON a stage writes for one robot, holding the named views of theta.

    {"format": "lfpid-params/3", "lfpid": "0.1.0", "robot": "franka", "urdf": "panda.urdf",
     "urdf_sha256": "...", "n_dof": 9, "joints": [...names...],
     "k_raw": (3, n) raw base gains theta_K (softplus^-1 of the normalised gains),
     "s": (n, 3) fuzzy input scales, "c": (3, n, R, 4) TS consequents,
     "constants": what turns them into a controller (`CONSTANTS`), "gains": the physical gains
     per joint (`gains.gains_of`, where the robot was loaded), "source": "..."}

A file is portable: it names the URDF by its file name and sha256, never by a path of the
machine that wrote it, and carries the constants that turn theta into physical gains. Read with
a robot (`load_params`), a file written for another URDF or other joints is refused.
"""
from __future__ import annotations

import hashlib
import json
import math
import os

import numpy as np

from . import __version__, controller
from .artifacts import write_json
from .controller import N_RULES, Theta, check_finite
from .errors import LfpidError
from .gains import Gains, gains_of
from .rate import MAX_RATE_HZ, PAPER, Rate
from .robots import Robot

FORMAT = "lfpid-params/3"
#: Earlier formats still read: lfpid-params/1 named k_raw "kbar"; /2 had no sha256 or constants.
RAW_GAINS_KEY = {FORMAT: "k_raw", "lfpid-params/2": "k_raw", "lfpid-params/1": "kbar"}
#: The largest |theta_K| a params file may hold: softplus(1000) = 1000 gain units, far past any
#: loop that stays stable at 240 Hz (labels and predictions lie within tens), yet finite to spare.
K_RAW_BOUND = 1000.0
#: What turns theta into the controller, beside the robot's own gain units: recorded in every file.
CONSTANTS = {"omega_c_rad_s": controller.OMEGA_C, "beta": controller.BETA,
             "scale_bounds": [controller.S_MIN, controller.S_MAX],
             "e_ref": {"revolute_rad": controller.E_REF_REVOLUTE, "prismatic_m": controller.E_REF_PRISMATIC},
             "de_ref_per_e_ref_1_s": controller.DE_REF_PER_E, "i_ref_per_e_ref_s": controller.I_REF_PER_E,
             "derivative_cutoff_hz": controller.DERIVATIVE_CUTOFF_HZ,
             "memberships": {"centres": controller.PARTITION.centres.tolist(),
                             "widths": controller.PARTITION.widths.tolist()}}


def urdf_sha256(urdf: str) -> str:
    """The sha256 of a URDF file's bytes."""
    with open(urdf, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def save_params(path: str | os.PathLike, robot: Robot, theta: Theta, source: str = "",
                backoff: float | None = None, held: tuple[int, ...] = (), **extra) -> None:
    """Write theta for `robot` to `path` atomically, with its physical gains (`gains.gains_of`; the
    `held` joints named, not exported)."""
    write_params(path, robot.name, robot.urdf, [j.name for j in robot.joints], theta, source, robot.rate,
                 gains=gains_of(robot, theta, backoff, held).as_dict(), **extra)


def write_params(path: str | os.PathLike, robot: str, urdf: str, joints: list[str], theta: Theta,
                 source: str = "", rate: Rate = PAPER, **extra) -> None:
    """`save_params` from the robot's name, URDF and joint names, without loading the robot (and
    so without its physical gains), for a loop at `rate`."""
    if len(joints) != theta.n:
        raise LfpidError(f"{len(joints)} joint names for a {theta.n}-DOF parameter vector")
    write_json(path, {"format": FORMAT, "lfpid": __version__, "robot": robot, "urdf": os.path.basename(urdf),
                      "urdf_sha256": urdf_sha256(urdf), "n_dof": theta.n, "joints": list(joints),
                      "k_raw": theta.k_raw, "s": theta.s, "c": theta.c,
                      "constants": {"dt_s": rate.dt, **CONSTANTS}, "rate": {"hz": rate.hz, "substeps": rate.substeps},
                      "source": source,
                      **extra})


def _read(path: str | os.PathLike) -> dict:
    try:
        with open(path) as fh:
            doc = json.load(fh)
    except FileNotFoundError:
        raise LfpidError(f"params file {path} does not exist") from None
    except IsADirectoryError:
        raise LfpidError(f"params file {path} is a folder, not a file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise LfpidError(f"params file {path} is not valid JSON: {exc}") from None
    except RecursionError:
        raise LfpidError(f"params file {path} nests too deep to be a params file") from None
    except OSError as exc:
        raise LfpidError(f"params file {path} cannot be read: {exc.strerror}") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("format"), str) or doc["format"] not in RAW_GAINS_KEY:
        raise LfpidError(f"params file {path} is not an {FORMAT} file")
    return doc


def params_backoff(path: str | os.PathLike) -> float | None:
    """The stability check's back-off a params file records, None when it records none."""
    gains = params_gains(path)
    return None if gains is None else gains.backoff


def params_gains(path: str | os.PathLike):
    """The physical gains a params file records (`gains.Gains`), None when it records none."""
    doc = _read(path)
    if doc.get("gains") is None:
        return None
    try:
        gains = Gains.from_dict(doc["gains"])
    except (KeyError, TypeError, ValueError, AttributeError, OverflowError) as exc:
        raise LfpidError(f"params file {path}: its gains are malformed: {type(exc).__name__} {exc}") from None
    numbers = [gains.rate_hz, gains.derivative_cutoff_hz, *(x for j in gains.joints for x in
               (j.kp, j.ki, j.kd, *j.kp_range, *j.ki_range, *j.kd_range, j.effort))]
    raw = doc["gains"]
    if (bad := _not_numbers([raw["rate_hz"], raw["derivative_cutoff_hz"],
                             *([j[k] for k in ("kp", "ki", "kd", "kp_range", "ki_range", "kd_range", "effort")]
                               for j in raw["joints"])])) is not None or not all(map(math.isfinite, numbers)):
        raise LfpidError(f"params file {path}: its gains hold {bad!r}, not a finite number")
    if gains.backoff is not None and not (_is_number(gains.backoff) and 0 < gains.backoff <= 1):
        raise LfpidError(f"params file {path}: its gains' backoff {gains.backoff!r} is not in (0, 1]")
    if not isinstance(gains.robot, str) or not all(isinstance(j.joint, str) for j in gains.joints):
        raise LfpidError(f"params file {path}: its gains name the robot or a joint by no string")
    if (why := _gains_inconsistent(doc, gains)) is not None:
        raise LfpidError(f"params file {path}: its gains {why}")
    return gains


def _gains_inconsistent(doc: dict, gains) -> str | None:
    """Why a params file's gains cannot be the controller it describes, or None: a rate or filter
    no loop runs at, no joints, a negative gain, an effort limit of 0, a gain outside the range its
    schedule moves it in, a joint named twice, or joints other than the file's own (its held ones
    left out); and a theta that is not finite."""
    if not (0 < gains.rate_hz <= MAX_RATE_HZ and gains.derivative_cutoff_hz > 0):
        return f"run at {gains.rate_hz:g} Hz with a {gains.derivative_cutoff_hz:g} Hz filter, which no loop can"
    if not gains.joints:
        return "name no joint"
    for j in gains.joints:
        for name, value, (lo, hi) in (("kp", j.kp, j.kp_range), ("ki", j.ki, j.ki_range), ("kd", j.kd, j.kd_range)):
            if value < 0 or not lo - 1e-9 * abs(lo) <= value <= hi + 1e-9 * abs(hi):
                return f"give joint {j.joint!r} {name} = {value:g}, negative or outside its range {lo:g}..{hi:g}"
        if j.effort <= 0:
            return f"give joint {j.joint!r} an effort limit of {j.effort:g}"
    names = [j.joint for j in gains.joints]
    if len(set(names)) < len(names):
        return f"name joint {next(n for n in names if names.count(n) > 1)!r} twice"
    if isinstance(doc.get("joints"), list):
        own = [n for n in doc["joints"] if n not in gains.held]
        if names != own:
            return f"are for joints {names}, the file's own are {own}"
    for key in ("k_raw", "s", "c"):
        try:
            finite = bool(np.all(np.isfinite(np.asarray(doc.get(key, []), float))))
        except (TypeError, ValueError):
            finite = False
        if not finite:
            return f"come with a theta whose {key} is not all finite numbers"
    return None


def params_rate(path: str | os.PathLike) -> Rate:
    """The rate and physics sub-steps a params file was tuned at (`PAPER` when it records none)."""
    rate = _read(path).get("rate")
    if rate is None:
        return PAPER
    try:
        return Rate(rate["hz"], rate["substeps"])
    except (TypeError, KeyError, ValueError) as exc:
        raise LfpidError(f"params file {path}: its rate is malformed: {exc}") from None


def params_task(path: str | os.PathLike) -> float | None:
    """The task scale a params file was checked on (`references.Task.scale`), None when it records none."""
    scale = _read(path).get("task_scale")
    if scale is not None and not (_is_number(scale) and 0 < scale <= 1):
        raise LfpidError(f"params file {path}: task_scale {scale!r} is not in (0, 1]")
    return scale


def _same_robot(path, doc: dict, robot: Robot) -> None:
    """Refuse a file written for another URDF (its sha256) or other joint names."""
    if not isinstance(doc.get("urdf_sha256"), (str, type(None))) or not isinstance(doc.get("joints", []), list):
        raise LfpidError(f"params file {path}: urdf_sha256 or joints is malformed")
    if doc.get("urdf_sha256") not in (None, sha := urdf_sha256(robot.urdf)):
        raise LfpidError(f"params file {path} was written for {doc.get('urdf')} (sha256 {doc['urdf_sha256'][:12]}), "
                         f"not for {os.path.basename(robot.urdf)} (sha256 {sha[:12]})")
    names = [j.name for j in robot.joints]
    if "joints" in doc and len(doc["joints"]) != len(names):
        raise LfpidError(f"params file {path} names {len(doc['joints'])} joints; {robot.name} has {len(names)}")
    if "joints" in doc and list(doc["joints"]) != names:
        first = next(k for k, (a, b) in enumerate(zip(doc["joints"], names)) if a != b)
        raise LfpidError(f"params file {path} names joint {first + 1} {doc['joints'][first]!r}; "
                         f"{robot.name}'s is {names[first]!r}")


def load_params(path: str | os.PathLike, robot: Robot | None = None) -> Theta:
    """Read and validate a params file; with `robot`, also check that it fits that robot's DOF count.

    Returns
    -------
    Theta
        The raw gains (3, n), scales (n, 3) and consequents (3, n, R, 4).

    Raises
    ------
    LfpidError
        A missing, malformed or non-finite file, or, with `robot`, one for another DOF count,
        another URDF (sha256) or other joint names.
    """
    doc = _read(path)
    keys = (RAW_GAINS_KEY[doc["format"]], "s", "c")
    n = doc.get("n_dof")
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise LfpidError(f"params file {path}: n_dof {n!r} is not a positive whole number")
    for k in keys:
        if k not in doc:
            raise LfpidError(f"params file {path} is malformed: it has no '{k}'")
        if (bad := _not_numbers(doc[k])) is not None:
            raise LfpidError(f"params file {path}: '{k}' holds {bad!r}, not a number")
    try:
        arrays = [np.asarray(doc[k], dtype=float) for k in keys]
    except (ValueError, OverflowError):                 # ragged nesting, or an integer past any float
        raise LfpidError(f"params file {path}: one of {keys} is not a regular array of floats") from None
    if robot is not None and n != robot.n_dof:
        raise LfpidError(f"params file {path} is for a {n}-DOF robot ({doc.get('robot')}), "
                         f"{robot.name} has {robot.n_dof} movable joints")
    if robot is not None:
        _same_robot(path, doc, robot)
    shapes = [(3, n), (n, 3), (3, n, N_RULES, 4)]
    for key, arr, shape in zip(keys, arrays, shapes):
        if arr.shape != shape:
            raise LfpidError(f"params file {path}: '{key}' has shape {arr.shape}, expected {shape}")
    theta = Theta(*arrays)
    try:
        check_finite(theta.pack())
    except LfpidError as exc:
        raise LfpidError(f"params file {path}: {exc}") from None
    if np.any(np.abs(theta.k_raw) > K_RAW_BOUND):
        raise LfpidError(f"params file {path}: a raw gain beyond +-{K_RAW_BOUND:g} (softplus of it is no gain a loop "
                         "at 240 Hz survives)")
    if np.any(theta.s <= 0):
        raise LfpidError(f"params file {path}: the fuzzy input scales must be positive")
    return theta


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _not_numbers(value):
    """The first leaf of nested lists that is no number (a bool, a string, null...), or None."""
    stack = [value]
    while stack:
        v = stack.pop()
        if isinstance(v, list):
            stack.extend(v)
        elif isinstance(v, bool) or not isinstance(v, (int, float)):
            return v
    return None
