"""Whole-body kinematics optimizer (thesis Ch. 4): problems (17), (18) and the consensus (19)."""

from kd_planner.kinematics.obstacles import Obstacle, obstacle_from_dict
from kd_planner.kinematics.reference import centroidal_from_configurations
from kd_planner.kinematics.result import KinematicsReport, KinematicsResult
from kd_planner.kinematics.settings import KinematicsSettings
from kd_planner.kinematics.solve import build_kinematic_problem, solve_kinematics

__all__ = [
    "KinematicsReport",
    "KinematicsResult",
    "KinematicsSettings",
    "Obstacle",
    "build_kinematic_problem",
    "centroidal_from_configurations",
    "obstacle_from_dict",
    "solve_kinematics",
]
