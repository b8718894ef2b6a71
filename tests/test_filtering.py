import numpy as np
import pytest

from lfpid.filtering import factor_table, feature_pca, filter_table
from lfpid.robots import FEATURE_NAMES
from lfpid.statistics import controllability_filter, ks_tests


def _rec(base, err, mass, feature=0.0):
    return {"id": f"{base}-{err}", "base": base, "rmse": err, "rmse_unit": "deg",
            "factors": {"mass": mass, "inertia": 2 * mass, "friction": 0.1},
            "features": {name: feature + k for k, name in enumerate(FEATURE_NAMES)}}


@pytest.fixture
def filtered():
    recs = [_rec("kuka", 1.0, 1.0, 0.0), _rec("kuka", 50.0, 2.0, 1.0), _rec("kuka", 60.0, 3.0, 5.0),
            _rec("franka", 2.0, 1.0, 2.0), _rec("franka", 3.0, 1.5, 3.0)]
    return controllability_filter(recs, 30.0, min_per_robot=2)       # kuka's 50 deg comes back by the minimum rule


def test_the_filter_table_counts_each_robot_and_sums_them(filtered):
    table = filter_table(filtered)
    assert list(table.index) == ["kuka", "franka", "total"]
    assert table.loc["kuka"].to_dict() == {"generated": 3, "below threshold": 1, "kept by the minimum rule": 1, "kept": 2}
    assert table.loc["total"].to_dict() == {"generated": 5, "below threshold": 3, "kept by the minimum rule": 1, "kept": 4}


def test_the_factor_table_sets_the_moments_before_and_after_beside_the_ks_test(filtered):
    kept = [r for r in filtered if r["kept"]]
    table = factor_table(filtered, kept, ks_tests(filtered, kept))
    assert list(table.index) == ["mass", "inertia", "friction"]
    assert table.loc["mass", "pre mean"] == pytest.approx(1.7) and table.loc["mass", "post mean"] == pytest.approx(1.375)
    assert table.loc["inertia", "post std"] == pytest.approx(2 * np.std([1.0, 2.0, 1.0, 1.5], ddof=1))
    assert table.loc["friction", "KS D"] == 0.0 and table.loc["friction", "KS p"] == 1.0    # one value everywhere


def test_the_pca_projects_every_generated_robot_and_marks_the_rejected(filtered):
    kept = [r for r in filtered if r["kept"]]
    pca = feature_pca(filtered, kept, k=2)
    assert pca.projection.shape == (5, 2) and pca.bases == ["kuka", "kuka", "kuka", "franka", "franka"]
    assert pca.kept.tolist() == [True, True, False, True, True]
    # the features move together: one component holds all the variance, and the kept robots less of it
    assert pca.fit["explained_pre"] == pytest.approx(1.0) and 0 < pca.fit["retention"] < 1
    assert pca.projection.mean(axis=0) == pytest.approx([0.0, 0.0], abs=1e-12)      # standardised on the pre-filter set
