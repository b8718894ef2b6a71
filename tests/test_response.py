"""Step responses per joint: figures of merit read as python-control's step_info reads them."""
import numpy as np
import pytest

from lfpid.controller import Controller, Theta
from lfpid.response import SETTLING, STEP_STEPS, StepReference, step_info, step_responses


def test_step_info_on_a_first_order_response_matches_its_closed_form():
    tau, dt = 0.1, 1e-4
    t = np.arange(0, 2.0, dt)
    y = 1.0 - np.exp(-t / tau)
    rise, settling, overshoot, sse = step_info(t, 2.0 + 0.5 * y, 2.0, 2.5)      # a step of 0.5 from 2
    assert rise == pytest.approx(tau * np.log(9), abs=2 * dt)                    # 10 % to 90 %
    assert settling == pytest.approx(-tau * np.log(SETTLING), abs=2 * dt)        # into the 2 % band for good
    assert overshoot == 0.0 and sse == pytest.approx(100 * np.exp(-2.0 / tau), abs=1e-9)


def test_step_info_of_a_response_that_never_arrives():
    t = np.arange(10) * 0.1
    rise, settling, overshoot, sse = step_info(t, np.full(10, 0.5), 0.0, 1.0)
    assert rise is None and settling == pytest.approx(1.0) and overshoot == 0.0 and sse == pytest.approx(50.0)


def test_each_joint_is_stepped_alone_and_a_stiffer_loop_rises_faster(robots):
    r = robots["kuka"]
    runs = step_responses(r, Controller.pid(r))
    assert [i.joint for i, _ in runs] == [j.name for j in r.joints]
    info, trace = runs[2]
    moved = np.flatnonzero(np.ptp(trace.q_ref, axis=0))
    assert moved.tolist() == [2] and info.stable and 0 < info.rise_time < info.settling_time
    stiff = step_responses(r, Controller.lfpid(r, Theta.default(r.n_dof, gains=(4.0, 0.05, 4.0))))[2][0]
    assert stiff.rise_time < info.rise_time
    ref = StepReference(np.zeros(2), np.array([0.0, 0.1]))
    q, qd = ref.at(np.array([0.0, 0.1]))
    assert q.tolist() == [[0.0, 0.0], [0.0, 0.1]] and not qd.any()


def test_the_step_is_taken_from_the_settled_hold_not_from_a_drop_under_gravity(tmp_path):
    # a horizontal bar on a pitch hinge: from rest with an empty integral the default PID lets it
    # sag; the step is taken after the hold, once the integral carries the load, from the nominal pose
    from conftest import one_joint_urdf
    from lfpid.robots import load_robot
    from lfpid.simulation import rollout
    urdf = tmp_path / "bar.urdf"
    urdf.write_text(one_joint_urdf(com=0.3, axis="0 1 0"))
    r = load_robot(str(urdf))
    drop = rollout(r, Controller.pid(r), StepReference(r.nominal, np.zeros(1)), STEP_STEPS)
    info, trace = step_responses(r, Controller.pid(r))[0]
    sag = np.abs(drop.q[:, 0] - r.nominal[0]).max()
    assert sag > 0.05 * abs(info.step)                                      # what the hold spares the step
    assert trace.q_ref[0, 0] == r.nominal[0] and trace.q_ref[1, 0] == r.nominal[0] + info.step
    assert abs(trace.q[0, 0] - r.nominal[0]) < 0.1 * sag and len(trace.q) == STEP_STEPS
    late = StepReference(np.zeros(1), np.array([0.1]), start=0.5)
    assert late.at(np.array([0.5, 0.51]))[0].ravel().tolist() == [0.0, 0.1]
