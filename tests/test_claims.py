import math
from pathlib import Path

import pytest
import yaml

import lfpid.book.claims as claims
from lfpid.book.claimrules import RULES, judge
from lfpid.book.claims import paper_claims, rounded
from lfpid.book.ledger import ledger
from lfpid.book.rules import VERDICTS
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
    assert [r.id for r in rows] == list(paper_claims())
    assert {r.verdict for r in rows} <= set(VERDICTS)
    fields = {"id", "what", "paper", "measured", "tolerance", "verdict", "measured_side", "arithmetic", "where", "why"}
    assert fields <= set(rows[0].as_dict())
    assert read_ledger_back(rows) == rows                                   # claims.json gives the same records


def read_ledger_back(rows):
    import tempfile

    from lfpid.book.ledger import read_ledger, write_ledger
    with tempfile.TemporaryDirectory() as d:
        write_ledger(f"{d}/claims.json", rows)
        return read_ledger(f"{d}/claims.json")


def test_a_claim_without_a_rule_fails_the_ledger(monkeypatch):
    import lfpid.book.ledger as ledger_module
    monkeypatch.setattr(ledger_module, "RULES", {k: v for k, v in RULES.items() if k != "C07"})
    with pytest.raises(LfpidError, match="C07"):
        ledger({})


def test_ledger_rows_carry_the_tolerance_the_verdict_and_the_papers_arithmetic():
    rows = {r.id: r for r in ledger({"C21": ({"franka": 0.2}, "05"), "C27": ({"percent": 8.0, "budget": {
        "PPO steps": 1000}}, "06")}, chapter="09")}
    assert rows["C21"].verdict == "not reproduced" and rows["C21"].tolerance == "within +-25% of each value"
    assert rows["C21"].where == {"paper": "Tables 2-3", "book": "05"} and rows["C01"].where["book"] == "09"
    assert rows["C27"].verdict == "inconsistent in the paper" and rows["C27"].measured_side == "below the paper's budget"
    assert "8.31" in rows["C27"].arithmetic and rows["C21"].arithmetic is None
    assert judge("C21", {"franka": 7.51}, {"franka": 7.51 * 1.25}).verdict == "reproduced"


def test_rounded_rounds_nested_floats_only():
    assert rounded({"a": [1.23456, 2], "b": {"c": 0.5555}}, 2) == {"a": [1.23, 2], "b": {"c": 0.56}}


def _projection_inputs(speedups=(None, None, None)):
    lab = {"steps_per_s_per_worker": 10_000.0, "sim_steps_per_variant": 150.0, "evals_per_variant": 2.0,
           "budget": {"steps": 100}, "speedup": speedups[0]}
    ppo = {"runs": {"main/franka": {"fps": 2000.0}, "main/laikago": {"fps": 2000.0}, "ablation/x": {"fps": 1.0}},
           "speedup": speedups[1]}
    rob = {"sweep": {"steps_per_second_per_core": 5000.0, "paper_profile_steps": 3.6e8, "speedup": speedups[2]}}
    return lab, ppo, rob


def test_paper_projection_scales_each_stage_by_its_size_and_its_measured_speedup():
    from lfpid.book.costs import amdahl, paper_projection
    from lfpid.profile import load_profile
    paper = load_profile("paper")
    rows = {r["stage"]: r for r in paper_projection(*_projection_inputs((1.5, 2.0, 1.0)), paper, 2, (2, 8))}
    b = paper.labelling.budget
    evals = b.population * (b.generations + 1) + b.polish_evals
    # 303 variants; the measured 75 % of each evaluation's steps simulated
    assert rows["labelling"]["core hours"] == pytest.approx(303 * evals * b.steps * 0.75 / 10_000 / 3600)
    assert rows["labelling"]["hours on 2 cores"] == pytest.approx(rows["labelling"]["core hours"] / 1.5)
    assert rows["labelling"]["hours on 8 cores"] == pytest.approx(rows["labelling"]["core hours"] / amdahl(1.5, 2, 8))
    assert rows["PPO"]["core hours"] == pytest.approx(18e6 / 2000 / 3600)   # 2 platforms + scratch + 15 ablations
    assert rows["PPO"]["hours on 8 cores"] == pytest.approx(rows["PPO"]["core hours"] / 8)     # it scaled perfectly
    assert rows["robustness sweep"]["hours on 8 cores"] == pytest.approx(20.0)                  # it did not scale


def test_the_floor_scales_each_simulating_stage_by_its_share_of_the_floor_and_leaves_ppo_as_measured():
    from lfpid.book.costs import paper_projection
    from lfpid.profile import load_profile
    lab, ppo, rob = _projection_inputs((1.5, 2.0, 1.0))
    lab["labelling_ratio"], rob["sweep"]["pid_to_floor"], rob["sweep"]["sweep_to_floor"] = 0.9, 0.8, 0.4
    rows = {r["stage"]: r for r in paper_projection(lab, ppo, rob, load_profile("paper"), 2, (2, 8))}
    assert rows["labelling"]["share of the floor"] == pytest.approx(0.72)
    assert rows["labelling"]["hours on 2 cores at the floor"] == pytest.approx(0.72 * rows["labelling"]["hours on 2 cores"])
    assert rows["robustness sweep"]["hours on 2 cores at the floor"] == pytest.approx(0.4 * 20.0)
    assert math.isnan(rows["PPO"]["share of the floor"])
    assert rows["PPO"]["hours on 2 cores at the floor"] == rows["PPO"]["hours on 2 cores"]
    del rob["sweep"]["sweep_to_floor"]                                  # not measured: no floor, not a zero
    rows = {r["stage"]: r for r in paper_projection(lab, ppo, rob, load_profile("paper"), 2, (2, 8))}
    assert math.isnan(rows["robustness sweep"]["hours on 2 cores at the floor"])


def test_a_stage_without_a_measured_speedup_is_projected_with_every_core_busy_and_says_so():
    from lfpid.book.costs import paper_projection
    from lfpid.profile import load_profile
    rows = {r["stage"]: r for r in paper_projection(*_projection_inputs(), load_profile("paper"), 2, (2, 8))}
    for r in rows.values():
        assert math.isnan(r["speedup on 2 (measured)"])
        assert r["hours on 8 cores"] == pytest.approx(r["core hours"] / 8)


def test_amdahl_returns_the_measurement_at_its_cores_and_bounds_the_rest():
    from lfpid.book.costs import amdahl
    assert amdahl(1.6, 2, 2) == pytest.approx(1.6)
    assert amdahl(2.0, 2, 8) == pytest.approx(8.0) and amdahl(1.0, 2, 8) == pytest.approx(1.0)
    s = 2 / 1.6 - 1
    assert amdahl(1.6, 2, 8) == pytest.approx(1 / (s + (1 - s) / 8))
    assert amdahl(2.5, 2, 2) == pytest.approx(2.0)            # a measurement above the cores is capped


def test_measured_speedup_is_the_busy_cores_over_the_time_any_unit_ran():
    from lfpid.book.costs import measured_speedup
    # two workers busy from t=100 to t=110: four units of 5 s each
    units = [{"seconds": 5.0, "finished": f} for f in (105.0, 105.0, 110.0, 110.0)]
    assert measured_speedup(units, workers=2) == pytest.approx(2.0)
    # a resumed stage: two units ran in an execution that stopped at t=60, the rest 40 s later; the
    # gap in which nothing ran does not count, so the figure is the one measured unit by unit
    resumed = [{"seconds": 5.0, "finished": f} for f in (55.0, 55.0, 60.0, 60.0)] + units
    assert measured_speedup(resumed, workers=2) == pytest.approx(2.0)
    # a moment in which nothing ran inside one execution counts as idle neither
    idle = [{"seconds": 5.0, "finished": f} for f in (105.0, 105.0, 111.0, 111.0)]
    assert measured_speedup(idle, workers=2) == pytest.approx(2.0)
    overlapping = [{"seconds": 10.0, "finished": 110.0}, {"seconds": 5.0, "finished": 115.0},
                   {"seconds": 5.0, "finished": 115.0}]           # 20 core-seconds in 15 s of busy time
    assert measured_speedup(overlapping, workers=2) == pytest.approx(20 / 15)
    assert measured_speedup(units[:2], workers=2) is None            # too few to fill the cores once
    assert measured_speedup([*units, {"seconds": 1.0}], workers=2) == pytest.approx(2.0)   # an untimed record
    one = [{"seconds": 5.0, "finished": 100.0 + 5 * k} for k in range(1, 4)]   # one at a time
    assert measured_speedup(one, workers=2) == pytest.approx(1.0)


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


def _released(scale: float, finger: float | None = None, steps: int = 1_000_000) -> dict:
    """Released-setting values at `scale` times the paper's (C40: times 7.0 deg, inside [6.8, 8.2] at
    1.1; C26's counts as printed), at `steps` PPO steps; `finger` replaces Franka's last joint's values."""
    c = paper_claims()
    budget = {"budget": {"PPO steps": steps}}
    table = {r: [[scale * b, scale * a] for b, a in c["C25"]["paper"][r]] for r in ("franka", "laikago")}
    if finger is not None:
        table["franka"][-1] = [finger, finger]
    mae = {k: c[k]["paper"]["MAE"] for k in ("C22", "C23")}
    return {"C21": {r: scale * v for r, v in c["C21"]["paper"].items()}, "C40": {"franka": scale * 7.0},
            "C22": {"MAE": [scale * mae["C22"][0], scale * mae["C22"][1], mae["C22"][2]], **budget},
            "C23": {"MAE": [scale * mae["C23"][0], scale * mae["C23"][1], mae["C23"][2]], **budget},
            "C24": {k: (v if k == "improvement" else scale * v) for k, v in c["C24"]["paper"].items()} | budget,
            "C25": {**{r: {"mae": v, "units": ["deg"] * (7 if r == "franka" else 12) + ["m*180/pi"] * 2 * (r == "franka")}
                       for r, v in table.items()}, **budget},
            "C26": {**c["C26"]["paper"], **budget}, "C27": {"percent": c["C27"]["paper"]["percent"], **budget}}


def test_the_released_setting_is_judged_beside_the_book_on_the_absolute_claims():
    from lfpid.book.claimrules import RELEASED_RULES
    from lfpid.book.claims import claims_table, values_table
    book = {"C21": ({"franka": 0.09, "laikago": 0.03}, "05")}
    plain = {r.id: r for r in ledger(book)}
    assert all(r.released is None for r in plain.values()) and "released setting" not in claims_table({}, list(
        plain.values()))
    rows = {r.id: r for r in ledger(book, released=_released(1.1))}
    assert {cid for cid, r in rows.items() if r.released} == set(RELEASED_RULES)
    assert set(RELEASED_RULES) == {"C21", "C22", "C23", "C24", "C25", "C26", "C27", "C40"}
    for cid in RELEASED_RULES:
        side = rows[cid].released
        assert side.earned == ("uninformative" if cid == "C26" else "reproduced"), (cid, side.note)
        # the book setting's verdict is the one without the released column
        assert (rows[cid].verdict, rows[cid].note) == (plain[cid].verdict, plain[cid].note)
    assert rows["C23"].released.verdict == "inconsistent in the paper"       # the paper's own arithmetic
    assert "42 of 42" in rows["C25"].released.note    # every joint before and after, the fingers as the paper counts
    far = _released(1.3, finger=1.0)                        # just outside the +-25 % on every error
    rows = {r.id: r for r in ledger(book, released=far)}
    for cid in ("C21", "C22", "C24", "C25", "C40"):
        assert rows[cid].released.verdict == "not reproduced", cid
    assert "franka/0/0" in rows["C25"].released.note
    assert rows["C26"].released.earned == "uninformative"    # counts, not errors: unchanged by the scale, and at chance
    # below the paper's budget the RL part is not judged, the error before RL still is
    low = {r.id: r for r in ledger(book, released=_released(1.1, steps=2048))}
    assert low["C22"].released.verdict == "below the paper's budget"
    assert {r.id: r for r in ledger(book, released=_released(1.3, steps=2048))}["C22"].released.verdict == \
        "not reproduced"
    table = claims_table({}, list(rows.values()))
    assert table.loc["C21", "released setting"] == "not reproduced" and table.loc["C01", "released setting"] == ""
    assert values_table(list(rows.values())).loc["C40", "released setting"] == f"{{'franka': {round(1.3 * 7.0, 3)}}}"
    # a released value not measured is "not measurable here", never a silent pass
    unmeasured = {r.id: r for r in ledger(book, released={})}
    assert {unmeasured[cid].released.verdict for cid in RELEASED_RULES} <= {"not measurable here",
                                                                                 "inconsistent in the paper"}


def test_why_differs_explains_every_claim_not_reproduced_from_the_released_findings():
    from lfpid.book.ledger import HEADROOM, SCALE, UNMEASURED, LedgerRow, finding_texts, why_differs
    from lfpid.book.rules import BEFORE_RL, RL_GAIN
    rows = ledger({"C21": ({"franka": 0.09, "laikago": 0.03}, "05"), "C03": ({"percent": 23.4}, "04")},
                  released=_released(1.3))
    why = why_differs(rows)
    failing = {r.id for r in rows if "not reproduced" in (r.verdict, r.measured_side)}
    assert set(why) == failing and "C21" in failing and "C03" not in failing     # C03 measured as printed
    assert why == {"C21": SCALE}
    fails = [LedgerRow(None, "", v, m, "", f, id=c) for c, v, m, f in (
        ("C22", "not reproduced", None, BEFORE_RL), ("C16", "not reproduced", None, None),
        ("C23", "inconsistent in the paper", "not reproduced", RL_GAIN),
        ("C19", "reproduced", None, None), ("C27", "inconsistent in the paper", "below the paper's budget", RL_GAIN))]
    assert why_differs(fails) == {"C22": SCALE, "C16": UNMEASURED, "C23": HEADROOM}

    findings = {"largest_step": {"franka": {"step": "reference outside the limits", "ratio": 9.5},
                                 "laikago": {"step": "position actuation", "ratio": 5.8}},
                "rl_comparison": [{"platform": p, "setting": s, "adapted": a, "before (deg)": b, "improvement (%)": i}
                                  for p, s, a, b, i in (("franka", "paper", "scales", 7.51, 16.6),
                                                        ("franka", "book", "scales", 0.085, 4.3),
                                                        ("franka", "released", "gains", 4.57, -0.09),
                                                        ("franka", "released", "scales", 4.6, 0.5),
                                                        ("laikago", "paper", "scales", 5.91, 2.1),
                                                        ("laikago", "book", "scales", 0.025, -0.2),
                                                        ("laikago", "released", "gains", 0.35, 0.4))]}
    texts = finding_texts(findings)
    assert texts[SCALE] == ("MAE before RL (franka / laikago) 0.085 / 0.025 deg in the book setting, 4.57 / 0.35 deg in "
                            "the released one, paper 7.51 / 5.91 deg; the factor of the regime moving it most: franka: "
                            '"reference outside the limits" x9.5; laikago: "position actuation" x5.8')
    assert texts[HEADROOM] == ("RL improvement (franka / laikago) 4.3 / -0.2 % in the book setting, -0.09 / 0.4 % in the "
                               "released one, paper 16.6 / 2.1 %")              # the released code's RL: the gains


def test_an_explanation_follows_the_part_that_failed_and_no_other():
    """C22 failing before RL is the error scale's, never the RL headroom's; failing only on its RL
    gain it is the headroom's; a claim whose failing part no finding explains gets none."""
    from lfpid.book.ledger import EXPLAINS, HEADROOM, SCALE, UNMEASURED, why_differs
    from lfpid.book.rules import BEFORE_RL, RL_GAIN
    mae = paper_claims()["C22"]["paper"]["MAE"]
    before_fails = ledger({"C22": ({"MAE": [0.1, 0.09, 10.0], "budget": {"PPO steps": 1000}}, "06")})
    assert why_differs(before_fails)["C22"] == SCALE and {r.id: r for r in before_fails}["C22"].failed == BEFORE_RL
    gain_fails = ledger({"C22": ({"MAE": [mae[0], mae[0], 0.0], "budget": {"PPO steps": 1_000_000}}, "06")})
    assert {r.id: r for r in gain_fails}["C22"].failed == RL_GAIN and why_differs(gain_fails)["C22"] == HEADROOM
    rows = ledger({"C16": ({"franka": [9.0, 9.0]}, "05")})
    assert why_differs(rows)["C16"] == UNMEASURED
    for r in [*before_fails, *gain_fails, *rows]:                   # every explanation names the part it explains
        if r.id in why_differs([r]) and why_differs([r])[r.id] != UNMEASURED:
            assert EXPLAINS[r.failed] == why_differs([r])[r.id]


def test_throughput_goals_are_met_at_the_goal_and_not_just_below_it():
    from lfpid.bench import GOALS
    from lfpid.book.costs import throughput_goals
    lab, ppo, rob = _projection_inputs()
    lab["labelling_ratio"] = GOALS["labelling_ratio"]
    rob["sweep"]["sweep_ratio"] = GOALS["sweep_ratio"] - 1e-9
    rows = {r["stage"]: r for r in throughput_goals(lab, ppo, rob)}
    assert rows["labelling"]["met"] and not rows["robustness sweep"]["met"]
    assert rows["PPO"]["measured"] == 2000.0 and rows["PPO"]["met"]
    del lab["labelling_ratio"]
    assert not {r["stage"]: r for r in throughput_goals(lab, ppo, rob)}["labelling"]["met"]      # not measured


def test_the_wall_goals_are_upper_bounds_met_at_the_goal_and_not_just_above_it():
    from lfpid.book.costs import WALL_GOALS, throughput_goals
    lab, ppo, rob = _projection_inputs()
    assert len(throughput_goals(lab, ppo, rob)) == 3                    # not given: no row
    minutes, hours = WALL_GOALS["default_build_minutes"], WALL_GOALS["paper_hours_2_cores"]
    rows = {r["stage"]: r for r in throughput_goals(lab, ppo, rob, build_minutes=minutes, paper_hours=hours + 1e-9)}
    assert rows["the default book"]["met"] and not rows["the paper profile"]["met"]
    rows = {r["stage"]: r for r in throughput_goals(lab, ppo, rob, build_minutes=minutes + 1e-9, paper_hours=hours)}
    assert not rows["the default book"]["met"] and rows["the paper profile"]["met"]


def test_the_counts_show_the_measured_side_of_every_claim_the_paper_contradicts():
    from lfpid.book.ledger import LedgerRow, count_table, measured_side_counts, verdict_counts
    rows = [LedgerRow(None, "", v, m, "", id=f"C{k:02d}") for k, (v, m) in enumerate(
        (("reproduced", None), ("inconsistent in the paper", "reproduced"), ("inconsistent in the paper", "not reproduced"),
         ("inconsistent in the paper", "not reproduced"), ("not reproduced", None)))]
    assert verdict_counts(rows)["inconsistent in the paper"] == 3 and verdict_counts(rows)["reproduced"] == 1
    side = measured_side_counts(rows)
    assert side["reproduced"] == 1 and side["not reproduced"] == 2 and sum(side.values()) == 3
    table = count_table(rows)
    assert table.loc["not reproduced", "claims"] == 1
    assert table.loc["not reproduced", "measured side of the inconsistent ones"] == 2
    assert table.loc["reproduced", "for example"].startswith("C00") and table.loc["uninformative", "for example"] == ""
    assert table.loc["uninformative", "meaning"].startswith("the rule passes a measurement drawn at chance")


def test_the_error_claims_compare_the_papers_quantity_and_say_which():
    """C21, C22 and C40: every joint as printed, the random split's Meta-LF-PID; the note says so,
    and the book's revolute-only figure rides beside without being judged."""
    from lfpid.book.claimrules import judge
    c21 = {"franka": 7.51, "laikago": 5.91, "book_figures": {"random split, revolute joints": {"franka": 0.1}}}
    v = judge("C21", paper_claims()["C21"]["paper"], c21)
    assert v.verdict == "reproduced" and "every joint as printed" in v.note and "random split" in v.note
    assert "2 of 2 values" in v.note                                      # the book's figure is not judged
    c22 = {"MAE": [7.51, 6.26, 16.6], "book_figures": {"revolute joints": {"MAE": [0.1, 0.1, 0.0]}},
           "budget": {"PPO steps": 1_000_000}}
    assert judge("C22", paper_claims()["C22"]["paper"], c22).verdict == "reproduced"
