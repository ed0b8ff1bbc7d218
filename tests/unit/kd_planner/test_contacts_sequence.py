"""ContactPlannerSettings: one test per kind of bad value, asserting the error and its message."""

from __future__ import annotations

import pytest

from kd_core.errors import InvalidMotion
from kd_planner.contacts import ContactPlannerSettings


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"time_step": 0.6}, "time_step=0.6 must be in [0.01, 0.5] s"),
        ({"time_step": 0.001}, "time_step=0.001 must be in [0.01, 0.5] s"),
        ({"iterations": 0}, "iterations=0 must be in [1, 50]"),
        ({"iterations": 51}, "iterations=51 must be in [1, 50]"),
        ({"surface_margin": -0.01}, "surface_margin=-0.01 must be in [0, 0.2] m"),
        ({"surface_margin": 0.3}, "surface_margin=0.3 must be in [0, 0.2] m"),
        ({"yaw_sectors": 1}, "yaw_sectors=1 must be in [2, 16]"),
        ({"yaw_sectors": 17}, "yaw_sectors=17 must be in [2, 16]"),
        ({"time_trust_region": 0.0}, "time_trust_region=0.0 must be > 0 s"),
        ({"node_limit": 0}, "node_limit=0 must be >= 1"),
    ],
)
def test_bad_values_name_the_field_and_the_range(overrides: dict, message: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(InvalidMotion) as info:
        ContactPlannerSettings(**overrides)
    assert str(info.value) == message


@pytest.mark.parametrize(
    "overrides", [{"time_step": 0.01}, {"time_step": 0.5}, {"iterations": 1}, {"surface_margin": 0}]
)
def test_bounds_are_valid(overrides: dict) -> None:  # type: ignore[type-arg]
    ContactPlannerSettings(**overrides)
