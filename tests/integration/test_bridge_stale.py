"""Stale commands over real DDS: the torque publisher stops, the bridge applies damping after the timeout."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

pytest.importorskip("kd_msgs.msg")

from kdtools.launcher import Graph, NodeSpec
from kdtools.ros_helpers import Client, RawMessages
from sensor_msgs.msg import JointState

from kd_core.robots import load_robot
from kd_msgs.msg import BridgeStatus, JointTorqueCommand

pytestmark = [pytest.mark.integration, pytest.mark.slow]

TIMEOUT_SEC = 0.02
DAMPING = 0.02
MS = 1_000_000


def stamp_ns(msg: Any) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def test_publisher_stops_then_damping_within_the_timeout() -> None:
    robot = load_robot("solo12")
    bridge = NodeSpec(
        name="mujoco_bridge",
        module="kd_mujoco_bridge.node",
        parameters={
            "robot": "solo12",
            "mode": "lockstep",
            "lockstep_wait_sec": 0.005,  # a silent controller slows the loop to <= 200 steps/s of wall time
            "command_timeout_sec": TIMEOUT_SEC,
            "damping": DAMPING,
        },
        wait_services=["/mujoco_bridge/reset"],
        wait_topics=["/joint_states"],
    )
    hold = NodeSpec(
        name="posture_hold",
        module="kd_mujoco_bridge.hold_node",
        parameters={"robot": "solo12", "stop_after_sec": 8.0},  # margin for the client to match first
        wait_topics=["/joint_torque_cmd"],
    )
    with Graph([bridge, hold], timeout_sec=90.0) as graph, Client(graph.domain_id, "stale_test") as client:
        states = RawMessages(JointState)
        commands = RawMessages(JointTorqueCommand)
        status: list[BridgeStatus] = []
        client.subscribe("/joint_states", JointState, states.append, depth=2000, raw=True)
        client.subscribe("/joint_torque_cmd", JointTorqueCommand, commands.append, depth=2000, raw=True)
        client.subscribe("/mujoco_bridge/status", BridgeStatus, status.append)
        assert client.spin_until(lambda: bool(commands), 30.0), "the posture hold never answered"

        def stopped_long_enough() -> bool:
            return bool(commands and states) and stamp_ns(states[-1]) > stamp_ns(commands[-1]) + 300 * MS

        assert client.spin_until(stopped_long_enough, 90.0)
        client.spin_for(0.3)
        assert graph.alive()
        last = commands[-1]
        s_last = stamp_ns(last)
        last_torque = np.clip(np.array(last.torques), -robot.tau_max, robot.tau_max)
        by_stamp = {stamp_ns(m): m for m in states}
        checked_command = checked_damping = 0
        first_damping = None
        for t in sorted(by_stamp):
            previous = by_stamp.get(t - MS)
            if previous is None or t - MS <= s_last:
                continue
            effort = np.array(by_stamp[t].effort)  # torque of the step from t - 1 ms
            if t - MS - s_last <= TIMEOUT_SEC * 1e9:
                np.testing.assert_allclose(effort, last_torque, rtol=0, atol=1e-12)
                checked_command += 1
            else:
                damping = np.clip(-DAMPING * np.array(previous.velocity), -robot.tau_max, robot.tau_max)
                np.testing.assert_allclose(effort, damping, rtol=0, atol=1e-12)
                checked_damping += 1
                first_damping = t if first_damping is None else min(first_damping, t)
            assert np.all(np.isfinite(by_stamp[t].position)) and np.all(np.isfinite(by_stamp[t].velocity))
        assert checked_command >= 10 and checked_damping >= 100
        assert first_damping is not None and first_damping <= s_last + int(TIMEOUT_SEC * 1e9) + 3 * MS
        assert client.spin_until(lambda: bool(status) and status[-1].late_commands >= 100, 10.0)
        assert status[-1].steps > 0 and np.isfinite(status[-1].sim_time_sec)
