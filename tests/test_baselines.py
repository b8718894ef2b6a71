import math

import numpy as np
import pytest
from conftest import one_joint_urdf

from lfpid import bullet
from lfpid.baselines import BISECTIONS, GAIN_RANGE, PROBE_STEPS, RULES, ultimate_gain, ziegler_nichols
from lfpid.bullet import pb
from lfpid.controller import gain_units
from lfpid.references import random_reference
from lfpid.robots import load_robot
from lfpid.simulation import Plant, rollout


def test_ziegler_nichols_is_finite_and_stable(robots):
    r = robots["kuka"]
    zn = ziegler_nichols(r, seed=0)
    assert zn.stable and np.all(np.isfinite(zn.gains)) and np.all(zn.gains > 0)
    assert np.all(zn.ku > 0) and np.all(np.isfinite(zn.tu)) and np.all(zn.tu > 0)
    assert zn.rule in RULES and 0 < zn.backoff <= 1
    a, ti, _ = RULES[zn.rule]
    np.testing.assert_allclose(zn.gains[0], a * zn.ku * zn.backoff ** 2)
    np.testing.assert_allclose(zn.gains[1], zn.integral * a * zn.ku / (ti * zn.tu) * zn.backoff ** 3)
    assert 0 < zn.integral <= 1
    tr = rollout(r, zn.controller(r), random_reference(r, np.random.default_rng(7)), 480)
    assert tr.stable and np.isfinite(tr.metrics().mae_deg)


# ---- the ultimate-gain experiment against the discrete stability limit ------------------------


#: Relative width of the final bisection bracket: the log range split BISECTIONS times.
RESOLUTION = math.exp((math.log(GAIN_RANGE[1]) - math.log(GAIN_RANGE[0])) / 2 ** BISECTIONS)   # 1.0045


def _semi_implicit_probe(a: float, q0: float) -> bool:
    """`baselines._probe` on the ideal discrete loop of an undamped inertia under P control,
    v <- v - a q / dt, q <- q + dt v (a = Kp dt^2 / J, semi-implicit Euler), with the probe's
    divergence bound and growth test."""
    q, v, err = q0, 0.0, []
    for _ in range(PROBE_STEPS):
        err.append(-q)
        if abs(q) > 10 * q0:
            return True
        v -= a * q / bullet.DT
        q += bullet.DT * v
    err = np.array(err)
    third = PROBE_STEPS // 3
    x = err - err[third:].mean()
    return bool(np.abs(x[-third:]).max() >= 1.02 * np.abs(x[:third]).max())


def _semi_implicit_ku(unit: float, inertia: float, q0: float) -> float:
    """`ultimate_gain`'s bisection over `_semi_implicit_probe`."""
    lo, hi = math.log(GAIN_RANGE[0]), math.log(GAIN_RANGE[1])
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        if _semi_implicit_probe(unit * math.exp(mid) * bullet.DT ** 2 / inertia, q0):
            hi = mid
        else:
            lo = mid
    return unit * math.exp(hi)


def test_a_loop_without_an_oscillation_gets_its_natural_period():
    from types import SimpleNamespace

    from lfpid.baselines import _with_period
    plant = SimpleNamespace(robot=SimpleNamespace(inertia=np.array([0.5])))
    assert _with_period(plant, 0, 200.0, math.inf) == (200.0, pytest.approx(2 * math.pi * math.sqrt(0.5 / 200.0)))
    assert _with_period(plant, 0, 200.0, 0.01) == (200.0, 0.01)


@pytest.mark.parametrize("j", [0.05, 0.8])
def test_ultimate_gain_of_one_undamped_joint_is_the_discrete_stability_limit(tmp_path, j):
    """With semi-implicit Euler the P loop of an inertia J has the poles
    z^2 - (2 - a) z + 1 = 0, a = Kp dt^2 / J: on the unit circle for 0 < a < 4, outside beyond,
    so K_u = 4 J / dt^2 and T_u -> 2 dt (the oscillation at the limit flips sign every step).

    Tolerances. Above the limit the error grows, so the bisection never ends more than one bracket
    (RESOLUTION, 0.45 %) above 4 J / dt^2. Below it the undamped loop does not decay either, and
    the probe calls a run growing once its last third peaks 2 % above its first third: measured,
    it flags a >= 3.963, so K_u comes out 0.93 % below 4 J / dt^2, more than one bracket. This
    is the probe's finite-window criterion, not PyBullet: the same bisection over the ideal
    semi-implicit recursion without any damping (`_semi_implicit_ku`) lands on the same bracket
    (equal to within RESOLUTION), so PyBullet adds no measurable damping here. Hence the bounds
    [0.99, RESOLUTION] x 4 J / dt^2 and, against the replica, one bracket.
    """
    path = tmp_path / "one_joint.urdf"
    path.write_text(one_joint_urdf(j=j))
    robot = load_robot(str(path))
    assert robot.n_dof == 1 and robot.damping[0] == 0.0 and robot.friction[0] == 0.0
    inertia = robot.inertia[0]
    assert inertia == pytest.approx(j, rel=1e-9)             # the point mass on the axis adds nothing
    dt = bullet.DT
    limit = 4 * inertia / dt ** 2
    with bullet.client() as cid:
        pb.setGravity(0, 0, 0, physicsClientId=cid)
        plant = Plant(robot, cid)
        counter = [0]
        ku, tu = ultimate_gain(plant, 0, counter)
    assert counter[0] <= (BISECTIONS + 2) * PROBE_STEPS
    assert 0.99 * limit <= ku <= RESOLUTION * limit, ku / limit
    lo, hi = robot.joints[0].span()
    replica = _semi_implicit_ku(gain_units(robot)[0, 0], inertia, 0.002 * (hi - lo))
    assert replica / RESOLUTION <= ku <= replica * RESOLUTION, (ku, replica)
    # T_u: the discrete oscillation just below K_u has the period 2 pi dt / theta, cos theta = 1 - a / 2
    # (2.131 dt here); the probe counts zero crossings of 120 samples of a beating oscillation
    # (measured 2.145 dt), hence 3 %
    theta = math.acos(1 - ku * dt ** 2 / inertia / 2)
    assert 2 * dt < tu < 2.25 * dt
    assert tu == pytest.approx(2 * math.pi * dt / theta, rel=0.03)
