"""Shared fixtures: one Simulator per robot per test module (model compilation costs ~0.1-0.3 s)."""

from __future__ import annotations

import pytest

from kd_core.robots import RobotModel, load_robot

ROBOTS = ["solo12", "talos"]


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request: pytest.FixtureRequest) -> RobotModel:
    return load_robot(request.param)
