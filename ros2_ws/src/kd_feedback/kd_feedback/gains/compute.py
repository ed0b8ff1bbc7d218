r"""``compute_gains``: the centroidal (Fig. 31) and whole-body (Fig. 32) gains of a motion plan.

Algorithm 2 is run once along the plan for each of the two problems (the plan is the
nominal: the tracking costs are centered on it, so the feedforward is about zero and the
nominal is not re-optimized; the controller tracks the plan, not a re-planned trajectory).
The centroidal problem uses the plan's own knots (its (4b) is the planner's discretization);
the whole-body problem a grid refined to steps of at most ``wb_max_step_sec`` (``resample``),
read back at the plan's knots. The whole-body risk sensitivity is ``wb_sigma`` (default: sigma):
the two problems have value scales that differ by orders of magnitude.

Outputs (N = plan.num_knots, E = len(plan.effectors), nv = robot.nv, n_j = joints):

- ``K_lambda`` (N, 6E, 9): :math:`\delta\lambda = K_\lambda \delta h`, δh = h_measured - h_plan =
  [δr, δl, δk]; λ stacked per effector in ``plan.effectors`` order as [f_e, τ_e] (world frame,
  τ about the CoP); rows of inactive effectors and the torque rows of point contacts are zero.
- ``K_h`` (N, 6, 9): :math:`\delta[\dot l; \dot k] = K_h \delta h` (momentum-rate matrix of (4b) at the plan,
  with the (c_e - r) x f terms, times K_lambda).
- ``K_q`` (N, n_j, 2nv): :math:`\delta\tau = K_q \delta x`, δx = [difference(q_plan, q_meas); v_meas - v_plan].
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from kd_core.errors import InvalidPlan, KdError, SolverFailed
from kd_core.plan import FeedbackGains, MotionPlan
from kd_core.robots import RobotModel
from kd_feedback.gains.blas_threads import single_threaded_blas
from kd_feedback.gains.centroidal import CentroidalProblem
from kd_feedback.gains.resample import resample_plan
from kd_feedback.gains.risk_sensitive import RiskSensitiveSettings, risk_sensitive_gains
from kd_feedback.gains.settings import GainSettings
from kd_feedback.gains.whole_body import WholeBodyProblem

DESCRIPTIONS = {
    "K_lambda": (
        "wrench correction d_lambda = K_lambda @ d_h; rows: per effector in plan.effectors order "
        "[fx, fy, fz, tx, ty, tz] (world frame, torque about the CoP; zero rows for inactive effectors "
        "and for the torques of point contacts); cols: d_h = h_measured - h_plan = [d_com (3) m, "
        "d_lmom (3) kg m/s, d_amom (3) kg m^2/s]"
    ),
    "K_h": (
        "momentum-rate correction [d_ldot; d_kdot] = K_h @ d_h (N, kg m/s^2, N m); rows: [ldot (3), "
        "kdot (3)]; cols: d_h = [d_com, d_lmom, d_amom]; K_h = dh_rate/d_lambda (eq. 4b, with (c_e - r) x f) "
        "@ K_lambda"
    ),
    "K_q": (
        "joint-torque correction d_tau = K_q @ d_x (N m); rows: actuated joints in plan.joint_names order; "
        "cols: d_x = [pinocchio.difference(q_plan, q_measured) (nv); v_measured - v_plan (nv)] "
        "(base part in the base frame, pinocchio free-flyer convention)"
    ),
}


def _check_inputs(plan: MotionPlan, robot: RobotModel) -> None:
    if not isinstance(plan, MotionPlan):
        raise InvalidPlan(f"compute_gains: plan must be a kd_core.MotionPlan, got {type(plan).__name__}")
    plan.validate()
    if plan.num_knots < 2:
        raise InvalidPlan(f"compute_gains: the plan has {plan.num_knots} knot(s); gains need at least 2")
    if plan.robot and plan.robot != robot.name:
        raise InvalidPlan(f"compute_gains: plan is for robot {plan.robot!r}, got robot model {robot.name!r}")
    if tuple(plan.joint_names) != tuple(robot.joint_names):
        raise InvalidPlan(
            f"compute_gains: plan joint_names ({len(plan.joint_names)}) do not match the robot's "
            f"{len(robot.joint_names)} joints in pinocchio order"
        )
    if plan.q.shape[1] != robot.nq or plan.v.shape[1] != robot.nv:
        raise InvalidPlan(
            f"compute_gains: q, v have {plan.q.shape[1]}, {plan.v.shape[1]} columns; robot has nq={robot.nq}, "
            f"nv={robot.nv}"
        )
    valid = robot.effector_names
    for name in plan.effectors:
        if name not in valid:
            raise InvalidPlan(f"compute_gains: unknown effector {name!r}; valid: {valid}")
    norms = np.linalg.norm(plan.q[:, 3:7], axis=1)
    if np.any(np.abs(norms - 1.0) > 1e-6):
        raise InvalidPlan("compute_gains: base quaternions q[:, 3:7] must have unit norm")


def compute_gains(plan: MotionPlan, robot: RobotModel, settings: GainSettings | None = None) -> FeedbackGains:
    """Centroidal and whole-body gains of ``plan`` (see the module docstring).

    Raises:
        InvalidPlan: mismatched dimensions, NaN, unknown effectors, a plan for another robot.
        InvalidCovariance: negative or non-finite noise levels in ``settings``.
        RiskSensitiveBreakdown: sigma too large for this plan; the message names the largest
            admissible sigma.
        SolverFailed: the recursion failed (indefinite H, overflow) or the centroidal stage alone
            used up ``time_limit_sec`` (checked before the whole-body stage starts).
    """
    settings = settings or GainSettings()
    try:
        settings.validate()
    except ValueError as exc:
        raise InvalidPlan(f"compute_gains: invalid settings: {exc}") from exc
    _check_inputs(plan, robot)
    start = time.perf_counter()
    rs = RiskSensitiveSettings(
        sigma=settings.sigma, form=settings.form, regularization_init=settings.regularization,
        breakdown_margin=settings.breakdown_margin, max_iterations=0, warm_start=False,
    )  # fmt: skip
    gains: dict[str, np.ndarray] = {}
    with single_threaded_blas(), np.errstate(all="ignore"):
        try:
            centroidal = CentroidalProblem(plan, robot, settings)
            result = risk_sensitive_gains(centroidal, centroidal.states, centroidal.controls, rs)
            gains["K_lambda"], gains["K_h"] = centroidal.knot_gains(result.L)
            if settings.whole_body:
                if time.perf_counter() - start > settings.time_limit_sec:
                    raise SolverFailed(f"compute_gains: time limit {settings.time_limit_sec} s exceeded")
                fine, knot_index = resample_plan(plan, settings.wb_max_step_sec)
                whole_body = WholeBodyProblem(fine, robot, settings)
                states = np.zeros((whole_body.horizon + 1, whole_body.state_dim))
                wb_rs = replace(rs, sigma=settings.sigma if settings.wb_sigma is None else settings.wb_sigma)
                result = risk_sensitive_gains(whole_body, states, whole_body.controls, wb_rs)
                gains["K_q"] = whole_body.knot_gains(result.L)[knot_index]
        except KdError:
            raise
        except (np.linalg.LinAlgError, FloatingPointError, ValueError) as exc:
            raise SolverFailed(f"compute_gains: numerical failure: {exc}") from exc
    out = FeedbackGains(
        plan_id=plan.plan_id, times=plan.times.copy(), gains=gains,
        descriptions={name: DESCRIPTIONS[name] for name in gains},
    )  # fmt: skip
    try:
        out.validate()
    except InvalidPlan as exc:
        raise SolverFailed(f"compute_gains: the gains are not finite ({exc})") from exc
    return out
