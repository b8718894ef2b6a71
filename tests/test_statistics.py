import numpy as np
import pytest

from lfpid.statistics import controllability_filter, error_distribution, ks_tests, pca_retention


def _rec(base, err, mass=1.0):
    return {"base": base, "rmse": err, "rmse_unit": "deg", "factors": {"mass": mass, "inertia": mass, "friction": 0.1}}


def test_filter_threshold_and_minimum_rule():
    recs = [_rec("a", e) for e in (5, 40, 50, 60)] + [_rec("b", e) for e in (1, 2)]
    out = controllability_filter(recs, 30.0, min_per_robot=2)
    a = [r for r in out if r["base"] == "a"]
    assert [r["kept"] for r in a] == [True, True, False, False]
    assert [r["kept_by_minimum"] for r in a] == [False, True, False, False]   # the best rejected one
    assert all(r["kept"] and not r["kept_by_minimum"] for r in out if r["base"] == "b")


def test_a_label_in_millimetres_is_refused_by_the_degree_threshold_naming_its_variant():
    import pytest

    from lfpid.errors import LfpidError
    recs = [_rec("a", 5.0), {**_rec("slider", 5.0), "id": "slider-v000", "rmse_unit": "mm"}]
    with pytest.raises(LfpidError, match="slider-v000: its label error is in mm"):
        controllability_filter(recs, 30.0, min_per_robot=1)
    assert controllability_filter(recs[:1], 30.0, min_per_robot=1)[0]["kept"]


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


def test_iqm_is_the_mean_of_the_middle_half():
    from lfpid.statistics import iqm
    assert iqm(np.arange(1.0, 9.0)) == 4.5                       # mean of 3, 4, 5, 6
    assert iqm([1.0, 2.0, 3.0, 4.0, 100.0, -50.0, 5.0, 6.0]) == 3.5  # the outlying seeds do not count
    assert iqm([1.0, np.nan, 2.0, 3.0, 4.0]) == 2.5 and np.isnan(iqm([np.nan]))


def test_the_stratified_bootstrap_keeps_every_stratum_whole():
    from lfpid.statistics import iqm, iqm_ci
    v = np.r_[np.zeros(10), np.full(10, 100.0)]
    strata = np.r_[np.zeros(10), np.ones(10)]
    # every resample holds ten 0s and ten 100s, so its IQM is 50: an interval of one point
    assert iqm_ci(v, np.random.default_rng(0), strata) == (50.0, 50.0)
    lo, hi = iqm_ci(v, np.random.default_rng(0))                 # one stratum: the mix varies
    assert lo < 50.0 < hi
    x = np.random.default_rng(1).normal(size=40)
    groups = np.repeat(np.arange(4), 10)
    lo, hi = iqm_ci(x, np.random.default_rng(2), groups)
    assert lo < iqm(x) < hi and iqm_ci(x, np.random.default_rng(2), groups) == (lo, hi)
    assert np.isnan(iqm_ci([1.0, np.nan], np.random.default_rng(0))[0])


def _effect(before, after, seed=0):
    from lfpid.statistics import paired_effect
    return paired_effect(before, after, np.random.default_rng(seed))


def test_a_clear_paired_effect_excludes_zero():
    rng = np.random.default_rng(3)
    before = rng.uniform(1.0, 2.0, 20)
    out = _effect(before, before * rng.uniform(0.75, 0.85, 20))
    assert set(out) == {"pairs", "diverged_before", "diverged_after", "improvement_pct", "ci", "p_value"}
    assert out["pairs"] == 20 and out["diverged_before"] == out["diverged_after"] == 0
    lo, hi = out["ci"]
    assert 15.0 < lo < out["improvement_pct"] < hi < 25.0 and out["p_value"] < 1e-4


def test_noise_gives_an_interval_across_zero():
    before = np.random.default_rng(4).uniform(1.0, 2.0, 20)
    d = np.random.default_rng(5).uniform(0.0, 0.2, 10)
    out = _effect(before, before * (1 + np.r_[d, -d]))             # as many seeds helped as hurt, as much
    assert out["improvement_pct"] == pytest.approx(0.0, abs=1e-9)
    assert out["ci"][0] < 0.0 < out["ci"][1] and out["p_value"] > 0.5


def test_a_failed_side_is_counted_not_paired():
    before = np.array([np.nan, 1.0, 1.0, 2.0, 4.0])
    after = np.array([1.0, np.nan, np.nan, 1.0, 3.0])
    out = _effect(before, after)
    assert out["pairs"] == 2 and out["diverged_before"] == 1 and out["diverged_after"] == 2
    assert out["improvement_pct"] == pytest.approx((50.0 + 25.0) / 2)
    one = _effect([1.0, np.nan], [0.5, 1.0])
    assert one["pairs"] == 1 and np.isnan(one["ci"]).all() and np.isnan(one["p_value"])


def test_the_ceiling_rule_gives_an_interval_of_spearmans_rho():
    from lfpid.statistics import ceiling_rule
    cv = np.linspace(0.1, 0.6, 10)
    assert ceiling_rule(cv, 3 * cv, np.random.default_rng(0))["spearman_ci"] == [1.0, 1.0]   # every resample ranks alike
    assert ceiling_rule(cv, -cv, np.random.default_rng(0))["spearman_ci"] == [-1.0, -1.0]
    noisy = cv + np.random.default_rng(1).normal(0, 0.1, 10)
    rule = ceiling_rule(cv, noisy, np.random.default_rng(0))
    lo, hi = rule["spearman_ci"]
    assert -1.0 <= lo < rule["spearman_rho"] < hi <= 1.0
    assert np.isnan(ceiling_rule(cv, noisy)["spearman_ci"]).all()                   # no generator, no interval
    assert np.isnan(ceiling_rule(cv[:3], noisy[:3], np.random.default_rng(0))["spearman_ci"]).all()


def test_median_seed_is_the_median_not_the_best():
    from lfpid.statistics import median_seed
    assert median_seed({0: 5.0, 1: 1.0, 2: 3.0, 3: 9.0, 4: 4.0}) == 4
    assert median_seed({7: 2.0, 8: 1.0, 9: float("nan")}) == 8
