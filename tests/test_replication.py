"""lfpid.book.replication: every seed's ledger side by side."""
import math

import numpy as np
import pytest

from lfpid.artifacts import write_json
from lfpid.book import replication
from lfpid.book.ledger import LedgerRow, write_ledger
from lfpid.errors import LfpidError


def _row(cid, verdict, measured, side=None, what="a claim"):
    return LedgerRow(measured, "", verdict, side, "", id=cid, what=what, paper=1.0,
                     where={"paper": "", "book": "10_claims"})


def _ledgers():
    return {
        0: [_row("C01", "reproduced", {"franka": 0.2, "laikago": 0.01}),
            _row("C02", "inconsistent in the paper", [1.0, 2.0], side="not reproduced"),
            _row("C21", "not reproduced", {"franka": 0.22, "laikago": 0.014}),
            _row("C35", "reproduced", {"franka": {"none": {"improvement_pct": 3.0, "pairs": 20}}})],
        1: [_row("C01", "reproduced", {"franka": 0.3, "laikago": math.nan}),
            _row("C02", "inconsistent in the paper", [1.5, 2.0], side="reproduced"),
            _row("C21", "not reproduced", {"franka": 0.25, "laikago": 0.02}),
            _row("C35", "not reproduced", {"franka": {"none": {"improvement_pct": -1.0, "pairs": 20}}})],
    }


def test_ledgers_are_found_by_seed_in_order(tmp_path):
    for s in (2, 0, 10):
        write_ledger(tmp_path / "smoke" / f"seed-{s}" / "claims" / "claims.json", [_row("C01", "reproduced", s)])
    (tmp_path / "smoke" / "seed-3").mkdir()                      # built, but no ledger yet
    write_json(tmp_path / "smoke" / "seed-x" / "claims" / "claims.json", [])
    found = replication.ledgers(tmp_path, "smoke")
    assert list(found) == [0, 2, 10] and found[10][0].measured == 10
    with pytest.raises(LfpidError, match="no claims ledger of profile 'default'"):
        replication.ledgers(tmp_path, "default")
    assert replication.ledger_bytes(tmp_path, "default") == b""      # a key even before any ledger
    write_json(tmp_path / "smoke" / "seed-2" / "build.json", {"commit": "abc", "dirty": False})
    assert replication.builds(tmp_path, "smoke") == {0: {"commit": None, "dirty": None},
                                                     2: {"commit": "abc", "dirty": False},
                                                     10: {"commit": None, "dirty": None}}
    before = replication.ledger_bytes(tmp_path, "smoke")
    write_ledger(tmp_path / "smoke" / "seed-2" / "claims" / "claims.json", [_row("C01", "not reproduced", 2)])
    assert replication.ledger_bytes(tmp_path, "smoke") != before     # any seed's change changes the key


def test_a_verdict_is_stable_only_if_verdict_and_measured_side_agree_on_every_seed():
    v = replication.verdict_table(_ledgers())
    assert v.stable.to_dict() == {"C01": True, "C02": False, "C21": True, "C35": False}
    # the verdict alone of C02 is the same (the paper's arithmetic set it); its measurement is not
    assert v.loc["C02", "seed 0"] == v.loc["C02", "seed 1"] == "inconsistent in the paper"
    assert (v.loc["C02", "seed 0 measured"], v.loc["C02", "seed 1 measured"]) == ("not reproduced", "reproduced")
    shown = replication.verdict_display(v)
    assert list(shown.columns) == ["what", "seed 0", "seed 1", "stable"]
    assert shown.loc["C02", "seed 1"] == "inconsistent in the paper; measured: reproduced"
    assert shown.loc["C01", "seed 0"] == v.loc["C01", "seed 0"]                   # no measured side: the verdict alone
    counts = replication.stability_counts(v, 0)
    assert counts.loc["total"].tolist() == [4, 2]
    assert counts.loc["reproduced"].tolist() == [2, 1]


def test_a_claim_missing_on_a_seed_is_not_stable():
    led = _ledgers()
    led[1] = [r for r in led[1] if r.id != "C21"]
    v = replication.verdict_table(led)
    assert not v.loc["C21", "stable"] and v.loc["C21", "seed 1"] == "not built"


def test_figures_flatten_numbers_and_keep_non_finite_as_nan():
    f = replication.figures({"a": 1, "b": [2.0, None], "c": {"d": True, "e": "x", "f": math.inf}})
    assert set(f) == {"a", "b[0]", "b[1]", "c.f"}
    assert f["a"] == 1.0 and math.isnan(f["b[1]"]) and f["c.f"] == math.inf
    assert replication.figures(3) == {"value": 3.0}


def test_spread_counts_a_non_finite_seed_and_gives_no_interval_below_the_minimum():
    s = replication.spread_table(_ledgers(), np.random.default_rng(0))
    row = s.loc[("C01", "laikago")]
    assert row.seeds == 1 and row["not finite"] == 1 and row["median"] == 0.01
    franka = s.loc[("C01", "franka")]
    assert (franka["min"], franka["max"], franka["median"]) == (0.2, 0.3, pytest.approx(0.25))
    assert math.isnan(franka["95% CI low"])                      # 2 seeds: no interval


def test_the_bootstrap_interval_of_the_median_needs_its_seeds():
    led = {s: [_row("C01", "reproduced", {"x": float(s)})] for s in range(replication.CI_MIN_SEEDS)}
    row = replication.spread_table(led, np.random.default_rng(0)).loc[("C01", "x")]
    assert 0.0 <= row["95% CI low"] <= row["median"] == 2.0 <= row["95% CI high"] <= 4.0
    fewer = dict(list(led.items())[:-1])
    assert math.isnan(replication.spread_table(fewer, np.random.default_rng(0)).loc[("C01", "x")]["95% CI low"])


def test_headline_points_one_per_seed_and_the_figure_draws_them():
    pts = replication.headline(_ledgers())
    assert len(pts) == 2 * (2 + 1)
    rl = pts[pts.effect == "RL improvement (%)"]
    assert rl.set_index("seed").value.to_dict() == {0: 3.0, 1: -1.0}
    fig = replication.headline_figure(pts)
    drawn = [ln for ax in fig.axes for ln in ax.lines if ln.get_label().startswith("seed")]
    assert len(drawn) == 4                                       # 2 seeds x 2 panels (one platform)


def test_the_coverage_text_says_when_seeds_are_few_or_builds_differ():
    same = {s: {"commit": "abc", "dirty": False} for s in range(3)}
    assert "3 pipeline seeds were built" in replication.coverage_text(same)
    assert "same clean commit" in replication.coverage_text(same)
    one = replication.coverage_text({0: {"commit": "abc", "dirty": False}})
    assert one.startswith("Only 1 pipeline seed was built, fewer than 3")
    mixed = {0: {"commit": "abc", "dirty": False}, 1: {"commit": "def", "dirty": False}}
    assert "did not all run at one clean commit" in replication.coverage_text(mixed)
    dirty = {0: {"commit": "abc", "dirty": True}}
    assert "did not all run at one clean commit" in replication.coverage_text(dirty)


def test_only_figures_that_move_or_fail_are_listed_and_shown_in_one_line_each():
    s = replication.spread_table(_ledgers(), np.random.default_rng(0))
    m = replication.moving(s)
    assert ("C02", "[1]") in s.index and ("C02", "[1]") not in m.index           # 2.0 on both seeds
    assert ("C01", "laikago") in m.index                                      # not finite on seed 1
    assert ("C02", "[0]") in m.index and m.loc[("C02", "[0]"), "relative range"] == pytest.approx(0.5 / 1.25)
    table = replication.shown(m)
    assert table.loc[("C02", "[0]"), "range"] == "1 to 1.5"
    assert table.loc[("C02", "[0]"), "95% CI of the median"] == "-"


def test_the_pages_findings_count_what_the_tables_hold():
    led = _ledgers()
    v, s, pts = replication.verdict_table(led), replication.spread_table(led, np.random.default_rng(0)), \
        replication.headline(led)
    stamps = {0: {"commit": "abc", "dirty": False}, 1: {"commit": "abc", "dirty": False}}
    f = replication.across_seeds(stamps, v, s, pts)
    assert (f.n_seeds, f.seeds, f.n_claims, f.n_stable, f.n_unstable, f.unstable) == (2, "0, 1", 4, 2, 2, "C02, C35")
    assert f.n_figures == len(s) and f.n_moving == len(replication.moving(s)) and f.n_missing == 0
    assert f.coverage == replication.coverage_text(stamps) and f.ci_min == replication.CI_MIN_SEEDS
    same = {0: led[0], 1: led[0]}
    assert replication.across_seeds(stamps, replication.verdict_table(same), s, pts).unstable == "none"
