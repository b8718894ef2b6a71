import numpy as np
import pytest

from lfpid.controller import (BETA, N_RULES, Controller, Theta, gain_units, inv_softplus,
                              manual_fuzzy_theta, param_dim, softplus)
from lfpid.errors import LfpidError


@pytest.mark.parametrize("name,dim", [("franka", 2970), ("kuka", 2310), ("laikago", 3960)])
def test_param_dim_of_the_platforms(robots, name, dim):
    assert robots[name].param_dim == dim == param_dim(robots[name].n_dof)


@pytest.mark.parametrize("n", [1, 2, 5, 13])
def test_param_dim_is_330n_and_views_round_trip(n):
    assert param_dim(n) == 330 * n == 6 * n * (1 + 2 * N_RULES)
    theta = np.random.default_rng(n).normal(size=param_dim(n))
    views = Theta.unpack(theta, n)
    assert views.k_raw.shape == (3, n) and views.s.shape == (n, 3) and views.c.shape == (3, n, N_RULES, 4)
    np.testing.assert_array_equal(views.pack(), theta)
    # the paper's ordering: Kbar = [Kp_1..Kp_n, Ki_1..Ki_n, Kd_1..Kd_n], then s per joint (e, de, I)
    assert views.k_raw[1, 0] == theta[n] and views.s[0, 1] == theta[3 * n + 1]


def test_unpack_refuses_wrong_size():
    with pytest.raises(LfpidError, match="needs 2970"):
        Theta.unpack(np.zeros(100), 9)


def test_softplus_inverse():
    y = np.array([1e-3, 0.05, 1.0, 2.0, 30.0])
    np.testing.assert_allclose(softplus(inv_softplus(y)), y, rtol=1e-12)


def _random_states(rng, steps, shape):
    return [(rng.normal(0, 0.3, shape), rng.normal(0, 3.0, shape)) for _ in range(steps)]


def test_zero_consequents_is_exactly_pid(robots):
    r = robots["franka"]
    rng = np.random.default_rng(1)
    th = Theta.default(r.n_dof, (1.3, 0.2, 1.7))
    th.k_raw += rng.normal(0, 0.3, th.k_raw.shape)
    th.s = rng.uniform(0.1, 10, th.s.shape)          # scales must not matter when c = 0
    lf = Controller.lfpid(r, th)
    pid = Controller(softplus(th.k_raw) * gain_units(r), r.effort)
    assert lf.fuzzy and not pid.fuzzy
    for e, de in _random_states(rng, 200, r.n_dof):
        np.testing.assert_array_equal(lf.step(e, de), pid.step(e, de))
        np.testing.assert_array_equal(lf.current_gains(), pid.current_gains())
    np.testing.assert_array_equal(lf.integ, pid.integ)


def test_gains_bounded_and_nonnegative_for_any_input(robots):
    r = robots["laikago"]
    rng = np.random.default_rng(2)
    th = Theta.unpack(rng.normal(0, 5, r.param_dim), r.n_dof)
    th.c *= 100                                          # extreme consequents
    ctl = Controller.lfpid(r, th)
    base = ctl.kbar[0]
    deviation = 0.0
    for e, de in _random_states(rng, 300, r.n_dof) + [(np.full(r.n_dof, 1e6), np.full(r.n_dof, -1e6))]:
        ctl.step(e, de)
        g = ctl.current_gains()
        assert np.all(np.isfinite(g)) and np.all(g >= 0)
        assert np.all(g >= base * (1 - BETA) - 1e-12) and np.all(g <= base * (1 + BETA) + 1e-12)
        deviation = max(deviation, float(np.max(np.abs(g / base - 1))))
    assert deviation > 0.05                              # the scheduling really acts


def test_torque_saturates_at_effort_and_integrator_is_bounded(robots):
    r = robots["kuka"]
    ctl = Controller.pid(r, (50.0, 5.0, 2.0))
    for _ in range(1000):
        tau = ctl.step(np.full(r.n_dof, 1.0), np.zeros(r.n_dof))
    np.testing.assert_array_equal(np.abs(tau), r.effort)
    ki = ctl.current_gains()[1]
    assert np.all(np.abs(ki * ctl.integ[0]) <= r.effort + 1e-9)


def test_batch_equals_individual(robots):
    r = robots["kuka"]
    rng = np.random.default_rng(3)
    thetas = [manual_fuzzy_theta(r.n_dof), Theta.unpack(rng.normal(0, 1, r.param_dim), r.n_dof)]
    singles = [Controller.lfpid(r, t) for t in thetas]
    batch = Controller(np.stack([c.kbar[0] for c in singles]), r.effort,
                       scales=np.stack([c.scales[0] for c in singles]),
                       consequents=np.stack([c.cons[0] for c in singles]))
    for e, de in _random_states(rng, 50, (2, r.n_dof)):
        out = batch.step(e, de)
        for b, c in enumerate(singles):
            np.testing.assert_allclose(out[b], c.step(e[b], de[b]), rtol=1e-13, atol=0)


def test_nan_parameters_refused(robots):
    th = Theta.default(robots["kuka"].n_dof).pack()
    th[5] = np.nan
    with pytest.raises(LfpidError, match="NaN"):
        Controller.lfpid(robots["kuka"], th)


def test_lfpid_refuses_other_dof(robots):
    with pytest.raises(LfpidError):
        Controller.lfpid(robots["kuka"], Theta.default(9))
