"""The linearised loop of the acceptance test (lfpid.linearised): it is the simulated loop, and
its margins and damping agree with closed forms and python-control."""
import math

import control
import numpy as np
import pytest

from lfpid import linearised as acc
from lfpid import bullet
from lfpid.bullet import pb
from lfpid.controller import Controller
from lfpid.rate import DT, PAPER, Rate
from lfpid.robots import load_robot
from lfpid.simulation import Plant


@pytest.fixture
def ideal(monkeypatch):
    """The closed forms' plant: no damping but what they name (Bullet's link damping off)."""
    monkeypatch.setattr(acc, "LINK_DAMPING", 0.0)


def _one_joint(mass=1.0, damping=0.0, stiffness=0.0):
    return acc.LinearPlant(np.zeros(1), np.array([[mass]]), np.array([damping]), np.array([[stiffness]]))


def _gains(kp, ki=0.0, kd=0.0):
    return acc.LoopGains(np.array([kp]), np.array([ki]), np.array([kd]))


def _simulated(robot, kbar, delay, steps, gravity):
    """q - q0 of the simulated loop from a small kick off the nominal pose, with the gravity torque
    at q0 fed forward (so that q0 is the loop's equilibrium), and its linear model's prediction."""
    n = robot.n_dof
    kick = np.random.default_rng(1).normal(0.0, 1e-4, n)
    with bullet.client() as cid:
        plant = Plant(robot, cid)
        if not gravity:
            pb.setGravity(0, 0, 0, physicsClientId=cid)
        model = acc.linearise(plant.body, cid, robot.nominal, robot.damping)
        hold = np.array(pb.calculateInverseDynamics(plant.body, robot.nominal.tolist(), [0.0] * n, [0.0] * n,
                                                    physicsClientId=cid))
        ctl = Controller(kbar, robot.effort * 1e6, dt=robot.rate.dt)     # no clamp: the loop is linear
        plant.torque_ready()
        plant.reset(robot.nominal + kick, np.zeros(n))
        queue = [np.zeros(n)] * delay
        sim = []
        for _ in range(steps):
            st = pb.getJointStates(plant.body, robot.joint_indices, physicsClientId=cid)
            q, v = np.array([s[0] for s in st]) - robot.nominal, np.array([s[1] for s in st])
            sim.append(q)
            queue.append(ctl.step(-q, -v).copy())
            tau = queue.pop(0) + hold
            for _ in range(robot.rate.substeps):
                pb.setJointMotorControlArray(plant.body, robot.joint_indices, pb.TORQUE_CONTROL, forces=tau.tolist(),
                                             physicsClientId=cid)
                pb.stepSimulation(physicsClientId=cid)
    a = acc.closed_loop(model, acc.LoopGains(*kbar), robot.rate, ctl.alpha, delay)
    x = np.zeros(len(a))
    x[:n] = kick
    lin = []
    for _ in range(steps):
        lin.append(x[:n].copy())
        x = a @ x
    return np.array(sim), np.array(lin), model, ctl.alpha


@pytest.mark.parametrize("delay", [0, 1, 2])
@pytest.mark.parametrize("gravity", [False, True])
def test_the_linear_model_is_the_simulated_loop(robots, delay, gravity):
    """Kuka at rest about its nominal pose, kicked by 1e-4 rad: PyBullet's loop and the model's
    agree to 1e-5 of the motion (semi-implicit Euler, explicit joint damping, Bullet's link damping,
    the gravity gradient)."""
    robot = robots["kuka"]
    kbar = Controller.pid(robot).kbar[0] * 0.1                 # a loop that stays small and stable
    sim, lin, model, _ = _simulated(robot, kbar, delay=delay, steps=120, gravity=gravity)
    assert np.abs(model.stiffness).max() > 1.0 if gravity else np.abs(model.stiffness).max() == 0.0
    scale = np.abs(sim).max()
    assert scale > 1e-5
    np.testing.assert_allclose(lin, sim, rtol=0, atol=1e-5 * scale)


@pytest.mark.parametrize("rate", [Rate(240.0, 4), Rate(1000.0, 1), Rate(500.0, 3)])
def test_the_linear_model_is_the_simulated_loop_at_any_rate_and_physics_step(rate):
    """At another control rate, and with several physics steps per period (the torque held), the
    model still follows PyBullet's loop to 1e-5 of the motion; Kuka's URDF damping, capped at 240 Hz,
    is simulated as written once the physics step is fine enough."""
    robot = load_robot("kuka", rate)
    assert robot.rate == rate and robot.joints[-1].damping == robot.joints[-1].damping_urdf == 0.5
    kbar = Controller.pid(robot).kbar[0] * 0.1
    sim, lin, _, _ = _simulated(robot, kbar, delay=1, steps=round(0.5 * rate.hz), gravity=True)
    scale = np.abs(sim).max()
    assert scale > 1e-5
    np.testing.assert_allclose(lin, sim, rtol=0, atol=1e-5 * scale)


def test_the_physics_step_is_part_of_the_model():
    """The same control period cut into 4 physics steps is another discrete plant: the sub-steps act."""
    plant = _one_joint(1.0, damping=200.0)
    one, four = (acc.plant_matrices(plant, rate, 0)[0][:2, :2] for rate in (PAPER, Rate(240.0, 4)))
    np.testing.assert_allclose(one[1, 1], 1 - (200.0 + acc.LINK_DAMPING) / 240)
    np.testing.assert_allclose(four[1, 1], (1 - (200.0 + acc.LINK_DAMPING) / 960) ** 4)


def test_the_gravity_gradient_and_the_link_damping_matter_to_the_prediction(robots, monkeypatch):
    """Without G, or without Bullet's link damping, the model predicts another motion: each acts."""
    robot = robots["kuka"]
    kbar = Controller.pid(robot).kbar[0] * 0.3
    sim, lin, model, alpha = _simulated(robot, kbar, delay=1, steps=120, gravity=True)
    a = acc.closed_loop(model._replace(stiffness=np.zeros_like(model.stiffness)), acc.LoopGains(*kbar), PAPER, alpha, 1)
    x = np.zeros(len(a))
    x[:robot.n_dof] = lin[0]
    for _ in range(119):
        x = a @ x
    assert np.abs(x[:robot.n_dof] - sim[-1]).max() > 1e-3 * np.abs(sim).max()
    monkeypatch.setattr(acc, "LINK_DAMPING", 0.0)
    _, undamped, _, _ = _simulated(robot, kbar, delay=1, steps=120, gravity=True)
    assert np.abs(undamped - sim).max() > 1e-3 * np.abs(sim).max()


def test_a_double_integrator_under_pd_has_the_closed_form_disk_margin(ideal):
    """L = (kd s + kp) / s^2: |S - 1/2| peaks at w^2 = kp at sqrt(kp / kd^2 + 1/4), so the disk
    margin is alpha = 1 / that, the phase margin 2 atan(alpha / 2), the gain margin (1 + alpha/2) / (1 - alpha/2)."""
    kp, kd = 1.0, 1.0
    alpha = 1 / math.sqrt(kp / kd ** 2 + 0.25)
    f = acc.loop_figures(_one_joint(), _gains(kp, kd=kd), Rate(1e4), alpha=1.0, delay=0)
    assert f.phase_margin_deg == pytest.approx(math.degrees(2 * math.atan(alpha / 2)), abs=0.05)
    assert f.gain_margin == pytest.approx((1 + alpha / 2) / (1 - alpha / 2), rel=2e-3)
    assert f.joint_phase_margin_deg[0] == pytest.approx(f.phase_margin_deg)
    # and the closed loop s^2 + kd s + kp: zeta = kd / (2 sqrt(kp))
    assert f.damping == pytest.approx(kd / (2 * math.sqrt(kp)), abs=1e-3)


def test_a_mass_spring_damper_agrees_with_python_control_on_the_continuous_loop(ideal):
    m, c, k, kp, kd = 2.0, 0.5, 3.0, 20.0, 1.5
    f = acc.loop_figures(_one_joint(m, c, k), _gains(kp, kd=kd), Rate(1e4), alpha=1.0, delay=0)
    loop = control.tf([kd, kp], [m, c, k])
    _, gm_db, pm = control.disk_margins(loop, np.logspace(-3, 4, 4000))
    assert f.phase_margin_deg == pytest.approx(pm, abs=0.1)
    assert f.gain_margin == pytest.approx(10 ** (gm_db / 20), rel=5e-3)
    assert f.damping == pytest.approx((c + kd) / (2 * math.sqrt(m * (k + kp))), abs=1e-3)


def test_one_sample_of_delay_costs_about_the_phase_of_a_sample_at_crossover():
    """A PD on a unit mass at 240 Hz (w_n = 40 rad/s, critically damped): the delay's lag at the
    crossover w_c of (kd s + kp) / s^2 is w_c dt; the disk margin loses about that, and a
    loop four times stiffer keeps almost none, lightly damped."""
    kp, kd = 1600.0, 80.0
    crossover = math.sqrt((kd ** 2 + math.sqrt(kd ** 4 + 4 * kp ** 2)) / 2)
    none = acc.loop_figures(_one_joint(), _gains(kp, kd=kd), PAPER, delay=0)
    late = acc.loop_figures(_one_joint(), _gains(kp, kd=kd), PAPER, delay=1)
    lost = none.phase_margin_deg - late.phase_margin_deg
    assert 0.5 < lost / math.degrees(crossover * DT) < 2.0
    stiff = acc.loop_figures(_one_joint(), _gains(4 * kp, kd=2 * kd), PAPER, delay=1)
    assert stiff.stable and stiff.phase_margin_deg < 15 and stiff.damping < 0.2


def test_an_unstable_loop_has_no_margin():
    f = acc.loop_figures(_one_joint(), _gains(1e6, kd=1e4), PAPER, delay=1)
    assert not f.stable and f.spectral_radius > 1 and f.phase_margin_deg == 0 and f.gain_margin == 1


def test_coupling_is_judged_on_the_full_mass_matrix():
    """Two joints, each stable alone at its own M_ii, unstable together: the loop at a time and
    the multiloop figures see the coupling."""
    mass = np.array([[1.0, 0.95], [0.95, 1.0]])
    plant = acc.LinearPlant(np.zeros(2), mass, np.zeros(2), np.zeros((2, 2)))
    kp, kd = np.full(2, 1600.0), np.full(2, 80.0)
    gains = acc.LoopGains(kp, np.zeros(2), kd)
    alone = acc.loop_figures(_one_joint(), _gains(1600.0, kd=80.0), PAPER, delay=1)
    coupled = acc.loop_figures(plant, gains, PAPER, delay=1)
    assert alone.stable and not coupled.stable


def test_the_least_damped_dominant_pole_ignores_a_fast_one():
    dt = 0.01
    slow = np.exp(dt * complex(-1.0, 4.0))          # zeta = 1 / sqrt(17)
    fast = 0.3 * np.exp(1j * 2.0)                    # gone within two samples
    zeta, hz = acc.least_damped(np.array([slow, slow.conjugate(), fast, 0.5]), dt)
    assert zeta == pytest.approx(1 / math.sqrt(17)) and hz == pytest.approx(math.sqrt(17) / (2 * math.pi))
    assert acc.least_damped(np.array([0.9, 0.2]), dt) == (1.0, 0.0)


@pytest.mark.parametrize("hz", [240.0, 500.0, 1000.0])
def test_dominance_is_a_time_constant_so_every_rate_judges_one_loop_alike(hz):
    # a lightly damped pair whose time constant is just above DOMINANT_SECONDS counts, one just below
    # does not, at every rate: the continuous loop decides, not the sampling
    dt = 1.0 / hz
    for tau, counted in ((acc.DOMINANT_SECONDS * 1.01, True), (acc.DOMINANT_SECONDS * 0.99, False)):
        z = np.exp(dt * complex(-1.0 / tau, 2.0 / tau))          # below Nyquist at 240 Hz
        zeta, _ = acc.least_damped(np.array([z, z.conjugate()]), dt)
        assert (zeta == pytest.approx(1 / math.sqrt(5))) is counted and (zeta == 1.0) is not counted


def test_a_legged_robots_legs_are_independent_loops_and_an_arm_is_one(robots):
    for name, sizes in (("laikago", [3, 3, 3, 3]), ("kuka", [7])):
        robot = robots[name]
        with bullet.client() as cid:
            plant = acc.linearise(robot.load(cid), cid, robot.nominal, robot.damping)
        groups = acc.coupled_groups(plant)
        assert [len(g) for g in groups] == sizes
        assert sorted(np.concatenate(groups).tolist()) == list(range(robot.n_dof))


def test_the_multiloop_margin_of_independent_loops_is_the_least_of_theirs(monkeypatch):
    """Two uncoupled joints, one stiffer: the pair's figures are the stiffer joint's alone."""
    monkeypatch.setattr(acc, "LINK_DAMPING", 0.0)
    pair = acc.LinearPlant(np.zeros(2), np.diag([1.0, 1.0]), np.zeros(2), np.zeros((2, 2)))
    gains = acc.LoopGains(np.array([400.0, 1600.0]), np.zeros(2), np.array([40.0, 80.0]))
    both = acc.loop_figures(pair, gains, PAPER, delay=1)
    soft, stiff = (acc.loop_figures(_one_joint(), _gains(kp, kd=kd), PAPER, delay=1) for kp, kd in ((400, 40), (1600, 80)))
    assert both.phase_margin_deg == pytest.approx(min(soft.phase_margin_deg, stiff.phase_margin_deg))
    np.testing.assert_allclose(both.joint_phase_margin_deg, [soft.phase_margin_deg, stiff.phase_margin_deg])
