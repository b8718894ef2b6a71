"""Artifacts on disk: atomic JSON writes and the per-stage folders artifacts/<profile>/seed-<seed>/<stage>/."""
from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any


def jsonable(obj: Any) -> Any:
    """JSON has no NaN: non-finite floats become null."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if hasattr(obj, "tolist"):
        return jsonable(obj.tolist())
    return obj


def write_json(path: str | os.PathLike, obj: Any) -> Path:
    """Write `obj` as JSON atomically (`write_text`)."""
    return write_text(path, json.dumps(jsonable(obj), indent=1, allow_nan=False) + "\n")


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write `text` atomically: a temporary file in the same folder, then a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    umask = os.umask(0)
    os.umask(umask)
    os.fchmod(fd, 0o666 & ~umask)           # mkstemp's 0600 would make artifacts private
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise
    return path


def read_json(path: str | os.PathLike) -> Any:
    with open(path) as fh:
        return json.load(fh)


def stage_dir(root: str | os.PathLike, profile: str, seed: int, stage: str) -> Path:
    """artifacts/<profile>/seed-<seed>/<stage>/, created if missing."""
    d = Path(root) / profile / f"seed-{seed}" / stage
    d.mkdir(parents=True, exist_ok=True)
    return d
