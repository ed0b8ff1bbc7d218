"""kd_mujoco_bridge: MuJoCo simulation of kd_core robots (no rclpy in the library)."""

from kd_mujoco_bridge.config import load_terrain_file, posture_configuration, posture_names
from kd_mujoco_bridge.errors import (
    BridgeError,
    InvalidCommand,
    InvalidConfiguration,
    InvalidModel,
    InvalidState,
    UnknownBody,
)
from kd_mujoco_bridge.model import BridgeModel, ContactParameters, EffectorGeometry, build_model, build_spec
from kd_mujoco_bridge.posture_hold import PostureHold, default_gains, quasi_static_torques
from kd_mujoco_bridge.safety import CommandGate, SafetyCounters, Selection
from kd_mujoco_bridge.simulator import ContactWrench, Simulator
from kd_mujoco_bridge.state import mujoco_to_pinocchio, pinocchio_to_mujoco, validate_state

__all__ = [
    "BridgeError",
    "BridgeModel",
    "CommandGate",
    "ContactParameters",
    "ContactWrench",
    "EffectorGeometry",
    "InvalidCommand",
    "InvalidConfiguration",
    "InvalidModel",
    "InvalidState",
    "PostureHold",
    "SafetyCounters",
    "Selection",
    "Simulator",
    "UnknownBody",
    "build_model",
    "build_spec",
    "default_gains",
    "load_terrain_file",
    "mujoco_to_pinocchio",
    "pinocchio_to_mujoco",
    "posture_configuration",
    "posture_names",
    "quasi_static_torques",
    "validate_state",
]
