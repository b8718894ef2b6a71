"""How the claims ledger judges each claim: one rule per claim, with its tolerance stated.

A rule reads the measured value first; only then does it set it beside the paper's. Every rule
states its tolerance in the claim's own units (`tolerance`): absolute for counts and percentage
points, relative for errors in degrees, a bound for costs, a confidence interval or a paired test
where the claim is about an effect. The verdict is one of `VERDICTS`:

- reproduced / not reproduced: the measurement is inside / outside the tolerance;
- holds by construction: the code sets the value (a profile's count, a sampler's moments), so
  agreeing with the paper shows nothing;
- below the paper's budget: judged at a smaller budget than the paper's (PPO steps, variants);
  the note names both budgets and what the measurement alone earns, and the paper profile judges
  it for real. A part no budget changes (the error before RL) that fails makes it not reproduced;
- inconsistent in the paper: the paper's own printed numbers disagree (`lfpid.book.consistency`); the
  measured side is still judged, in `measured_side`;
- implausible in the paper: a printed value that a stated model of the paper's own method rules
  out (not two printed numbers that disagree: `Implausible`); the measured side is still judged;
- uninformative: the rule would pass a measurement drawn at chance more often than not
  (`Uninformative`), so agreeing with the paper shows little; the measured side is still judged;
- not measurable here: nothing was measured at this profile, with the reason.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

REPRODUCED, NOT_REPRODUCED = "reproduced", "not reproduced"
BY_CONSTRUCTION, BELOW_BUDGET = "holds by construction", "below the paper's budget"
INCONSISTENT, NOT_MEASURABLE = "inconsistent in the paper", "not measurable here"
UNINFORMATIVE, IMPLAUSIBLE = "uninformative", "implausible in the paper"
VERDICTS = (REPRODUCED, NOT_REPRODUCED, BY_CONSTRUCTION, BELOW_BUDGET, INCONSISTENT, IMPLAUSIBLE, UNINFORMATIVE,
            NOT_MEASURABLE)
#: What each class means, in a line (chapter 10's table of classes).
MEANINGS = {
    REPRODUCED: "the measurement lies within the rule's stated tolerance",
    NOT_REPRODUCED: "it lies outside",
    BY_CONSTRUCTION: "the code sets the value, so agreement shows nothing",
    BELOW_BUDGET: "judged at a smaller budget than the paper's; the note says what the measurement alone earns",
    INCONSISTENT: "the paper's own printed numbers disagree; the measured side is still judged",
    IMPLAUSIBLE: "a printed value a stated model of the paper's own method rules out; the measured side is still judged",
    UNINFORMATIVE: "the rule passes a measurement drawn at chance more often than not; the measured side is still judged",
    NOT_MEASURABLE: "nothing was measured at this profile, for the reason given",
}
#: A rule that a chance measurement passes with at least this probability decides nothing.
CHANCE_PASS = 0.5
#: Keys of a measured value that describe it rather than being compared: the budget it was
#: measured at, confidence intervals, counts of what was left out or diverged, the paper's
#: definition where the judged figure uses another.
CONTEXT_KEYS = frozenset({"budget", "note", "also_reported", "units", "ci", "rejected", "n", "columns", "all_columns",
                          "divergence", "samples", "book_figures"})


#: The parts of a claim a rule can tell failed, from which the ledger explains a verdict
#: (`lfpid.book.ledger.why_differs`): the error before RL, which no PPO budget changes; an error
#: in degrees (or what the label errors set: the filter's counts); what RL gains.
BEFORE_RL, ERROR_SCALE, RL_GAIN = "the error before RL", "the error scale", "the RL gain"


@dataclass(frozen=True)
class Verdict:
    """One claim's verdict (a class of `VERDICTS`) and its note; `measured_side` is the class the
    measurement alone earns where the verdict is about the paper or the budget, `arithmetic`
    the paper-internal sum behind "inconsistent in the paper", and `failed` the part of the claim
    that failed (`BEFORE_RL`, `ERROR_SCALE`, `RL_GAIN`) where the rule can tell."""
    verdict: str
    note: str
    measured_side: str | None = None
    arithmetic: str | None = None
    failed: str | None = None


def missing(measured) -> bool:
    """True when nothing was measured: None, an empty container, NaN."""
    return (measured is None or (isinstance(measured, (dict, list, tuple)) and len(measured) == 0)
            or (isinstance(measured, float) and math.isnan(measured)))


def _no_measurement() -> Verdict:
    return Verdict(NOT_MEASURABLE, "no measurement at this profile")


def leaves(x, path=()):
    """(path, value) for every number or boolean in nested dicts / lists, skipping `CONTEXT_KEYS`."""
    if isinstance(x, dict):
        for k, v in x.items():
            if k not in CONTEXT_KEYS:
                yield from leaves(v, (*path, str(k)))
    elif isinstance(x, (list, tuple)):
        for i, v in enumerate(x):
            yield from leaves(v, (*path, i))
    elif isinstance(x, (bool, int, float)):
        yield path, x


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


# ---- rules on values -------------------------------------------------------------------------
@dataclass(frozen=True)
class Values:
    """Each paper value (restricted to `keys`) beside the measured value at the same place:
    reproduced when every one is within `abs_tol` (in `unit`: counts, percentage points) or, with
    `rel`, within that fraction of the paper's value (errors in degrees, times). With `pp_index`,
    list entries at that index (Tables 2-6's improvement column) are taken in percentage points
    within `pp_tol`. A failure is in `part`, or, where only improvements fail, in `RL_GAIN`."""
    abs_tol: float | None = None
    rel: float | None = None
    unit: str = ""
    keys: tuple[str, ...] | None = None
    pp_index: int | str | None = None
    pp_tol: float = 5.0
    part: str | None = None
    scope: str = ""

    @property
    def tolerance(self) -> str:
        scope = f" ({', '.join(self.keys)})" if self.keys else ""
        base = (f"within +-{self.rel:.0%} of each value" if self.rel is not None
                else f"+-{self.abs_tol:g} {self.unit} on each value".replace("  ", " "))
        pp = f"; improvements +-{self.pp_tol:g} pp" if self.pp_index is not None else ""
        return base + scope + pp

    def ok(self, path: tuple, m: float, p: float) -> bool:
        if self.pp_index is not None and path and path[-1] == self.pp_index:
            return abs(m - p) <= self.pp_tol
        if self.rel is not None:
            return abs(m - p) <= self.rel * abs(p)
        return abs(m - p) <= self.abs_tol

    def judge(self, paper, measured) -> Verdict:
        if missing(measured):
            return _no_measurement()
        p_leaves = dict(leaves({k: paper[k] for k in self.keys} if self.keys else paper))
        m_leaves = dict(leaves(measured))
        common = [k for k in p_leaves if k in m_leaves and _number(m_leaves[k])]
        if not common:
            return Verdict(NOT_MEASURABLE, "nothing measured that the paper's value can be set beside")
        bad = [k for k in common if not (p_leaves[k] == m_leaves[k] if isinstance(p_leaves[k], bool)
                                         else self.ok(k, float(m_leaves[k]), float(p_leaves[k])))]
        note = f"{self.scope + ': ' if self.scope else ''}{len(common) - len(bad)} of {len(common)} values within tolerance"
        if not bad:
            return Verdict(REPRODUCED, note)
        k = bad[0]
        note += f"; e.g. {'/'.join(map(str, k))}: paper {p_leaves[k]:.4g}, measured {m_leaves[k]:.4g}"
        gains_only = self.pp_index is not None and all(b and b[-1] == self.pp_index for b in bad)
        return Verdict(NOT_REPRODUCED, note, failed=RL_GAIN if gains_only else self.part)


def _scalar(value, key: str | None, index: int | None = None):
    v = value.get(key) if isinstance(value, dict) and key is not None else value
    if isinstance(v, (list, tuple)) and index is not None:
        v = v[index] if index < len(v) else None
    return v


@dataclass(frozen=True)
class AtMost:
    """A cost: reproduced when the measured value is at most the paper's (the upper end of a
    printed range), with no allowance: a cost claim says "it takes no longer than this"."""
    key: str
    unit: str
    measured_key: str | None = None
    index: int | None = None

    @property
    def tolerance(self) -> str:
        return f"at most the paper's {self.unit}" + (f" ({self.measured_key.replace('_', ' ')})" if self.measured_key else "")

    def judge(self, paper, measured) -> Verdict:
        m = _scalar(measured, self.measured_key or self.key, self.index)
        if missing(measured) or not _number(m):
            return _no_measurement()
        p = _scalar(paper, self.key, self.index)
        hi = max(p) if isinstance(p, (list, tuple)) else p
        return Verdict(REPRODUCED if m <= hi else NOT_REPRODUCED, f"measured {m:.4g} {self.unit}, paper at most {hi:g}")


@dataclass(frozen=True)
class Interval:
    """Reproduced when the measured value lies inside the paper's printed interval, as printed."""
    key: str
    measured_key: str
    unit: str
    part: str | None = None
    scope: str = ""

    @property
    def tolerance(self) -> str:
        return f"inside the paper's interval ({self.unit}), no widening"

    def judge(self, paper, measured) -> Verdict:
        m = _scalar(measured, self.measured_key)
        if missing(measured) or not _number(m):
            return _no_measurement()
        lo, hi = paper[self.key]
        note = f"{self.scope + ': ' if self.scope else ''}measured {m:.4g} {self.unit}, paper [{lo:g}, {hi:g}]"
        return Verdict(REPRODUCED, note) if lo <= m <= hi else Verdict(NOT_REPRODUCED, note, failed=self.part)


@dataclass(frozen=True)
class Spans:
    """A spread: reproduced when the measured range covers the paper's within `margin` at each end."""
    key: str
    margin: float

    @property
    def tolerance(self) -> str:
        return f"measured range covers the paper's within {self.margin:g} at each end"

    def judge(self, paper, measured) -> Verdict:
        m = _scalar(measured, self.key)
        if missing(measured) or not isinstance(m, (list, tuple)) or len(m) != 2:
            return _no_measurement()
        (lo, hi), (plo, phi) = m, paper[self.key]
        ok = lo <= plo + self.margin and hi >= phi - self.margin
        return Verdict(REPRODUCED if ok else NOT_REPRODUCED, f"measured {lo:.3g}-{hi:.3g}, paper {plo:g}-{phi:g}")


@dataclass(frozen=True)
class Equals:
    """A yes/no claim: reproduced when the measured answer (at `key`) is the paper's. `means`
    says how the answer is decided from the measurement."""
    means: str
    key: str | None = None

    @property
    def tolerance(self) -> str:
        return f"same answer; {self.means}"

    def judge(self, paper, measured) -> Verdict:
        m = _scalar(measured, self.key)
        if missing(measured) or not isinstance(m, bool):
            return _no_measurement()
        return Verdict(REPRODUCED if m == paper else NOT_REPRODUCED, f"paper {paper}, measured {m}")


@dataclass(frozen=True)
class InsideCI:
    """A statistic with sampling error, judged as an equivalence: from at least `min_n` samples
    (`measured["samples"]`), reproduced when each measured 95 % interval (`measured["ci"][key]`)
    lies inside the paper's value (at `keys`, or the list entries named by `keys` at `path`)
    +- `margin` of it; not reproduced when an interval excludes the paper's value. An interval
    that holds the paper's value but is wider than the margin decides nothing: more samples would
    ("below the paper's budget"), so a smaller sample can never pass more easily."""
    keys: tuple[str, ...]
    path: str | None = None
    margin: float = 0.25
    min_n: int = 10
    part: str | None = None

    @property
    def tolerance(self) -> str:
        return (f"the measured 95 % CI of {', '.join(self.keys)} inside the paper's value +-{self.margin:.0%}, "
                f"from at least {self.min_n} samples")

    def judge(self, paper, measured) -> Verdict:
        if missing(measured) or not isinstance(measured.get("ci"), dict):
            return _no_measurement()
        p = paper[self.path] if self.path else paper
        pv = dict(zip(self.keys, p)) if isinstance(p, (list, tuple)) else {k: p[k] for k in self.keys}
        cis = {k: measured["ci"].get(k) for k in self.keys}
        if any(c is None or not all(map(_number, c)) for c in cis.values()):
            return Verdict(NOT_MEASURABLE, "no confidence interval (fewer than 2 samples)")
        n = measured.get("samples")
        note = "; ".join(f"{k}: paper {pv[k]:g}, CI [{cis[k][0]:.3g}, {cis[k][1]:.3g}]" for k in self.keys)
        if not isinstance(n, int) or n < self.min_n:
            return Verdict(NOT_MEASURABLE, f"{n} samples, fewer than the {self.min_n} an interval needs to decide; {note}")
        if any(not cis[k][0] <= pv[k] <= cis[k][1] for k in self.keys):
            return Verdict(NOT_REPRODUCED, note, failed=self.part)
        wide = [k for k in self.keys if not (pv[k] - self.margin * abs(pv[k]) <= cis[k][0]
                                             and cis[k][1] <= pv[k] + self.margin * abs(pv[k]))]
        if wide:
            return Verdict(BELOW_BUDGET, f"{note}: from {n} samples the interval of {', '.join(wide)} is wider than "
                                         f"+-{self.margin:.0%} of the paper's value, so it holds the paper's value "
                                         "without showing it; more samples would decide")
        return Verdict(REPRODUCED, note)


@dataclass(frozen=True)
class Rule:
    """A claim-specific test `test(paper, measured) -> (passed or None, note[, failed part])` with
    its tolerance in words; None, or a measurement without the fields the test reads, means
    nothing could be judged. A failure is in the part the test names, else in `part`."""
    test: Callable
    tolerance: str
    part: str | None = None

    def judge(self, paper, measured) -> Verdict:
        if missing(measured):
            return _no_measurement()
        try:
            passed, note, *which = self.test(paper, measured)
        except (KeyError, TypeError, IndexError, AttributeError) as exc:
            return Verdict(NOT_MEASURABLE, f"the measurement lacks what the rule reads ({exc!r})")
        if passed is None:
            return Verdict(NOT_MEASURABLE, note)
        return Verdict(REPRODUCED, note) if passed else Verdict(NOT_REPRODUCED, note, failed=(which or [self.part])[0])
