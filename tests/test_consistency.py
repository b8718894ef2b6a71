"""The paper against itself: each check finds the printed contradiction, and passes once the numbers agree."""
import copy

import pytest

from lfpid.book import consistency as c
from lfpid.book.claims import paper_claims


@pytest.fixture
def printed():
    return copy.deepcopy(paper_claims())


def _set(claims, cid, value):
    claims[cid]["paper"] = value
    return claims


def test_as_printed_every_known_contradiction_is_found(printed):
    found = {f.__name__: f(printed) for f in (c.variant_counts, c.frequency_spread, c.labelling_steps, c.augmented_nmae,
                                              c.parameter_count, c.laikago_table, c.weighted_improvement, c.ppo_minutes,
                                              c.robustness_table, c.representative_seed, c.de_cost, c.inertia_range,
                                              c.meta_minutes, c.labelling_time, c.laikago_joint_row, c.cv_gain_order,
                                              c.low_error_platforms)}
    assert not any(a.consistent for a in found.values()), [k for k, a in found.items() if a.consistent]
    assert "so of the 303 (300 virtual + 3 real) 0 are Laikago's" in found["variant_counts"].text
    assert "0.0866, and the printed pre-filter std 0.087 is the second's" in found["inertia_range"].text
    assert "2.5-5.0 h on one core" in found["labelling_time"].text and "39.5 min" in found["labelling_time"].text
    assert "J1: 1.38 -> 1.52 deg is -10.1 %, Table 4 prints -9.6 %" in found["laikago_joint_row"].text
    assert "Franka 0.46, Laikago 0.63" in found["cv_gain_order"].text
    assert "Table C.1: 3 min, Sec 4.3: 5 min, Table A.1: 8 min" in found["meta_minutes"].text
    hours = c.pipeline_hours(printed)                                 # RL counted once, as Table A.5 lists it
    assert hours.consistent and "2.8 h with RL once, 5.3 h with RL on each" in hours.text
    assert c.franka_table(printed).consistent                       # Table 2 is Table 4's Franka mean
    assert "(16.6 x 9 + 2.1 x 12) / 21 = 8.31 %" in found["weighted_improvement"].text
    assert "5.912 -> 5.912 deg (0.0 %)" in found["laikago_table"].text
    assert "44.86 -> 40.87 deg and 10.64 %" in found["robustness_table"].text
    assert "z = (10.0 - 4.81) / 1.64 = 3.16" in found["representative_seed"].text
    assert "256,000" in found["labelling_steps"].text


def test_each_check_passes_when_the_printed_numbers_agree(printed, monkeypatch):
    assert c.weighted_improvement(_set(printed, "C27", {"percent": 8.3})).consistent
    assert c.labelling_steps(_set(printed, "C13", {**printed["C13"]["paper"], "sim_steps": 256_000})).consistent
    lk = printed["C23"]["paper"]
    assert c.laikago_table(_set(printed, "C23", {**lk, "MAE": [5.91, 5.91, 0.0]})).consistent
    assert not c.laikago_table(_set(printed, "C23", {**lk, "MAE": [5.91, 5.93, 0.0]})).consistent
    assert c.augmented_nmae(_set(printed, "C15", {"augmented": 3.33, "base_only": 31.2, "also_reported": 3.33})).consistent
    assert c.parameter_count(_set(printed, "C18", {"count": 5, "also_reported": 5})).consistent
    t6 = dict(printed["C32"]["paper"])
    t6["average"] = [44.86, 40.87, 10.64]
    t6["none"] = [7.51, 6.26, 13.2]
    assert not c.robustness_table(_set(printed, "C32", t6)).consistent      # the mean row moves with "none"
    t6["average"] = [44.86, 40.87, (13.2 + 2.9 + 8.1 + 19.2 + 6.4) / 5]
    assert c.robustness_table(_set(printed, "C32", t6)).consistent
    assert c.representative_seed(_set(printed, "C33", {"percent": [10.0, 1.64]})).consistent
    assert c.ppo_minutes(_set(printed, "C28", {**printed["C28"]["paper"], "also_reported_hours": 1 / 6})).consistent
    assert c.variant_counts(_set(printed, "C04", {"franka": 100, "kuka": 100})).consistent    # 303 = 3 x 100 + 3
    monkeypatch.setattr(c, "TABLE_A5_MINUTES", {**c.TABLE_A5_MINUTES, "RL per robot": 300})
    assert not c.pipeline_hours(printed).consistent                    # 5.3 h with RL once: not about 3 h
    monkeypatch.setattr(c, "ALGORITHM1_INERTIA", c.TABLE_A3_INERTIA)
    assert c.inertia_range(printed).consistent
    monkeypatch.setattr(c, "META_MINUTES", {"Table C.1": 5, "Sec 4.3": 5, "Table A.1": 7})
    assert c.meta_minutes(printed).consistent
    monkeypatch.setattr(c, "TABLE_A3_LABEL", {"minutes_per_sample": 0.5, "cores": 23, "total_minutes": 6.6})
    assert c.labelling_time(printed).consistent
    monkeypatch.setattr(c, "TABLE4_LAIKAGO_PCT", {"J1": -10.1, "J8": -9.6})
    assert c.laikago_joint_row(printed).consistent
    lk = [list(r) for r in printed["C25"]["paper"]["laikago"]]
    printed["C25"]["paper"]["laikago"] = [[5.0, r[1]] for r in lk]       # uniform errors: CV 0, below Franka's
    assert c.cv_gain_order(printed).consistent and c.low_error_platforms(printed).consistent is False
    printed["C25"]["paper"]["laikago"] = [[4.0, r[1]] for r in lk]
    assert c.low_error_platforms(printed).consistent
    monkeypatch.setattr(c, "TABLE_C1_DE_PLATFORM", {**c.TABLE_C1_DE_PLATFORM, "minutes": (0.5, 1)})
    assert c.de_cost(printed).consistent
    assert c.frequency_spread(_set(printed, "C12", {"range": [0.91, 1.11]})).consistent
