"""Tests of the whole-body gains (Fig. 32): pinocchio linearization and K_q."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from kd_core import load_robot
from kd_feedback.gains import (
    GainSettings,
    RiskSensitiveSettings,
    WholeBodyProblem,
    risk_sensitive_gains,
    standing_plan,
    sway_plan,
    walking_plan,
)
from kd_feedback.gains.blas_threads import single_threaded_blas
from kd_feedback.gains.finite_differences import jacobian


@pytest.fixture(autouse=True)
def _one_blas_thread():
    with single_threaded_blas():
        yield


def gains_of(problem: WholeBodyProblem, sigma: float = 0.0):
    states = np.zeros((problem.horizon + 1, problem.state_dim))
    return risk_sensitive_gains(problem, states, problem.controls, RiskSensitiveSettings(sigma=sigma))


@pytest.mark.parametrize(("robot_name", "make"), [("solo12", sway_plan), ("talos", walking_plan)])
def test_analytic_linearization_matches_finite_differences(robot_name: str, make) -> None:
    robot = load_robot(robot_name)
    plan = make(robot)
    problem = WholeBodyProblem(plan, robot, GainSettings())
    rng = np.random.default_rng(0)
    for k in (3, plan.num_knots // 2):
        x = 1e-2 * rng.standard_normal(problem.state_dim)
        u = problem.controls[k] + 0.1 * rng.standard_normal(problem.control_dim)
        A, B = problem.dynamics_jacobians(k, x, u)
        A_fd, B_fd = problem.dynamics_jacobians_fd(k, x, u)
        assert np.max(np.abs(A - A_fd)) < 1e-6 * (1.0 + np.max(np.abs(A_fd)))
        assert np.max(np.abs(B - B_fd)) < 1e-6 * (1.0 + np.max(np.abs(B_fd)))


def test_contact_force_derivative_matches_finite_differences() -> None:
    robot = load_robot("talos")
    plan = walking_plan(robot)
    problem = WholeBodyProblem(plan, robot, GainSettings())
    k = 5
    rng = np.random.default_rng(1)
    q = pin.integrate(robot.model, plan.q[k], 0.05 * rng.standard_normal(robot.nv))
    w = problem.controls[k, problem.nj + 6 :] + 10.0 * rng.standard_normal(6 * problem.E) * problem.masks[k]
    analytic = problem._contact_force_derivative(k, q, w)
    numeric = jacobian(
        lambda d: problem._contact_generalized_force(k, pin.integrate(robot.model, q, d), w),
        np.zeros(robot.nv),
    )
    assert np.max(np.abs(analytic - numeric)) < 1e-6 * (1.0 + np.max(np.abs(numeric)))


def test_nominal_torques_reproduce_the_plan_accelerations() -> None:
    robot = load_robot("solo12")
    plan = sway_plan(robot)
    problem = WholeBodyProblem(plan, robot, GainSettings())
    data = robot.model.createData()
    for k in (0, 50, 150):
        q, v, tau = problem._split(k, np.zeros(problem.state_dim), problem.controls[k])
        w = problem.controls[k, problem.nj + 6 :] * problem.masks[k]
        a = pin.aba(robot.model, data, q, v, tau + problem._contact_generalized_force(k, q, w))
        assert np.allclose(a, plan.a[k], atol=1e-8)
    # The planned wrenches balance the plan: the base slack of the nominal is small against m g.
    assert np.max(np.abs(problem.controls[:, problem.nj : problem.nj + 6])) < 0.05 * robot.mass * 9.81


def test_whole_body_gains_stabilize_the_linearized_standing_robot() -> None:
    robot = load_robot("solo12")
    plan = standing_plan(robot, duration_sec=1.5)
    problem = WholeBodyProblem(plan, robot, GainSettings())
    result = gains_of(problem)
    model = problem.linearize(np.zeros((problem.horizon + 1, problem.state_dim)), problem.controls)
    rng = np.random.default_rng(2)
    dx0 = np.concatenate([0.02 * rng.standard_normal(robot.nv), 0.2 * rng.standard_normal(robot.nv)])
    closed, open_loop = dx0.copy(), dx0.copy()
    for k in range(problem.horizon):
        closed = (model.A[k] + model.B[k] @ result.L[k]) @ closed
        open_loop = model.A[k] @ open_loop
    assert np.linalg.norm(closed) < 0.05 * np.linalg.norm(dx0)
    assert np.linalg.norm(open_loop) > np.linalg.norm(dx0)
    K_q = problem.knot_gains(result.L)
    assert K_q.shape == (plan.num_knots, robot.num_joints, 2 * robot.nv)
    # The heavily penalized slack hardly moves compared with the joint torques.
    slack = result.L[:, problem.nj : problem.nj + 6]
    assert np.max(np.abs(slack)) * 1e6 < np.max(np.abs(result.L[:, : problem.nj])) * robot.mass * 9.81


def test_noise_on_selected_joints_changes_only_risk_sensitive_gains() -> None:
    robot = load_robot("solo12")
    plan = standing_plan(robot, duration_sec=0.5)
    legs = ("HFE", "KFE")
    all_joints = WholeBodyProblem(plan, robot, GainSettings(wb_process_noise=50.0))
    selected = WholeBodyProblem(plan, robot, GainSettings(wb_process_noise=50.0, noise_joints=legs))
    assert np.allclose(gains_of(all_joints).L, gains_of(selected).L)
    L_all = gains_of(all_joints, sigma=1e-4).L
    L_sel = gains_of(selected, sigma=1e-4).L
    assert not np.allclose(L_all, L_sel)
    diag = selected._noise_diag(1.0)[6 : robot.nv]
    names = robot.joint_names
    assert all(
        (d == 1.0 * selected.position_scale[6 + i] ** 2) == any(p in names[i] for p in legs)
        for i, d in enumerate(diag)
    )
