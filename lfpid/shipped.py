"""The model `lfpid tune` uses without `--model`: package data, with where it came from.

Chapter 11 trains the candidate networks and chooses, on its validation zoo (never on the test
zoo or the platforms), the one that transfers best; its summary names the choice and why.
`make model` (`python -m lfpid.shipped`) exports that choice from the book's artifacts to
lfpid/data/meta.npz (a `predictor.Predictor`: numpy only, so `lfpid tune` imports no torch) and
records in lfpid/data/meta.json the commit the artifacts were built from, the profile, the seed,
the file, the choice and the npz's sha256. `load` refuses a file whose bytes are not the recorded
ones.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import NamedTuple

from .artifacts import read_json, write_json
from .errors import LfpidError
from .predictor import Predictor, sha256

DATA = Path(__file__).parent / "data"
MODEL, RECORD = "meta.npz", "meta.json"
#: The chapter whose summary names the model to ship.
CHAPTER = "11_beyond"


class Provenance(NamedTuple):
    """Where the shipped model came from (lfpid/data/meta.json)."""

    commit: str             #: the commit the book's artifacts were built from
    dirty: bool | None      #: whether that tree had uncommitted changes
    profile: str
    seed: int
    source: str             #: the model file, relative to the profile's seed folder
    model: str              #: the candidate's name in chapter 11
    why: str                #: the validation measurement that chose it
    sha256: str             #: of meta.npz


def provenance(data: Path = DATA) -> Provenance:
    """The shipped model's record."""
    try:
        return Provenance(**json.loads((data / RECORD).read_text()))
    except (OSError, ValueError, TypeError) as exc:
        raise LfpidError(f"the shipped model's record {data / RECORD} is unreadable: {exc}") from None


def load(data: Path = DATA) -> Predictor:
    """The shipped model, after checking its bytes against the recorded sha256."""
    record = provenance(data)
    if not (data / MODEL).exists():
        raise LfpidError(f"the shipped model {data / MODEL} is missing: `make model` writes it")
    if (digest := sha256(data / MODEL)) != record.sha256:
        raise LfpidError(f"the shipped model {data / MODEL} has sha256 {digest[:12]}..., not the recorded "
                         f"{record.sha256[:12]}...: `make model` rewrites both")
    return Predictor.load(data / MODEL)


def ship(artifacts: str | os.PathLike, profile: str, seed: int, data: Path = DATA) -> Provenance:
    """Export chapter 11's choice from artifacts/<profile>/seed-<seed> into `data` (model, then record)."""
    from .meta import MetaModel  # torch: only exporting a trained model needs it
    run = Path(artifacts) / profile / f"seed-{seed}"
    summary = run / CHAPTER / "summary.json"
    if not summary.exists():
        raise LfpidError(f"{summary} does not exist: build chapter {CHAPTER} at profile {profile} first (make book)")
    choice = read_json(summary).get("shipped")
    if not choice:
        raise LfpidError(f"{summary} names no model to ship: rebuild chapter {CHAPTER}")
    build = read_json(run / "build.json") if (run / "build.json").exists() else {}
    source = Path(CHAPTER) / choice["file"]
    data.mkdir(parents=True, exist_ok=True)
    MetaModel.load(run / source).predictor().save(data / MODEL)
    record = Provenance(build.get("commit", "unknown"), build.get("dirty"), profile, seed, str(source),
                        choice["model"], choice["why"], sha256(data / MODEL))
    write_json(data / RECORD, record._asdict())
    return record


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m lfpid.shipped",
                                 description="Export the model chapter 11 chose into lfpid/data (make model).")
    ap.add_argument("--artifacts", default="artifacts")
    ap.add_argument("--profile", default="default")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    try:
        record = ship(args.artifacts, args.profile, args.seed)
    except LfpidError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(record._asdict(), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
