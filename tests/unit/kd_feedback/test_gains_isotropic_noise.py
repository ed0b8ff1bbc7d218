"""Noise levels of the reference problems (arm, car) and the final-cost expansion shape."""

from __future__ import annotations

import numpy as np
import pytest

from kd_feedback.gains import CarParkingProblem, CostExpansion, TwoLinkArmProblem

PROBLEMS = [TwoLinkArmProblem, CarParkingProblem]


@pytest.mark.parametrize("problem_type", PROBLEMS)
def test_levels_scale_identities(problem_type: type) -> None:
    problem = problem_type(process_noise=1e-3, measurement_noise=2e-3, initial_covariance=3e-3)
    n = problem.state_dim
    x, u = problem.x0, np.zeros(problem.control_dim)
    C, Omega = problem.process_noise(0, x, u)
    D, Gamma = problem.measurement_noise(0, x, u)
    assert C.shape == (n, n) and np.allclose(Omega, 1e-3 * np.eye(n))
    assert np.array_equal(D, np.eye(n)) and np.allclose(Gamma, 2e-3 * np.eye(n))
    assert np.allclose(problem.initial_covariance(), 3e-3 * np.eye(n))


@pytest.mark.parametrize("problem_type", PROBLEMS)
@pytest.mark.parametrize("field", ["process_noise", "measurement_noise", "initial_covariance"])
@pytest.mark.parametrize("value", [-1e-3, float("nan"), float("inf")])
def test_bad_levels_name_the_field(problem_type: type, field: str, value: float) -> None:
    with pytest.raises(ValueError, match=rf"^{field}={value} must be finite and >= 0$"):
        problem_type(**{field: value})


@pytest.mark.parametrize("problem_type", PROBLEMS)
def test_final_expansion_has_empty_control_terms(problem_type: type) -> None:
    problem = problem_type()
    n = problem.state_dim
    expansion = problem.final_cost_expansion(problem.x0 + 0.1)
    assert expansion.value == pytest.approx(problem.final_cost(problem.x0 + 0.1))
    assert expansion.qx.shape == (n,) and expansion.Qxx.shape == (n, n)
    assert expansion.qu.shape == (0,) and expansion.Pxu.shape == (n, 0) and expansion.Ruu.shape == (0, 0)


def test_cost_expansion_final() -> None:
    qx, Qxx = np.arange(3.0), np.eye(3)
    expansion = CostExpansion.final(2.0, qx, Qxx)
    assert expansion.value == 2.0 and expansion.qx is qx and expansion.Qxx is Qxx
    assert expansion.qu.shape == (0,) and expansion.Pxu.shape == (3, 0) and expansion.Ruu.shape == (0, 0)
