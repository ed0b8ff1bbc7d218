"""The lockstep tick rule (same stamp on both messages, once per stamp) and the base state reading."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from kd_core.lockstep import StatePair, read_base_state
from kd_core.stamps import set_stamp


def _message(time_ns: int) -> SimpleNamespace:
    msg = SimpleNamespace(header=SimpleNamespace(stamp=SimpleNamespace(sec=0, nanosec=0)))
    set_stamp(msg.header.stamp, time_ns)
    return msg


def test_due_once_per_common_stamp() -> None:
    pair = StatePair()
    assert pair.due() is None
    pair.base = _message(1_000_000)
    assert pair.due() is None  # no joint states yet
    pair.joints = _message(0)
    assert pair.due() is None  # stamps differ
    pair.joints = _message(1_000_000)
    assert pair.due() == 1_000_000
    assert pair.due() is None  # answered already
    pair.joints = _message(1_000_000)  # the same state again (e.g. a re-delivery)
    assert pair.due() is None
    pair.base = _message(2_000_000)
    assert pair.due() is None
    pair.joints = _message(2_000_000)
    assert pair.due() == 2_000_000


def test_read_base_state_matches_the_bridge_layout() -> None:
    geometry = pytest.importorskip("nav_msgs.msg")
    base = geometry.Odometry()
    rng = np.random.default_rng(1)
    expected_q, expected_v = rng.standard_normal(7), rng.standard_normal(6)
    pose, twist = base.pose.pose, base.twist.twist
    pose.position.x, pose.position.y, pose.position.z = expected_q[:3]
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = expected_q[3:]
    twist.linear.x, twist.linear.y, twist.linear.z = expected_v[:3]
    twist.angular.x, twist.angular.y, twist.angular.z = expected_v[3:]
    q, v = np.full(19, 7.0), np.full(18, 7.0)
    read_base_state(base, q, v)
    assert np.array_equal(q[:7], expected_q) and np.array_equal(v[:6], expected_v)
    assert np.all(q[7:] == 7.0) and np.all(v[6:] == 7.0)  # joints untouched
