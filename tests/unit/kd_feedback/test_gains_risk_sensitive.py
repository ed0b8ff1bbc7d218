"""Tests of the risk-sensitive recursion (42)-(43), the EKF pass (40)-(41), TV-LQR and the box QP."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from kd_feedback.gains import (
    InvalidCovariance,
    LinearQuadraticModel,
    RiskSensitiveBreakdown,
    RiskSensitiveSettings,
    certainty_equivalent_backward_pass,
    compute_estimator_gains,
    largest_admissible_sigma,
    risk_sensitive_backward_pass,
    solve_box_qp,
    solve_risk_sensitive,
    tv_lqr,
    validate_covariance,
)
from kd_feedback.gains.backward_pass import BreakdownDetected
from kd_feedback.gains.problem import CostExpansion, OptimalControlProblem


def lti_model(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, N: int,
    omega: float = 0.0, gamma: float = 0.0, sigma0: float = 0.0, QN: np.ndarray | None = None,
) -> LinearQuadraticModel:  # fmt: skip
    n, m = B.shape
    return LinearQuadraticModel(
        A=np.tile(A, (N, 1, 1)), B=np.tile(B, (N, 1, 1)), F=np.tile(np.eye(n), (N, 1, 1)),
        process_factor=np.tile(np.sqrt(omega) * np.eye(n), (N, 1, 1)),
        measurement_factor=np.tile(np.sqrt(gamma) * np.eye(n), (N, 1, 1)),
        q=np.zeros(N + 1), qx=np.zeros((N + 1, n)),
        Qxx=np.concatenate([np.tile(Q, (N, 1, 1)), (Q if QN is None else QN)[None]]),
        qu=np.zeros((N, m)), Pxu=np.zeros((N, n, m)), Ruu=np.tile(R, (N, 1, 1)), Sigma0=sigma0 * np.eye(n),
    )  # fmt: skip


def random_ltv_model(
    seed: int, N: int = 30, n: int = 4, m: int = 2, gamma: float = 0.1
) -> LinearQuadraticModel:
    rng = np.random.default_rng(seed)
    A = np.eye(n) + 0.2 * rng.standard_normal((N, n, n))
    B = rng.standard_normal((N, n, m))
    F = rng.standard_normal((N, 3, n))
    Qh = rng.standard_normal((N + 1, n, n))
    Rh = rng.standard_normal((N, m, m))
    P = 0.1 * rng.standard_normal((N, n, m))
    Q = np.einsum("kij,klj->kil", Qh, Qh) + np.eye(n)
    R = np.einsum("kij,klj->kil", Rh, Rh) + np.eye(m)
    return LinearQuadraticModel(
        A=A, B=B, F=F, process_factor=0.3 * rng.standard_normal((N, n, 2)),
        measurement_factor=np.sqrt(gamma) * rng.standard_normal((N, 3, 3)),
        q=np.zeros(N + 1), qx=rng.standard_normal((N + 1, n)), Qxx=Q, qu=rng.standard_normal((N, m)), Pxu=P,
        Ruu=R, Sigma0=0.5 * np.eye(n),
    )  # fmt: skip


DOUBLE_INTEGRATOR = (np.array([[1.0, 0.1], [0.0, 1.0]]), np.array([[0.005], [0.1]]))


# --- sigma = 0: separation principle and Riccati -------------------------------------------------
@pytest.mark.parametrize("gamma", [0.0, 1e-3, 0.1, 10.0])
@pytest.mark.parametrize("seed", [0, 1])
def test_sigma_zero_equals_tv_lqr_for_any_measurement_noise(gamma: float, seed: int) -> None:
    model = random_ltv_model(seed, gamma=gamma)
    est = compute_estimator_gains(model)
    bp = risk_sensitive_backward_pass(model, est.K, 0.0)
    L_lqr, S_lqr = tv_lqr(model.A, model.B, model.Qxx[:-1], model.Ruu, model.Qxx[-1], P=model.Pxu)
    n = model.state_dim
    # Equal up to round-off. The individual blocks of S can be much larger than their sum (here up
    # to 1e9 when the random F leaves unstable modes unobservable), so the round-off scales with them.
    roundoff = 1e-15 * np.max(np.abs(bp.S))
    assert np.max(np.abs(bp.L - L_lqr)) < 1e-10 * (1 + np.max(np.abs(L_lqr))) + roundoff
    # The sum of the four blocks of the extended value Hessian follows the Riccati recursion.
    M = bp.S[:, :n, :n] + bp.S[:, :n, n:] + bp.S[:, n:, :n] + bp.S[:, n:, n:]
    assert np.max(np.abs(M - S_lqr)) < 1e-9 * (1 + np.max(np.abs(S_lqr))) + 100 * roundoff
    ce = certainty_equivalent_backward_pass(model)
    assert np.max(np.abs(ce.L - bp.L)) < 1e-10 * (1 + np.max(np.abs(L_lqr))) + roundoff
    assert np.max(np.abs(ce.l - bp.l)) < 1e-9 * (1 + np.max(np.abs(bp.l))) + 100 * roundoff


def test_tv_lqr_matches_explicit_riccati_recursion() -> None:
    A, B = DOUBLE_INTEGRATOR
    Q, R, QN = np.diag([1.0, 0.1]), np.array([[0.01]]), np.diag([10.0, 1.0])
    L, S = tv_lqr(A, B, Q, R, QN, horizon=20)
    P = QN.copy()
    for k in range(19, -1, -1):
        K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        assert np.allclose(L[k], -K, atol=1e-12)
        P = Q + A.T @ P @ A - A.T @ P @ B @ K
        assert np.allclose(S[k], P, atol=1e-10)


@pytest.mark.parametrize("gamma", [0.0, 1.0])
def test_long_horizon_converges_to_discrete_are(gamma: float) -> None:
    A, B = DOUBLE_INTEGRATOR
    Q, R = np.diag([1.0, 0.1]), np.array([[0.01]])
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    model = lti_model(A, B, Q, R, N=600, omega=0.01, gamma=gamma, sigma0=0.1, QN=Q)
    bp = risk_sensitive_backward_pass(model, compute_estimator_gains(model).K, 0.0)
    n = 2
    M0 = bp.S[0, :n, :n] + bp.S[0, :n, n:] + bp.S[0, n:, :n] + bp.S[0, n:, n:]
    assert np.max(np.abs(M0 - P)) < 1e-8 * np.max(np.abs(P))
    assert np.max(np.abs(bp.L[0] + K)) < 1e-8 * np.max(np.abs(K))


def test_estimator_converges_to_steady_state_kalman_gain() -> None:
    A, B = DOUBLE_INTEGRATOR
    model = lti_model(A, B, np.eye(2), np.eye(1), N=400, omega=0.02, gamma=0.5, sigma0=1.0)
    est = compute_estimator_gains(model)
    W, V = 0.02 * np.eye(2), 0.5 * np.eye(2)
    Sigma = scipy.linalg.solve_discrete_are(A.T, np.eye(2), W, V)  # prior covariance of the predictor
    K = A @ Sigma @ np.linalg.inv(Sigma + V)
    assert np.allclose(est.Sigma[-1], Sigma, rtol=1e-8, atol=1e-12)
    assert np.allclose(est.K[-1], K, rtol=1e-8, atol=1e-12)


# --- sigma != 0 ------------------------------------------------------------------------------------
def test_gains_rise_with_process_noise_on_double_integrator() -> None:
    A, B = DOUBLE_INTEGRATOR
    norms = []
    for omega in [0.0, 0.002, 0.004, 0.008, 0.016]:
        model = lti_model(A, B, np.diag([1.0, 0.1]), np.array([[0.01]]), N=50, omega=omega)
        bp = risk_sensitive_backward_pass(model, compute_estimator_gains(model).K, 1.0, "exact")
        norms.append(np.linalg.norm(bp.L[0]))
    assert np.all(np.diff(norms) > 0.0), norms


def test_first_order_and_exact_forms_agree_to_second_order_in_sigma() -> None:
    model = random_ltv_model(3, gamma=0.2)
    est = compute_estimator_gains(model)
    base = risk_sensitive_backward_pass(model, est.K, 0.0).L
    errors = []
    for sigma in [1e-3, 2e-3]:
        first = risk_sensitive_backward_pass(model, est.K, sigma, "first_order").L
        exact = risk_sensitive_backward_pass(model, est.K, sigma, "exact").L
        assert np.max(np.abs(first - base)) > 0.0
        errors.append(np.max(np.abs(first - exact)))
    # O(sigma^2): doubling sigma multiplies the difference by about 4.
    assert 3.0 < errors[1] / errors[0] < 5.0


def test_breakdown_is_detected_with_the_largest_admissible_sigma() -> None:
    A, B = DOUBLE_INTEGRATOR
    model = lti_model(A, B, np.diag([100.0, 1.0]), np.array([[0.01]]), N=50, omega=0.5, gamma=0.1, sigma0=0.1)
    est = compute_estimator_gains(model)
    for form in ("first_order", "exact"):
        with pytest.raises(BreakdownDetected):
            risk_sensitive_backward_pass(model, est.K, 100.0, form)
        sigma_max = largest_admissible_sigma(model, est, 100.0, RiskSensitiveSettings(form=form))
        assert 0.0 < sigma_max < 100.0
        bp = risk_sensitive_backward_pass(model, est.K, 0.999 * sigma_max, form)
        assert np.all(np.isfinite(bp.L)) and np.all(np.isfinite(bp.S))
        with pytest.raises(BreakdownDetected):
            risk_sensitive_backward_pass(model, est.K, 1.01 * sigma_max, form)


class ScalarProblem(OptimalControlProblem):
    """x+ = x + u + noise, cost x^2 + 0.1 u^2, x0 = 1 (linear, for the solver loop)."""

    state_dim = 1
    control_dim = 1
    horizon = 20

    def __init__(self, omega: float, gamma: float = 0.0, bad_omega: np.ndarray | None = None) -> None:
        self.x0 = np.array([1.0])
        self.omega = omega
        self.gamma = gamma
        self.bad_omega = bad_omega

    def dynamics(self, k: int, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return x + u

    def process_noise(self, k: int, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.bad_omega is not None:
            return np.eye(1, self.bad_omega.shape[0]), self.bad_omega
        return np.eye(1), np.array([[self.omega]])

    def measurement_noise(self, k: int, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.eye(1), np.array([[self.gamma]])

    def running_cost(self, k: int, x: np.ndarray, u: np.ndarray) -> float:
        return float(x @ x + 0.1 * u @ u)

    def running_cost_expansion(self, k: int, x: np.ndarray, u: np.ndarray) -> CostExpansion:
        return CostExpansion(
            self.running_cost(k, x, u), 2 * x, 0.2 * u, 2 * np.eye(1), np.zeros((1, 1)), 0.2 * np.eye(1)
        )

    def final_cost(self, x: np.ndarray) -> float:
        return float(10 * x @ x)

    def final_cost_expansion(self, x: np.ndarray) -> CostExpansion:
        return CostExpansion(
            self.final_cost(x), 20 * x, np.zeros(0), 20 * np.eye(1), np.zeros((1, 0)), np.zeros((0, 0))
        )


def test_solver_breakdown_error_names_sigma_and_sigma_max() -> None:
    with pytest.raises(RiskSensitiveBreakdown) as info:
        solve_risk_sensitive(ScalarProblem(omega=1.0), RiskSensitiveSettings(sigma=50.0))
    err = info.value
    assert err.sigma == 50.0 and 0.0 < err.sigma_max < 50.0
    assert "sigma=50" in str(err) and f"sigma_max={err.sigma_max:.6g}" in str(err)
    result = solve_risk_sensitive(ScalarProblem(omega=1.0), RiskSensitiveSettings(sigma=0.9 * err.sigma_max))
    assert np.all(np.isfinite(result.L)) and result.converged


def test_solver_on_linear_problem_converges_in_one_step_to_lqr() -> None:
    result = solve_risk_sensitive(ScalarProblem(omega=0.0), RiskSensitiveSettings())
    L, _ = tv_lqr(np.eye(1), np.eye(1), 2 * np.eye(1), 0.2 * np.eye(1), 20 * np.eye(1), horizon=20)
    assert result.converged and result.iterations <= 2
    assert np.allclose(result.L, L, atol=1e-10)
    assert np.max(np.abs(result.l)) < 1e-8


# --- bad input -------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("matrix", "message"),
    [
        (np.array([[1.0, 0.5], [0.0, 1.0]]), "not symmetric"),
        (np.array([[1.0, 0.0], [0.0, -0.1]]), "not positive semi-definite"),
        (np.eye(3), "expected (2, 2)"),
        (np.array([[np.nan, 0.0], [0.0, 1.0]]), "NaN or inf"),
    ],
)
def test_bad_covariances_raise_clear_errors(matrix: np.ndarray, message: str) -> None:
    with pytest.raises(InvalidCovariance, match=message.replace("(", r"\(").replace(")", r"\)")):
        validate_covariance("Omega", matrix, 2)


def test_problem_with_bad_covariance_raises_before_any_numbers() -> None:
    with pytest.raises(InvalidCovariance, match="process noise covariance Omega at step 0"):
        solve_risk_sensitive(ScalarProblem(omega=0.0, bad_omega=np.array([[-1.0]])))
    with pytest.raises(InvalidCovariance, match="not symmetric"):
        solve_risk_sensitive(ScalarProblem(omega=0.0, bad_omega=np.array([[1.0, 2.0], [0.0, 1.0]])))


# --- box QP ------------------------------------------------------------------------------------------
def test_box_qp_satisfies_kkt_conditions() -> None:
    rng = np.random.default_rng(7)
    for _ in range(20):
        Hh = rng.standard_normal((3, 3))
        H = Hh @ Hh.T + 0.1 * np.eye(3)
        g = 3.0 * rng.standard_normal(3)
        lower, upper = -np.ones(3), np.ones(3)
        res = solve_box_qp(H, g, lower, upper)
        x = res.x
        assert np.all(x >= lower - 1e-9) and np.all(x <= upper + 1e-9)
        grad = H @ x + g
        # Free controls: zero gradient; clamped ones: gradient pushing outward.
        assert np.all(np.abs(grad[res.free]) < 1e-6)
        clamped = ~res.free
        assert np.all((grad[clamped] > 0) == (x[clamped] <= lower[clamped] + 1e-6))


class WrongNoiseShapeProblem(ScalarProblem):
    def process_noise(self, k: int, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.ones((2, 1)), np.eye(1)  # C has 2 rows for a 1-state system


def test_wrong_noise_matrix_dimensions_raise_invalid_plan() -> None:
    from kd_core import InvalidPlan

    with pytest.raises(
        InvalidPlan, match=r"process noise matrix C at step 0 has shape \(2, 1\), expected \(1, nw\)"
    ):
        solve_risk_sensitive(WrongNoiseShapeProblem(omega=0.0))


def test_model_validation_names_the_bad_array() -> None:
    import dataclasses

    from kd_core import InvalidPlan

    A, B = DOUBLE_INTEGRATOR
    model = lti_model(A, B, np.eye(2), np.eye(1), N=5)
    with pytest.raises(InvalidPlan, match="Ruu has shape"):
        dataclasses.replace(model, Ruu=np.zeros((5, 2, 2))).validate()
    with pytest.raises(InvalidPlan, match="A holds NaN"):
        dataclasses.replace(model, A=np.full((5, 2, 2), np.nan)).validate()


@pytest.mark.parametrize("sigma", [0.0, 0.2, -0.5])
def test_exact_merit_equals_monte_carlo_risk_sensitive_cost(sigma: float) -> None:
    r"""The merit of the exact form is :math:`\tfrac1\sigma \log E[e^{\sigma J}]` of the closed loop
    (true system, EKF of (40)-(41), policy u = L x_hat), here estimated from 400k seeded rollouts."""
    A, B, Q, R, QN, omega, gamma, N = 1.0, 1.0, 1.0, 0.5, 2.0, 0.2, 0.3, 8
    model = LinearQuadraticModel(
        A=np.full((N, 1, 1), A), B=np.full((N, 1, 1), B), F=np.ones((N, 1, 1)),
        process_factor=np.full((N, 1, 1), np.sqrt(omega)), measurement_factor=np.full((N, 1, 1), np.sqrt(gamma)),
        q=np.zeros(N + 1), qx=np.zeros((N + 1, 1)), Qxx=np.concatenate([np.full((N, 1, 1), Q), [[[QN]]]]),
        qu=np.zeros((N, 1)), Pxu=np.zeros((N, 1, 1)), Ruu=np.full((N, 1, 1), R), Sigma0=np.zeros((1, 1)),
    )  # fmt: skip
    est = compute_estimator_gains(model)
    bp = risk_sensitive_backward_pass(model, est.K, sigma, "exact")
    rng = np.random.default_rng(0)
    samples = 400_000
    x = np.zeros(samples)
    xh = np.zeros(samples)
    J = np.zeros(samples)
    for k in range(N):
        u = bp.L[k, 0, 0] * xh
        J += 0.5 * Q * x**2 + 0.5 * R * u**2
        w = np.sqrt(omega) * rng.standard_normal(samples)
        g = np.sqrt(gamma) * rng.standard_normal(samples)
        K = est.K[k, 0, 0]
        x, xh = A * x + B * u + w, A * xh + B * u + K * (x - xh) + K * g
    J += 0.5 * QN * x**2
    if sigma == 0.0:
        estimate = float(np.mean(J))
    else:
        estimate = float(np.log(np.mean(np.exp(sigma * J))) / sigma)
    assert abs(estimate - bp.merit) < 0.02 * bp.merit, (estimate, bp.merit)


class ConcaveControlProblem(ScalarProblem):
    """ScalarProblem with a control cost of -100 u^2: H = R + B^T S B stays indefinite."""

    def running_cost(self, k: int, x: np.ndarray, u: np.ndarray) -> float:
        return float(x @ x - 100.0 * u @ u)

    def running_cost_expansion(self, k: int, x: np.ndarray, u: np.ndarray) -> CostExpansion:
        return CostExpansion(
            self.running_cost(k, x, u), 2 * x, -200.0 * u, 2 * np.eye(1), np.zeros((1, 1)), -200.0 * np.eye(1)
        )


def test_indefinite_hessian_fails_naming_the_knot_and_the_largest_lambda() -> None:
    from kd_core.errors import SolverFailed
    from kd_feedback.gains import risk_sensitive_gains

    problem = ConcaveControlProblem(omega=0.0)
    settings = RiskSensitiveSettings(regularization_max=1.0)
    with pytest.raises(SolverFailed, match=r"^H \+ lambda I indefinite at knot \d+ up to lambda=1$") as info:
        solve_risk_sensitive(problem, settings)
    assert info.value.__cause__ is None and info.value.__suppress_context__
    controls = np.zeros((problem.horizon, 1))
    with pytest.raises(SolverFailed, match=r"^H \+ lambda I indefinite at knot \d+ up to lambda=1$"):
        risk_sensitive_gains(problem, problem.rollout(controls), controls, settings)
