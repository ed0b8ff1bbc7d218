r"""``posture_hold``: a minimal torque publisher answering the bridge (tests, benchmark, bring-up).

Not the kd stack's controller (kd_feedback is): it holds the standing posture
with the PD + quasi-static feedforward of ``kd_mujoco_bridge.posture_hold``,
following the graph protocol's tick rule: store the latest /joint_states and
/base_state, tick when both carry the same stamp (once per stamp), publish
/joint_torque_cmd with that stamp.

Parameters: ``robot`` (solo12), ``stop_after_sec`` (seconds of sim time after
its first answer at which it stops answering, to exercise the bridge's
stale-command path; < 0 = never),
``posture`` ("" = the robot's reference posture, else an SRDF posture name).

Run: ``python -m kd_mujoco_bridge.hold_node --ros-args -p robot:=talos``.
"""

from __future__ import annotations

import time
from array import array

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState

from kd_core.lockstep import StatePair, read_base_state
from kd_core.node_main import run_node
from kd_core.qos import STATE_QOS
from kd_core.robots import load_robot
from kd_msgs.msg import JointTorqueCommand
from kd_mujoco_bridge.config import posture_configuration
from kd_mujoco_bridge.fast_io import SubscriptionPoller
from kd_mujoco_bridge.posture_hold import PostureHold


class PostureHoldNode(Node):
    def __init__(self) -> None:
        super().__init__("posture_hold")
        self.declare_parameter("robot", "solo12")
        self.declare_parameter("stop_after_sec", -1.0)
        self.declare_parameter("posture", "")
        self.robot = load_robot(self.get_parameter("robot").value)
        posture = self.get_parameter("posture").value
        self.controller = PostureHold.for_robot(self.robot, posture_configuration(self.robot, posture))
        self.stop_after_ns = int(float(self.get_parameter("stop_after_sec").value) * 1e9)
        self.publisher = self.create_publisher(JointTorqueCommand, "/joint_torque_cmd", STATE_QOS)
        self.subscriptions_fast = [
            self.create_subscription(JointState, "/joint_states", self.on_joints, STATE_QOS),
            self.create_subscription(Odometry, "/base_state", self.on_base, STATE_QOS),
        ]
        self.state = StatePair()  # the latest /joint_states and /base_state, the tick rule
        self.first_tick_ns = -1
        self.command = JointTorqueCommand()
        self.command.joint_names = list(self.robot.joint_names)
        self.q = np.zeros(self.robot.nq)
        self.v = np.zeros(self.robot.nv)

    def on_joints(self, msg: JointState) -> None:
        self.state.joints = msg
        self.try_tick()

    def on_base(self, msg: Odometry) -> None:
        self.state.base = msg
        self.try_tick()

    def try_tick(self) -> None:
        stamp = self.state.due()
        if stamp is None:
            return
        if self.first_tick_ns < 0:
            self.first_tick_ns = stamp
        if 0 <= self.stop_after_ns < stamp - self.first_tick_ns:
            return
        joints = self.state.joints
        read_base_state(self.state.base, self.q, self.v)
        self.q[7:] = joints.position
        self.v[6:] = joints.velocity
        tau = self.controller.compute_torques(self.q, self.v)
        self.command.header.stamp = joints.header.stamp
        buffer = array("d")
        buffer.frombytes(np.ascontiguousarray(tau).tobytes())
        self.command.torques = buffer
        self.publisher.publish(self.command)


def run(node: PostureHoldNode, executor: SingleThreadedExecutor) -> None:
    """Take state messages with a ``SubscriptionPoller``; spin the executor (parameters) every 0.1 s."""
    poller = SubscriptionPoller(node.context, node.subscriptions_fast)
    next_spin = 0.0
    while node.context.ok():
        ready = poller.wait(0.05)
        if ready:
            poller.dispatch(ready)
        now = time.monotonic()
        if now >= next_spin:
            executor.spin_once(timeout_sec=0.0)
            next_spin = now + 0.1


def _spin(node: PostureHoldNode) -> None:
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    run(node, executor)


def main(args: list[str] | None = None) -> None:
    run_node("posture_hold", PostureHoldNode, _spin, args)


if __name__ == "__main__":
    main()
