r"""Motion files: schema, validation and loading (ARCHITECTURE.md §5).

One YAML file per motion under ``kd_planner/motions/<robot>/<name>.yaml``::

    robot: solo12
    name: jump
    description: free text
    knots: {count: 48, dt: 0.025, dt_min: 0.015, dt_max: 0.04, fixed_duration: true}
    initial_state:
      posture: standing            # SRDF posture name (default: the robot's reference posture)
      joints: {FL_KFE: -1.6}        # optional overrides (name -> rad) or a full list of n values
      base_position: [0, 0, 0.23]   # optional; default: posture put on the ground (z) at x = y = 0
      base_orientation: [0, 0, 0, 1]
      velocity: [...]               # optional (nv,), pinocchio free-flyer convention
      com: [...]; lmom: [...]; amom: [...]   # optional; default from pinocchio at (q0, v0)
    terrain:                        # list of convex surfaces; default: flat ground, mu 0.7
      - {name: ground, vertices: [[x, y, z], ...], friction: 0.7}
      - {name: step1, center: [0.3, 0, 0.1], size: [0.3, 1.0], pitch: 0.0, roll: 0.0, friction: 0.7}
    contacts:                       # effector -> phases, times in seconds
      FL_FOOT:
        - {t_start: 0.0, t_end: 0.4, surface: ground}           # position: placement at q0
        - {t_start: 0.7, t_end: 1.2, offset: [0.1, 0.0]}        # 2D offset: z from the surface
        - {t_start: 1.3, t_end: 1.5, position: [0.3, 0.1, 0.0175], orientation: [0, 0, 0, 1]}
    targets:
      com_offset: [0.3, 0, 0]       # or com: [x, y, z]; final CoM target
      lmom: [0, 0, 0]; amom: [0, 0, 0]
      via_points: [{time: 0.6, com_offset: [0, 0, 0.06], weight: 1000}]
    dynamics: {heuristic: trust_region, time_optimization: false, ...}   # see DynamicsSettings
    kinematics: {...}               # passed through, validated by kd_planner.kinematics
    kinodynamic: {...}              # passed through, validated by kd_planner.kinodynamic

Conventions. A contact ``position`` is the effector's contact frame origin (the
sole frame for flat feet, the sphere centre for point feet and hands, as in
``kd_core.ContactPhase``); the contact point used for surface membership (13)
is that origin moved by ``radius`` against the surface normal. A 2D ``offset``
is horizontal and puts the contact point on the plane of the phase's surface,
which is what a step onto a stair tread means. The default orientation is the
effector orientation at q0, tilted by the smallest rotation that aligns its z
axis with the surface normal (flat contacts only; point contacts keep it).

Every error is ``kd_core.InvalidMotion`` naming the file, the key, the value and
the valid range; unknown keys are errors except inside ``kinematics`` and
``kinodynamic``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yaml

from kd_core.errors import InvalidMotion, InvalidPlan, InvalidSurface, KdError
from kd_core.plan import ContactPhase, ContactPlan
from kd_core.robots import RobotModel, load_robot, robot_names
from kd_core.terrain import Surface, Terrain
from kd_planner.dynamics.settings import (
    FRICTION_CONES,
    HEURISTICS,
    DynamicsSettings,
    DynamicsWeights,
    ExternalForce,
)

MOTIONS_DIR = Path(__file__).parent / "motions"
MAX_KNOTS = 2000
_MEMBERSHIP_TOL = 1e-3  # [m] a contact point this close to its surface counts as on it


@dataclass(frozen=True)
class ViaPoint:
    """A CoM (and optionally linear momentum) reward at a nominal time (user reward of (4a)).

    Attributes:
        time: nominal time [s]; matched to knot round(time / dt).
        com: (3,) CoM target [m] or None; lmom: (3,) linear momentum target [kg m/s] or None.
        weight: weight of the CoM term (normalized units, see DynamicsWeights).
    """

    time: float
    com: np.ndarray | None
    lmom: np.ndarray | None
    weight: float


@dataclass(frozen=True)
class MotionTargets:
    """Final targets of the motion: CoM [m], linear [kg m/s] and angular [kg m^2/s] momentum."""

    com: np.ndarray | None = None
    lmom: np.ndarray | None = None
    amom: np.ndarray | None = None
    via_points: tuple[ViaPoint, ...] = ()


@dataclass(frozen=True)
class MotionSpec:
    """A validated motion file.

    Attributes:
        robot, name, description: identification.
        knots: N, the number of timesteps (N + 1 knots including the initial one).
        dt: nominal timestep [s]; dt_min, dt_max: bounds (4f) under time optimization [s].
        duration: nominal horizon N dt [s]; fixed_duration: sum of timesteps = duration.
        q0: (nq,) initial configuration; v0: (nv,) initial velocity (pinocchio conventions).
        com0, lmom0, amom0: (3,) initial centroidal state h = (r, l, k).
        contact_plan: nominal contact phases (effector, times, contact frame pose, surface).
        terrain: the surfaces.
        dynamics: settings of the dynamics optimizer.
        targets: final CoM / momentum targets and via points.
        kinematics, kinodynamic: raw sections for the kinematics optimizer and the loop.
        source: where the text came from (path or "<text>"); text: the YAML text.
    """

    robot: str
    name: str
    knots: int
    dt: float
    dt_min: float
    dt_max: float
    duration: float
    fixed_duration: bool
    q0: np.ndarray
    v0: np.ndarray
    com0: np.ndarray
    lmom0: np.ndarray
    amom0: np.ndarray
    contact_plan: ContactPlan
    terrain: Terrain
    dynamics: DynamicsSettings
    targets: MotionTargets
    kinematics: dict[str, Any] = field(default_factory=dict)
    kinodynamic: dict[str, Any] = field(default_factory=dict)
    description: str = ""
    source: str = "<text>"
    text: str = ""

    @property
    def nominal_times(self) -> np.ndarray:
        """(N + 1,) nominal knot times k dt [s]."""
        return np.arange(self.knots + 1) * self.dt


class _Section:
    """Typed access to one mapping of the file; every error names ``where.key``."""

    def __init__(self, data: Any, where: str, source: str) -> None:
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise InvalidMotion(f"{source}: {where or 'file'} must be a mapping, got {data!r}")
        self.data = data
        self.where = where
        self.source = source
        self.used: set[str] = set()

    def key(self, name: str) -> str:
        return f"{self.where}.{name}" if self.where else name

    def error(self, name: str, message: str) -> InvalidMotion:
        sep = "" if message.startswith("=") else ": "
        return InvalidMotion(f"{self.source}: {self.key(name)}{sep}{message}")

    def has(self, name: str) -> bool:
        return name in self.data and self.data[name] is not None

    def raw(self, name: str, default: Any = None) -> Any:
        self.used.add(name)
        value = self.data.get(name, default)
        return default if value is None else value

    def section(self, name: str) -> _Section:
        return _Section(self.raw(name, {}), self.key(name), self.source)

    def number(
        self,
        name: str,
        default: float | None = None,
        lo: float = -math.inf,
        hi: float = math.inf,
        lo_open: bool = False,
    ) -> float:
        value = self.raw(name, default)
        if value is None:
            raise self.error(name, "is required")
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(name, f"={value!r} must be a number")
        value = float(value)
        below = value <= lo if lo_open else value < lo
        if not math.isfinite(value) or below or value > hi:
            left = "(" if lo_open else "["
            raise self.error(name, f"={value!r} must be in {left}{lo:g}, {hi:g}]")
        return value

    def integer(self, name: str, default: int | None = None, lo: int = 0, hi: int = 10**9) -> int:
        value = self.raw(name, default)
        if value is None:
            raise self.error(name, "is required")
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(name, f"={value!r} must be an integer in [{lo}, {hi}]")
        if value < lo or value > hi:
            raise self.error(name, f"={value} must be in [{lo}, {hi}]")
        return int(value)

    def flag(self, name: str, default: bool) -> bool:
        value = self.raw(name, default)
        if not isinstance(value, bool):
            raise self.error(name, f"={value!r} must be true or false")
        return value

    def string(self, name: str, default: str | None = None, choices: tuple[str, ...] | None = None) -> str:
        value = self.raw(name, default)
        if value is None:
            raise self.error(name, "is required")
        if not isinstance(value, str):
            raise self.error(name, f"={value!r} must be a string")
        if choices is not None and value not in choices:
            raise self.error(name, f"={value!r} must be one of {list(choices)}")
        return value

    def vector(self, name: str, size: int | tuple[int, ...], default: Any = None) -> np.ndarray | None:
        value = self.raw(name, default)
        if value is None:
            return None
        sizes = (size,) if isinstance(size, int) else size
        try:
            array = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise self.error(name, f"={value!r} must be a list of {sizes} numbers") from None
        if array.ndim != 1 or array.shape[0] not in sizes:
            raise self.error(name, f"={value!r} must be a list of {' or '.join(map(str, sizes))} numbers")
        if not np.all(np.isfinite(array)):
            raise self.error(name, f"={value!r} must be finite")
        return array

    def finish(self, allowed: list[str] | None = None) -> None:
        valid = sorted(allowed if allowed is not None else self.used)
        unknown = sorted(set(self.data) - set(valid))
        if unknown:
            raise InvalidMotion(
                f"{self.source}: unknown key{'s' if len(unknown) > 1 else ''} "
                f"{', '.join(self.key(u) for u in unknown)}; valid keys: {valid}"
            )


def _rpy_rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    return np.array(pin.rpy.rpyToMatrix(roll, pitch, yaw))


def _parse_terrain(items: Any, source: str) -> Terrain:
    if items is None:
        return Terrain.flat_ground()
    if not isinstance(items, list) or not items:
        raise InvalidMotion(f"{source}: terrain must be a non-empty list of surfaces, got {items!r}")
    surfaces = []
    for i, item in enumerate(items):
        s = _Section(item, f"terrain[{i}]", source)
        name = s.string("name", f"surface_{i}")
        friction = s.number("friction", 0.7, lo=0.0, hi=10.0)
        if s.has("vertices"):
            vertices = np.asarray(s.raw("vertices"), dtype=float)
            s.finish(["name", "friction", "vertices"])
        elif s.has("center") and s.has("size"):
            center = s.vector("center", 3)
            size = s.vector("size", 2)
            assert center is not None and size is not None
            if np.any(size <= 0.0):
                raise s.error("size", f"={size.tolist()} must be > 0 (lengths along x and y [m])")
            roll = s.number("roll", 0.0, lo=-1.2, hi=1.2)
            pitch = s.number("pitch", 0.0, lo=-1.2, hi=1.2)
            yaw = s.number("yaw", 0.0, lo=-math.pi, hi=math.pi)
            s.finish(["name", "friction", "center", "size", "roll", "pitch", "yaw"])
            hx, hy = size / 2.0
            corners = np.array([[-hx, -hy, 0.0], [hx, -hy, 0.0], [hx, hy, 0.0], [-hx, hy, 0.0]])
            vertices = center + corners @ _rpy_rotation(roll, pitch, yaw).T
        else:
            raise s.error("vertices", "a surface needs 'vertices' or both 'center' and 'size'")
        try:
            surfaces.append(Surface(name=name, vertices=vertices, friction=friction))
        except InvalidSurface as exc:
            raise InvalidMotion(f"{source}: terrain[{i}] ({name!r}): {exc}") from exc
    try:
        return Terrain(tuple(surfaces))
    except InvalidSurface as exc:
        raise InvalidMotion(f"{source}: terrain: {exc}") from exc


def _parse_initial_state(
    s: _Section, robot: RobotModel
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    model = robot.model
    references = {entry.key(): np.array(entry.data(), dtype=float) for entry in model.referenceConfigurations}
    postures = sorted(references)
    default_posture = next(
        (name for name, q in references.items() if np.allclose(q, robot.q_reference)),
        postures[0] if postures else "",
    )
    posture = s.string("posture", default_posture, choices=tuple(postures))
    q0 = references[posture].copy()
    joints = s.raw("joints")
    n = robot.num_joints
    if isinstance(joints, dict):
        for jn, value in joints.items():
            if jn not in robot.joint_names:
                raise s.error("joints", f"unknown joint {jn!r}; valid: {list(robot.joint_names)}")
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise s.error(f"joints.{jn}", f"={value!r} must be a number [rad]")
            q0[7 + robot.joint_names.index(jn)] = float(value)
    elif joints is not None:
        values = s.vector("joints", n)
        assert values is not None
        q0[7:] = values
    i = np.arange(n)
    outside = i[(q0[7:] < robot.q_lower - 1e-9) | (q0[7:] > robot.q_upper + 1e-9)]
    if outside.size:
        j = int(outside[0])
        raise s.error(
            "joints",
            f"{robot.joint_names[j]}={q0[7 + j]:g} rad must be in [{robot.q_lower[j]:g}, {robot.q_upper[j]:g}]",
        )
    quat = s.vector("base_orientation", 4, [0.0, 0.0, 0.0, 1.0])
    assert quat is not None
    if abs(np.linalg.norm(quat) - 1.0) > 1e-6:
        raise s.error("base_orientation", f"={quat.tolist()} must be a unit quaternion (x, y, z, w)")
    q0[3:7] = quat
    q0[:3] = 0.0
    # Default base height: lowest foot contact point on z = 0 (as RobotModel.standing_configuration).
    placements = robot.effector_placements(q0)
    lows = [
        placements[e.name].translation[2] - (e.radius if e.contact == "point" else 0.0)
        for e in robot.end_effectors
        if e.role == "foot"
    ]
    q0[2] = -min(lows)
    base = s.vector("base_position", 3)
    if base is not None:
        q0[:3] = base
    v0 = s.vector("velocity", robot.nv, np.zeros(robot.nv))
    assert v0 is not None
    data = model.createData()
    pin.computeCentroidalMomentum(model, data, q0, v0)
    com_default = np.array(data.com[0])
    h = np.array(data.hg.vector)
    com0 = s.vector("com", 3, com_default)
    lmom0 = s.vector("lmom", 3, h[:3])
    amom0 = s.vector("amom", 3, h[3:])
    assert com0 is not None and lmom0 is not None and amom0 is not None
    s.finish(["posture", "joints", "base_position", "base_orientation", "velocity", "com", "lmom", "amom"])
    return q0, v0, com0, lmom0, amom0


def _align_z(rotation: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """``rotation`` turned by the smallest rotation taking its z axis onto ``normal``."""
    z = rotation[:, 2]
    axis = np.cross(z, normal)
    s = np.linalg.norm(axis)
    c = float(np.clip(z @ normal, -1.0, 1.0))
    if s < 1e-9:
        return rotation
    turn = np.array(pin.exp3(axis / s * math.atan2(s, c)))
    return turn @ rotation


def _parse_contacts(
    data: Any, source: str, robot: RobotModel, q0: np.ndarray, terrain: Terrain, horizon: float
) -> ContactPlan:
    if not isinstance(data, dict) or not data:
        raise InvalidMotion(
            f"{source}: contacts must map effector names to phase lists; valid effectors: "
            f"{robot.effector_names}"
        )
    placements = robot.effector_placements(q0)
    phases = []
    for effector, items in data.items():
        if effector not in robot.effector_names:
            raise InvalidMotion(
                f"{source}: contacts.{effector}: unknown effector {effector!r} for robot "
                f"{robot.name!r}; valid: {robot.effector_names}"
            )
        if not isinstance(items, list):
            raise InvalidMotion(f"{source}: contacts.{effector} must be a list of phases, got {items!r}")
        ee = robot.effector(effector)
        radius = ee.radius if ee.contact == "point" else 0.0
        for i, item in enumerate(items):
            s = _Section(item, f"contacts.{effector}[{i}]", source)
            t_start = s.number("t_start", lo=0.0)
            t_end = s.number("t_end", lo=0.0)
            if t_end <= t_start:
                raise s.error("t_end", f"={t_end:g} must be > t_start={t_start:g}")
            if t_end > horizon + 1e-9:
                raise s.error("t_end", f"={t_end:g} must be in [0, {horizon:g}] (the motion's horizon)")
            initial = placements[effector]
            position = s.vector("position", 3)
            offset = s.vector("offset", (2, 3))
            if position is not None and offset is not None:
                raise s.error("offset", "give either 'position' or 'offset', not both")
            if position is None:
                position = np.array(initial.translation, dtype=float)
                if offset is not None:
                    position[: offset.shape[0]] += offset
            surface_name = s.string("surface", "")
            if surface_name:
                if surface_name not in terrain.names():
                    raise s.error(
                        "surface", f"={surface_name!r} is not a terrain surface; valid: {terrain.names()}"
                    )
                surface = terrain.surface(surface_name)
            else:
                candidates = [
                    sf
                    for sf in terrain.surfaces
                    if abs(float(sf.normal @ (position - radius * sf.normal)) - sf.offset) < 0.05
                    and np.all(sf.A @ position <= sf.b + _MEMBERSHIP_TOL)
                ]
                if not candidates:
                    raise s.error(
                        "surface", f"no terrain surface under position {np.round(position, 4).tolist()}"
                    )
                surface = candidates[0]
            normal = surface.normal
            if offset is not None and offset.shape[0] == 2:
                # Put the contact point on the surface plane, moving along z.
                point = position - radius * normal
                position[2] += (surface.offset - float(normal @ point)) / normal[2]
            quat = s.vector("orientation", 4)
            if quat is None:
                rotation = np.array(initial.rotation)
                if ee.contact == "flat":
                    rotation = _align_z(rotation, normal)
                quat = np.array(pin.Quaternion(rotation).coeffs())
            elif abs(np.linalg.norm(quat) - 1.0) > 1e-6:
                raise s.error("orientation", f"={quat.tolist()} must be a unit quaternion (x, y, z, w)")
            s.finish(["t_start", "t_end", "position", "offset", "surface", "orientation"])
            point = position - radius * normal
            if not surface.contains(point.tolist(), _MEMBERSHIP_TOL):
                raise s.error(
                    "position",
                    f"contact point {np.round(point, 4).tolist()} is not on surface {surface.name!r} "
                    f"(plane distance {float(normal @ point) - surface.offset:.4g} m, "
                    f"edge margins {np.round(surface.b - surface.A @ point, 4).tolist()} must be >= 0)",
                )
            phases.append(ContactPhase(effector, t_start, t_end, position, quat, surface.name))
    plan = ContactPlan(tuple(phases), robot=robot.name)
    try:
        plan.validate(robot.effector_names, horizon)
    except InvalidPlan as exc:
        raise InvalidMotion(f"{source}: contacts: {exc}") from exc
    return plan


def _parse_targets(s: _Section, com0: np.ndarray, horizon: float, weights: DynamicsWeights) -> MotionTargets:
    if s.has("com") and s.has("com_offset"):
        raise s.error("com_offset", "give either 'com' or 'com_offset', not both")
    com = s.vector("com", 3)
    offset = s.vector("com_offset", 3)
    if offset is not None:
        com = com0 + offset
    lmom = s.vector("lmom", 3)
    amom = s.vector("amom", 3)
    vias = s.raw("via_points", [])
    if not isinstance(vias, list):
        raise s.error("via_points", f"={vias!r} must be a list")
    via_points = []
    for i, item in enumerate(vias):
        v = _Section(item, s.key(f"via_points[{i}]"), s.source)
        time = v.number("time", lo=0.0, hi=horizon)
        if v.has("com") and v.has("com_offset"):
            raise v.error("com_offset", "give either 'com' or 'com_offset', not both")
        via_com = v.vector("com", 3)
        via_offset = v.vector("com_offset", 3)
        if via_offset is not None:
            via_com = com0 + via_offset
        via_lmom = v.vector("lmom", 3)
        if via_com is None and via_lmom is None:
            raise v.error("com", "a via point needs 'com', 'com_offset' or 'lmom'")
        weight = v.number("weight", weights.com_via, lo=0.0)
        v.finish(["time", "com", "com_offset", "lmom", "weight"])
        via_points.append(ViaPoint(time, via_com, via_lmom, weight))
    s.finish(["com", "com_offset", "lmom", "amom", "via_points"])
    return MotionTargets(com, lmom, amom, tuple(via_points))


def _parse_dynamics(s: _Section, robot: RobotModel, horizon: float) -> DynamicsSettings:
    d = DynamicsSettings()
    w = s.section("weights")
    weight_values = {}
    for name in DynamicsWeights.names():
        weight_values[name] = w.number(name, getattr(d.weights, name), lo=0.0)
    w.finish(DynamicsWeights.names())
    limits_raw = s.raw("max_effector_com_distance", {})
    limits: dict[str, float] = {}
    if isinstance(limits_raw, bool) or not isinstance(limits_raw, int | float | dict):
        raise s.error("max_effector_com_distance", f"={limits_raw!r} must be a number [m] or a mapping")
    if isinstance(limits_raw, int | float):
        limits_raw = {"default": limits_raw}
    lim = _Section(limits_raw, s.key("max_effector_com_distance"), s.source)
    for name in limits_raw:
        if name != "default" and name not in robot.effector_names:
            raise lim.error(name, f"unknown effector {name!r}; valid: {['default', *robot.effector_names]}")
        limits[name] = lim.number(name, lo=0.0, hi=10.0, lo_open=True)
    externals = []
    items = s.raw("external_forces", [])
    if not isinstance(items, list):
        raise s.error("external_forces", f"={items!r} must be a list")
    for i, item in enumerate(items):
        e = _Section(item, s.key(f"external_forces[{i}]"), s.source)
        t_start = e.number("t_start", lo=0.0, hi=horizon)
        t_end = e.number("t_end", lo=0.0, hi=horizon)
        if t_end <= t_start:
            raise e.error("t_end", f"={t_end:g} must be > t_start={t_start:g}")
        force = e.vector("force", 3, [0.0, 0.0, 0.0])
        torque = e.vector("torque", 3, [0.0, 0.0, 0.0])
        assert force is not None and torque is not None
        e.finish(["t_start", "t_end", "force", "torque"])
        externals.append(ExternalForce(t_start, t_end, tuple(force.tolist()), tuple(torque.tolist())))  # type: ignore[arg-type]
    max_iterations = s.integer("max_iterations", d.max_iterations, lo=1, hi=1000)
    settings = DynamicsSettings(
        heuristic=s.string("heuristic", d.heuristic, HEURISTICS),
        time_optimization=s.flag("time_optimization", d.time_optimization),
        contact_optimization=s.flag("contact_optimization", d.contact_optimization),
        friction_cone=s.string("friction_cone", d.friction_cone, FRICTION_CONES),
        cop_box_scale=s.number("cop_box_scale", d.cop_box_scale, lo=0.0, hi=1.0, lo_open=True),
        max_effector_com_distance=limits,
        max_normal_force=s.number("max_normal_force", d.max_normal_force, lo=0.0, hi=100.0),
        weights=DynamicsWeights(**weight_values),
        max_iterations=max_iterations,
        phase1_iterations=s.integer(
            "phase1_iterations", min(d.phase1_iterations, max_iterations), lo=1, hi=max_iterations
        ),
        tolerance=s.number("tolerance", d.tolerance, lo=0.0, hi=1.0, lo_open=True),
        objective_tolerance=s.number("objective_tolerance", d.objective_tolerance, lo=0.0, hi=1.0),
        time_limit_sec=s.number("time_limit_sec", d.time_limit_sec, lo=0.0, hi=3600.0, lo_open=True),
        trust_region_sigma0=s.number(
            "trust_region_sigma0", d.trust_region_sigma0, lo=0.0, hi=1e3, lo_open=True
        ),
        trust_region_decay=s.number("trust_region_decay", d.trust_region_decay, lo=0.0, hi=1.0, lo_open=True),
        soft_eta_phase1=s.number("soft_eta_phase1", d.soft_eta_phase1, lo=1e4, hi=1e6),
        soft_eta_phase2=s.number("soft_eta_phase2", d.soft_eta_phase2, lo=1e4, hi=1e6),
        time_trust_region=s.number("time_trust_region", d.time_trust_region, lo=0.0, hi=10.0, lo_open=True),
        min_improvement=s.number("min_improvement", d.min_improvement, lo=0.0, hi=1.0),
        external_forces=tuple(externals),
    )
    s.finish([f.name for f in fields(DynamicsSettings)])
    return settings


def parse_motion(text: str, source: str = "<text>") -> MotionSpec:
    """Parse and validate a motion file's text (schema in the module docstring).

    Raises:
        InvalidMotion: naming the key, the value and the valid range.
    """
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise InvalidMotion(f"{source}: not valid YAML: {exc}") from exc
    top = _Section(data, "", source)
    robot_name = top.string("robot", choices=tuple(robot_names()))
    try:
        robot = load_robot(robot_name)
    except KdError as exc:  # pragma: no cover - names were checked above
        raise InvalidMotion(f"{source}: robot: {exc}") from exc
    name = top.string("name")
    description = top.string("description", "")
    k = top.section("knots")
    count = k.integer("count", lo=2, hi=MAX_KNOTS)
    if k.has("dt") and k.has("duration"):
        dt = k.number("dt", lo=0.0, lo_open=True, hi=1.0)
        duration = k.number("duration", lo=0.0, lo_open=True)
        if abs(count * dt - duration) > 1e-9 * max(1.0, duration):
            raise k.error("duration", f"={duration:g} must equal count * dt = {count * dt:g}")
    elif k.has("duration"):
        duration = k.number("duration", lo=0.0, lo_open=True)
        dt = duration / count
    else:
        dt = k.number("dt", lo=0.0, lo_open=True, hi=1.0)
        duration = count * dt
    dt_min = k.number("dt_min", dt, lo=0.0, lo_open=True)
    dt_max = k.number("dt_max", dt, lo=0.0, lo_open=True)
    if dt_min > dt_max:
        raise k.error("dt_min", f"dt_min={dt_min:g} must be <= dt_max={dt_max:g}")
    if not dt_min <= dt <= dt_max:
        raise k.error("dt", f"={dt:g} must be in [dt_min={dt_min:g}, dt_max={dt_max:g}]")
    fixed_duration = k.flag("fixed_duration", True)
    k.finish(["count", "dt", "duration", "dt_min", "dt_max", "fixed_duration"])
    q0, v0, com0, lmom0, amom0 = _parse_initial_state(top.section("initial_state"), robot)
    terrain = _parse_terrain(top.raw("terrain"), source)
    contact_plan = _parse_contacts(top.raw("contacts"), source, robot, q0, terrain, duration)
    dynamics = _parse_dynamics(top.section("dynamics"), robot, duration)
    targets = _parse_targets(top.section("targets"), com0, duration, dynamics.weights)
    kinematics = top.raw("kinematics", {})
    kinodynamic = top.raw("kinodynamic", {})
    for key, value in (("kinematics", kinematics), ("kinodynamic", kinodynamic)):
        if not isinstance(value, dict):
            raise InvalidMotion(f"{source}: {key} must be a mapping, got {value!r}")
    top.finish(
        ["robot", "name", "description", "knots", "initial_state", "terrain", "contacts", "targets",
         "dynamics", "kinematics", "kinodynamic"]
    )  # fmt: skip
    return MotionSpec(
        robot=robot_name, name=name, knots=count, dt=dt, dt_min=dt_min, dt_max=dt_max,
        duration=duration, fixed_duration=fixed_duration, q0=q0, v0=v0, com0=com0, lmom0=lmom0,
        amom0=amom0, contact_plan=contact_plan, terrain=terrain, dynamics=dynamics, targets=targets,
        kinematics=dict(kinematics), kinodynamic=dict(kinodynamic), description=description,
        source=source, text=text,
    )  # fmt: skip


def motion_path(robot: str, name: str) -> Path:
    """Path of the shipped motion file ``motions/<robot>/<name>.yaml``."""
    return MOTIONS_DIR / robot / f"{name}.yaml"


def list_motions(robot: str | None = None) -> list[str]:
    """Names of the shipped motions of ``robot`` (or "<robot>/<name>" for all robots), sorted."""
    if robot is not None:
        return sorted(p.stem for p in (MOTIONS_DIR / robot).glob("*.yaml"))
    return sorted(f"{p.parent.name}/{p.stem}" for p in MOTIONS_DIR.glob("*/*.yaml"))


def load_motion(robot: str, name: str) -> MotionSpec:
    """Load and validate a shipped motion file.

    Raises:
        InvalidMotion: the file does not exist (the message lists the valid names) or is invalid.
    """
    path = motion_path(robot, name)
    if not path.is_file():
        raise InvalidMotion(
            f"no motion {name!r} for robot {robot!r}; valid: {list_motions(robot) if robot else []}"
        )
    spec = parse_motion(path.read_text(), source=str(path))
    if spec.robot != robot:
        raise InvalidMotion(f"{path}: robot={spec.robot!r} must be {robot!r} (the folder it is in)")
    return spec
