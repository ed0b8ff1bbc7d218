"""Start-up configuration: terrain files and initial postures."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from kd_core.robots import load_robot
from kd_mujoco_bridge.config import load_terrain_file, posture_configuration, posture_names
from kd_mujoco_bridge.errors import InvalidConfiguration


def test_terrain_file_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "terrain.yaml"
    path.write_text(
        "surfaces:\n"
        "  - {name: ground, vertices: [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], friction: 0.6}\n"
        "  - {name: step, vertices: [[1, -1, 0.1], [1.3, -1, 0.1], [1.3, 1, 0.1], [1, 1, 0.1]]}\n"
    )
    terrain = load_terrain_file(str(path))
    assert terrain is not None
    assert terrain.names() == ["ground", "step"]
    assert terrain.surface("ground").friction == 0.6
    assert load_terrain_file("") is None


@pytest.mark.parametrize(
    ("text", "message"),
    [("surfaces: 3\n", "'surfaces' list"), ("surfaces: [\n", "not valid YAML"), ("- a\n", "'surfaces' list")],
)
def test_bad_terrain_files(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(InvalidConfiguration, match=message):
        load_terrain_file(str(path))


def test_missing_terrain_file() -> None:
    with pytest.raises(InvalidConfiguration, match="does not exist"):
        load_terrain_file("/nonexistent/terrain.yaml")


def test_postures_stand_on_the_ground() -> None:
    robot = load_robot("solo12")
    np.testing.assert_array_equal(posture_configuration(robot, ""), robot.standing_configuration())
    assert "standing" in posture_names(robot)
    for name in posture_names(robot):
        q = posture_configuration(robot, name)
        lowest = min(p.translation[2] for p in robot.effector_placements(q).values()) - 0.0175
        assert lowest == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(InvalidConfiguration, match="valid:"):
        posture_configuration(robot, "no_such_posture")
