"""kd_mujoco_bridge: MuJoCo simulation of kd_core robots (no rclpy in the library)."""

from kd_mujoco_bridge.errors import BridgeError, InvalidCommand, InvalidModel, InvalidState, UnknownBody
from kd_mujoco_bridge.model import BridgeModel, ContactParameters, EffectorGeometry, build_model, build_spec
from kd_mujoco_bridge.posture_hold import PostureHold, default_gains, quasi_static_torques
from kd_mujoco_bridge.simulator import ContactWrench, Simulator
from kd_mujoco_bridge.state import mujoco_to_pinocchio, pinocchio_to_mujoco, validate_state

__all__ = [
    "BridgeError",
    "BridgeModel",
    "ContactParameters",
    "ContactWrench",
    "EffectorGeometry",
    "InvalidCommand",
    "InvalidModel",
    "InvalidState",
    "PostureHold",
    "Simulator",
    "UnknownBody",
    "build_model",
    "build_spec",
    "default_gains",
    "mujoco_to_pinocchio",
    "pinocchio_to_mujoco",
    "quasi_static_torques",
    "validate_state",
]
