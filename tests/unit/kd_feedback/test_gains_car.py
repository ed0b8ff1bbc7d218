"""Tests of the car-parking problem (Sec. 5.6.2, parameters of [31]) and the box-QP control step."""

from __future__ import annotations

import numpy as np
import pytest

from kd_feedback.gains import (
    CarParkingProblem,
    RiskSensitiveResult,
    RiskSensitiveSettings,
    compute_estimator_gains,
    risk_sensitive_backward_pass,
    solve_risk_sensitive,
)
from kd_feedback.gains.blas_threads import single_threaded_blas
from kd_feedback.gains.finite_differences import gradient, jacobian


@pytest.fixture(scope="module")
def solved() -> tuple[CarParkingProblem, RiskSensitiveResult]:
    problem = CarParkingProblem()
    with single_threaded_blas():
        return problem, solve_risk_sensitive(problem, RiskSensitiveSettings(max_iterations=10))


def test_analytic_dynamics_jacobians_match_finite_differences() -> None:
    problem = CarParkingProblem()
    rng = np.random.default_rng(0)
    for _ in range(10):
        x = np.array([rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-4, 4), rng.uniform(-3, 3)])
        u = np.array([rng.uniform(-0.5, 0.5), rng.uniform(-2, 2)])
        A, B = problem.dynamics_jacobians(0, x, u)
        A_fd, B_fd = problem.dynamics_jacobians_fd(0, x, u)
        assert np.max(np.abs(A - A_fd)) < 1e-8 and np.max(np.abs(B - B_fd)) < 1e-8


def test_cost_expansions_match_finite_differences() -> None:
    problem = CarParkingProblem()
    x, u = np.array([0.3, -0.2, 1.0, 0.5]), np.array([0.1, -0.4])
    e = problem.running_cost_expansion(0, x, u)
    assert np.allclose(e.qx, gradient(lambda y: problem.running_cost(0, y, u), x), atol=1e-8)
    assert np.allclose(e.qu, gradient(lambda v: problem.running_cost(0, x, v), u), atol=1e-8)
    assert np.allclose(e.Qxx, jacobian(lambda y: problem.running_cost_expansion(0, y, u).qx, x), atol=1e-6)
    f = problem.final_cost_expansion(x)
    assert np.allclose(f.qx, gradient(problem.final_cost, x), atol=1e-8)
    assert np.allclose(f.Qxx, jacobian(lambda y: problem.final_cost_expansion(y).qx, x), atol=1e-5)


def test_solver_reduces_the_cost_and_keeps_the_nominal_within_bounds(solved) -> None:
    problem, result = solved
    initial = problem.total_cost(problem.rollout(problem.initial_controls()), problem.initial_controls())
    assert result.cost < 0.9 * initial
    assert np.all(result.controls >= problem.control_lower - 1e-12)
    assert np.all(result.controls <= problem.control_upper + 1e-12)
    assert np.all(np.diff(result.merit_history) < 0.0)
    assert np.all(np.isfinite(result.L))
    # The returned gains are those of the local problem, not of the line-search regularization.
    assert result.regularization == 0.0


def test_gains_are_restricted_to_the_free_controls(solved) -> None:
    problem, result = solved
    clamped = ~result.free
    assert clamped.any() and result.free.any()
    assert np.all(result.L[clamped] == 0.0)
    # A clamped control of the box-QP step sits on a bound (u_n + l, the control of the next nominal).
    u = result.controls + result.l
    on_bound = np.isclose(u, problem.control_lower) | np.isclose(u, problem.control_upper)
    assert np.all(on_bound[clamped])


def test_constrained_gains_keep_saturated_controls_on_their_bounds(solved) -> None:
    """Under perturbations, u = u_n + L dx never pushes a clamped control past its bound (its gain
    row is zero), while the unconstrained gains of the same nominal do."""
    problem, result = solved
    model = problem.linearize(result.states, result.controls)
    unconstrained = risk_sensitive_backward_pass(model, compute_estimator_gains(model).K, 0.0).L
    clamped = ~result.free
    rng = np.random.default_rng(1)

    def clamped_violation(L: np.ndarray) -> float:
        worst = 0.0
        for _ in range(3):
            x = problem.x0 + 1e-3 * rng.standard_normal(4)
            for k in range(problem.horizon):
                u = result.controls[k] + L[k] @ (x - result.states[k])
                excess = np.maximum(u - problem.control_upper, 0.0) + np.maximum(
                    problem.control_lower - u, 0.0
                )
                worst = max(worst, float(np.max(excess[clamped[k]], initial=0.0)))
                x = problem.dynamics(k, x, problem.clip_controls(u))
        return worst

    assert clamped_violation(result.L) == 0.0
    assert clamped_violation(unconstrained) > 1e-6
