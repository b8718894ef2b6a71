import numpy as np
import pytest

from lfpid.controller import Theta, manual_fuzzy_theta
from lfpid.errors import LfpidError
from lfpid.labelling import BOUNDS, default_z, theta_from_z
from lfpid.tuning import budget_evaluations, budgeted_search, project


def test_projection_recovers_a_point_of_the_subspace():
    rng = np.random.default_rng(3)
    lo, hi = np.array(BOUNDS).T
    for _ in range(5):
        z = rng.uniform(lo, hi)
        np.testing.assert_allclose(project(theta_from_z(z, 4)), z, atol=1e-12)
    np.testing.assert_allclose(project(Theta.default(3)), default_z(), atol=1e-12)


def test_the_budget_sets_the_final_checks_aside():
    assert budget_evaluations(10.0, 0.1, 4.0) == 60
    assert budget_evaluations(3.0, 0.1, 4.0) == 0


def test_a_search_is_deterministic_and_never_worse_than_the_default_pid(robots):
    r = robots["kuka"]
    zn = Theta.default(r.n_dof)                 # stands in for Z-N: its experiment is tested elsewhere
    runs = [budgeted_search(r, manual_fuzzy_theta(r.n_dof), evaluations=20, seed=5, zn=zn) for _ in range(2)]
    a, b = runs
    np.testing.assert_array_equal(a.theta.pack(), b.theta.pack())
    assert a.name == b.name and a.score == b.score and a.evaluations == b.evaluations
    assert a.score <= a.candidates["default PID"]
    with pytest.raises(LfpidError, match="not both"):
        budgeted_search(r, zn, seconds=1.0, evaluations=3, zn=zn)
    with pytest.raises(LfpidError, match="positive number of seconds"):
        budgeted_search(r, zn, seconds=0.0, zn=zn)
