"""Planner service logic without ROS: every bad request names its field."""

from __future__ import annotations

import pytest

from kd_core import ContactPhase, ContactPlan, InvalidMotion, UnknownRobot, load_robot
from kd_planner import requests
from kd_planner.motion_file import motion_path


def test_robot_defaults_and_unknown_robot() -> None:
    assert requests.resolve_robot("", "solo12").name == "solo12"
    assert requests.resolve_robot("talos", "solo12").name == "talos"
    with pytest.raises(UnknownRobot, match="field 'robot'.*valid robots"):
        requests.resolve_robot("atlas", "solo12")


def test_motion_by_name_or_text() -> None:
    robot = load_robot("solo12")
    spec = requests.resolve_motion(robot, "jump", "")
    assert spec.name == "jump" and spec.robot == "solo12"
    text = motion_path("solo12", "jump").read_text()
    assert requests.resolve_motion(robot, "", text).knots == spec.knots


@pytest.mark.parametrize(
    ("motion", "text", "needle"),
    [
        ("moonwalk", "", "field 'motion': no motion 'moonwalk'"),
        ("jump", "robot: solo12", "give one of them, not both"),
        ("", "", "both empty"),
        ("", "knots: [1, 2", "request.motion_yaml: not valid YAML"),
    ],
)
def test_bad_motion_fields(motion: str, text: str, needle: str) -> None:
    with pytest.raises(InvalidMotion, match=needle):
        requests.resolve_motion(load_robot("solo12"), motion, text)


def test_motion_for_another_robot() -> None:
    text = motion_path("talos", "walk").read_text()
    with pytest.raises(InvalidMotion, match="the motion is for robot 'talos'"):
        requests.resolve_motion(load_robot("solo12"), "", text)


def test_bad_contact_plans_are_refused_before_planning() -> None:
    robot = load_robot("solo12")
    with pytest.raises(InvalidMotion, match="no phases"):
        requests.plan_motion(robot, "jump", "", ContactPlan())
    bad = ContactPlan((ContactPhase("left_sole", 0.0, 1.0),))
    with pytest.raises(InvalidMotion, match="field 'contact_plan'.*unknown effector"):
        requests.plan_motion(robot, "jump", "", bad)
    overlapping = ContactPlan((ContactPhase("FL_FOOT", 0.0, 0.6), ContactPhase("FL_FOOT", 0.5, 1.0)))
    with pytest.raises(InvalidMotion, match="overlap"):
        requests.plan_motion(robot, "jump", "", overlapping)


def test_scenario_fields() -> None:
    robot = load_robot("solo12")
    with pytest.raises(InvalidMotion, match="field 'scenario': no scenario"):
        requests.plan_contacts(robot, "nowhere", "")
    with pytest.raises(InvalidMotion, match="both empty"):
        requests.plan_contacts(robot, "", "")
    with pytest.raises(InvalidMotion, match="scenario is for robot 'talos'"):
        requests.plan_contacts(robot, "stairs_handrail", "")


def test_shipped_scenario_plans() -> None:
    result = requests.plan_contacts(load_robot("solo12"), "gap_crossing", "")
    assert result.contact_plan.phases and result.status in (
        "optimal",
        "gap_limit",
        "node_limit",
        "time_limit",
    )


@pytest.mark.parametrize("field", ["motion", "scenario"])
def test_name_and_text_together_or_oversized_text_name_the_fields(field: str) -> None:
    robot = load_robot("solo12")
    call = requests.resolve_motion if field == "motion" else requests.plan_contacts
    with pytest.raises(InvalidMotion) as info:
        call(robot, "some_name", "robot: solo12")
    assert str(info.value) == f"fields '{field}' and '{field}_yaml': give one of them, not both"
    too_long = "#" * (requests.MAX_REQUEST_TEXT + 1)
    with pytest.raises(InvalidMotion) as info:
        call(robot, "", too_long)
    assert str(info.value) == (
        f"field '{field}_yaml': {len(too_long)} characters, at most {requests.MAX_REQUEST_TEXT}"
    )
