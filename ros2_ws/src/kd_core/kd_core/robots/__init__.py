"""Robot models of the kd stack (pinocchio + effectors + limits)."""

from kd_core.robots.model import EndEffector, RobotModel, build_robot, example_robot_data_dir
from kd_core.robots.registry import load_robot, robot_names

__all__ = ["EndEffector", "RobotModel", "build_robot", "example_robot_data_dir", "load_robot", "robot_names"]
