"""A fresh build again: the pipeline at one profile and seed built a second time from empty
artifacts and an empty numba cache, as a fresh clone builds it, and its claims ledger compared
claim by claim with the first build's. Everything but the figures that time the build machine
(`claimrules.WALL_CLOCK`, and the projected minutes of the paper's PPO budget that other claims
quote, `qualifiers.COST_KEY`) must be identical: a difference is a build that depends on chance
(worker order, a cache, a clock).

    python -m lfpid.book.rebuild --profile smoke --seed 0     (after `make book PROFILE=smoke`)
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import sys
import tempfile
from dataclasses import asdict, fields, is_dataclass
from pathlib import Path
from typing import Any, NamedTuple

from ..errors import LfpidError, UnitError
from .claimrules import WALL_CLOCK
from .qualifiers import COST_KEY, COST_PHRASE
from .ledger import LedgerRow, read_ledger
from .replication import LEDGER
from .runner import ROOT, run_book

#: The fields of a wall-clock claim's row that follow from its time (`WALL_CLOCK`).
TIMED_FIELDS = frozenset({"measured", "verdict", "measured_side", "note", "failed", "why", "released"})


_COST = re.compile(re.escape(COST_PHRASE).replace(re.escape("{:.0f}"), r"[0-9,.]+"))


def without_times(value: Any) -> Any:
    """`value` (a ledger field) with the wall-clock figures a claim quotes taken out: the cost of the
    paper's budget (`COST_KEY`) from every dict in it, and its phrase (`COST_PHRASE`) from every text."""
    if isinstance(value, dict):
        return {k: without_times(v) for k, v in value.items() if k != COST_KEY}
    if isinstance(value, (list, tuple)):
        return type(value)(without_times(v) for v in value)
    if isinstance(value, str):
        return _COST.sub(COST_PHRASE.format(0), value)
    if is_dataclass(value):                     # the released setting's judgement
        return without_times(asdict(value))
    return value


class Difference(NamedTuple):
    """One field of one claim on which two builds disagree."""

    claim: str
    field: str
    first: Any
    second: Any


def differences(first: list[LedgerRow], second: list[LedgerRow]) -> list[Difference]:
    """Where two ledgers disagree, claim by claim and field by field, the timed fields of the
    `WALL_CLOCK` claims and the figures `without_times` takes out apart; a claim only one of them
    holds is a difference of its "id"."""
    a, b = {r.id: r for r in first}, {r.id: r for r in second}
    out = [Difference(cid, "id", cid in a, cid in b) for cid in sorted(set(a) ^ set(b))]
    for cid in [c for c in a if c in b]:
        for f in fields(LedgerRow):
            if cid in WALL_CLOCK and f.name in TIMED_FIELDS:
                continue
            x, y = without_times(getattr(a[cid], f.name)), without_times(getattr(b[cid], f.name))
            if x != y:
                out.append(Difference(cid, f.name, x, y))
    return out


def rebuild(profile: str, seed: int, into: Path, root: Path = ROOT) -> Path:
    """Build every chapter at `profile` and `seed` into `into` (artifacts, executed notebooks and
    numba's cache, all empty at the start) and return the path of its claims ledger."""
    into = Path(into)
    if into.exists() and any(into.iterdir()):
        raise LfpidError(f"{into} is not empty: a rebuild starts from nothing")
    os.environ["NUMBA_CACHE_DIR"] = str(into / "numba")         # the chapters' kernels and workers inherit it
    run_book(profile, seed, root, artifacts=into / "artifacts", executed=into / "executed")
    return into / "artifacts" / profile / f"seed-{seed}" / LEDGER


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m lfpid.book.rebuild", description=__doc__.split("\n")[0])
    p.add_argument("--profile", default="smoke")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--artifacts", type=Path, default=ROOT / "artifacts", help="where the first build's artifacts are")
    p.add_argument("--into", type=Path, default=None, help="the second build's folder (default: a temporary one)")
    a = p.parse_args(argv)
    first = a.artifacts / a.profile / f"seed-{a.seed}" / LEDGER
    into = a.into or Path(tempfile.mkdtemp(prefix="lfpid-rebuild-"))
    try:
        if not first.is_file():
            raise LfpidError(f"no first build's ledger at {first}: run make book PROFILE={a.profile} SEED={a.seed}")
        found = differences(read_ledger(first), read_ledger(rebuild(a.profile, a.seed, into)))
    except (LfpidError, UnitError) as exc:
        print(f"lfpid.book.rebuild: error: {exc}", file=sys.stderr)
        return 2
    finally:
        if a.into is None:
            shutil.rmtree(into, ignore_errors=True)
    rows = read_ledger(first)
    compared = [r.id for r in rows if r.id not in WALL_CLOCK]
    print(f"[rebuild] {a.profile} seed {a.seed}: {len(rows)} claims, {len(compared)} compared in full and "
          f"{len(rows) - len(compared)} timed ones without their times ({', '.join(sorted(WALL_CLOCK))})")
    for d in found:
        print(f"[rebuild] {d.claim} {d.field}: {d.first!r} != {d.second!r}")
    print(f"[rebuild] {'identical' if not found else f'{len(found)} differences'}")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
