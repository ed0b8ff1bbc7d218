"""Wire codecs of the lockstep messages: what they write is what rclpy decodes, what they read is what rclpy wrote.

The messages are compared field by field after a round trip through rclpy's own
(de)serialization, never byte by byte (CDR padding bytes are unspecified).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

pytest.importorskip("rclpy")

from geometry_msgs.msg import Wrench
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from kd_core.lockstep import (
    ClockWire,
    ContactFlagsReader,
    ContactWrenchesWire,
    JointStateWire,
    NamedDoublesReader,
    OdometryWire,
    PhaseTimer,
    StatePair,
    TorqueCommandWire,
    WireFormatError,
    read_contact_flags,
    read_odometry,
    read_stamp,
)
from kd_core.stamps import set_stamp, stamp_to_ns
from kd_msgs.msg import ContactWrenches, JointTorqueCommand

NAMES = [
    "FL_HAA",
    "FL_HFE",
    "FL_KFE",
    "FR_HAA",
    "FR_HFE",
    "a",
    "ab",
    "abc",
    "abcd",
    "HR_KFE_long_name",
    "x",
    "yz",
]
STAMPS = [0, 1, 999_999_999, 1_000_000_000, 12_345_678_901, 2**31 * 1_000_000_000 - 1]


def _joint_state(names: list[str], values: np.ndarray | None = None) -> JointState:
    msg = JointState()
    msg.name = list(names)
    n = len(names)
    values = np.zeros((3, n)) if values is None else values
    msg.position, msg.velocity, msg.effort = (values[k].tolist() for k in range(3))
    return msg


@pytest.mark.parametrize("stamp", STAMPS)
def test_joint_state_wire_decodes_as_the_message(stamp: int) -> None:
    rng = np.random.default_rng(stamp % 1000)
    wire = JointStateWire(serialize_message(_joint_state(NAMES)))
    values = rng.standard_normal((3, len(NAMES)))
    wire.set_stamp(stamp)
    wire.position[:], wire.velocity[:], wire.effort[:] = values
    decoded = deserialize_message(wire.payload(), JointState)
    expected = _joint_state(NAMES, values)
    set_stamp(expected.header.stamp, stamp)
    assert decoded == expected
    assert stamp_to_ns(decoded.header.stamp) == stamp


def test_named_doubles_reader_fast_path_and_other_names() -> None:
    rng = np.random.default_rng(3)
    reader = NamedDoublesReader(serialize_message(_joint_state(NAMES)), 3)
    values = rng.standard_normal((3, len(NAMES)))
    msg = _joint_state(NAMES, values)
    set_stamp(msg.header.stamp, 7_000_001)
    stamp, names, arrays = reader.read(serialize_message(msg))
    assert stamp == 7_000_001 and names is None  # same names: not decoded
    assert all(np.array_equal(a, v) for a, v in zip(arrays, values))
    shuffled = NAMES[::-1]
    stamp, names, arrays = reader.read(serialize_message(_joint_state(shuffled, values)))
    assert names == shuffled and np.array_equal(arrays[0], values[0])
    short = JointState()
    short.name = NAMES[:3]
    short.position = [1.0, 2.0]
    stamp, names, arrays = reader.read(serialize_message(short))
    assert names == NAMES[:3] and [a.size for a in arrays] == [2, 0, 0]


def test_odometry_wire_and_reader_follow_the_base_layout() -> None:
    rng = np.random.default_rng(5)
    template = Odometry()
    template.header.frame_id = "world"
    template.child_frame_id = "base_link"
    wire = OdometryWire(serialize_message(template))
    x = rng.standard_normal(13)
    wire.set_stamp(42)
    wire.pose[:] = x[:7]
    wire.twist[:] = x[7:]
    decoded = deserialize_message(wire.payload(), Odometry)
    p, o, t = decoded.pose.pose.position, decoded.pose.pose.orientation, decoded.twist.twist
    assert [p.x, p.y, p.z, o.x, o.y, o.z, o.w] == x[:7].tolist()
    assert [t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z] == x[7:].tolist()
    assert decoded.child_frame_id == "base_link" and decoded.header.frame_id == "world"
    assert np.all(decoded.pose.covariance == 0.0) and np.all(decoded.twist.covariance == 0.0)
    q, v = np.full(19, 9.0), np.full(18, 9.0)
    assert read_odometry(serialize_message(decoded), q, v) == 42
    assert np.array_equal(q[:7], x[:7]) and np.array_equal(v[:6], x[7:])
    assert np.all(q[7:] == 9.0) and np.all(v[6:] == 9.0)


def test_contact_wrenches_wire_and_flags() -> None:
    rng = np.random.default_rng(7)
    effectors = ["FL_FOOT", "FR_FOOT", "HL", "HR_FOOT_long"]
    template = ContactWrenches()
    template.header.frame_id = "world"
    template.effectors = effectors
    template.wrenches = [Wrench() for _ in effectors]
    template.in_contact = [False] * len(effectors)
    wire = ContactWrenchesWire(serialize_message(template))
    w = rng.standard_normal((4, 6))
    flags = np.array([True, False, True, True])
    wire.set_stamp(3_000_000_005)
    wire.wrenches[:] = w
    wire.set_flags(flags)
    decoded = deserialize_message(wire.payload(), ContactWrenches)
    assert list(decoded.effectors) == effectors and list(decoded.in_contact) == flags.tolist()
    for k, wrench in enumerate(decoded.wrenches):
        f, tq = wrench.force, wrench.torque
        assert [f.x, f.y, f.z, tq.x, tq.y, tq.z] == w[k].tolist()
    assert read_contact_flags(wire.payload()) == (3_000_000_005, dict(zip(effectors, flags.tolist())))
    with pytest.raises(WireFormatError, match="one wrench per effector"):
        template.wrenches = []
        ContactWrenchesWire(serialize_message(template))


def test_command_and_clock_wires() -> None:
    command = JointTorqueCommand()
    command.joint_names = NAMES
    command.torques = [0.0] * len(NAMES)
    wire = TorqueCommandWire(serialize_message(command))
    tau = np.linspace(-3.0, 3.0, len(NAMES))
    wire.set_stamp(1_500_000_000)
    wire.torques[:] = tau
    decoded = deserialize_message(wire.payload(), JointTorqueCommand)
    assert list(decoded.joint_names) == NAMES and np.array_equal(np.asarray(decoded.torques), tau)
    assert stamp_to_ns(decoded.header.stamp) == 1_500_000_000
    stamp, names, (torques,) = NamedDoublesReader(serialize_message(command), 1).read(wire.payload())
    assert stamp == 1_500_000_000 and names is None and np.array_equal(torques, tau)
    clock = ClockWire(serialize_message(Clock()))
    clock.set_stamp(5_000_000_123)
    assert stamp_to_ns(deserialize_message(clock.payload(), Clock).clock) == 5_000_000_123
    assert read_stamp(clock.payload()) == 5_000_000_123


def test_malformed_buffers_raise_wire_format_error() -> None:
    reader = NamedDoublesReader(serialize_message(_joint_state(NAMES)), 3)
    good = serialize_message(_joint_state(NAMES, np.ones((3, len(NAMES)))))
    with pytest.raises(WireFormatError, match="little-endian"):
        reader.read(b"\x00\x00" + good[2:])  # big-endian encapsulation
    with pytest.raises(WireFormatError):
        reader.read(good[: len(good) // 2])  # truncated
    with pytest.raises(WireFormatError):
        reader.read(b"\x00\x01\x00\x00")


def test_due_at_is_the_tick_rule_on_stamps() -> None:
    pair = StatePair()
    assert pair.due_at(-1, -1) is None
    assert pair.due_at(1_000_000, 0) is None
    assert pair.due_at(1_000_000, 1_000_000) == 1_000_000
    assert pair.due_at(1_000_000, 1_000_000) is None  # once per stamp
    assert pair.due_at(2_000_000, 2_000_000) == 2_000_000


def test_phase_timer_charges_cpu_to_phases() -> None:
    timer = PhaseTimer(("idle", "busy"))
    for _ in range(3):
        time.sleep(0.01)  # sleeping uses (almost) no CPU
        timer.mark("idle")
        end = time.thread_time() + 0.01
        while time.thread_time() < end:
            pass
        timer.mark("busy")
        timer.tick()
    summary = timer.summary()
    assert timer.ticks == 3
    assert summary["busy"] >= 10_000.0 > summary["idle"]
    assert summary["total"] == pytest.approx(summary["busy"] + summary["idle"])
    assert timer.line().startswith("timing ticks=3 idle=")
    timer.reset()
    assert timer.ticks == 0 and timer.summary()["total"] == 0.0
    with pytest.raises(ValueError, match="distinct"):
        PhaseTimer(("a", "a"))


def test_contact_flags_reader_reuses_the_dict_until_flags_change() -> None:
    effectors = ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"]
    template = ContactWrenches()
    template.effectors = effectors
    template.wrenches = [Wrench() for _ in effectors]
    template.in_contact = [True] * 4
    wire = ContactWrenchesWire(serialize_message(template))
    reader = ContactFlagsReader()
    wire.set_stamp(1)
    stamp, first = reader.read(wire.payload())
    assert stamp == 1 and first == dict.fromkeys(effectors, True)
    wire.set_stamp(2)
    wire.wrenches[:] = 1.0  # wrenches change, flags do not
    stamp, second = reader.read(wire.payload())
    assert stamp == 2 and second is first
    wire.set_flags(np.array([True, False, True, True]))
    _, third = reader.read(wire.payload())
    assert third is not first and third == {**dict.fromkeys(effectors, True), "FR_FOOT": False}
    template.effectors = ["a", "b", "c", "d"]  # other names, same flags
    template.in_contact = [True, False, True, True]
    _, fourth = reader.read(serialize_message(template))
    assert list(fourth) == ["a", "b", "c", "d"] and fourth["b"] is False
