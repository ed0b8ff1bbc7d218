r"""Contact-planning scenarios: self-contained YAML files (robot, terrain, sequence, settings).

Schema (every key is checked; an unknown key or a bad value raises
``InvalidMotion`` naming it and the valid choices)::

    name: str                       # defaults to the file name
    robot: solo12 | talos
    description: str
    terrain: [{name, vertices: [[x, y, z], ...] (CCW seen from above), friction}]
    initial_state: {com: [3], com_velocity: [3] (m/s) | lmom: [3] (kg m/s), amom: [3]}
    goal: {com: [3], com_velocity: [3], com_tolerance: m, axes: [3]}
    heading: rad
    yaw_range: [min, max]           # SOC reachability
    max_yaw_change: rad
    limits:                         # per effector name, or "default"
      default: {step_min: [3], step_max: [3], com_distance: m, com_offset: [3],
                max_force: (m g), circles: [{center: [2], radius: m}]}
    contacts:                       # the first N_0 with a position are fixed
      - {effector, t_start, t_end, position: [3], yaw: rad, surface: name}
    settings: {dynamics_model, reachability, formulation, time_step, time_step_range,
               time_trust_region, iterations, surface_margin, yaw_sectors,
               angular_momentum, absolute_gap, relative_gap, node_limit, time_limit_sec,
               weights: {...ContactWeights fields}}

Shipped scenarios live next to this module in ``scenarios/<name>.yaml``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from kd_core.errors import InvalidMotion, InvalidSurface, KdError
from kd_core.robots import load_robot, robot_names
from kd_core.terrain import Terrain
from kd_planner.contacts.sequence import (
    ContactPlannerSettings,
    ContactSequence,
    ContactSpec,
    ContactWeights,
    EffectorLimits,
    Goal,
)

SCENARIO_DIR = Path(__file__).parent / "scenarios"

_TOP_KEYS = {
    "name", "robot", "description", "terrain", "initial_state", "goal", "heading", "yaw_range",
    "max_yaw_change", "limits", "contacts", "settings",
}  # fmt: skip
_STATE_KEYS = {"com", "com_velocity", "lmom", "amom"}
_GOAL_KEYS = {"com", "com_velocity", "com_tolerance", "axes"}
_LIMIT_KEYS = {"step_min", "step_max", "com_distance", "com_offset", "max_force", "circles"}
_CONTACT_KEYS = {"effector", "t_start", "t_end", "position", "yaw", "surface"}
_SETTINGS_KEYS = {f.name for f in dataclasses.fields(ContactPlannerSettings)}
_WEIGHT_KEYS = {f.name for f in dataclasses.fields(ContactWeights)}


@dataclass(frozen=True)
class ContactScenario:
    """A contact-planning problem: the robot name, terrain, sequence and settings."""

    name: str
    robot: str
    terrain: Terrain
    sequence: ContactSequence
    settings: ContactPlannerSettings
    description: str = ""


def _check_keys(where: str, item: Any, valid: set[str]) -> dict:
    if not isinstance(item, dict):
        raise InvalidMotion(f"{where}: expected a mapping, got {type(item).__name__}")
    unknown = sorted(set(item) - valid)
    if unknown:
        raise InvalidMotion(f"{where}: unknown key(s) {unknown}; valid: {sorted(valid)}")
    return item


def _vector(where: str, value: Any, size: int) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=float).reshape(size)
    except (TypeError, ValueError) as exc:
        raise InvalidMotion(f"{where}={value!r} must be a list of {size} numbers") from exc
    if not np.all(np.isfinite(v)):
        raise InvalidMotion(f"{where}={value!r} must be finite")
    return v


def _number(where: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidMotion(f"{where}={value!r} must be a number") from exc
    if not np.isfinite(v):
        raise InvalidMotion(f"{where}={value!r} must be finite")
    return v


def _limits(where: str, item: Any) -> EffectorLimits:
    d = _check_keys(where, item, _LIMIT_KEYS)
    kwargs: dict[str, Any] = {}
    for key in ("step_min", "step_max", "com_offset"):
        if key in d:
            kwargs[key] = _vector(f"{where}.{key}", d[key], 3)
    for key in ("com_distance", "max_force"):
        if key in d:
            kwargs[key] = _number(f"{where}.{key}", d[key])
    if "circles" in d:
        circles = []
        for i, c in enumerate(d["circles"] or []):
            c = _check_keys(f"{where}.circles[{i}]", c, {"center", "radius"})
            circles.append(
                (
                    _vector(f"{where}.circles[{i}].center", c["center"], 2),
                    _number(f"{where}.circles[{i}]", c["radius"]),
                )
            )
        kwargs["circles"] = tuple(circles)
    try:
        return EffectorLimits(**kwargs)
    except InvalidMotion as exc:
        raise InvalidMotion(f"{where}: {exc}") from exc


def _settings(item: Any) -> ContactPlannerSettings:
    d = dict(_check_keys("settings", item or {}, _SETTINGS_KEYS))
    if "weights" in d:
        w = _check_keys("settings.weights", d["weights"], _WEIGHT_KEYS)
        d["weights"] = ContactWeights(**{k: _number(f"settings.weights.{k}", v) for k, v in w.items()})
    if "time_step_range" in d:
        d["time_step_range"] = tuple(_vector("settings.time_step_range", d["time_step_range"], 2))
    for key in ("time_step", "time_trust_region", "surface_margin", "absolute_gap", "relative_gap",
                "time_limit_sec"):  # fmt: skip
        if key in d:
            d[key] = _number(f"settings.{key}", d[key])
    for key in ("iterations", "yaw_sectors", "node_limit"):
        if key in d:
            d[key] = int(_number(f"settings.{key}", d[key]))
    return ContactPlannerSettings(**d)


def parse_scenario(text: str, name: str = "", robot: str | None = None) -> ContactScenario:
    """Parse scenario YAML text (see the module docstring for the schema).

    Args:
        text: the YAML document.
        name: fallback name when the document has none.
        robot: overrides the document's robot (the service passes its robot name).

    Raises:
        InvalidMotion: bad YAML, unknown keys, bad values, unknown robot.
        InvalidSurface: a surface that is not a convex planar polygon.
    """
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise InvalidMotion(f"scenario {name!r}: not valid YAML: {exc}") from exc
    d = _check_keys(f"scenario {name!r}", doc, _TOP_KEYS)
    name = str(d.get("name", name))
    robot_name = robot or d.get("robot")
    if robot_name not in robot_names():
        raise InvalidMotion(f"scenario {name!r}: robot={robot_name!r}; valid: {robot_names()}")
    for key in ("terrain", "initial_state", "contacts"):
        if key not in d:
            raise InvalidMotion(f"scenario {name!r}: missing key {key!r}")
    if not isinstance(d["terrain"], list):
        raise InvalidMotion(f"scenario {name!r}: terrain must be a list of surfaces")
    for i, s in enumerate(d["terrain"]):
        _check_keys(f"terrain[{i}]", s, {"name", "vertices", "friction"})
    try:
        terrain = Terrain.from_dicts(d["terrain"])
    except (TypeError, ValueError) as exc:
        raise InvalidSurface(f"scenario {name!r}: bad terrain surface: {exc}") from exc
    state = _check_keys("initial_state", d["initial_state"], _STATE_KEYS)
    if "com" not in state:
        raise InvalidMotion("initial_state: missing key 'com'")
    mass = load_robot(robot_name).mass
    if "com_velocity" in state and "lmom" in state:
        raise InvalidMotion("initial_state: give com_velocity or lmom, not both")
    lmom = (
        _vector("initial_state.lmom", state["lmom"], 3)
        if "lmom" in state
        else mass * _vector("initial_state.com_velocity", state.get("com_velocity", [0, 0, 0]), 3)
    )
    goal_d = _check_keys("goal", d.get("goal") or {}, _GOAL_KEYS)
    goal = Goal(
        com=_vector("goal.com", goal_d["com"], 3) if "com" in goal_d else None,
        com_velocity=_vector("goal.com_velocity", goal_d["com_velocity"], 3)
        if "com_velocity" in goal_d
        else None,
        com_tolerance=_number("goal.com_tolerance", goal_d["com_tolerance"])
        if "com_tolerance" in goal_d
        else None,
        axes=_vector("goal.axes", goal_d.get("axes", [1, 1, 1]), 3),
    )
    limits_d = d.get("limits") or {}
    if not isinstance(limits_d, dict):
        raise InvalidMotion("limits: expected a mapping of effector name -> limits")
    effector_names = load_robot(robot_name).effector_names
    unknown = sorted(set(limits_d) - {"default", *effector_names})
    if unknown:
        raise InvalidMotion(f"limits: unknown effector(s) {unknown}; valid: ['default', *{effector_names}]")
    default = _limits("limits.default", limits_d["default"]) if "default" in limits_d else EffectorLimits()
    limits = {k: _limits(f"limits.{k}", v) for k, v in limits_d.items() if k != "default"}
    if not isinstance(d["contacts"], list):
        raise InvalidMotion("contacts: expected a list")
    contacts = []
    for i, c in enumerate(d["contacts"]):
        c = _check_keys(f"contacts[{i}]", c, _CONTACT_KEYS)
        for key in ("effector", "t_start", "t_end"):
            if key not in c:
                raise InvalidMotion(f"contacts[{i}]: missing key {key!r}")
        contacts.append(
            ContactSpec(
                effector=str(c["effector"]),
                t_start=_number(f"contacts[{i}].t_start", c["t_start"]),
                t_end=_number(f"contacts[{i}].t_end", c["t_end"]),
                position=_vector(f"contacts[{i}].position", c["position"], 3) if "position" in c else None,
                yaw=_number(f"contacts[{i}].yaw", c["yaw"]) if "yaw" in c else None,
                surface=str(c.get("surface", "")),
            )
        )
    kwargs: dict[str, Any] = {}
    if "heading" in d:
        kwargs["heading"] = _number("heading", d["heading"])
    if "yaw_range" in d:
        kwargs["yaw_range"] = tuple(_vector("yaw_range", d["yaw_range"], 2))
    if "max_yaw_change" in d:
        kwargs["max_yaw_change"] = _number("max_yaw_change", d["max_yaw_change"])
    sequence = ContactSequence(
        contacts=tuple(contacts),
        initial_com=_vector("initial_state.com", state["com"], 3),
        initial_lmom=lmom,
        initial_amom=_vector("initial_state.amom", state.get("amom", [0, 0, 0]), 3),
        goal=goal,
        limits=limits,
        default_limits=default,
        **kwargs,
    )
    return ContactScenario(
        name=name,
        robot=str(robot_name),
        terrain=terrain,
        sequence=sequence,
        settings=_settings(d.get("settings")),
        description=str(d.get("description", "")).strip(),
    )


def list_scenarios() -> list[str]:
    """Names of the shipped scenarios, sorted."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def load_scenario(name: str, robot: str | None = None) -> ContactScenario:
    """The shipped scenario ``name`` (see ``list_scenarios``).

    Raises:
        InvalidMotion: unknown name (the message lists the valid ones) or a bad file.
    """
    if name not in list_scenarios():
        raise InvalidMotion(f"unknown contact scenario {name!r}; valid: {list_scenarios()}")
    text = (SCENARIO_DIR / f"{name}.yaml").read_text()
    try:
        return parse_scenario(text, name=name, robot=robot)
    except KdError as exc:
        raise type(exc)(f"scenario file {name}.yaml: {exc}") from exc
