"""Tests of the centroidal gains (Fig. 31) on synthetic Solo12 and Talos plans."""

from __future__ import annotations

import numpy as np
import pytest

from kd_core import load_robot
from kd_feedback.gains import (
    CentroidalProblem,
    GainSettings,
    RiskSensitiveSettings,
    jump_plan,
    momentum_rate_matrix,
    risk_sensitive_gains,
    standing_plan,
    sway_plan,
    walking_plan,
)
from kd_feedback.gains.blas_threads import single_threaded_blas
from kd_feedback.gains.centroidal import CentroidalScales


@pytest.fixture(autouse=True)
def _one_blas_thread():
    with single_threaded_blas():
        yield


@pytest.fixture(scope="module")
def solo():
    return load_robot("solo12")


def gains_of(plan, robot, sigma: float = 0.0):
    problem = CentroidalProblem(plan, robot, GainSettings())
    result = risk_sensitive_gains(
        problem, problem.states, problem.controls, RiskSensitiveSettings(sigma=sigma)
    )
    return problem, result


@pytest.mark.parametrize("make", [standing_plan, sway_plan, jump_plan])
def test_synthetic_plans_satisfy_the_discrete_centroidal_dynamics(solo, make) -> None:
    plan = make(solo)
    plan.validate()
    problem = CentroidalProblem(plan, solo, GainSettings())
    defect = max(
        np.max(np.abs(problem.dynamics(k, problem.states[k], problem.controls[k]) - problem.states[k + 1]))
        for k in range(problem.horizon)
    )
    assert defect < 1e-9


@pytest.mark.parametrize(("robot_name", "make"), [("solo12", jump_plan), ("talos", walking_plan)])
def test_analytic_jacobians_match_finite_differences(robot_name: str, make) -> None:
    robot = load_robot(robot_name)
    plan = make(robot)
    problem = CentroidalProblem(plan, robot, GainSettings())
    rng = np.random.default_rng(0)
    for k in rng.choice(problem.horizon, 6, replace=False):
        x = problem.states[k] + 0.01 * rng.standard_normal(9)
        u = problem.controls[k] + rng.standard_normal(problem.control_dim)
        A, B = problem.dynamics_jacobians(k, x, u)
        A_fd, B_fd = problem.dynamics_jacobians_fd(k, x, u)
        scale = 1.0 + np.max(np.abs(A_fd))
        assert np.max(np.abs(A - A_fd)) < 1e-7 * scale
        assert np.max(np.abs(B - B_fd)) < 1e-7 * (1.0 + np.max(np.abs(B_fd)))


def test_gains_stabilize_a_perturbed_linearized_rollout_where_open_loop_does_not(solo) -> None:
    plan = sway_plan(solo, duration_sec=2.0)
    problem, result = gains_of(plan, solo)
    model = problem.linearize(problem.states, problem.controls)
    sc = CentroidalScales.of(solo.mass, GainSettings())
    weight = 1.0 / np.sqrt(sc.state_variances())
    dh0 = np.concatenate([[0.02, -0.01, 0.01], solo.mass * np.array([0.1, 0.05, -0.05]), [0.0, 0.0, 0.0]])
    closed, open_loop = dh0.copy(), dh0.copy()
    for k in range(problem.horizon):
        closed = (model.A[k] + model.B[k] @ result.L[k]) @ closed
        open_loop = model.A[k] @ open_loop
    initial = np.linalg.norm(weight * dh0)
    assert np.linalg.norm(weight * closed) < 0.02 * initial
    assert np.linalg.norm(weight * open_loop) > 10.0 * initial


def test_knot_gains_layout(solo) -> None:
    plan = jump_plan(solo)
    problem, result = gains_of(plan, solo)
    K_lambda, K_h = problem.knot_gains(result.L)
    N, E = plan.num_knots, len(plan.effectors)
    assert K_lambda.shape == (N, 6 * E, 9) and K_h.shape == (N, 6, 9)
    for j in range(N):
        assert np.allclose(K_h[j], momentum_rate_matrix(plan, solo, j) @ K_lambda[j])
        for e in range(E):
            rows = K_lambda[j, 6 * e : 6 * e + 6]
            assert np.all(rows[3:] == 0.0)  # point feet: no torque
            if not plan.contact_active[j, e]:
                assert np.all(rows == 0.0)
    flight = ~plan.contact_active.any(axis=1)
    assert flight.any() and np.all(K_h[flight] == 0.0)
    assert np.all(np.linalg.norm(K_lambda[~flight], axis=(1, 2)) > 0.0)


def test_talos_flat_feet_get_torque_gains_and_hands_none() -> None:
    talos = load_robot("talos")
    plan = walking_plan(talos, steps=3)
    problem, result = gains_of(plan, talos)
    K_lambda, _ = problem.knot_gains(result.L)
    hands = [i for i, name in enumerate(plan.effectors) if "hand" in name]
    feet = [i for i, name in enumerate(plan.effectors) if "sole" in name]
    for e in hands:
        assert np.all(K_lambda[:, 6 * e : 6 * e + 6] == 0.0)
    for e in feet:
        active = plan.contact_active[:, e]
        assert np.all(np.linalg.norm(K_lambda[active, 6 * e + 3 : 6 * e + 6], axis=(1, 2)) > 0.0)


def test_centroidal_gains_rise_with_process_noise_when_risk_averse(solo) -> None:
    plan = standing_plan(solo, duration_sec=1.0)
    norms = []
    for omega in [0.0, 1.0, 2.0, 4.0]:
        settings = GainSettings(process_noise=omega)
        problem = CentroidalProblem(plan, solo, settings)
        result = risk_sensitive_gains(
            problem, problem.states, problem.controls, RiskSensitiveSettings(sigma=1e-3, form="exact")
        )
        norms.append(np.linalg.norm(result.L[plan.num_knots // 2]))
    assert np.all(np.diff(norms) > 0.0), norms
