r"""Feedback gain design (thesis Ch. 5): TV-LQR and risk-sensitive control with process and
measurement noise (Algorithm 2, recursion (42)-(43) on the extended state), the reference
problems of Sec. 5.6.1-5.6.2, and the centroidal (Fig. 31) and whole-body (Fig. 32) gains of a
motion plan (``compute_gains``). No ROS here.
"""

from kd_feedback.gains.arm import TwoLinkArmProblem
from kd_feedback.gains.backward_pass import (
    BackwardPassResult,
    certainty_equivalent_backward_pass,
    risk_sensitive_backward_pass,
)
from kd_feedback.gains.box_qp import BoxQpResult, solve_box_qp
from kd_feedback.gains.car import CarParkingProblem
from kd_feedback.gains.centroidal import CentroidalProblem, momentum_rate_matrix
from kd_feedback.gains.compute import compute_gains
from kd_feedback.gains.covariance import validate_covariance
from kd_feedback.gains.errors import InvalidCovariance, RiskSensitiveBreakdown
from kd_feedback.gains.estimator import EstimatorPass, compute_estimator_gains
from kd_feedback.gains.problem import CostExpansion, LinearQuadraticModel, OptimalControlProblem
from kd_feedback.gains.reference_plans import (
    jump_plan,
    standing_plan,
    sway_plan,
    synthetic_plan,
    walking_plan,
)
from kd_feedback.gains.risk_sensitive import (
    RiskSensitiveResult,
    RiskSensitiveSettings,
    largest_admissible_sigma,
    risk_sensitive_gains,
    solve_risk_sensitive,
)
from kd_feedback.gains.settings import GainSettings
from kd_feedback.gains.tv_lqr import tv_lqr
from kd_feedback.gains.whole_body import WholeBodyProblem

__all__ = [
    "BackwardPassResult",
    "BoxQpResult",
    "CarParkingProblem",
    "CentroidalProblem",
    "CostExpansion",
    "EstimatorPass",
    "GainSettings",
    "InvalidCovariance",
    "LinearQuadraticModel",
    "OptimalControlProblem",
    "RiskSensitiveBreakdown",
    "RiskSensitiveResult",
    "RiskSensitiveSettings",
    "TwoLinkArmProblem",
    "WholeBodyProblem",
    "certainty_equivalent_backward_pass",
    "compute_estimator_gains",
    "compute_gains",
    "jump_plan",
    "largest_admissible_sigma",
    "momentum_rate_matrix",
    "risk_sensitive_backward_pass",
    "risk_sensitive_gains",
    "solve_box_qp",
    "solve_risk_sensitive",
    "standing_plan",
    "sway_plan",
    "synthetic_plan",
    "tv_lqr",
    "validate_covariance",
    "walking_plan",
]
