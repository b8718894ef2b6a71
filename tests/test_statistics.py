import numpy as np
import pytest

from lfpid.statistics import controllability_filter, error_distribution, ks_tests, pca_retention


def _rec(base, err, mass=1.0):
    return {"base": base, "rmse_deg": err, "factors": {"mass": mass, "inertia": mass, "friction": 0.1}}


def test_filter_threshold_and_minimum_rule():
    recs = [_rec("a", e) for e in (5, 40, 50, 60)] + [_rec("b", e) for e in (1, 2)]
    out = controllability_filter(recs, 30.0, min_per_robot=2)
    a = [r for r in out if r["base"] == "a"]
    assert [r["kept"] for r in a] == [True, True, False, False]
    assert [r["kept_by_minimum"] for r in a] == [False, True, False, False]   # the best rejected one
    assert all(r["kept"] and not r["kept_by_minimum"] for r in out if r["base"] == "b")


def test_ks_identical_samples():
    recs = [_rec("a", 1, m) for m in np.linspace(0.9, 1.1, 20)]
    ks = ks_tests(recs, recs)
    assert ks["mass"]["D"] == 0.0 and ks["mass"]["p"] == pytest.approx(1.0)


def test_pca_retention_is_one_for_the_same_set_and_drops_for_a_corner():
    x = np.random.default_rng(0).normal(size=(200, 10))
    x[:, 0] = 3.0                                         # a constant feature
    assert pca_retention(x, x)["retention"] == pytest.approx(1.0)
    corner = x[(x[:, 1] > 0) & (x[:, 2] > 0)]
    assert pca_retention(x, corner)["retention"] < 0.95


def test_error_distribution():
    d = error_distribution([1.0, 2.0, 3.0])
    assert d == {"mean": 2.0, "std": 1.0, "min": 1.0, "max": 3.0}


def test_bootstrap_interval_brackets_the_mean_and_is_seeded():
    from lfpid.statistics import bootstrap_ci
    v = np.random.default_rng(0).normal(5.0, 1.0, 40)
    lo, hi = bootstrap_ci(v, np.random.default_rng(1))
    assert lo < v.mean() < hi and hi - lo < 1.0
    assert bootstrap_ci(v, np.random.default_rng(1)) == (lo, hi)
    assert np.isnan(bootstrap_ci([1.0], np.random.default_rng(1))[0])


def test_paired_comparison_counts_the_seeds_where_after_is_lower():
    from lfpid.statistics import paired_comparison
    before = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    after = before * np.array([0.9, 0.9, 0.9, 0.9, 1.1, np.nan])
    out = paired_comparison(before, after)
    assert out["seeds"] == 5 and out["share_helps"] == 0.8
    assert out["improvement_pct"] == pytest.approx((4 * 10 - 10) / 5)


def test_median_seed_is_the_median_not_the_best():
    from lfpid.statistics import median_seed
    assert median_seed({0: 5.0, 1: 1.0, 2: 3.0, 3: 9.0, 4: 4.0}) == 4
    assert median_seed({7: 2.0, 8: 1.0, 9: float("nan")}) == 8
