"""kd_core: the data model shared by every node of the kd stack (no rclpy here)."""

from kd_core.errors import (
    InfeasibleProblem,
    InvalidMotion,
    InvalidPlan,
    InvalidSurface,
    KdError,
    SolverFailed,
    UnknownRobot,
)
from kd_core.plan import (
    ContactPhase,
    ContactPlan,
    FeedbackGains,
    MotionPlan,
    PlanSample,
    PlanStats,
    interpolate_configuration,
    slerp,
)
from kd_core.robots import EndEffector, RobotModel, load_robot, robot_names
from kd_core.terrain import Surface, Terrain

__all__ = [
    "ContactPhase",
    "ContactPlan",
    "EndEffector",
    "FeedbackGains",
    "InfeasibleProblem",
    "InvalidMotion",
    "InvalidPlan",
    "InvalidSurface",
    "KdError",
    "MotionPlan",
    "PlanSample",
    "PlanStats",
    "RobotModel",
    "SolverFailed",
    "Surface",
    "Terrain",
    "UnknownRobot",
    "interpolate_configuration",
    "load_robot",
    "robot_names",
    "slerp",
]
