"""Hierarchical inverse dynamics (thesis Sec. 5.5.3, Table 1): tasks, constraints and the QP cascade."""

from kd_feedback.hid.base import Constraint, Task
from kd_feedback.hid.base_orientation import BaseOrientationTask
from kd_feedback.hid.cascade import HidSettings, HidSolution, HierarchicalInverseDynamics
from kd_feedback.hid.center_of_pressure import CenterOfPressure
from kd_feedback.hid.contact_force import ContactForceTask
from kd_feedback.hid.floating_base import FloatingBaseDynamics, recover_torques, torque_map
from kd_feedback.hid.friction_cone import FrictionCone
from kd_feedback.hid.joint_posture import JointPostureTask
from kd_feedback.hid.layout import Contact, VariableLayout
from kd_feedback.hid.momentum_rate import MomentumRateTask
from kd_feedback.hid.stance_acceleration import StanceAccelerationTask
from kd_feedback.hid.state import DynamicsState
from kd_feedback.hid.swing_acceleration import SwingAccelerationTask, SwingReference
from kd_feedback.hid.torque_limits import TorqueLimits

__all__ = [
    "BaseOrientationTask",
    "CenterOfPressure",
    "Constraint",
    "Contact",
    "ContactForceTask",
    "DynamicsState",
    "FloatingBaseDynamics",
    "FrictionCone",
    "HidSettings",
    "HidSolution",
    "HierarchicalInverseDynamics",
    "JointPostureTask",
    "MomentumRateTask",
    "StanceAccelerationTask",
    "SwingAccelerationTask",
    "SwingReference",
    "Task",
    "TorqueLimits",
    "VariableLayout",
    "recover_torques",
    "torque_map",
]
