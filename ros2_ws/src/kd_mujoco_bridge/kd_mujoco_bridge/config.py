"""Start-up configuration of the bridge: terrain files and initial postures (no ROS)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from kd_core.robots import RobotModel
from kd_core.terrain import Terrain
from kd_mujoco_bridge.errors import InvalidConfiguration


def load_terrain_file(path: str) -> Terrain | None:
    """A terrain YAML file (``surfaces: [{name, vertices, friction}]``); "" -> None.

    Raises:
        InvalidConfiguration: missing file, bad YAML or invalid surfaces (the message names them).
    """
    if not path:
        return None
    file = Path(path)
    if not file.is_file():
        raise InvalidConfiguration(f"terrain_file {path!r} does not exist")
    try:
        with open(file) as f:
            data = yaml.safe_load(f) or {}
    except yaml.YAMLError as exc:
        raise InvalidConfiguration(f"terrain_file {path!r} is not valid YAML: {exc}") from exc
    if not isinstance(data, dict) or not isinstance(data.get("surfaces"), list):
        raise InvalidConfiguration(f"terrain_file {path!r}: expected a mapping with a 'surfaces' list")
    return Terrain.from_dicts(data["surfaces"])


def posture_names(robot: RobotModel) -> list[str]:
    """Names of the SRDF postures of ``robot``, sorted."""
    return sorted(entry.key() for entry in robot.model.referenceConfigurations)


def posture_configuration(robot: RobotModel, posture: str) -> np.ndarray:
    """SRDF posture ``posture`` ("" = reference) with the lowest foot contact on z = 0."""
    if not posture:
        return robot.standing_configuration()
    configurations = robot.model.referenceConfigurations
    if posture not in configurations:
        raise InvalidConfiguration(
            f"initial_posture {posture!r} is not an SRDF posture of {robot.name}; valid: {posture_names(robot)}"
        )
    q = np.array(configurations[posture])
    lows = []
    for effector, placement in robot.effector_placements(q).items():
        e = robot.effector(effector)
        if e.role == "foot":
            lows.append(placement.translation[2] - (e.radius if e.contact == "point" else 0.0))
    q[2] -= min(lows)
    return q
