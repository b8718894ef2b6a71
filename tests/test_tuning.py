import math

import numpy as np
import pytest
from conftest import one_joint_urdf

from lfpid.controller import S_MAX, S_MIN, Theta, manual_fuzzy_theta
from lfpid.errors import LfpidError
from lfpid.labelling import BOUNDS, default_z, theta_from_z
from lfpid.robots import load_robot
from lfpid.budgeted import GUARANTEES, budget_evaluations, budgeted_search
from lfpid.tuning import STARTS, Curve, evaluations_to_reach, project, search_curve, search_scores

#: The curves' budget: one DE generation after the initial population, then Nelder-Mead.
CURVE_EVALUATIONS = 24


def test_projection_reads_the_scales_the_controller_runs():
    # a 7-DOF arm's prediction had a scale <= 0 (log10 of it crashed `lfpid tune --budget`): the
    # projection reads the clipped scale, as the controller does, and a scale of 0 projects as S_MIN
    theta = Theta.default(7)
    theta.s[:, 1] = [0.0, -0.3, -1.0, 0.0, -2.0, 0.5, -0.1]
    z = project(theta)
    assert np.all(np.isfinite(z))
    assert z[4] == pytest.approx(math.log10(S_MIN))
    clipped = Theta(theta.k_raw, np.clip(theta.s, S_MIN, S_MAX), theta.c)
    np.testing.assert_array_equal(z, project(clipped))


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



@pytest.fixture(scope="module")
def spinner(tmp_path_factory):
    """A one-joint robot: a search of `CURVE_EVALUATIONS` evaluations on it takes about a second."""
    path = tmp_path_factory.mktemp("spinner") / "one_joint.urdf"
    path.write_text(one_joint_urdf(j=0.05))
    return load_robot(str(path))


@pytest.fixture(scope="module")
def curves(spinner):
    pred = manual_fuzzy_theta(spinner.n_dof)
    return {s: search_curve(spinner, s, pred, CURVE_EVALUATIONS, range(1, CURVE_EVALUATIONS + 1), seed=1)
            for s in STARTS}


def test_the_budget_runs_from_the_callers_start_on_a_12_joint_robot(robots):
    """`lfpid tune --budget` counts from the command's start: the robot's loading and the feasible
    task's scaling (`api.tune`, `started`) are spent from it. A budget spent before the search
    leaves it no evaluation: the candidates alone are scored, and the zero-shot prediction and the
    default PID, the guarantees,
    are the ones checked, and the better of them handed out."""
    import time
    from lfpid.api import tune
    laikago = robots["laikago"]
    tuned = tune(laikago, budget=4.0, task="feasible", started=time.perf_counter() - 4.0)
    found = tuned.search
    assert found.evaluations == 3 and found.name in GUARANTEES and found.seconds >= 4.0
    # no worse, on the check's own references, than the default PID, which passes it unchanged here
    assert found.score <= found.candidates["default PID"]
    fresh = tune(laikago, evaluations=24, task="feasible")       # with evaluations to spend, it searches
    assert fresh.search.evaluations > 3


def test_a_search_curve_reads_the_best_so_far_at_every_checkpoint(spinner, curves):
    pred = manual_fuzzy_theta(spinner.n_dof)
    for start, c in curves.items():
        assert c.start == start and c.spent == CURVE_EVALUATIONS                 # every evaluation is the search's
        assert c.evaluations == tuple(range(1, CURVE_EVALUATIONS + 1))
        assert len(c.scores) == len(c.thetas) == len(c.seconds) == CURVE_EVALUATIONS
        assert np.all(np.diff(c.scores) <= 0) and np.all(np.diff(c.seconds) >= 0) and c.seconds[0] > 0
        assert c.scores[-1] < c.scores[0]
        assert all(th.n == spinner.n_dof for th in c.thetas)
        # the recorded theta is the one that scored the recorded score
        assert search_scores(spinner, [c.thetas[-1]]) == [c.scores[-1]]
    assert len({c.scores[0] for c in curves.values()}) == len(STARTS)          # the starts start apart
    # the warm start's first evaluation is the projected prediction (DE's rescaling of its
    # population moves a member by an ulp at most), the default PID's the default PID
    warm, default = curves[STARTS[0]], curves[STARTS[1]]
    np.testing.assert_allclose(warm.thetas[0].pack(), theta_from_z(project(pred), 1).pack(), rtol=1e-12)
    np.testing.assert_allclose(default.thetas[0].pack(), Theta.default(1).pack(), rtol=1e-12, atol=1e-15)
    first = search_scores(spinner, [theta_from_z(project(pred), 1), Theta.default(1)])
    assert warm.scores[0] == pytest.approx(first[0], rel=1e-9)
    assert default.scores[0] == pytest.approx(first[1], rel=1e-9)


def test_a_search_curve_is_deterministic_by_seed(spinner, curves):
    pred = manual_fuzzy_theta(spinner.n_dof)
    full = curves[STARTS[0]]
    again = search_curve(spinner, STARTS[0], pred, CURVE_EVALUATIONS, range(1, CURVE_EVALUATIONS + 1), seed=1)
    assert again.scores == full.scores and again.evaluations == full.evaluations
    for a, b in zip(again.thetas, full.thetas):
        np.testing.assert_array_equal(a.pack(), b.pack())
    marks = (1, 9, 17, CURVE_EVALUATIONS)                                    # fewer checkpoints read the same
    some = search_curve(spinner, STARTS[0], pred, CURVE_EVALUATIONS, marks, seed=1)
    assert some.evaluations == marks and some.scores == tuple(full.scores[k - 1] for k in marks)
    other = search_curve(spinner, STARTS[2], None, CURVE_EVALUATIONS, marks, seed=2)  # no prediction needed
    assert other.scores != tuple(curves[STARTS[2]].scores[k - 1] for k in marks)


def test_a_search_curve_refuses_what_it_cannot_run(spinner):
    pred = manual_fuzzy_theta(spinner.n_dof)
    with pytest.raises(LfpidError, match="unknown start"):
        search_curve(spinner, "cold", pred, 24, [24])
    with pytest.raises(LfpidError, match="no room"):
        search_curve(spinner, STARTS[0], pred, 21, [21])
    for marks in ([], [0, 24], [5, 5], [12, 25]):
        with pytest.raises(LfpidError, match="checkpoints"):
            search_curve(spinner, STARTS[0], pred, 24, marks)
    with pytest.raises(LfpidError, match="finite prediction"):
        search_curve(spinner, STARTS[0], None, 24, [24])


def test_evaluations_to_reach_is_the_first_checkpoint_at_or_below_the_target():
    th = Theta.default(1)
    c = Curve("x", (1, 8, 16, 40), (5.0, 3.0, 2.0, 2.0), (th,) * 4, (0.1, 0.2, 0.3, 0.4), 40)
    assert evaluations_to_reach(c, 6.0) == 1
    assert evaluations_to_reach(c, 3.0) == 8                                  # at the target counts
    assert evaluations_to_reach(c, 2.5) == 16
    assert evaluations_to_reach(c, 2.0) == 16
    assert evaluations_to_reach(c, np.nextafter(2.0, 0.0)) is None            # just below the best: never
    assert evaluations_to_reach(c, 1.0) is None
