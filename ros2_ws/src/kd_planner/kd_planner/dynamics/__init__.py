"""Centroidal dynamics optimizer: problem (4) by sequential convex (SOCP) approximation (thesis Ch. 3)."""

from kd_planner.dynamics.bilinear import BilinearTerms
from kd_planner.dynamics.consensus import ConsensusTarget
from kd_planner.dynamics.problem import DynamicsProblem, build_dynamics_problem
from kd_planner.dynamics.residual import IntegratedSequence, Residual, dynamics_residual, integrate_wrenches
from kd_planner.dynamics.settings import DynamicsSettings, DynamicsWeights, ExternalForce
from kd_planner.dynamics.solver import DynamicsReport, DynamicsResult, solve_dynamics
from kd_planner.dynamics.torque_limits import TorqueLimitRows, build_torque_limit_rows
from kd_planner.dynamics.trajectory import CentroidalTrajectory

__all__ = [
    "BilinearTerms",
    "CentroidalTrajectory",
    "ConsensusTarget",
    "DynamicsProblem",
    "DynamicsReport",
    "DynamicsResult",
    "DynamicsSettings",
    "DynamicsWeights",
    "ExternalForce",
    "IntegratedSequence",
    "Residual",
    "TorqueLimitRows",
    "build_dynamics_problem",
    "build_torque_limit_rows",
    "dynamics_residual",
    "integrate_wrenches",
    "solve_dynamics",
]
