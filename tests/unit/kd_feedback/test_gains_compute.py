"""Tests of ``compute_gains`` (the interface of ``~/compute_gains``): outputs and bad input."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from kd_core import FeedbackGains, InvalidPlan, KdError, load_robot
from kd_feedback.gains import (
    GainSettings,
    InvalidCovariance,
    RiskSensitiveBreakdown,
    compute_gains,
    jump_plan,
    standing_plan,
    walking_plan,
)


@pytest.fixture(scope="module")
def solo():
    return load_robot("solo12")


@pytest.fixture(scope="module")
def jump(solo):
    return jump_plan(solo)


def test_outputs_have_the_agreed_layout(solo, jump) -> None:
    gains = compute_gains(jump, solo)
    assert isinstance(gains, FeedbackGains)
    assert gains.plan_id == jump.plan_id
    assert np.array_equal(gains.times, jump.times)
    N, E, nv, nj = jump.num_knots, len(jump.effectors), solo.nv, solo.num_joints
    assert gains.gains["K_lambda"].shape == (N, 6 * E, 9)
    assert gains.gains["K_h"].shape == (N, 6, 9)
    assert gains.gains["K_q"].shape == (N, nj, 2 * nv)
    assert set(gains.descriptions) == {"K_lambda", "K_h", "K_q"}
    gains.validate()
    for value in gains.gains.values():
        assert np.all(np.isfinite(value))


def test_talos_plan_and_risk_sensitive_settings() -> None:
    talos = load_robot("talos")
    plan = walking_plan(talos, steps=3)
    gains = compute_gains(plan, talos, GainSettings(sigma=1e-3, form="exact", noise_joints=("leg",)))
    assert gains.gains["K_q"].shape == (plan.num_knots, talos.num_joints, 2 * talos.nv)
    gains.validate()


def test_sigma_zero_gains_ignore_measurement_noise(solo) -> None:
    plan = standing_plan(solo, duration_sec=0.5)
    a = compute_gains(plan, solo, GainSettings(measurement_noise=0.0, wb_measurement_noise=0.0))
    b = compute_gains(plan, solo, GainSettings(measurement_noise=10.0, wb_measurement_noise=10.0))
    for name in a.gains:
        assert np.allclose(a.gains[name], b.gains[name], rtol=1e-9, atol=1e-12)


def test_breakdown_is_an_error_naming_the_admissible_sigma(solo) -> None:
    plan = standing_plan(solo, duration_sec=0.5)
    with pytest.raises(RiskSensitiveBreakdown) as info:
        compute_gains(plan, solo, GainSettings(sigma=1e6, whole_body=False))
    assert info.value.sigma == 1e6 and 0.0 < info.value.sigma_max < 1e6
    assert "sigma_max=" in str(info.value)
    ok = compute_gains(plan, solo, GainSettings(sigma=0.5 * info.value.sigma_max, whole_body=False))
    ok.validate()


def _broken(plan, **changes):
    return dataclasses.replace(plan, **changes)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda p: {"forces": p.forces[:, :2]}, "forces has shape"),
        (lambda p: {"q": p.q[:, :-1]}, "columns"),
        (lambda p: {"com": np.where(np.arange(p.num_knots)[:, None] == 3, np.nan, p.com)}, "NaN"),
        (lambda p: {"robot": "talos"}, "plan is for robot"),
        (lambda p: {"effectors": ("FL_FOOT", "FR_FOOT", "HL_FOOT", "NOSE")}, "unknown effector"),
        (lambda p: {"times": p.times[::-1].copy()}, "strictly increasing"),
    ],
)
def test_bad_plans_raise_invalid_plan(solo, jump, change, message: str) -> None:
    with pytest.raises(InvalidPlan, match=message):
        compute_gains(_broken(jump, **change(jump)), solo)


def test_single_knot_plan_is_rejected(solo, jump) -> None:
    one = _broken(
        jump, times=jump.times[:1], com=jump.com[:1], lmom=jump.lmom[:1], amom=jump.amom[:1],
        forces=jump.forces[:1], torques=jump.torques[:1], cops=jump.cops[:1],
        effector_positions=jump.effector_positions[:1], effector_orientations=jump.effector_orientations[:1],
        contact_active=jump.contact_active[:1], q=jump.q[:1], v=jump.v[:1], a=jump.a[:1],
    )  # fmt: skip
    with pytest.raises(InvalidPlan, match="at least 2"):
        compute_gains(one, solo)


@pytest.mark.parametrize("field", ["process_noise", "measurement_noise", "wb_initial_covariance"])
def test_negative_noise_levels_raise_invalid_covariance(solo, jump, field: str) -> None:
    with pytest.raises(InvalidCovariance, match=field):
        changes: dict[str, Any] = {field: -1.0}
        compute_gains(jump, solo, dataclasses.replace(GainSettings(), **changes))


def test_bad_settings_raise_kd_errors(solo, jump) -> None:
    with pytest.raises(KdError, match="form"):
        compute_gains(jump, solo, GainSettings(form="second_order"))
    with pytest.raises(KdError, match="sigma"):
        compute_gains(jump, solo, GainSettings(sigma=float("nan")))


def test_gains_of_a_real_planner_plan_stabilize_its_linearized_centroidal_dynamics(solo) -> None:
    """On the Solo12 jump of the kino-dynamic planner (skipped if the planner cannot be imported)."""
    kinodynamic = pytest.importorskip("kd_planner.kinodynamic")
    motion_file = pytest.importorskip("kd_planner.motion_file")
    from kd_feedback.gains import CentroidalProblem, RiskSensitiveSettings, risk_sensitive_gains
    from kd_feedback.gains.centroidal import CentroidalScales

    plan = kinodynamic.plan_motion(motion_file.load_motion("solo12", "jump"), solo)
    gains = compute_gains(plan, solo)
    gains.validate()
    assert gains.gains["K_lambda"].shape == (plan.num_knots, 6 * len(plan.effectors), 9)
    problem = CentroidalProblem(plan, solo, GainSettings())
    # The planner integrates (4b) the same way as the gain designer's process model.
    defect = max(
        np.max(np.abs(problem.dynamics(k, problem.states[k], problem.controls[k]) - problem.states[k + 1]))
        for k in range(problem.horizon)
    )
    assert defect < 1e-6
    result = risk_sensitive_gains(problem, problem.states, problem.controls, RiskSensitiveSettings())
    assert np.allclose(problem.knot_gains(result.L)[0], gains.gains["K_lambda"])
    model = problem.linearize(problem.states, problem.controls)
    weight = 1.0 / np.sqrt(CentroidalScales.of(solo.mass, GainSettings()).state_variances())
    dh0 = np.concatenate([[0.02, -0.01, 0.01], solo.mass * np.array([0.1, 0.05, -0.05]), np.zeros(3)])
    closed, open_loop = dh0.copy(), dh0.copy()
    for k in range(problem.horizon):
        closed = (model.A[k] + model.B[k] @ result.L[k]) @ closed
        open_loop = model.A[k] @ open_loop
    assert np.linalg.norm(weight * closed) < 1e-3 * np.linalg.norm(weight * dh0)
    assert np.linalg.norm(weight * open_loop) > 10.0 * np.linalg.norm(weight * dh0)
