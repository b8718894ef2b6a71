"""Rules that qualify another rule's verdict, for what the measurement alone cannot settle: a
value the code sets (`ByConstruction`, `SetByProfile`), a budget below the paper's (`Budget`),
printed numbers the paper contradicts or a stated model rules out (`Inconsistent`,
`Implausible`), and a rule a chance measurement passes (`Uninformative`). Each wraps a rule of
`lfpid.book.rules` and keeps what that rule says of the measurement as the measured side."""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from .rules import (BEFORE_RL, BELOW_BUDGET, BY_CONSTRUCTION, CHANCE_PASS, IMPLAUSIBLE, INCONSISTENT, NOT_MEASURABLE,
                    NOT_REPRODUCED, UNINFORMATIVE, Verdict, _no_measurement, _number, missing)

#: The key of a measured budget that says what the paper's budget would cost on this machine (min),
#: and how a note says it: a wall-clock figure, which two builds of the same code need not share.
COST_KEY = "minutes per run at the paper's budget"
COST_PHRASE = "; the paper's budget would take about {:.0f} min per run here"


@dataclass(frozen=True)
class ByConstruction:
    """The code sets the value when `when(measured)` (e.g. nothing was filtered, so the kept
    sample is the sampled one); otherwise `rule` judges it. Without `rule` it always holds. With
    `show`, the note of a value set by construction quotes what `rule` computes of it."""
    reason: str
    rule: object = None
    when: Callable = lambda measured: True
    show: bool = False

    @property
    def tolerance(self) -> str:
        return self.rule.tolerance if self.rule is not None else "none: the code sets it"

    def judge(self, paper, measured) -> Verdict:
        if missing(measured):
            return _no_measurement()
        if self.rule is None or self.when(measured):
            return Verdict(BY_CONSTRUCTION, f"{self.reason}: {self.rule.judge(paper, measured).note}" if self.show
                           else self.reason)
        return self.rule.judge(paper, measured)


@dataclass(frozen=True)
class SetByProfile:
    """A count the profile sets: it holds by construction at the paper's count, and is below the
    paper's budget under it."""
    what: str

    tolerance = "none: the profile sets it"

    def judge(self, paper, measured) -> Verdict:
        if missing(measured):
            return _no_measurement()
        if measured >= paper:
            return Verdict(BY_CONSTRUCTION, f"the profile sets {measured} {self.what}")
        return Verdict(BELOW_BUDGET, f"the profile sets {measured} {self.what}, the paper {paper}", BY_CONSTRUCTION)


@dataclass(frozen=True)
class Budget:
    """`rule` judged at the budget `measured["budget"][name]` against the paper's `paper_budget`.
    At or above it the rule's verdict stands. Below it the verdict is "below the paper's budget",
    unless the part `independent(paper, measured) -> (paper part, measured part)` that no budget
    changes already fails, by `independent_rule` (default: `rule`), or `decide(paper, measured,
    budget) -> Verdict | None` settles it from what the measurement says of the paper's budget."""
    rule: object
    name: str
    paper_budget: int
    independent: Callable | None = None
    part: str = ""
    independent_rule: object = None
    decide: Callable | None = None

    @property
    def tolerance(self) -> str:
        return f"{self.rule.tolerance}; at {self.paper_budget:,} {self.name}"

    def judge(self, paper, measured) -> Verdict:
        if missing(measured):
            return _no_measurement()
        budget = (measured.get("budget") or {}).get(self.name) if isinstance(measured, dict) else None
        side = self.rule.judge(paper, measured)
        if not _number(budget):
            return Verdict(NOT_MEASURABLE, f"the {self.name} it was measured at are not recorded")
        if budget >= self.paper_budget or side.verdict == NOT_MEASURABLE:
            return side
        if self.independent is not None:
            fixed = (self.independent_rule or self.rule).judge(*self.independent(paper, measured))
            if fixed.verdict == NOT_REPRODUCED:
                return Verdict(NOT_REPRODUCED, f"{self.part} already fails, at any budget: {fixed.note}",
                               failed=BEFORE_RL if self.part == BEFORE_RL else fixed.failed)
        if self.decide is not None and (settled := self.decide(paper, measured, budget)) is not None:
            return settled
        cost = (measured.get("budget") or {}).get(COST_KEY)
        costs = COST_PHRASE.format(cost) if _number(cost) else ""
        return Verdict(BELOW_BUDGET, f"judged at {budget:,} of the paper's {self.paper_budget:,} {self.name}{costs}: "
                                     f"{side.verdict} ({side.note})", side.verdict, failed=side.failed)


@dataclass(frozen=True)
class Inconsistent:
    """A claim whose printed numbers the paper contradicts (`check(claims) -> Arithmetic`). When
    the arithmetic disagrees the verdict is "inconsistent in the paper", and `rule` still judges
    the measured side; when it agrees, `rule`'s verdict stands. Without a measurement it is not
    measurable, with the arithmetic noted."""
    check: Callable
    rule: object

    @property
    def tolerance(self) -> str:
        return self.rule.tolerance

    def judge(self, paper, measured, claims: dict) -> Verdict:
        side = self.rule.judge(paper, measured)
        sums = self.check(claims)
        if sums.consistent:
            return side
        if missing(measured):
            return Verdict(NOT_MEASURABLE, f"{side.note}; the paper: {sums.text}", arithmetic=sums.text)
        return Verdict(INCONSISTENT, f"{sums.text}. Measured side: {side.verdict} ({side.note})", side.verdict, sums.text,
                       side.failed)


@dataclass(frozen=True)
class Uninformative:
    """`rule`, which a measurement drawn at chance passes with probability `chance(paper)` (e.g.
    a count of 12 joints within +-1 of 6 improving, under a coin flip per joint: 61 %). At or above
    `CHANCE_PASS` the verdict is "uninformative", the rule's verdict its measured side; below it
    the rule's verdict stands."""
    rule: object
    chance: Callable
    null: str

    @property
    def tolerance(self) -> str:
        return f"{self.rule.tolerance} (a pass by chance: {self.null})"

    def judge(self, paper, measured) -> Verdict:
        side = self.rule.judge(paper, measured)
        p = self.chance(paper)
        if side.verdict in (NOT_MEASURABLE, BELOW_BUDGET) or p < CHANCE_PASS:
            return side
        return Verdict(UNINFORMATIVE, f"{self.null} passes this rule with probability {p:.0%}: {side.verdict} "
                                      f"({side.note})", side.verdict, failed=side.failed)


@dataclass(frozen=True)
class Implausible(Inconsistent):
    """A claim whose printed value the `model` (stated in the note) rules out, through `check`: as
    `Inconsistent`, with the class "implausible in the paper"."""
    model: str = ""

    def judge(self, paper, measured, claims: dict) -> Verdict:
        v = super().judge(paper, measured, claims)
        if v.verdict != INCONSISTENT:
            return v
        return Verdict(IMPLAUSIBLE, f"under {self.model}: {v.note}", v.measured_side, v.arithmetic, v.failed)


def judge(rule, paper, measured, claims: dict) -> Verdict:
    """`rule`'s verdict on one claim; `claims` (every claim) feeds the paper-internal checks."""
    return rule.judge(paper, measured, claims) if isinstance(rule, Inconsistent) else rule.judge(paper, measured)
