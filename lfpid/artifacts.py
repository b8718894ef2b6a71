"""Artifacts on disk: atomic JSON writes and the per-stage folders artifacts/<profile>/seed-<seed>/<stage>/."""
from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any


def jsonable(obj: Any) -> Any:
    """JSON has no NaN: non-finite floats become null; a dataclass record becomes its fields."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return jsonable(dataclasses.asdict(obj))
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
    """Write `text` atomically (`write_bytes`)."""
    return write_bytes(path, text.encode())


def write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write `data` atomically, the one way every writer of lfpid writes a file: a temporary file
    of a unique name in the same folder, created exclusively (so a planted file or symlink of any
    name is never written through), flushed to disk, then renamed over `path` (a symlink at `path`
    is replaced, never followed). A failure leaves no temporary file behind."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    umask = os.umask(0)
    os.umask(umask)
    try:
        os.fchmod(fd, 0o666 & ~umask)       # mkstemp's 0600 would make artifacts private
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return path


def remove_stale_temporaries(folder: str | os.PathLike) -> int:
    """Delete what a writer killed mid-write (kill -9) left in `folder`: `write_bytes`'s temporary
    files (".<name>.<random>.tmp"), which no finished result ever is. Returns how many."""
    stale = list(Path(folder).glob(".*.tmp")) if Path(folder).is_dir() else []
    for f in stale:
        with contextlib.suppress(FileNotFoundError):
            f.unlink()
    return len(stale)


def read_json(path: str | os.PathLike) -> Any:
    with open(path) as fh:
        return json.load(fh)


def stage_dir(root: str | os.PathLike, profile: str, seed: int, stage: str) -> Path:
    """artifacts/<profile>/seed-<seed>/<stage>/, created if missing."""
    d = Path(root) / profile / f"seed-{seed}" / stage
    d.mkdir(parents=True, exist_ok=True)
    return d
