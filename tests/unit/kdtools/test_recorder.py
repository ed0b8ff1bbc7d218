"""MCAP output of the recorder: schemas resolve and every message decodes back to what was sent."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import pytest

pytest.importorskip("kd_msgs.msg")

from geometry_msgs.msg import Wrench
from kdtools.recorder import SEPARATOR, RecordedTopic, Recorder, message_definition
from mcap_ros2.reader import read_ros2_messages
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message

from kd_msgs.msg import ContactWrenches


def test_definitions_include_every_dependency_once() -> None:
    text = message_definition("kd_msgs/msg/MotionPlan")
    for dependency in ("std_msgs/Header", "kd_msgs/ContactPlan", "kd_msgs/ContactPhase", "geometry_msgs/Point",
                       "kd_msgs/Terrain", "kd_msgs/Surface", "kd_msgs/PlanStats", "builtin_interfaces/Time"):  # fmt: skip
        assert text.count(f"MSG: {dependency}\n") == 1, dependency
    assert text.count(SEPARATOR) == text.count("MSG: ")


def test_written_mcap_decodes_back(tmp_path: Path) -> None:
    recorder = Recorder.__new__(Recorder)
    recorder.client = SimpleNamespace()
    recorder._subscriptions = []
    odometry = [Odometry() for _ in range(3)]
    for i, msg in enumerate(odometry):
        msg.header.stamp.sec = i
        msg.pose.pose.position.z = 0.1 * i
    wrench = ContactWrenches(effectors=["FL_FOOT"], in_contact=[True], wrenches=[Wrench()])
    wrench.wrenches[0].force.z = 24.5
    recorder.topics = {
        "/base_state": RecordedTopic("/base_state", "nav_msgs/msg/Odometry", Odometry,
                                     [(1000 + i, serialize_message(m)) for i, m in enumerate(odometry)]),
        "/contact_wrenches": RecordedTopic("/contact_wrenches", "kd_msgs/msg/ContactWrenches", ContactWrenches,
                                           [(2000, serialize_message(wrench))]),
    }  # fmt: skip
    path = tmp_path / "run.mcap"
    assert recorder.write_mcap(path) == 4
    decoded = list(read_ros2_messages(str(path)))
    assert len(decoded) == 4
    heights = [m.ros_msg.pose.pose.position.z for m in decoded if m.channel.topic == "/base_state"]
    assert heights == pytest.approx([0.0, 0.1, 0.2])
    wrenches = [m.ros_msg for m in decoded if m.channel.topic == "/contact_wrenches"]
    assert list(wrenches[0].effectors) == ["FL_FOOT"] and list(wrenches[0].in_contact) == [True]
    assert wrenches[0].wrenches[0].force.z == 24.5
