"""The graph's QoS profiles: reliable keep-last, with the depths and durabilities of the protocol."""

from __future__ import annotations

import pytest

pytest.importorskip("rclpy")

from rclpy.qos import QoSDurabilityPolicy, QoSHistoryPolicy, QoSReliabilityPolicy

from kd_core.qos import LATCHED_QOS, STATE_QOS, STATUS_QOS, reliable_qos


@pytest.mark.parametrize(
    ("profile", "depth", "durability"),
    [
        (STATE_QOS, 5, QoSDurabilityPolicy.VOLATILE),
        (STATUS_QOS, 10, QoSDurabilityPolicy.VOLATILE),
        (LATCHED_QOS, 1, QoSDurabilityPolicy.TRANSIENT_LOCAL),
    ],
)
def test_profiles(profile, depth: int, durability: QoSDurabilityPolicy) -> None:  # type: ignore[no-untyped-def]
    assert profile.reliability == QoSReliabilityPolicy.RELIABLE
    assert profile.history == QoSHistoryPolicy.KEEP_LAST
    assert profile.depth == depth
    assert profile.durability == durability


def test_reliable_qos_builds_equal_profiles() -> None:
    assert reliable_qos(5) == STATE_QOS
    assert reliable_qos(1, transient_local=True) == LATCHED_QOS
    assert reliable_qos(2000).depth == 2000
