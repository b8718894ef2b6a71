"""A second fresh build's ledger against the first (lfpid.book.rebuild)."""
from dataclasses import replace

import pytest

from lfpid.book import rebuild
from lfpid.book.claimrules import WALL_CLOCK
from lfpid.book.ledger import LedgerRow, write_ledger
from lfpid.book.rebuild import Difference, differences
from lfpid.errors import LfpidError


def _row(cid, measured, verdict="reproduced", note=""):
    return LedgerRow(measured, "+-10 %", verdict, None, note, id=cid, what="w", paper=1.0)


LEDGER = [_row("C01", 303), _row("C19", 0.097, note="0.097 ms"), _row("C22", {"mae": 0.16})]


def test_identical_ledgers_have_no_difference():
    assert differences(LEDGER, list(LEDGER)) == []


def test_a_timed_claim_may_differ_in_its_time_and_verdict_but_not_in_what_it_claims():
    assert "C19" in WALL_CLOCK
    timed = replace(LEDGER[1], measured=0.31, verdict="not reproduced", note="0.31 ms")
    assert differences(LEDGER, [LEDGER[0], timed, LEDGER[2]]) == []
    claimed = replace(LEDGER[1], paper=2.0)
    assert differences(LEDGER, [LEDGER[0], claimed, LEDGER[2]]) == [Difference("C19", "paper", 1.0, 2.0)]


def test_any_change_of_another_claim_is_a_difference():
    assert "C22" not in WALL_CLOCK
    moved = replace(LEDGER[2], measured={"mae": 0.1600001})
    assert differences(LEDGER, [LEDGER[0], LEDGER[1], moved]) == [
        Difference("C22", "measured", {"mae": 0.16}, {"mae": 0.1600001})]
    assert differences(LEDGER, [LEDGER[0], LEDGER[1], replace(LEDGER[2], note="x")]) == [
        Difference("C22", "note", "", "x")]


def test_the_projected_cost_of_the_papers_budget_is_a_time_wherever_a_claim_quotes_it():
    from lfpid.book.qualifiers import COST_KEY, COST_PHRASE
    row = _row("C24", {"after": 0.039, "budget": {"PPO steps": 4096, COST_KEY: 24.49}},
               note="judged at 4,096" + COST_PHRASE.format(24.49) + ": reproduced")
    later = replace(row, measured={"after": 0.039, "budget": {"PPO steps": 4096, COST_KEY: 25.28}},
                    note="judged at 4,096" + COST_PHRASE.format(25.28) + ": reproduced")
    assert differences([row], [later]) == []
    steps = replace(later, measured={"after": 0.039, "budget": {"PPO steps": 2048, COST_KEY: 25.28}})
    assert [d.field for d in differences([row], [steps])] == ["measured"]
    worded = replace(later, note="judged at 2,048" + COST_PHRASE.format(25.28) + ": reproduced")
    assert [d.field for d in differences([row], [worded])] == ["note"]


def test_a_claim_one_ledger_lacks_is_a_difference():
    assert differences(LEDGER, LEDGER[:2]) == [Difference("C22", "id", True, False)]


def test_the_command_refuses_without_a_first_build_and_a_non_empty_folder(tmp_path, capsys):
    assert rebuild.main(["--profile", "smoke", "--artifacts", str(tmp_path / "none")]) == 2
    assert "no first build's ledger" in capsys.readouterr().err
    first = tmp_path / "a" / "smoke" / "seed-0" / "claims" / "claims.json"
    write_ledger(first, LEDGER)
    (tmp_path / "into").mkdir()
    (tmp_path / "into" / "x").write_text("")
    assert rebuild.main(["--artifacts", str(tmp_path / "a"), "--into", str(tmp_path / "into")]) == 2
    assert "is not empty" in capsys.readouterr().err
    with pytest.raises(LfpidError):
        rebuild.rebuild("smoke", 0, tmp_path / "into")
