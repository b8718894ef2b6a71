"""lfpid.schedule: the gain schedule as a map, on the platforms' own controllers."""
import numpy as np
import pytest

from lfpid.controller import BETA, Theta, manual_fuzzy_theta
from lfpid.schedule import gain_surface, membership_curves


def test_each_partition_peaks_at_one_on_its_centres_and_sums_to_a_cover():
    curves = membership_curves(points=401)
    assert curves.mu.shape == (3, 401, 3)
    assert curves.mu.max(axis=(1,)) == pytest.approx(np.ones((3, 3)), abs=1e-3)
    assert (curves.mu.sum(axis=2) > 0.1).all()                          # no input value falls outside every set


def test_the_textbook_table_raises_kp_at_large_error_and_stays_within_beta(robots):
    r = robots["franka"]
    s = gain_surface(r, manual_fuzzy_theta(r.n_dof), joint=1, points=21)
    assert s.relative.shape == (3, 21, 21) and s.e.shape == (21, 21)
    assert np.abs(s.relative).max() <= BETA + 1e-12
    centre, edge = s.relative[0, 10, 10], s.relative[0, 10, 0]         # de = 0: e = 0 against e = -2
    assert edge > centre                                               # large error: larger Kp
    flat = gain_surface(r, Theta.default(r.n_dof), joint=1, points=5)  # zero consequents: no schedule
    np.testing.assert_allclose(flat.relative, 0.0, atol=1e-12)
