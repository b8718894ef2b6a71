from pathlib import Path

import pytest
import yaml

import lfpid.claims as claims
from lfpid.claims import RULES, judge, ledger, paper_claims, rounded
from lfpid.rules import VERDICTS
from lfpid.errors import LfpidError

SHARED = Path(__file__).resolve().parents[2] / "shared" / "claims.yaml"


@pytest.mark.skipif(not SHARED.exists(), reason="the shared claims file is not beside the repository")
def test_the_project_holds_every_claim_of_the_shared_file_as_printed():
    doc = yaml.safe_load(SHARED.read_text())
    shared = {cid: c for section in doc.values() if isinstance(section, dict) for cid, c in section.items()}
    assert paper_claims() == shared


def test_every_claim_has_a_rule_and_the_ledger_covers_every_id():
    assert set(RULES) == set(paper_claims())
    rows = ledger({})
    assert [r["id"] for r in rows] == list(paper_claims())
    assert {r["verdict"] for r in rows} <= set(VERDICTS)
    assert {"id", "what", "paper", "measured", "tolerance", "verdict", "measured_side", "arithmetic", "where"} <= set(rows[0])


def test_a_claim_without_a_rule_fails_the_ledger(monkeypatch):
    monkeypatch.setattr(claims, "RULES", {k: v for k, v in RULES.items() if k != "C07"})
    with pytest.raises(LfpidError, match="C07"):
        ledger({})


def test_ledger_rows_carry_the_tolerance_the_verdict_and_the_papers_arithmetic():
    rows = {r["id"]: r for r in ledger({"C21": ({"franka": 0.2}, "05"), "C27": ({"percent": 8.0, "budget": {
        "PPO steps": 1000}}, "06")}, chapter="09")}
    assert rows["C21"]["verdict"] == "not reproduced" and rows["C21"]["tolerance"] == "within +-25% of each value"
    assert rows["C21"]["where"] == {"paper": "Tables 2-3", "book": "05"} and rows["C01"]["where"]["book"] == "09"
    assert rows["C27"]["verdict"] == "inconsistent in the paper" and rows["C27"]["measured_side"] == "below the paper's budget"
    assert "8.31" in rows["C27"]["arithmetic"] and rows["C21"]["arithmetic"] is None
    assert judge("C21", {"franka": 7.51}, {"franka": 7.51 * 1.25}).verdict == "reproduced"


def test_rounded_rounds_nested_floats_only():
    assert rounded({"a": [1.23456, 2], "b": {"c": 0.5555}}, 2) == {"a": [1.23, 2], "b": {"c": 0.56}}


def test_paper_projection_scales_each_stage_by_its_size_and_the_cores():
    from lfpid.costs import paper_projection
    from lfpid.config import load_profile
    paper = load_profile("paper")
    lab = {"steps_per_s_per_worker": 10_000.0}
    ppo = {"runs": {"main/franka": {"fps": 2000.0}, "main/laikago": {"fps": 2000.0}, "ablation/x": {"fps": 1.0}}}
    rob = {"sweep": {"steps_per_second_per_core": 5000.0, "paper_projected_hours": 20.0, "cores": 2}}
    two = {r["stage"]: r["hours"] for r in paper_projection(lab, ppo, rob, paper, on_cores=2)}
    eight = {r["stage"]: r["hours"] for r in paper_projection(lab, ppo, rob, paper, on_cores=8)}
    b = paper.labelling.budget
    evals = b.population * (b.generations + 1) + b.polish_evals
    assert two["labelling"] == pytest.approx(303 * evals * b.steps / 10_000 / 2 / 3600)
    assert two["PPO"] == pytest.approx(18e6 / (2000 * 2) / 3600)          # 2 platforms + scratch + 15 ablations
    assert two["robustness sweep"] == 20.0
    assert all(eight[k] == pytest.approx(two[k] / 4) for k in two)


def test_the_packaged_claims_are_complete_on_their_own():
    """No file outside the repository: the claims shipped in the package are C01..C40 in order,
    each with a non-empty description, paper value and location, and nothing else."""
    packaged = Path(claims.__file__).resolve().parent / "paper_claims.yaml"
    assert claims.CLAIMS_FILE.resolve() == packaged
    doc = yaml.safe_load(packaged.read_text())
    ids = [cid for section in doc.values() for cid in section]
    assert ids == [f"C{k:02d}" for k in range(1, 41)]
    assert list(paper_claims()) == ids
    for cid, claim in paper_claims().items():
        assert set(claim) == {"what", "paper", "where"}, cid
        assert isinstance(claim["what"], str) and claim["what"].strip(), cid
        assert isinstance(claim["where"], str) and claim["where"].strip(), cid
        value = claim["paper"]
        assert value is not None and value != "" and value != {} and value != [], cid
        if isinstance(value, dict):
            assert all(v is not None for v in value.values()), cid


def test_the_released_setting_is_judged_beside_the_book_on_the_absolute_claims():
    from lfpid.claims import RELEASED_RULES, claims_table, values_table
    book = {"C21": ({"franka": 0.09, "laikago": 0.03}, "05")}
    plain = {r["id"]: r for r in ledger(book)}
    assert all(r["released"] is None for r in plain.values()) and "released setting" not in claims_table({}, list(
        plain.values()))
    franka = [row[0] for row in paper_claims()["C25"]["paper"]["franka"]]
    near = {"C21": {"franka": 7.0, "laikago": 5.5}, "C40": {"franka": 7.0},
            "C25": {"franka": {"mae": [1.1 * x for x in franka], "units": ["deg"] * 7 + ["m*180/pi"] * 2}}}
    rows = {r["id"]: r for r in ledger(book, released=near)}
    assert {cid for cid, r in rows.items() if r["released"]} == set(RELEASED_RULES) == {"C21", "C25", "C40"}
    for cid in RELEASED_RULES:
        assert rows[cid]["released"]["verdict"] == "reproduced", (cid, rows[cid]["released"]["note"])
        # the book setting's verdict is the one without the released column
        assert (rows[cid]["verdict"], rows[cid]["note"]) == (plain[cid]["verdict"], plain[cid]["note"])
    assert "9 of 9" in rows["C25"]["released"]["note"]          # the fingers are judged too, as the paper counts them
    far = {"C21": {"franka": 3.7, "laikago": 0.2}, "C40": {"franka": 3.7},
           "C25": {"franka": {"mae": [1.1 * x for x in franka[:8]] + [1.0], "units": ["deg"] * 7 + ["m*180/pi"] * 2}}}
    rows = {r["id"]: r for r in ledger(book, released=far)}
    assert {rows[cid]["released"]["verdict"] for cid in RELEASED_RULES} == {"not reproduced"}
    assert "franka/8" in rows["C25"]["released"]["note"]
    table = claims_table({}, list(rows.values()))
    assert table.loc["C21", "released setting"] == "not reproduced" and table.loc["C01", "released setting"] == ""
    assert values_table(list(rows.values())).loc["C40", "released setting"] == "{'franka': 3.7}"
    # a released value not measured is "not measurable here", never a silent pass
    unmeasured = {r["id"]: r for r in ledger(book, released={})}
    assert {unmeasured[cid]["released"]["verdict"] for cid in RELEASED_RULES} == {"not measurable here"}
