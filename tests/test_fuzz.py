"""Seeded mutation fuzzing of the two input files a user hands lfpid: a params file and a URDF.
Whatever a field is replaced by, the reader either accepts the file, with finite numbers, or
refuses it with one `LfpidError`; no other exception escapes. The mutations are drawn from a
fixed RNG, so a failure names its seed and replays."""
from __future__ import annotations

import json
import math
import re

import numpy as np

from lfpid.errors import LfpidError

#: What a hostile or careless file puts in a field.
HOSTILE = [None, True, False, 0, -1, 1.5, 1e300, -1e300, "nan", "inf", "", "x", [], {}, [[]], [None],
           [1e300, 1], {"a": 1}, 10**400, "1e5"]
CASES = 300


def _mutate(value, rng):
    """`value` with one leaf, one list or the whole replaced by a hostile value."""
    if isinstance(value, dict) and value and rng.random() < 0.8:
        k = list(value)[rng.integers(len(value))]
        return {**value, k: _mutate(value[k], rng)}
    if isinstance(value, list) and value and rng.random() < 0.8:
        i = int(rng.integers(len(value)))
        return [*value[:i], _mutate(value[i], rng), *value[i + 1:]]
    return HOSTILE[rng.integers(len(HOSTILE))]


def test_a_mutated_params_file_is_read_or_refused_in_one_error(tmp_path, robots):
    from lfpid.controller import Theta
    from lfpid.paramfile import load_params, params_backoff, params_gains, params_task, save_params
    whole = tmp_path / "whole.json"
    save_params(whole, robots["kuka"], Theta.default(7))
    doc = json.loads(whole.read_text())
    rng = np.random.default_rng(2026)
    refused = 0
    for case in range(CASES):
        path = tmp_path / f"m{case}.json"
        path.write_text(json.dumps(_mutate(doc, rng)))
        try:
            theta = load_params(path, robots["kuka"])
            params_gains(path), params_backoff(path), params_task(path)
        except LfpidError as exc:
            refused += 1
            assert "\n" not in str(exc) and str(path) in str(exc), (case, exc)
        else:
            assert np.isfinite(theta.pack()).all() and (theta.s > 0).all(), case
    assert 0 < refused < CASES                                              # both branches were taken


ATTRIBUTE = re.compile(r'(mass value|ixx|iyy|izz|ixy|lower|upper|effort|velocity)="([^"]*)"')
NUMBERS = ["-1", "0", "nan", "inf", "-inf", "1e300", "heavy", "", "1e-300", "-0", "3"]


def test_a_mutated_urdf_is_loaded_or_refused_in_one_error(tmp_path):
    from conftest import one_joint_urdf

    from lfpid.robots import load_robot
    base = one_joint_urdf()
    spots = list(ATTRIBUTE.finditer(base))
    rng = np.random.default_rng(2026)
    refused = 0
    for case in range(CASES // 3):
        text = base
        for m in sorted((spots[i] for i in rng.choice(len(spots), size=2, replace=False)), key=lambda m: -m.start()):
            text = text[:m.start(2)] + NUMBERS[rng.integers(len(NUMBERS))] + text[m.end(2):]
        path = tmp_path / f"u{case}.urdf"
        path.write_text(text)
        try:
            robot = load_robot(str(path))
        except LfpidError as exc:
            refused += 1
            assert "\n" not in str(exc), (case, exc)
        else:
            assert all(math.isfinite(x) for x in robot.features.values()) and np.isfinite(robot.inertia).all(), (case, text)
    assert 0 < refused < CASES // 3
