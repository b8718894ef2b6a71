import numpy as np
import pytest
from conftest import one_joint_urdf, upright_urdf

from lfpid import bullet
from lfpid.feasibility import HEADROOM, Demand, Infeasible, demand, feasible_task, shortfall, worst_shortfall
from lfpid.references import PAPER_TASK, Reference, Task, peak_motion
from lfpid.robots import load_robot
from lfpid.stability import CHECK_STEPS, check_references, task_for


def test_the_demand_of_a_rotor_is_its_inertia_times_the_peak_acceleration(tmp_path):
    path = tmp_path / "rotor.urdf"
    path.write_text(one_joint_urdf(j=0.05))          # spins about z: no gravity load, inertia 0.05 kg m^2
    r = load_robot(str(path))
    ref = Reference(np.array([0.4]), np.array([0.5]), np.array([np.pi / 2]), np.zeros(1))
    with bullet.client() as cid:
        need = demand(r, ref, 2.0, cid, r.load(cid))
    w = 2 * np.pi * 0.5
    np.testing.assert_allclose(need.torque, 0.05 * 0.4 * w * w, rtol=1e-6)
    np.testing.assert_allclose(need.speed, 0.4 * w, rtol=1e-3)


def test_a_shortfall_at_its_edge(robots):
    r = robots["kuka"]
    limit = r.effort.copy()
    assert shortfall(r, Demand(HEADROOM * limit, np.zeros(7)), HEADROOM) is None
    over = HEADROOM * limit
    over[2] *= 1 + 1e-9
    why = shortfall(r, Demand(over, np.zeros(7)), HEADROOM)
    assert why.joint == 2 and why.limit == "effort" and why.name == "lbr_iiwa_joint_3"


def test_the_fastest_speed_of_a_task_bounds_its_references(robots):
    from lfpid.feasibility import fastest_demand
    r = robots["franka"]
    for task in (PAPER_TASK, Task(0.6)):
        bound = fastest_demand(r, task).speed
        rng = np.random.default_rng(1)
        for _ in range(20):
            ref = task.reference(r, rng)
            assert np.all(np.abs(ref.at(np.linspace(0, 10, 400))[1]) <= bound * (1 + 1e-12))
        # the corner a joint can reach: amplitude A_max (or its range) at f_max
        assert bound[0] == pytest.approx(task.amplitude[1] * 2 * np.pi * task.frequency[1])
        assert bound[0] == peak_motion(task)[0]                           # one formula, on a span that does not clamp


def test_the_paper_task_is_refused_where_the_limits_cannot_do_it(tmp_path, robots):
    path = tmp_path / "upright.urdf"
    path.write_text(upright_urdf(effort=0.001))
    with pytest.raises(Infeasible, match=r"upright cannot do the paper's task: .*joint 1 \(hinge\) needs [\d.]+ N m "
                                         r"against its effort limit of 0.001 N m"):
        task_for(load_robot(str(path)))
    # the real Franka's joint 1 turns at 2.175 rad/s; the fastest references of Sec 3.4 ask 2.51
    with pytest.raises(Infeasible, match=r"joint 1 \(panda_joint1\) needs 2.51 rad/s against its velocity limit"):
        task_for(robots["franka"])
    assert task_for(robots["kuka"]) is PAPER_TASK
    assert task_for(robots["kuka"], "feasible") is PAPER_TASK


def test_the_feasible_task_is_the_largest_that_fits(robots):
    r = robots["franka"]
    seconds = CHECK_STEPS * bullet.DT

    def refs(task):
        return check_references(r, task=task)

    task = task_for(r, "feasible")
    assert 0.5 < task.scale < 1
    assert worst_shortfall(r, refs(task), seconds, HEADROOM, task) is None
    above = Task(task.scale + 1e-3)
    assert worst_shortfall(r, refs(above), seconds, HEADROOM, above) is not None
    path_task = feasible_task(r, refs, seconds)
    assert path_task == task


def test_even_a_tenth_of_the_task_can_be_beyond_a_robot(tmp_path):
    path = tmp_path / "upright.urdf"
    path.write_text(upright_urdf(effort=0.001))
    with pytest.raises(Infeasible, match="cannot do even 10% of the task"):
        task_for(load_robot(str(path)), "feasible")


def test_a_task_scale_outside_its_range_is_refused():
    for bad in (0.0, -0.5, 1.5):
        with pytest.raises(ValueError, match="scale lies in"):
            Task(bad)
