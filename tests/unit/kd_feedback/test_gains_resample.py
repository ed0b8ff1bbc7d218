"""Tests of the fine time grid used for the whole-body gains."""

from __future__ import annotations

import numpy as np

from kd_core import load_robot
from kd_feedback.gains import compute_gains, walking_plan
from kd_feedback.gains.resample import fine_times, resample_plan
from kd_feedback.gains.settings import GainSettings


def test_fine_times_keep_every_knot_and_bound_the_step() -> None:
    times = np.array([0.0, 0.1, 0.15, 0.45])
    fine, index = fine_times(times, 0.04)
    assert np.array_equal(fine[index], times)
    assert np.all(np.diff(fine) <= 0.04 + 1e-12) and np.all(np.diff(fine) > 0.0)
    assert fine.shape[0] == 1 + 3 + 2 + 8


def test_resampled_plan_is_valid_and_interpolates_the_plan() -> None:
    robot = load_robot("talos")
    plan = walking_plan(robot, steps=3, dt=0.05)
    fine, index = resample_plan(plan, 0.01)
    fine.validate()
    assert fine.plan_id == plan.plan_id
    assert np.allclose(fine.q[index], plan.q) and np.allclose(fine.com[index], plan.com)
    assert np.array_equal(fine.contact_active[index], plan.contact_active)
    mid = index[3] + 2
    assert np.allclose(fine.com[mid], plan.sample(float(fine.times[mid])).com)
    # No wrench on an inactive effector.
    assert np.all(fine.forces[~fine.contact_active] == 0.0)


def test_whole_body_gains_on_a_coarse_plan_are_read_back_at_its_knots() -> None:
    robot = load_robot("solo12")
    from kd_feedback.gains import jump_plan

    plan = jump_plan(robot, dt=0.05)
    gains = compute_gains(plan, robot, GainSettings(wb_max_step_sec=0.025))
    assert gains.gains["K_q"].shape == (plan.num_knots, robot.num_joints, 2 * robot.nv)
    gains.validate()
