import numpy as np
import pytest

from lfpid import bullet
from lfpid.adapt_env import AdaptEnv
from lfpid.bullet import pb
from lfpid.controller import Controller, manual_fuzzy_theta
from lfpid.errors import LfpidError
from lfpid.references import random_reference
from lfpid.scenarios import FORCE_EVERY, SCENARIOS, Scenario
from lfpid.simulation import Plant, rollout


def masses(cid, body):
    return np.array([pb.getDynamicsInfo(body, k, physicsClientId=cid)[0]
                     for k in range(-1, pb.getNumJoints(body, physicsClientId=cid))])


def test_same_seed_same_disturbance_other_seeds_differ(robots):
    r = robots["franka"]
    for name in SCENARIOS[1:]:
        a, b, c = (Scenario(name).draw(r, np.random.default_rng(s), 500) for s in (5, 5, 6))
        assert (a.payload, a.uncertainty_seed) == (b.payload, b.uncertainty_seed)
        np.testing.assert_array_equal(a.forces, b.forces)
        assert (a.payload, a.uncertainty_seed, a.forces.tobytes()) != (c.payload, c.uncertainty_seed, c.forces.tobytes())
    assert Scenario("none").draw(r, np.random.default_rng(0)) is None
    with pytest.raises(LfpidError, match="unknown scenario"):
        Scenario("earthquake")


def test_payload_lands_on_the_hand_and_is_undone(robots):
    r = robots["franka"]
    with bullet.client() as cid:
        body = Plant(r, cid).body
        hand = r.payload_link
        assert pb.getJointInfo(body, hand, physicsClientId=cid)[12].decode() == "panda_hand"
        before = masses(cid, body)
        d = Scenario("payload").draw(r, np.random.default_rng(1))
        d.setup(cid, body, r)
        after = masses(cid, body)
        assert 0.5 <= d.payload <= 2.0 and d.payload_at == hand
        np.testing.assert_allclose(after - before, np.eye(len(before))[hand + 1] * d.payload)
        d.restore(cid, body)
        np.testing.assert_array_equal(masses(cid, body), before)


def test_the_quadruped_payload_goes_on_the_fixed_trunk_and_leaves_the_body_alone(robots):
    r = robots["laikago"]
    ref = random_reference(r, np.random.default_rng(0))
    ctl = Controller.lfpid(r, manual_fuzzy_theta(r.n_dof))
    with bullet.client() as cid:
        plant = Plant(r, cid)
        assert r.payload_link == -1
        calm = rollout(r, ctl, ref, 200, plant=plant)
        d = Scenario("payload").draw(r, np.random.default_rng(0))
        loaded = rollout(r, ctl, ref, 200, plant=plant, disturbance=d)
        d.restore(cid, plant.body)
        again = rollout(r, ctl, ref, 200, plant=plant)
    assert d.payload_at == -1
    np.testing.assert_array_equal(loaded.error, calm.error)    # a fixed trunk carries it, no joint does
    np.testing.assert_array_equal(again.error, calm.error)


def test_parameter_uncertainty_changes_the_body_not_the_controller(robots):
    r = robots["kuka"]
    theta = manual_fuzzy_theta(r.n_dof)
    kbar, inertia = Controller.lfpid(r, theta).kbar.copy(), r.inertia.copy()
    with bullet.client() as cid:
        plant = Plant(r, cid)
        before = masses(cid, plant.body)
        d = Scenario("param_uncertainty").draw(r, np.random.default_rng(2))
        d.setup(cid, plant.body, r)
        ratio = masses(cid, plant.body) / np.where(before > 0, before, 1)
        first = masses(cid, plant.body)
        assert np.all(ratio[before > 0] >= 0.8) and np.all(ratio[before > 0] <= 1.2)
        assert not np.allclose(ratio[before > 0], 1.0)
        np.testing.assert_array_equal(r.inertia, inertia)                   # nominal model untouched
        np.testing.assert_array_equal(Controller.lfpid(r, theta).kbar, kbar)
        d.restore(cid, plant.body)
        np.testing.assert_array_equal(masses(cid, plant.body), before)
        d.setup(cid, plant.body, r)                                           # nothing accumulates
        np.testing.assert_array_equal(masses(cid, plant.body), first)


def test_random_pushes_perturb_tracking_only_from_their_step(robots):
    r = robots["franka"]
    ref = random_reference(r, np.random.default_rng(0))
    ctl = Controller.lfpid(r, manual_fuzzy_theta(r.n_dof))
    with bullet.client() as cid:
        plant = Plant(r, cid)
        calm = rollout(r, ctl, ref, 3 * FORCE_EVERY, plant=plant)
        push = Scenario("random_force").draw(r, np.random.default_rng(3), 3 * FORCE_EVERY)
        pushed = rollout(r, ctl, ref, 3 * FORCE_EVERY, plant=plant, disturbance=push)
    assert push.force_link == r.ee_link and np.all(np.linalg.norm(push.forces, axis=1) >= 50)
    # the first push acts at step 0 and shows from the next state on
    np.testing.assert_array_equal(pushed.error[0], calm.error[0])
    assert not np.allclose(pushed.error[1:], calm.error[1:])


def test_env_draws_a_disturbance_per_episode_from_its_seed(robots):
    env = AdaptEnv(robots["franka"], episode_steps=10, scenario=Scenario("mixed"))
    try:
        env.reset(seed=4)
        first = (env.disturbance.payload, env.disturbance.uncertainty_seed)
        loaded = masses(env.cid, env.plant.body)
        env.reset(seed=5)
        assert (env.disturbance.payload, env.disturbance.uncertainty_seed) != first
        env.reset(seed=4)
        assert (env.disturbance.payload, env.disturbance.uncertainty_seed) == first
        np.testing.assert_array_equal(masses(env.cid, env.plant.body), loaded)
    finally:
        env.close()


def test_controllers_of_one_cell_do_not_affect_each_other(robots):
    from lfpid.controller import Theta
    from lfpid.robustness import ControllerSpec, sweep_cell
    r = robots["franka"]
    fuzzy = ControllerSpec("fuzzy", manual_fuzzy_theta(r.n_dof).pack())
    pid = ControllerSpec("pid", Theta.of_pid(r, Controller.pid(r).kbar[0]).pack())
    both = sweep_cell("franka", [fuzzy, pid], "mixed", 1, 2, 120, pipeline=0)
    alone = sweep_cell("franka", [pid], "mixed", 1, 2, 120, pipeline=0)
    assert both["episodes"]["pid"] == alone["episodes"]["pid"]
    assert both["episodes"]["pid"] != both["episodes"]["fuzzy"]


def _torques(robot, disturbance=None, steps=120):
    ref = random_reference(robot, np.random.default_rng(0))
    ctl = Controller.lfpid(robot, manual_fuzzy_theta(robot.n_dof))
    with bullet.client() as cid:
        plant = Plant(robot, cid)
        out = rollout(robot, ctl, ref, steps, plant=plant, disturbance=disturbance)
        if disturbance is not None:
            disturbance.restore(cid, plant.body)
        again = rollout(robot, ctl, ref, steps, plant=plant)
    return out, again


@pytest.mark.parametrize("name", ["franka", "kuka", "laikago"])
def test_parameter_uncertainty_changes_the_dynamics_even_without_urdf_friction(robots, name):
    r = robots[name]
    calm, _ = _torques(r)
    d = Scenario("param_uncertainty").draw(r, np.random.default_rng(3))
    perturbed, restored = _torques(r, d)
    assert np.all(d.friction > 0) and np.all(d.damping > 0)            # every joint's friction and damping act
    np.testing.assert_array_equal(np.where(r.friction > 0, 0, d.friction) > 0, r.friction == 0)
    from lfpid.scenarios import ABSENT_DAMPING, ABSENT_FRICTION
    from lfpid.synthesis import RANGES
    assert (ABSENT_FRICTION, ABSENT_DAMPING) == (RANGES["friction"], RANGES["damping"])
    assert not np.allclose(perturbed.tau, calm.tau)
    np.testing.assert_array_equal(restored.tau, calm.tau)               # restore puts friction and damping back


def test_the_payload_acts_on_a_chain_without_a_hand_link(robots):
    r = robots["kuka"]
    assert r.payload_link == r.n_dof - 1
    calm, _ = _torques(r)
    d = Scenario("payload").draw(r, np.random.default_rng(1))
    loaded, restored = _torques(r, d)
    assert d.payload_at == r.payload_link
    assert not np.allclose(loaded.tau, calm.tau)
    np.testing.assert_array_equal(restored.tau, calm.tau)
