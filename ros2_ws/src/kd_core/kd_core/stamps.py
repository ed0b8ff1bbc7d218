"""Message stamps (``builtin_interfaces/Time``: ``sec``, ``nanosec``) and sim time as integer nanoseconds.

The graph protocol (ARCHITECTURE.md §2) pairs messages by equal stamps, so nodes compare times as
integer nanoseconds (exact), never as float seconds. Works on any object with ``sec`` and
``nanosec`` attributes (no rclpy import).
"""

from __future__ import annotations

from typing import Any

NANOSECONDS_PER_SECOND = 1_000_000_000


def stamp_to_ns(stamp: Any) -> int:
    """Integer nanoseconds of ``stamp``."""
    return int(stamp.sec) * NANOSECONDS_PER_SECOND + int(stamp.nanosec)


def stamp_to_sec(stamp: Any) -> float:
    """Seconds of ``stamp`` as a float (for reports and plots, not for pairing messages)."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def set_stamp(stamp: Any, time_ns: int) -> None:
    """Write ``time_ns`` (>= 0) [ns] into ``stamp`` in place."""
    stamp.sec = time_ns // NANOSECONDS_PER_SECOND
    stamp.nanosec = time_ns % NANOSECONDS_PER_SECOND
