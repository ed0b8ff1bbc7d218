"""QoS profiles of the kd graph (graph protocol, ARCHITECTURE.md §2), shared by nodes and client tools.

Every topic of the stack is reliable and keep-last; they differ in depth and durability:

- ``STATE_QOS``: the lockstep topics (``/clock``, ``/base_state``, ``/contact_wrenches``,
  ``/joint_states``, ``/joint_torque_cmd``), depth 5, volatile.
- ``STATUS_QOS``: ``~/status`` and other monitoring topics, depth 10, volatile.
- ``LATCHED_QOS``: the planner's ``~/motion_plan`` and ``~/markers``, depth 1, transient local
  (a late subscriber still gets the latest message).

Uses rclpy (not imported by ``kd_core/__init__``, which stays free of it).
"""

from __future__ import annotations

from rclpy.qos import QoSDurabilityPolicy, QoSHistoryPolicy, QoSProfile, QoSReliabilityPolicy


def reliable_qos(depth: int, *, transient_local: bool = False) -> QoSProfile:
    """A reliable keep-last profile of ``depth`` messages (>= 1); volatile unless ``transient_local``."""
    return QoSProfile(
        reliability=QoSReliabilityPolicy.RELIABLE,
        history=QoSHistoryPolicy.KEEP_LAST,
        depth=depth,
        durability=QoSDurabilityPolicy.TRANSIENT_LOCAL if transient_local else QoSDurabilityPolicy.VOLATILE,
    )


STATE_QOS = reliable_qos(5)
STATUS_QOS = reliable_qos(10)
LATCHED_QOS = reliable_qos(1, transient_local=True)
