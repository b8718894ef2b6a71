"""The claims ledger as typed records: one `LedgerRow` per claim of the paper, its verdict by the
claim's rule (`lfpid.book.claimrules.RULES`), written to and read from claims.json by one function
each, and what the chapters count and explain from it."""
from __future__ import annotations

import os
from dataclasses import asdict, dataclass, replace
from typing import Any

from ..artifacts import read_json, write_json
from ..errors import LfpidError
from . import qualifiers, rules
from .claimrules import RELEASED_RULES, RULES, judge
from .claims import paper_claims


@dataclass(frozen=True)
class Judged:
    """A measured value judged by a rule: the value, the rule's tolerance, the verdict, the
    measured side where the paper is inconsistent (else None), the note quoting what was compared,
    and the part of the claim that failed where the rule tells (`rules.BEFORE_RL`, ...)."""

    measured: Any
    tolerance: str
    verdict: str
    measured_side: str | None
    note: str
    failed: str | None = None

    @property
    def earned(self) -> str:
        """What the measurement earns: the verdict, or the measured side where the paper is inconsistent."""
        return self.measured_side or self.verdict


@dataclass(frozen=True)
class LedgerRow(Judged):
    """One claim of the paper in the ledger: its id, what it claims, the paper's printed value,
    the book setting's judgement, the paper's arithmetic where it contradicts itself, where each
    side comes from ({"paper": section, "book": chapter}), and the released setting's judgement
    (`RELEASED_RULES`; None for the other claims), and which finding of chapter 09 explains a claim
    that is not reproduced (`why_differs`; None for the others)."""

    id: str = ""
    what: str = ""
    paper: Any = None
    arithmetic: Any = None
    where: dict | None = None
    released: Judged | None = None
    why: str | None = None

    def as_dict(self) -> dict:
        """The JSON form of claims.json."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> LedgerRow:
        released = d.get("released")
        return cls(**{**d, "released": Judged(**released) if released else None})


def ledger(measured: dict[str, tuple[object, str]], chapter: str | None = None,
           released: dict[str, object] | None = None) -> list[LedgerRow]:
    """The claims ledger, one row per claim of the paper, in the paper's order. `measured` maps an
    id to (value, chapter that measured it); a claim nothing measured is placed in `chapter`.
    `released` maps the ids of `RELEASED_RULES` to their value in the released setting, each then
    judged by that rule beside the book setting's verdict; each row says `why_differs`. Raises if a
    claim has no rule."""
    claims = paper_claims()
    missing = sorted(set(claims) - set(RULES))
    if missing:
        raise LfpidError(f"claims without a verdict rule: {', '.join(missing)}")
    rows = []
    for cid, c in claims.items():
        value, where = measured.get(cid, (None, chapter))
        v = judge(cid, c["paper"], value)
        side = None
        if released is not None and cid in RELEASED_RULES:
            rv = qualifiers.judge(RELEASED_RULES[cid], c["paper"], released.get(cid), claims)
            side = Judged(released.get(cid), RELEASED_RULES[cid].tolerance, rv.verdict, rv.measured_side, rv.note,
                          rv.failed)
        rows.append(LedgerRow(value, RULES[cid].tolerance, v.verdict, v.measured_side, v.note, v.failed, id=cid,
                              what=c["what"],
                              paper=c["paper"], arithmetic=v.arithmetic, where={"paper": c["where"], "book": where},
                              released=side))
    why = why_differs(rows)
    return [replace(r, why=why.get(r.id)) for r in rows]


def write_ledger(path: str | os.PathLike, rows: list[LedgerRow]) -> None:
    """The ledger as claims.json (atomically)."""
    write_json(path, [r.as_dict() for r in rows])


def read_ledger(path: str | os.PathLike) -> list[LedgerRow]:
    """The ledger a build wrote (`write_ledger`)."""
    return [LedgerRow.from_dict(d) for d in read_json(path)]


def verdict_counts(rows: list[LedgerRow]) -> dict[str, int]:
    """How many claims of the ledger fall in each verdict class, in `rules.VERDICTS` order."""
    return {v: sum(r.verdict == v for r in rows) for v in rules.VERDICTS}


def measured_side_counts(rows: list[LedgerRow]) -> dict[str, int]:
    """How the measurement alone falls on the claims the paper contradicts (verdict "inconsistent
    in the paper"), per class, in `rules.VERDICTS` order: the count a headline must not hide."""
    sides = [r.measured_side for r in rows if r.verdict == rules.INCONSISTENT]
    return {v: sides.count(v) for v in rules.VERDICTS if v != rules.INCONSISTENT}


def count_table(rows: list[LedgerRow]):
    """The ledger's counts twice, a pandas DataFrame by verdict class: what the class means
    (`rules.MEANINGS`), the claims as judged, the measured side of those the paper contradicts,
    and an example claim of the class."""
    import pandas as pd  # pandas: only the table needs it
    side = measured_side_counts(rows)
    example = {v: next((f"{r.id}: {r.what}" for r in rows if r.verdict == v), "") for v in rules.VERDICTS}
    return pd.DataFrame({"meaning": rules.MEANINGS, "claims": verdict_counts(rows),
                         "measured side of the inconsistent ones": {v: side.get(v, "") for v in rules.VERDICTS},
                         "for example": example}).rename_axis("verdict")


#: Which finding of chapter 09_released bears on a claim that is not reproduced: the error scale
#: of the regime (absolute errors in degrees, and the filters and labels they set), or the RL
#: headroom (what PPO can still gain). A claim whose failing part is neither is one that chapter
#: does not explain.
SCALE, HEADROOM, UNMEASURED = "error scale", "RL headroom", "not measured in chapter 09"
#: The finding that explains each part of a claim that can fail (`rules.Verdict.failed`).
EXPLAINS = {rules.BEFORE_RL: SCALE, rules.ERROR_SCALE: SCALE, rules.RL_GAIN: HEADROOM}


def why_differs(rows: list[LedgerRow]) -> dict[str, str]:
    """Which finding of chapter 09_released explains each claim that is not reproduced, from the
    part of it that failed (`EXPLAINS`): {id: SCALE | HEADROOM | UNMEASURED} for every row whose
    verdict, or measured side, is "not reproduced"."""
    return {r.id: EXPLAINS.get(r.failed, UNMEASURED) for r in rows if rules.NOT_REPRODUCED in (r.verdict, r.measured_side)}


def _by_platform(findings: dict, setting: str, adapted: str, key: str) -> str:
    rows = {x["platform"]: x[key] for x in findings["rl_comparison"]
            if x["setting"] == setting and x["adapted"] == adapted}
    return " / ".join(f"{rows[r]:.3g}" for r in sorted(rows))


def finding_texts(findings: dict) -> dict[str, str]:
    """What chapter 09_released measured, per finding of `why_differs`, platforms in name order.

    `findings` is that chapter's summary: "rl_comparison" (`lfpid.released.rl_comparison`) and
    "largest_step" (per platform, `lfpid.released.largest_step`). The scale finding is the MAE
    before RL in each setting and the factor of the regime that moves it most; the headroom
    finding RL's improvement in each setting.
    """
    steps = findings["largest_step"]
    platforms = " / ".join(sorted(steps))
    big = "; ".join(f"{p}: \"{v['step']}\" x{v['ratio']:.2g}" for p, v in sorted(steps.items()))
    return {
        SCALE: (f"MAE before RL ({platforms}) {_by_platform(findings, 'book', 'scales', 'before (deg)')} deg in the book "
                f"setting, {_by_platform(findings, 'released', 'gains', 'before (deg)')} deg in the released one, paper "
                f"{_by_platform(findings, 'paper', 'scales', 'before (deg)')} deg; the factor of the regime moving it "
                f"most: {big}"),
        HEADROOM: (f"RL improvement ({platforms}) {_by_platform(findings, 'book', 'scales', 'improvement (%)')} % in the "
                   f"book setting, {_by_platform(findings, 'released', 'gains', 'improvement (%)')} % in the released "
                   f"one, paper {_by_platform(findings, 'paper', 'scales', 'improvement (%)')} %"),
        UNMEASURED: "the released regime does not bear on these claims as chapter 09 measures it",
    }
