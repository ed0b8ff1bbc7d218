"""Tests of the 2-DOF arm via-point problem (Sec. 5.6.1) and the noise studies of Fig. 34."""

from __future__ import annotations

import numpy as np
import pytest

from kd_feedback.gains import (
    RiskSensitiveBreakdown,
    RiskSensitiveSettings,
    TwoLinkArmProblem,
    solve_risk_sensitive,
)
from kd_feedback.gains.arm import task_jacobian, task_state
from kd_feedback.gains.blas_threads import single_threaded_blas
from kd_feedback.gains.diagnostics import noise_terms
from kd_feedback.gains.finite_differences import gradient, jacobian


@pytest.fixture(autouse=True)
def _one_blas_thread():
    with single_threaded_blas():
        yield


def via_gains(
    sigma: float, form: str = "exact", process_noise: float = 0.0, measurement_noise: float = 0.0
) -> list[float]:
    problem = TwoLinkArmProblem(process_noise=process_noise, measurement_noise=measurement_noise)
    result = solve_risk_sensitive(problem, RiskSensitiveSettings(sigma=sigma, form=form))
    assert result.converged, result.status
    return problem.gain_norms_at_viapoints(result.L)[:3]


def test_analytic_dynamics_jacobians_match_finite_differences() -> None:
    problem = TwoLinkArmProblem()
    rng = np.random.default_rng(0)
    for _ in range(5):
        x = np.concatenate([rng.uniform(-2, 2, 2), rng.uniform(-3, 3, 2)])
        u = rng.uniform(-5, 5, 2)
        A, B = problem.dynamics_jacobians(0, x, u)
        A_fd, B_fd = problem.dynamics_jacobians_fd(0, x, u)
        assert np.max(np.abs(A - A_fd)) < 1e-8
        assert np.max(np.abs(B - B_fd)) < 1e-8


def test_cost_gradients_and_task_jacobian_match_finite_differences() -> None:
    problem = TwoLinkArmProblem()
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.uniform(-2, 2, 2), rng.uniform(-3, 3, 2)])
    u = rng.uniform(-5, 5, 2)
    assert np.max(np.abs(task_jacobian(x) - jacobian(task_state, x))) < 1e-8
    k = problem.via_knots[0]
    e = problem.running_cost_expansion(k, x, u)
    assert np.allclose(e.qx, gradient(lambda y: problem.running_cost(k, y, u), x), rtol=1e-6, atol=1e-6)
    assert np.allclose(e.qu, gradient(lambda v: problem.running_cost(k, x, v), u), rtol=1e-6, atol=1e-9)
    f = problem.final_cost_expansion(x)
    assert np.allclose(f.qx, gradient(problem.final_cost, x), rtol=1e-6, atol=1e-6)
    # Gauss-Newton Hessians are PSD.
    assert np.min(np.linalg.eigvalsh(e.Qxx)) > -1e-9 and np.min(np.linalg.eigvalsh(f.Qxx)) > -1e-9


def test_risk_neutral_solution_passes_through_the_via_points() -> None:
    problem = TwoLinkArmProblem()
    result = solve_risk_sensitive(problem, RiskSensitiveSettings())
    assert result.converged
    for knot, target in zip(problem.via_knots, problem.via_targets):
        assert np.linalg.norm(task_state(result.states[knot])[:2] - target[:2]) < 1e-2
    assert np.linalg.norm(task_state(result.states[-1])[:2] - problem.goal[:2]) < 1e-2
    assert result.merit_history[-1] <= result.merit_history[0]


@pytest.mark.parametrize("form", ["first_order", "exact"])
def test_gains_rise_strictly_with_process_noise_at_the_via_points(form: str) -> None:
    """Fig. 34 (centre): sigma = 1, process noise omega in 5 levels (first via point: +34 % first order,
    +41 % exact; omega = 1e-2 breaks down)."""
    levels = [0.0, 5e-4, 1e-3, 1.5e-3, 2e-3]
    norms = np.array([via_gains(1.0, form, process_noise=w) for w in levels])  # (levels, 3 via points)
    assert np.all(np.diff(norms, axis=0) > 0.0), norms
    assert np.all(norms[-1] > 1.2 * norms[0])  # a visible effect, not round-off


def test_sigma_zero_gains_do_not_depend_on_measurement_noise_on_the_arm() -> None:
    reference = via_gains(0.0, process_noise=1e-3, measurement_noise=0.0)
    for gamma in [1e-3, 1e-1]:
        assert np.allclose(via_gains(0.0, process_noise=1e-3, measurement_noise=gamma), reference, rtol=1e-9)


def test_measured_measurement_noise_trend_on_the_arm() -> None:
    r"""Pins the measured Fig. 34 (right) behaviour of the faithful algorithm (see the benchmark).

    Iterated and nonlinear, nominal re-optimized at every level, exact form, process noise
    omega = 1e-3, Sigma_0 = 0. The thesis's "lower gains under measurement noise" is *not*
    reproduced at the via points, for either sign of sigma:

    - risk averse (sigma = 1): the via-point gains rise strictly but weakly with Gamma (about 0.1 %
      from Gamma = 0 to 3e-4), and Gamma = 1e-3 breaks down (sigma_max about 0.88).
    - risk seeking (sigma = -1): no breakdown; the via-point gains also rise, by about 0.5 % up to
      Gamma = 1e-2.
    - sigma = 0: no effect at all (separation; ``test_sigma_zero_gains_do_not_depend...``).

    Which terms drive it (``diagnostics.noise_terms``, checked in the next test): Gamma reaches the
    gains only through M-hat = M + sigma r_x^T alpha r_x + sigma r_xh^T beta r_xh. The direct term
    with beta = K D Gamma D^T K^T stays below 1 % of the process term (the Kalman gain shrinks as
    Gamma grows, so beta stays small); the x-x_hat coupling blocks of S make the x rows r_x grow
    as the estimate degrades, and the process term that they weight moves the gains. Gain norms
    are the peaks of ||L_k|| on the approach to each via point (``gain_norms_at_viapoints``).
    """
    levels = [0.0, 1e-5, 1e-4, 3e-4]
    averse = np.array([via_gains(1.0, process_noise=1e-3, measurement_noise=g) for g in levels])
    assert np.all(np.diff(averse, axis=0) > 0.0), averse
    assert np.all(averse[-1] < 1.02 * averse[0])
    with pytest.raises(RiskSensitiveBreakdown) as info:
        via_gains(1.0, process_noise=1e-3, measurement_noise=1e-3)
    assert 0.5 < info.value.sigma_max < 1.0
    seeking = np.array(
        [via_gains(-1.0, process_noise=1e-3, measurement_noise=g) for g in (0.0, 1e-4, 1e-3, 1e-2)]
    )
    assert np.all(np.diff(seeking, axis=0) > 0.0), seeking
    assert np.all(seeking[-1] < 1.01 * seeking[0])


def test_measurement_noise_acts_through_the_process_term_not_beta() -> None:
    """The decomposition behind the pinned trend, at the second via point (sigma = 1)."""
    values = []
    for gamma in (0.0, 3e-4):
        problem = TwoLinkArmProblem(process_noise=1e-3, measurement_noise=gamma)
        result = solve_risk_sensitive(problem, RiskSensitiveSettings(sigma=1.0, form="exact"))
        model = problem.linearize(result.states, result.controls)
        values.append(noise_terms(model, result.K, result.S, problem.via_knots[1], 1.0))
    assert values[0].beta_norm == 0.0
    assert values[1].beta_norm < 0.01 * values[1].alpha_norm
    assert values[1].alpha_norm > 1.05 * values[0].alpha_norm


def test_breakdown_on_the_arm_names_sigma_max_and_below_it_the_solve_succeeds() -> None:
    with pytest.raises(RiskSensitiveBreakdown) as info:
        solve_risk_sensitive(
            TwoLinkArmProblem(process_noise=1e-2), RiskSensitiveSettings(sigma=1.0, form="exact")
        )
    sigma_max = info.value.sigma_max
    assert 0.0 < sigma_max < 1.0 and "sigma_max=" in str(info.value)
    result = solve_risk_sensitive(
        TwoLinkArmProblem(process_noise=1e-2),
        RiskSensitiveSettings(sigma=0.5 * sigma_max, form="exact", max_iterations=5),
    )
    assert np.all(np.isfinite(result.L)) and result.merit <= result.merit_history[0]
