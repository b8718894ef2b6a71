"""lfpid.book.findings.claims: chapter 10's counts and phrases follow the ledger and the projection."""
from lfpid.book import rules
from lfpid.book.chapter import glue_names
from lfpid.book.costs import WALL_GOALS
from lfpid.book.costs import GOAL_CORES
from lfpid.book.findings.claims import floor_verdict, ledger_findings, projection_findings, slug
from lfpid.book.ledger import Judged, LedgerRow


def _row(cid, verdict, side=None, released=None):
    return LedgerRow(1.0, "", verdict, side, "", id=cid, released=released)


ROWS = [_row("C01", rules.REPRODUCED),
        _row("C02", rules.INCONSISTENT, side=rules.NOT_REPRODUCED),
        _row("C03", rules.INCONSISTENT, side=rules.REPRODUCED,
             released=Judged(1.0, "", rules.NOT_REPRODUCED, None, "")),
        _row("C04", rules.NOT_REPRODUCED, released=Judged(1.0, "", rules.NOT_REPRODUCED, None, ""))]


def test_ledger_findings_count_each_class_and_name_its_claims():
    names = glue_names(ledger_findings(ROWS))
    assert names["n-reproduced"] == 1 and names["ids-reproduced"] == "C01"
    assert names["n-inconsistent-in-the-paper"] == 2 and names["ids-inconsistent-in-the-paper"] == "C02, C03"
    assert names["n-below-the-papers-budget"] == 0 and names["ids-below-the-papers-budget"] == "none"
    assert names["side-not-reproduced"] == 1 and names["side-reproduced"] == 1
    assert "side-inconsistent-in-the-paper" not in names
    assert names["n-claims"] == 4 and names["n-both"] == 2
    assert (names["moved"], names["n-moved"]) == ("C03", 1)          # C04 earns the same in both settings
    assert slug(rules.BELOW_BUDGET) == "below-the-papers-budget"


def test_the_floor_verdict_turns_at_the_goal_and_names_other_cores():
    goal = WALL_GOALS["paper_hours_2_cores"]
    assert floor_verdict(goal, GOAL_CORES).startswith("within")
    assert floor_verdict(goal * 1.001, GOAL_CORES).startswith("over")
    assert floor_verdict(goal / 2, 8) == f"the project's goal of {goal:.0f} hours is for {GOAL_CORES} cores"


def test_projection_findings_read_this_machines_and_the_papers_cores():
    f = projection_findings({2: 12.0, 8: 3.0}, 5.0, 2, 8, 2)
    assert (f.projected_hours, f.projected_paper, f.floor_hours) == (12.0, 3.0, 5.0)
    assert f.floor_verdict == floor_verdict(5.0, 2)
