"""KinematicsSettings (the motion file's ``kinematics:`` section) and obstacle parsing."""

from __future__ import annotations

import numpy as np
import pytest

import kd_planner.kinematics as kinematics
from kd_core import InvalidMotion
from kd_planner.kinematics import KinematicsSettings, obstacle_from_dict


def test_every_public_name_imports() -> None:
    for name in kinematics.__all__:
        assert getattr(kinematics, name) is not None
    assert kinematics.__all__ == sorted(kinematics.__all__)


def test_defaults_and_overrides() -> None:
    assert KinematicsSettings.from_dict(None) == KinematicsSettings()
    assert KinematicsSettings.from_dict({}) == KinematicsSettings()
    s = KinematicsSettings.from_dict(
        {
            "swing_height_m": 0.08,
            "horizon": False,
            "ik_max_iterations": 5,
            "obstacles": [{"type": "sphere", "center": [0, 0, 0.1], "radius": 0.05}],
            "via_points": {"FL_FOOT": [[0.4, 0.2, 0.1, 0.1]]},
        }
    )
    assert s.swing_height_m == 0.08 and s.horizon is False and s.ik_max_iterations == 5
    assert s.obstacles[0].kind == "sphere" and s.obstacles[0].radius == 0.05
    assert s.via_points["FL_FOOT"] == ((0.4, 0.2, 0.1, 0.1),)


@pytest.mark.parametrize(
    ("section", "message"),
    [
        ({"swing_height": 0.1}, r"unknown key 'swing_height'; valid keys: \[.*'swing_height_m'"),
        ({"swing_height_m": -0.1}, r"swing_height_m=-0.1 is out of range \[0, 1\]"),
        ({"weight_com": float("nan")}, r"weight_com=nan is out of range"),
        ({"ik_max_iterations": 0}, r"ik_max_iterations=0 is out of range \[1, 1000\]"),
        ({"ik_max_iterations": 2.5}, "expected an integer"),
        ({"horizon_corrections": -1}, r"horizon_corrections=-1 is out of range \[0, 100\]"),
        ({"ik_cost_tolerance": 2.0}, r"ik_cost_tolerance=2.0 is out of range \[0, 1\]"),
        (
            {"ik_cost_tolerance_before_horizon": -1e-3},
            r"ik_cost_tolerance_before_horizon=-0.001 is out of range",
        ),
        ({"horizon": 1}, "expected true or false"),
        ({"weight_com": "big"}, "expected a number"),
        ({"obstacles": {"type": "box"}}, "expected a list"),
        ({"via_points": {"FL_FOOT": [[0.1, 0.2]]}}, r"each via point is \[t, x, y, z\]"),
        ("nope", "expected a mapping"),
    ],
)
def test_bad_sections_raise_invalid_motion(section, message) -> None:
    with pytest.raises(InvalidMotion, match=message):
        KinematicsSettings.from_dict(section)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ({"type": "cylinder"}, r"type='cylinder'; valid types: \['box', 'sphere'\]"),
        ({"type": "box", "center": [0, 0, 0], "half_size": [0.1, 0.0, 0.1]}, "must be > 0"),
        ({"type": "box", "center": [0, 0], "half_size": [0.1, 0.1, 0.1]}, "expected 3 finite numbers"),
        ({"type": "sphere", "center": [0, 0, 0], "radius": -1}, r"radius=-1 must be a number in \(0, 100\)"),
        ({"type": "sphere", "center": [0, 0, 0], "radius": 1, "size": 2}, r"unknown keys \['size'\]"),
    ],
)
def test_bad_obstacles_raise_invalid_motion(item, message) -> None:
    with pytest.raises(InvalidMotion, match=message):
        obstacle_from_dict(item, 0)


def test_obstacle_signed_distance() -> None:
    box = obstacle_from_dict({"type": "box", "center": [0, 0, 0], "half_size": [1, 2, 3]})
    d = box.distance(np.array([[0, 0, 0], [2, 0, 0], [2, 3, 0], [0.5, 0, 0]]))
    np.testing.assert_allclose(d, [-1.0, 1.0, np.sqrt(2.0), -0.5])
    sphere = obstacle_from_dict({"type": "sphere", "center": [1, 0, 0], "radius": 0.5})
    np.testing.assert_allclose(sphere.distance(np.array([[1, 0, 0], [3, 0, 0]])), [-0.5, 1.5])
