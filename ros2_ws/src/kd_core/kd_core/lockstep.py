r"""The controller side of the lockstep protocol (graph protocol, ARCHITECTURE.md §2).

Per sim step the bridge publishes ``/base_state`` (nav_msgs/Odometry) and then ``/joint_states``
(sensor_msgs/JointState), both stamped with the sim time t. A controller keeps the latest of
each and ticks when both carry the same stamp, exactly once per stamp (``StatePair``); it reads
them into pinocchio's (q, v) with ``read_base_state``: q[0:7] = (position, quaternion x y z w)
of the base in the world, v[0:6] = (linear, angular) base velocity in the base frame.
Works on any objects with the message fields (no rclpy import).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from kd_core.stamps import stamp_to_ns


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
        stamp = stamp_to_ns(joints.header.stamp)
        if stamp != stamp_to_ns(base.header.stamp) or stamp == self.last_stamp_ns:
            return None
        self.last_stamp_ns = stamp
        return stamp


def read_base_state(base: Any, q: np.ndarray, v: np.ndarray) -> None:
    """Write the base pose of ``base`` (Odometry) into q[0:7] and its twist into v[0:6], in place."""
    p, o = base.pose.pose.position, base.pose.pose.orientation
    t = base.twist.twist
    q[0:7] = (p.x, p.y, p.z, o.x, o.y, o.z, o.w)
    v[0:6] = (t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z)
