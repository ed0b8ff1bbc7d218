"""Shared pytest set-up: import paths of the workspace sources and scripts."""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for sub in ("scripts", "ros2_ws/src/kd_mujoco_bridge", "ros2_ws/src/kd_feedback", "ros2_ws/src/kd_planner",
            "ros2_ws/src/kd_core"):  # fmt: skip
    path = str(ROOT / sub)
    if path not in sys.path:
        sys.path.insert(0, path)
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("MUJOCO_GL", "osmesa")


def pytest_configure(config: object) -> None:
    """Give this test run a ROS_DOMAIN_ID of its own (held until the run ends)."""
    from kdtools.domain import acquire_domain

    lease = acquire_domain()
    os.environ["ROS_DOMAIN_ID"] = str(lease.domain_id)
    config._kd_domain_lease = lease  # type: ignore[attr-defined]
