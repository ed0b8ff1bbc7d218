"""kd_mujoco_bridge: MuJoCo simulation of kd_core robots (no rclpy in the library).

Library (no ROS)::

    from kd_core.robots import load_robot
    from kd_mujoco_bridge import Simulator, PostureHold

    robot = load_robot("talos")
    simulator = Simulator(robot, terrain=None, timestep=1e-3)   # floor plane at z = 0
    simulator.reset()                                 # robot.standing_configuration(), v = 0
    q, v = simulator.state()                          # pinocchio conventions (base twist in the base frame)
    simulator.step(tau)                               # (n,) torques, robot.joint_names order, clamped
    force, torque, in_contact = simulator.contact_wrenches()["left_sole"]   # world frame, on the robot
    simulator.apply_external_wrench("", force_xyz, torque_xyz, duration_sec=0.1)   # "" = the base
    simulator.reset(q, v, terrain=terrain)            # rebuilds the MjModel for a new terrain

Modules: ``model`` (MjSpec from the robot's URDF, parity settings, contact
geoms, terrain solids), ``state`` (q, v <-> qpos, qvel), ``simulator``,
``safety`` (the command gate of the node), ``posture_hold`` (PD + quasi-static
feedforward used by tests and benchmarks), ``config`` (terrain files, SRDF
postures). ROS nodes (import rclpy): ``node`` (``mujoco_bridge``),
``hold_node`` (``posture_hold`` torque publisher), ``fast_io``.
"""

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
