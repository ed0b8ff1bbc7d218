"""What the planner services do, without ROS: validate a request, plan, answer.

The node (``kd_planner.node``) converts messages and calls these functions;
every bad input raises a ``kd_core.KdError`` subclass whose message names the
request field and what is valid, which the node returns as ``success=false``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from kd_core.errors import InvalidMotion, KdError, UnknownRobot
from kd_core.plan import ContactPlan, MotionPlan
from kd_core.robots import RobotModel, load_robot, robot_names

MAX_REQUEST_TEXT = 1_000_000  # characters of YAML a request may carry


def resolve_robot(name: str, default: str) -> RobotModel:
    """The robot of a request: ``name`` or the node's default when empty."""
    chosen = name or default
    try:
        return load_robot(chosen)
    except UnknownRobot as exc:
        raise UnknownRobot(f"field 'robot': unknown robot {chosen!r}; valid robots: {robot_names()}") from exc


def _check_name_or_text(field: str, name: str, text: str) -> None:
    """A request names a shipped file in ``field`` or carries its text in ``<field>_yaml``, not both."""
    if name and text:
        raise InvalidMotion(f"fields '{field}' and '{field}_yaml': give one of them, not both")
    if len(text) > MAX_REQUEST_TEXT:
        raise InvalidMotion(f"field '{field}_yaml': {len(text)} characters, at most {MAX_REQUEST_TEXT}")


def resolve_motion(robot: RobotModel, motion: str, motion_yaml: str) -> Any:
    """The MotionSpec named by ``motion`` (a shipped file) or given as ``motion_yaml`` text."""
    from kd_planner.motion_file import list_motions, load_motion, parse_motion

    _check_name_or_text("motion", motion, motion_yaml)
    if motion:
        available = list_motions(robot.name)
        if motion not in available:
            raise InvalidMotion(
                f"field 'motion': no motion {motion!r} for robot {robot.name!r}; valid: {available}"
            )
        spec = load_motion(robot.name, motion)
    elif motion_yaml:
        spec = parse_motion(motion_yaml, source="request.motion_yaml")
    else:
        raise InvalidMotion(
            f"fields 'motion' and 'motion_yaml' are both empty; give a shipped motion name "
            f"(valid for {robot.name!r}: {list_motions(robot.name)}) or a motion file's text"
        )
    if spec.robot != robot.name:
        raise InvalidMotion(f"field 'robot' is {robot.name!r} but the motion is for robot {spec.robot!r}")
    return spec


def plan_motion(
    robot: RobotModel,
    motion: str,
    motion_yaml: str,
    contact_plan: ContactPlan | None,
    progress: Callable[[str], None] | None = None,
) -> MotionPlan:
    """Run the kino-dynamic planner (Fig. 3) for a request; raises KdError on bad input."""
    from kd_planner.kinodynamic import plan_motion as run_kinodynamic

    spec = resolve_motion(robot, motion, motion_yaml)
    if contact_plan is not None:
        if not contact_plan.phases:
            raise InvalidMotion("field 'contact_plan': use_contact_plan is true but the plan has no phases")
        try:
            contact_plan.validate(robot.effector_names)
        except KdError as exc:
            raise InvalidMotion(f"field 'contact_plan': {exc}") from exc
    plan = run_kinodynamic(spec, robot, contact_plan=contact_plan, progress=progress)
    plan.validate()
    return plan


def plan_contacts(robot: RobotModel, scenario: str, scenario_yaml: str) -> Any:
    """Run the mixed-integer contact planner (Sec. 3.3.2) on a shipped or given scenario."""
    from kd_planner.contacts import list_scenarios, load_scenario, parse_scenario
    from kd_planner.contacts import plan_contacts as run

    _check_name_or_text("scenario", scenario, scenario_yaml)
    if scenario:
        available = list_scenarios()
        if scenario not in available:
            raise InvalidMotion(f"field 'scenario': no scenario {scenario!r}; valid: {available}")
        problem = load_scenario(scenario)
    elif scenario_yaml:
        problem = parse_scenario(scenario_yaml)
    else:
        raise InvalidMotion(
            f"fields 'scenario' and 'scenario_yaml' are both empty; valid scenario names: {list_scenarios()}"
        )
    if problem.robot != robot.name:
        raise InvalidMotion(
            f"field 'robot' is {robot.name!r} but the scenario is for robot {problem.robot!r}"
        )
    return run(problem.terrain, robot, problem.sequence, problem.settings)
