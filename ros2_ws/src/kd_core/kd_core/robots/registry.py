"""Registry of robots: every ``data/<name>.yaml`` file is a robot.

Add a robot by adding a data file (URDF/SRDF from example-robot-data, posture,
effectors, limits); no code changes are needed.
"""

from __future__ import annotations

import functools
from pathlib import Path

import yaml

from kd_core.errors import UnknownRobot
from kd_core.robots.model import RobotModel, build_robot

DATA_DIR = Path(__file__).parent / "data"


def robot_names() -> list[str]:
    """Names of every robot in the registry, sorted."""
    return sorted(p.stem for p in DATA_DIR.glob("*.yaml"))


@functools.cache
def _load(name: str) -> RobotModel:
    with open(DATA_DIR / f"{name}.yaml") as f:
        return build_robot(yaml.safe_load(f))


def load_robot(name: str) -> RobotModel:
    """The robot called ``name`` (cached; treat it as read-only).

    Raises:
        UnknownRobot: the name is not in the registry; the message lists valid names.
    """
    if not isinstance(name, str) or name not in robot_names():
        raise UnknownRobot(f"unknown robot {name!r}; valid robots: {robot_names()}")
    return _load(name)
