r"""The controller side of the lockstep protocol (graph protocol, ARCHITECTURE.md §2).

Per sim step the bridge publishes ``/base_state`` (nav_msgs/Odometry) and then ``/joint_states``
(sensor_msgs/JointState), both stamped with the sim time t. A controller keeps the latest of
each and ticks when both carry the same stamp, exactly once per stamp (``StatePair``); it reads
them into pinocchio's (q, v) with ``read_base_state``: q[0:7] = (position, quaternion x y z w)
of the base in the world, v[0:6] = (linear, angular) base velocity in the base frame.
Works on any objects with the message fields (no rclpy import).
"""

from __future__ import annotations

import struct
import time
from typing import Any

import numpy as np

from kd_core.stamps import NANOSECONDS_PER_SECOND, stamp_to_ns


class StatePair:
    """The latest ``joints`` (/joint_states) and ``base`` (/base_state) messages and the tick rule."""

    def __init__(self) -> None:
        self.joints: Any = None
        self.base: Any = None
        self.last_stamp_ns = -1

    def due(self) -> int | None:
        """The common stamp [ns] when both messages carry one not answered yet (then marked answered), else None."""
        joints, base = self.joints, self.base
        if joints is None or base is None:
            return None
        return self.due_at(stamp_to_ns(joints.header.stamp), stamp_to_ns(base.header.stamp))

    def due_at(self, joints_ns: int, base_ns: int) -> int | None:
        """The same rule on the stamps [ns] of the latest joint and base states (< 0: none yet)."""
        if joints_ns < 0 or joints_ns != base_ns or joints_ns == self.last_stamp_ns:
            return None
        self.last_stamp_ns = joints_ns
        return joints_ns


def read_base_state(base: Any, q: np.ndarray, v: np.ndarray) -> None:
    """Write the base pose of ``base`` (Odometry) into q[0:7] and its twist into v[0:6], in place."""
    p, o = base.pose.pose.position, base.pose.pose.orientation
    t = base.twist.twist
    q[0:7] = (p.x, p.y, p.z, o.x, o.y, o.z, o.w)
    v[0:6] = (t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z)


class PhaseTimer:
    """CPU time of the calling thread per named phase of a loop, summed over ticks (profiling aid).

    ``mark(phase)`` charges the thread CPU time since the previous mark to ``phase``;
    ``tick()`` counts one loop iteration; ``summary()`` gives mean microseconds per tick
    per phase and ``reset()`` starts a new window. Uses ``time.thread_time_ns`` (CPU of
    this thread only: other threads and other processes are excluded; a mark costs ~1 us).
    """

    def __init__(self, phases: tuple[str, ...]) -> None:
        if not phases or len(set(phases)) != len(phases):
            raise ValueError(f"phases must be distinct names, got {phases!r}")
        self.phases = tuple(phases)
        self._index = {name: i for i, name in enumerate(self.phases)}
        self._ns = [0] * len(self.phases)
        self.ticks = 0
        self._last = time.thread_time_ns()

    def mark(self, phase: str) -> None:
        """Charge the thread CPU time since the last mark (or reset) to ``phase``."""
        now = time.thread_time_ns()
        self._ns[self._index[phase]] += now - self._last
        self._last = now

    def skip(self) -> None:
        """Forget the CPU time since the last mark (charged to no phase)."""
        self._last = time.thread_time_ns()

    def tick(self) -> None:
        self.ticks += 1

    def summary(self) -> dict[str, float]:
        """Mean thread CPU per tick [us] of every phase and their ``total``; zeros before a tick."""
        n = max(self.ticks, 1)
        out = {name: self._ns[i] * 1e-3 / n for i, name in enumerate(self.phases)}
        out["total"] = sum(self._ns) * 1e-3 / n
        return out

    def reset(self) -> None:
        self._ns = [0] * len(self.phases)
        self.ticks = 0
        self._last = time.thread_time_ns()

    def line(self) -> str:
        """``timing ticks=N phase=us ... total=us`` (the benchmark parses it from the node's log)."""
        parts = " ".join(f"{k}={v:.1f}" for k, v in self.summary().items())
        return f"timing ticks={self.ticks} {parts} (thread CPU us per tick)"


# ---------------------------------------------------------------------------------------------
# Wire codecs of the 1 kHz lockstep messages (serialized CDR, no message objects per tick)
#
# rclpy converts every message between Python objects and C structures on publish and take
# (strings of the name lists, covariance arrays, nested Wrench objects): tens of microseconds
# per message, most of a lockstep tick's I/O. The 1 kHz paths therefore publish and take the
# SERIALIZED form (``Publisher.publish(bytes)``, subscriptions created with ``raw=True``):
# the messages on the wire are the standard types, unchanged, so any other subscriber
# (recorder, CLI, tests) decodes them as usual. Layout: the 4-byte encapsulation header
# (0x00 0x01 = plain CDR, little endian) and the fields in declaration order, each primitive
# aligned to its size counted from the end of that header; a string is uint32 length
# (including the terminating NUL) + bytes + NUL; a sequence is uint32 count + elements.
# Writers start from a template serialized once by rclpy (``serialize_message``) and only
# overwrite the stamp and the numbers in place; readers walk the layout with ``struct``.
# A buffer that is not little-endian plain CDR raises ``WireFormatError`` and the caller falls
# back to rclpy's deserialization.
# ---------------------------------------------------------------------------------------------

_STAMP = struct.Struct("<iI")
_U32 = struct.Struct("<I")


class WireFormatError(ValueError):
    """A serialized message is not in the layout the codecs read (caller: deserialize it instead)."""


class _Cursor:
    """Walks a serialized message (positions are buffer indices; alignment counts from index 4)."""

    __slots__ = ("buf", "pos")

    def __init__(self, buf: bytes | bytearray | memoryview) -> None:
        if len(buf) < 12 or bytes(buf[0:2]) != b"\x00\x01":
            raise WireFormatError("not a little-endian plain CDR message")
        self.buf = buf
        self.pos = 4

    def align(self, size: int) -> None:
        self.pos += -(self.pos - 4) % size

    def u32(self) -> int:
        self.align(4)
        if self.pos + 4 > len(self.buf):
            raise WireFormatError(f"truncated message at byte {self.pos}")
        (value,) = _U32.unpack_from(self.buf, self.pos)
        self.pos += 4
        return int(value)

    def stamp(self) -> int:
        """A builtin_interfaces/Time at the cursor, as integer nanoseconds."""
        self.align(4)
        sec, nanosec = _STAMP.unpack_from(self.buf, self.pos)
        self.pos += 8
        return int(sec) * NANOSECONDS_PER_SECOND + int(nanosec)

    def string(self) -> bytes:
        n = self.u32()
        if n == 0 or self.pos + n > len(self.buf):
            raise WireFormatError(f"bad string length {n} at byte {self.pos - 4}")
        value = bytes(self.buf[self.pos : self.pos + n - 1])
        self.pos += n
        return value

    def strings(self) -> list[bytes]:
        return [self.string() for _ in range(self.u32())]

    def skip_strings(self, expected: bytes) -> bool:
        """Skip a string sequence; True if its serialized bytes equal ``expected`` (fast path)."""
        self.align(4)
        if expected and self.buf[self.pos : self.pos + len(expected)] == expected:
            self.pos += len(expected)
            return True
        self.strings()
        return False

    def doubles(self, count: int | None = None) -> tuple[int, int]:
        """(byte offset, count) of a float64 sequence (``count`` None) or array (fixed ``count``)."""
        if count is None:
            count = self.u32()
        if count:
            self.align(8)
        start = self.pos
        self.pos += 8 * count
        if self.pos > len(self.buf):
            raise WireFormatError(f"truncated float64 sequence at byte {start}")
        return start, count

    def octets(self) -> tuple[int, int]:
        """(byte offset, count) of a sequence of 1-byte elements (bool, uint8)."""
        count = self.u32()
        start = self.pos
        self.pos += count
        if self.pos > len(self.buf):
            raise WireFormatError(f"truncated sequence at byte {start}")
        return start, count


def _header(c: _Cursor) -> int:
    """Skip a std_msgs/Header; its stamp [ns]."""
    stamp = c.stamp()
    c.string()  # frame_id
    return stamp


class WireMessage:
    """A serialized message built from a template, rewritten in place (stamp at byte 4).

    ``fields`` maps a name to a writable float64 numpy view into the buffer; ``payload()``
    is the bytes to publish. Subclasses find the field offsets of their type.
    """

    def __init__(self, template: bytes) -> None:
        self.buffer = bytearray(template)
        self.fields: dict[str, np.ndarray] = {}

    def _view(self, name: str, offset: int, count: int) -> np.ndarray:
        view = np.frombuffer(self.buffer, dtype="<f8", count=count, offset=offset)
        self.fields[name] = view
        return view

    def set_stamp(self, time_ns: int) -> None:
        _STAMP.pack_into(self.buffer, 4, time_ns // NANOSECONDS_PER_SECOND, time_ns % NANOSECONDS_PER_SECOND)

    def payload(self) -> bytes:
        return bytes(self.buffer)


class JointStateWire(WireMessage):
    """sensor_msgs/JointState with fixed names; fields ``position``, ``velocity``, ``effort``."""

    def __init__(self, template: bytes) -> None:
        super().__init__(template)
        c = _Cursor(self.buffer)
        _header(c)
        c.strings()
        for name in ("position", "velocity", "effort"):
            self._view(name, *c.doubles())
        self.position, self.velocity, self.effort = (
            self.fields[k] for k in ("position", "velocity", "effort")
        )


class OdometryWire(WireMessage):
    """nav_msgs/Odometry; fields ``pose`` (x y z qx qy qz qw) and ``twist`` (linear, angular)."""

    def __init__(self, template: bytes) -> None:
        super().__init__(template)
        c = _Cursor(self.buffer)
        _header(c)
        c.string()  # child_frame_id
        self.pose = self._view("pose", *c.doubles(7))
        c.doubles(36)
        self.twist = self._view("twist", *c.doubles(6))
        c.doubles(36)


class ContactWrenchesWire(WireMessage):
    """kd_msgs/ContactWrenches with fixed effectors; ``wrenches`` (k, 6) view, ``set_flags``."""

    def __init__(self, template: bytes) -> None:
        super().__init__(template)
        c = _Cursor(self.buffer)
        _header(c)
        count = len(c.strings())
        if c.u32() != count:
            raise WireFormatError("the template must hold one wrench per effector")
        start, _ = c.doubles(6 * count)  # Wrench = 2 x Vector3 = 6 float64, no padding between
        self.wrenches = self._view("wrenches", start, 6 * count).reshape(count, 6)
        self._flags, flag_count = c.octets()
        if flag_count != count:
            raise WireFormatError("the template must hold one in_contact flag per effector")

    def set_flags(self, flags: np.ndarray) -> None:
        """Write the in_contact flags (bool, one per effector)."""
        k = len(flags)
        self.buffer[self._flags : self._flags + k] = np.asarray(flags, dtype=np.uint8).tobytes()


class ClockWire(WireMessage):
    """rosgraph_msgs/Clock (only the stamp)."""


class TorqueCommandWire(WireMessage):
    """kd_msgs/JointTorqueCommand with fixed joint names; field ``torques``."""

    def __init__(self, template: bytes) -> None:
        super().__init__(template)
        c = _Cursor(self.buffer)
        _header(c)
        c.strings()
        self.torques = self._view("torques", *c.doubles())


def _names_block(template: bytes) -> bytes:
    """The serialized string sequence that follows the header of ``template``."""
    c = _Cursor(template)
    _header(c)
    c.align(4)
    start = c.pos
    c.strings()
    return bytes(template[start : c.pos])


class NamedDoublesReader:
    """Reads messages ``header, string[] names, float64[] a, float64[] b, ...`` (JointState, commands).

    ``read(buf)`` returns ``(stamp_ns, names, arrays)``: ``names`` is None when the names equal
    those of ``template`` (compared as serialized bytes: no string is decoded), else the decoded
    list; ``arrays`` are read-only float64 views into ``buf`` (copy them to keep them).
    """

    def __init__(self, template: bytes, sequences: int) -> None:
        self.names = _names_block(template)
        self.sequences = sequences

    def read(self, buf: bytes) -> tuple[int, list[str] | None, list[np.ndarray]]:
        c = _Cursor(buf)
        stamp = _header(c)
        names: list[str] | None = None
        if not c.skip_strings(self.names):
            c2 = _Cursor(buf)
            _header(c2)
            names = [s.decode("utf-8", "replace") for s in c2.strings()]
        arrays = []
        for _ in range(self.sequences):
            offset, count = c.doubles()
            arrays.append(np.frombuffer(buf, dtype="<f8", count=count, offset=offset))
        return stamp, names, arrays


def read_odometry(buf: bytes, q: np.ndarray, v: np.ndarray) -> int:
    """Serialized nav_msgs/Odometry -> q[0:7] (pose), v[0:6] (twist) in place, as ``read_base_state``; its stamp [ns]."""
    c = _Cursor(buf)
    stamp = _header(c)
    c.string()
    offset, _ = c.doubles(7)
    q[0:7] = np.frombuffer(buf, dtype="<f8", count=7, offset=offset)
    c.doubles(36)
    offset, _ = c.doubles(6)
    v[0:6] = np.frombuffer(buf, dtype="<f8", count=6, offset=offset)
    return stamp


class ContactFlagsReader:
    """Reads the in_contact flags of serialized kd_msgs/ContactWrenches, caching the result.

    ``read(buf)`` returns ``(stamp_ns, flags)``; ``flags`` (effector -> in contact) is the
    same dict object as long as the effector names (compared as serialized bytes) and the
    flags do not change, so a reader of it must not modify it.
    """

    def __init__(self) -> None:
        self._names = b""
        self._flags = b""
        self._dict: dict[str, bool] = {}

    def read(self, buf: bytes) -> tuple[int, dict[str, bool]]:
        c = _Cursor(buf)
        stamp = _header(c)
        c.align(4)
        start = c.pos
        same_names = c.skip_strings(self._names)
        names_block = bytes(buf[start : c.pos]) if not same_names else self._names
        c.doubles(6 * c.u32())
        offset, count = c.octets()
        flags = bytes(buf[offset : offset + count])
        if not same_names or flags != self._flags:
            self._dict = read_contact_flags(buf)[1]
            self._names, self._flags = names_block, flags
        return stamp, self._dict


def read_contact_flags(buf: bytes) -> tuple[int, dict[str, bool]]:
    """Serialized kd_msgs/ContactWrenches -> (stamp [ns], effector -> in_contact)."""
    c = _Cursor(buf)
    stamp = _header(c)
    names = c.strings()
    c.doubles(6 * c.u32())
    offset, count = c.octets()
    flags = bytes(buf[offset : offset + count])
    return stamp, {n.decode("utf-8", "replace"): bool(f) for n, f in zip(names, flags)}


def read_stamp(buf: bytes) -> int:
    """The stamp [ns] at the start of a serialized message (Header first, or rosgraph_msgs/Clock)."""
    return _Cursor(buf).stamp()
