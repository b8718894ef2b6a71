from fractions import Fraction

import numpy as np
import pytest

from lfpid.controller import (BETA, DERIVATIVE_CUTOFF_HZ, N_RULES, Controller, Theta, gain_units, inv_softplus,
                              manual_fuzzy_theta, param_dim, softplus, step_latency_us)
from lfpid.errors import LfpidError
from lfpid.rate import DT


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
    for e, de in [*_random_states(rng, 300, r.n_dof), (np.full(r.n_dof, 1e6), np.full(r.n_dof, -1e6))]:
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


# ---- anti-windup and the derivative filter (`_step`) ------------------------------------------
def _fma(x: float, y: float, z: float) -> float:
    """x * y + z rounded once, as a fused multiply-add (the kernel is compiled with fastmath
    `contract`, which lets LLVM fuse `a + b * c`)."""
    return float(Fraction(x) * Fraction(y) + Fraction(z))


def _one_step_values(x: float, y: float, z: float) -> set[float]:
    """The two exact IEEE results of z + x * y: fused, or rounded after the product and the sum."""
    return {_fma(x, y, z), z + x * y}


def _single(kp, ki, kd, effort, **kw):
    return Controller(np.array([[kp], [ki], [kd]], float), np.array([effort], float), **kw)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_no_integration_while_saturated_in_the_direction_the_error_pushes(sign):
    ctl = _single(1000.0, 10.0, 0.0, effort=0.01)
    for _ in range(300):
        tau = ctl.step(np.array([sign * 0.5]), np.zeros(1))
        assert tau[0] == sign * 0.01                                   # saturated
        assert ctl.integ[0, 0] == 0.0                                  # and nothing wound up


def test_integration_continues_while_saturated_against_the_error():
    # the D term drives the torque to +limit while the error is negative: integrating unwinds
    ctl = _single(1.0, 10.0, 1000.0, effort=0.01, derivative_cutoff_hz=None)
    expected = 0.0
    for _ in range(20):
        tau = ctl.step(np.array([-0.01]), np.array([1.0]))
        assert tau[0] == 0.01
        assert ctl.integ[0, 0] in _one_step_values(-0.01, DT, expected)
        expected = ctl.integ[0, 0]
    assert ctl.integ[0, 0] < 0.0


def test_unsaturated_integration_is_exactly_the_sum_of_e_dt():
    rng = np.random.default_rng(11)
    ctl = _single(0.0, 3.0, 0.0, effort=np.inf)
    prev = 0.0
    for e in rng.normal(0, 1.0, 500):
        ctl.step(np.array([e]), np.zeros(1))
        assert ctl.integ[0, 0] in _one_step_values(float(e), DT, prev)
        prev = ctl.integ[0, 0]
    # the same errors on a controller with a finite, never reached limit integrate identically
    far = _single(0.0, 3.0, 0.0, effort=1e9)
    near = _single(0.0, 3.0, 0.0, effort=np.inf)
    for e in rng.normal(0, 1.0, 200):
        far.step(np.array([e]), np.zeros(1))
        near.step(np.array([e]), np.zeros(1))
    assert far.integ[0, 0] == near.integ[0, 0]


def test_the_integral_action_never_exceeds_the_effort_limit(robots):
    """|Ki I| <= effort after every step, with the Ki of that step, also when fuzzy scheduling
    changes Ki from step to step. The kernel enforces |I| <= fl(effort / Ki) exactly; the product
    Ki * fl(effort / Ki) may round one ulp above the limit (measured: 1.0000000000000002 x effort),
    which is the only slack allowed below."""
    r = robots["laikago"]
    rng = np.random.default_rng(5)
    th = Theta.unpack(rng.normal(0, 2, r.param_dim), r.n_dof)
    ctl = Controller.lfpid(r, th)
    one_ulp_above = np.nextafter(r.effort, np.inf)
    saturated = 0
    for k in range(1500):
        e = rng.normal(0, 1.0, r.n_dof) + 2 * np.sign(np.sin(k / 50))    # long pushes both ways
        tau = ctl.step(e, rng.normal(0, 3, r.n_dof))
        ki = ctl.current_gains()[1]
        assert np.all(np.abs(ctl.integ[0]) <= r.effort / ki)
        assert np.all(np.abs(ki * ctl.integ[0]) <= one_ulp_above)
        saturated += int(np.sum(np.abs(tau) == r.effort))
    assert saturated > 1000                                              # the limits were reached


def test_without_the_filter_the_first_derivative_term_is_exactly_kd_de():
    rng = np.random.default_rng(12)
    de = rng.normal(0, 3, (400, 1))
    kd = 3.7
    ctl = Controller(np.broadcast_to(np.array([[0.0], [0.0], [kd]]), (400, 3, 1)), np.full((400, 1), np.inf),
                     derivative_cutoff_hz=None)
    assert ctl.alpha == 1.0
    np.testing.assert_array_equal(ctl.step(np.zeros((400, 1)), de), kd * de)


def test_without_the_filter_the_derivative_term_is_always_exactly_kd_de():
    kd = 3.7
    ctl = _single(0.0, 0.0, kd, effort=np.inf, derivative_cutoff_hz=None)
    for de in (0.1, 0.7, 0.3, 1e-3, 100.0, 1e-15):
        assert ctl.step(np.zeros(1), np.array([de]))[0] == kd * de, de


def test_the_default_derivative_filter_is_first_order_at_the_cutoff():
    ctl = _single(0.0, 0.0, 2.5, effort=np.inf)
    alpha = DT / (DT + 1.0 / (2 * np.pi * DERIVATIVE_CUTOFF_HZ))
    assert ctl.alpha == alpha and 0.0 < alpha < 1.0
    steps = [0.0] * 3 + [1.0] * 40 + [-0.5] * 40                         # steps in de
    d = 0.0
    out = []
    for de in steps:
        tau = ctl.step(np.zeros(1), np.array([de]))[0]
        assert ctl.dfilt[0, 0] in _one_step_values(alpha, de - d, d)      # d_k = d_{k-1} + alpha (de - d_{k-1})
        d = ctl.dfilt[0, 0]
        assert tau == 2.5 * d                                             # the D term acts on the filtered d
        out.append(d)
    out = np.array(out)
    assert np.all(out[:3] == 0.0)
    k = np.arange(1, 41)
    np.testing.assert_allclose(out[3:43], 1.0 - (1.0 - alpha) ** k, rtol=1e-13)
    np.testing.assert_allclose(out[43:], -0.5 + (out[42] + 0.5) * (1.0 - alpha) ** k, rtol=1e-12, atol=1e-15)
    ctl.reset()
    assert ctl.dfilt[0, 0] == 0.0 and ctl.integ[0, 0] == 0.0


def test_step_latency_times_the_controller_and_leaves_its_state_reset():
    ctl = Controller(np.ones((1, 3, 2)), np.full(2, 10.0))
    us = step_latency_us(ctl, calls=50, blocks=2)
    assert 0 < us < 1e6
    assert not ctl.integ.any() and not ctl.dfilt.any()


def test_fastest_per_call_warms_up_then_times_every_block():
    from lfpid.timing import fastest_per_call
    calls = []
    seconds = fastest_per_call(lambda: calls.append(1), calls=5, blocks=3)
    assert len(calls) == 1 + 5 * 3 and 0 < seconds < 1
