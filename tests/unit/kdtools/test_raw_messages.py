"""kdtools.ros_helpers.RawMessages: serialized messages decoded on read, exactly as sent."""

from __future__ import annotations

import pytest

pytest.importorskip("rclpy")

from kdtools.ros_helpers import RawMessages
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState


def _state(i: int) -> JointState:
    msg = JointState(name=["a", "b"], position=[0.1 * i, -0.2 * i])
    msg.header.stamp.sec = i
    return msg


def test_items_decode_to_the_messages_sent_in_order() -> None:
    buffer = RawMessages(JointState)
    for i in range(6):
        buffer.append(serialize_message(_state(i)))
    assert len(buffer) == 6
    assert buffer[-1].header.stamp.sec == 5 and buffer[0].header.stamp.sec == 0
    assert [m.header.stamp.sec for m in buffer[2:4]] == [2, 3]
    assert [m.header.stamp.sec for m in buffer] == list(range(6))
    assert list(buffer[3].position) == [pytest.approx(0.3), pytest.approx(-0.6)]
    assert buffer[-1] is buffer[5]  # decoded once, then cached


def test_clear_and_bad_index() -> None:
    buffer = RawMessages(JointState)
    buffer.append(serialize_message(_state(1)))
    with pytest.raises(IndexError, match="index 3 out of range for 1 messages"):
        buffer[3]
    buffer.clear()
    assert len(buffer) == 0 and list(buffer) == []
