"""Tests of kd_planner.motion_file: shipped motions load, bad files name the bad item."""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import pytest
import yaml

from kd_core import ContactPlan, InvalidMotion, Terrain, load_robot
from kd_planner.dynamics import DynamicsSettings
from kd_planner.motion_file import MotionSpec, list_motions, load_motion, motion_path, parse_motion

BASE: dict[str, Any] = {
    "robot": "solo12",
    "name": "test_jump",
    "knots": {"count": 20, "dt": 0.05, "dt_min": 0.03, "dt_max": 0.08},
    "initial_state": {"posture": "standing"},
    "terrain": [{"name": "ground", "center": [0.0, 0.0, 0.0], "size": [4.0, 4.0], "friction": 0.7}],
    "contacts": {
        e: [{"t_start": 0.0, "t_end": 0.4, "surface": "ground"}, {"t_start": 0.6, "t_end": 1.0}]
        for e in ("FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT")
    },
    "targets": {"com_offset": [0.0, 0.0, 0.0]},
    "dynamics": {"heuristic": "trust_region"},
    "kinematics": {"anything": {"nested": 1}},
}


def text(data: dict) -> str:
    return yaml.safe_dump(data)


def mutated(path: list, value: object) -> str:
    data = copy.deepcopy(BASE)
    node = data
    for key in path[:-1]:
        node = node.setdefault(key, {}) if isinstance(node, dict) else node[key]
    if value is _DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return text(data)


_DELETE = object()


def test_base_file_parses_with_defaults() -> None:
    spec = parse_motion(text(BASE))
    robot = load_robot("solo12")
    assert isinstance(spec, MotionSpec)
    assert spec.knots == 20 and spec.duration == pytest.approx(1.0)
    assert spec.q0.shape == (robot.nq,) and spec.v0.shape == (robot.nv,)
    np.testing.assert_allclose(spec.com0, robot.com(spec.q0), atol=1e-12)
    np.testing.assert_allclose(spec.lmom0, 0.0, atol=1e-12)
    assert isinstance(spec.contact_plan, ContactPlan) and isinstance(spec.terrain, Terrain)
    assert isinstance(spec.dynamics, DynamicsSettings) and spec.dynamics.tolerance == 1e-4
    assert spec.kinematics == {"anything": {"nested": 1}} and spec.kinodynamic == {}
    # default positions: effector placements at q0; point feet touch the ground (radius above it)
    placements = robot.effector_placements(spec.q0)
    for phase in spec.contact_plan.phases:
        np.testing.assert_allclose(phase.position, placements[phase.effector].translation, atol=1e-9)
        assert phase.position[2] == pytest.approx(robot.effector(phase.effector).radius, abs=1e-9)
        assert phase.surface == "ground"


def test_offsets_put_contacts_on_the_surface_plane() -> None:
    data = copy.deepcopy(BASE)
    data["terrain"].append({"name": "step", "center": [0.5, 0.0, 0.1], "size": [0.4, 1.0]})
    data["contacts"]["FL_FOOT"][1] = {"t_start": 0.6, "t_end": 1.0, "offset": [0.3, 0.0], "surface": "step"}
    spec = parse_motion(text(data))
    phase = spec.contact_plan.phases_of("FL_FOOT")[1]
    assert phase.position[2] == pytest.approx(0.1 + 0.0175)
    assert spec.terrain.surface("step").contains((phase.position - [0, 0, 0.0175]).tolist())


@pytest.mark.parametrize("robot", ["solo12", "talos"])
def test_shipped_motions_load(robot: str) -> None:
    names = list_motions(robot)
    assert names, f"no motions shipped for {robot}"
    for name in names:
        spec = load_motion(robot, name)
        assert spec.robot == robot and spec.name == name
        assert motion_path(robot, name).is_file()
        assert spec.text and spec.source.endswith(f"{name}.yaml")
    assert all(m.split("/")[0] in ("solo12", "talos") for m in list_motions())


def test_required_motions_are_shipped() -> None:
    assert {"jump", "trot"} <= set(list_motions("solo12"))
    assert {"walk", "stairs_up"} <= set(list_motions("talos"))


def test_jump_has_a_full_flight_phase() -> None:
    spec = load_motion("solo12", "jump")
    starts = [p.t_start for p in spec.contact_plan.phases if p.t_start > 0]
    ends = [p.t_end for p in spec.contact_plan.phases if p.t_start == 0]
    flight = min(starts) - max(ends)
    assert 0.2 - 1e-9 <= flight <= 0.3 and 1.0 <= spec.duration <= 1.5


@pytest.mark.parametrize(
    ("path", "value", "needle"),
    [
        (["contacts", "FL_FOOT", 1, "t_start"], 0.3, "overlap"),
        (["contacts", "FL_FOOT", 0, "t_end"], 0.0, "t_end=0 must be > t_start=0"),
        (["contacts", "FL_FOOT", 1, "t_end"], 1.5, "horizon"),
        (["knots", "dt_min"], 0.09, "dt_min=0.09 must be <= dt_max=0.08"),
        (["contacts", "LEFT_PAW"], [{"t_start": 0.0, "t_end": 0.4}], "unknown effector 'LEFT_PAW'"),
        (["terrain", 0, "friction"], -0.5, "friction=-0.5 must be in [0, 10]"),
        (["dynamics", "heuristic"], "newton", "heuristic='newton' must be one of"),
        (["dynamics", "tolerance"], -1.0, "dynamics.tolerance=-1.0 must be in (0, 1]"),
        (["dynamics", "weights", "force"], -1.0, "dynamics.weights.force=-1.0"),
        (["dynamics", "max_effector_com_distance"], {"TAIL": 0.3}, "unknown effector 'TAIL'"),
        (["dynamics", "unknown_setting"], 1, "unknown key dynamics.unknown_setting"),
        (["knots", "count"], 1, "knots.count=1 must be in [2, 2000]"),
        (["knots", "count"], 2.5, "knots.count=2.5 must be an integer"),
        (["bogus"], 1, "unknown key bogus"),
        (["robot"], "atlas", "robot='atlas' must be one of"),
        (["initial_state", "posture"], "crouch", "posture='crouch' must be one of"),
        (["initial_state", "joints"], {"FL_KNEE": 1.0}, "unknown joint 'FL_KNEE'"),
        (["initial_state", "base_orientation"], [0, 0, 0, 2], "unit quaternion"),
        (["contacts", "FL_FOOT", 0, "position"], [0.2, 0.2, 0.3], "is not on surface 'ground'"),
        (["contacts", "FL_FOOT", 1, "surface"], "lava", "surface='lava' is not a terrain surface"),
        (["targets", "via_points"], [{"time": 0.5}], "a via point needs"),
        (["targets", "via_points"], [{"time": 5.0, "com": [0, 0, 0]}], "time=5.0 must be in [0, 1]"),
        (["kinematics"], [1, 2], "kinematics must be a mapping"),
        (["knots"], _DELETE, "knots.count: is required"),
        (["terrain", 0, "size"], [-1.0, 1.0], "must be > 0"),
    ],
)
def test_bad_input_names_the_item(path: list, value: object, needle: str) -> None:
    with pytest.raises(InvalidMotion) as info:
        parse_motion(mutated(path, value), source="bad.yaml")
    assert needle in str(info.value), str(info.value)
    assert "bad.yaml" in str(info.value)


def test_not_yaml_and_missing_file() -> None:
    with pytest.raises(InvalidMotion, match="not valid YAML"):
        parse_motion("robot: [solo12", source="x.yaml")
    with pytest.raises(InvalidMotion, match="valid: .*jump"):
        load_motion("solo12", "moonwalk")


def test_passthrough_sections_are_not_validated_here() -> None:
    spec = parse_motion(mutated(["kinodynamic"], {"iterations": 3, "whatever": [1]}))
    assert spec.kinodynamic == {"iterations": 3, "whatever": [1]}
