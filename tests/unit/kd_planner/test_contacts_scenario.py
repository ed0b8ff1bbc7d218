"""Scenario files of the contact planner (kd_planner.contacts.scenario)."""

from __future__ import annotations

import numpy as np
import pytest

import kd_planner.contacts as contacts
from kd_core import InvalidMotion, InvalidSurface, load_robot
from kd_planner.contacts import list_scenarios, load_scenario, parse_scenario
from kd_planner.contacts.scenario import SCENARIO_DIR

EXPECTED = {"gap_crossing", "push_recovery", "slope_down", "stairs_handrail", "stepping_stones"}


def test_exports_import() -> None:
    assert contacts.__all__ == sorted(contacts.__all__)
    for name in contacts.__all__:
        assert getattr(contacts, name) is not None


def test_shipped_scenarios_load_and_are_consistent() -> None:
    assert set(list_scenarios()) == EXPECTED
    for name in list_scenarios():
        sc = load_scenario(name)
        robot = load_robot(sc.robot)
        assert sc.name == name and sc.description
        assert 0 < sc.sequence.num_fixed < len(sc.sequence.contacts) or name == "gap_crossing"
        for c in sc.sequence.contacts:
            assert c.effector in robot.effector_names
            if c.position is not None:
                assert sc.terrain.surfaces_containing(c.position.tolist(), 1e-3), (
                    f"{name}: fixed contact off terrain"
                )


def test_parse_round_trip_of_a_shipped_file() -> None:
    text = (SCENARIO_DIR / "push_recovery.yaml").read_text()
    sc = parse_scenario(text)
    robot = load_robot("talos")
    np.testing.assert_allclose(sc.sequence.initial_lmom, [robot.mass * 1.0, 0.0, 0.0])
    assert sc.settings.dynamics_model == "iterative"
    assert sc.terrain.names() == ["tile_a", "tile_b"]


MINIMAL = """
robot: solo12
terrain:
  - {name: g, vertices: [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]}
initial_state: {com: [0, 0, 0.2]}
contacts:
  - {effector: FL_FOOT, t_start: 0.0, t_end: 0.5}
"""


@pytest.mark.parametrize(
    ("edit", "error", "match"),
    [
        (("robot: solo12", "robot: atlas"), InvalidMotion, "robot='atlas'; valid"),
        (("initial_state:", "initial_stat:"), InvalidMotion, r"unknown key\(s\) \['initial_stat'\]"),
        (("t_end: 0.5}", "t_end: 0.5, foot: 1}"), InvalidMotion, r"contacts\[0\]: unknown key"),
        (("t_end: 0.5", "t_end: -0.5"), InvalidMotion, "t_end=-0.5 must be > t_start"),
        (("com: [0, 0, 0.2]", "com: [0, 0]"), InvalidMotion, "initial_state.com"),
        (("[1, 1, 0], [-1, 1, 0]", "[0, 0.2, 0], [1, 1, 0], [-1, 1, 0]"), InvalidSurface, "convex"),
        (("contacts:", "settings: {dynamics_model: lip}\ncontacts:"), InvalidMotion, "dynamics_model='lip'"),
        (("robot", "robot: [unclosed"), InvalidMotion, "not valid YAML"),
        (
            ("contacts:", "limits: {FL_HAND: {com_distance: 0.1}}\ncontacts:"),
            InvalidMotion,
            "unknown effector",
        ),
        (("contacts:", "limits: {default: {com_distance: -1}}\ncontacts:"), InvalidMotion, "com_distance=-1"),
    ],
)
def test_bad_scenarios_are_rejected(edit: tuple[str, str], error: type, match: str) -> None:
    text = MINIMAL.replace(edit[0], edit[1], 1)
    with pytest.raises(error, match=match):
        parse_scenario(text)


def test_unknown_scenario_name_lists_valid_ones() -> None:
    with pytest.raises(InvalidMotion, match="valid: \\['gap_crossing'"):
        load_scenario("moon_walk")
