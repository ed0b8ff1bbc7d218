"""Stamps <-> integer nanoseconds: exact round trips (messages are paired by equal stamps)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from kd_core.stamps import set_stamp, stamp_to_ns, stamp_to_sec


def test_round_trip_is_exact() -> None:
    rng = np.random.default_rng(0)
    for time_ns in [0, 1, 999_999_999, 1_000_000_000, *rng.integers(0, 2**62, 100).tolist()]:
        stamp = SimpleNamespace(sec=-1, nanosec=-1)
        set_stamp(stamp, int(time_ns))
        assert 0 <= stamp.nanosec < 1_000_000_000
        assert stamp_to_ns(stamp) == time_ns


def test_seconds() -> None:
    assert stamp_to_sec(SimpleNamespace(sec=3, nanosec=250_000_000)) == 3.25
    assert stamp_to_ns(SimpleNamespace(sec=3, nanosec=250_000_000)) == 3_250_000_000
