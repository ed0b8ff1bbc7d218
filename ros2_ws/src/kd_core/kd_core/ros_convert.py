"""The only place that maps kd_core dataclasses to kd_msgs messages and back.

Every conversion is lossless: ``x_from_msg(x_to_msg(x))`` reproduces every
field bit for bit (float64 arrays travel as ``array('d')`` buffers, row-major,
with the shapes documented in the .msg files). This module imports the
generated message classes lazily, so the rest of kd_core never needs ROS.
"""

from __future__ import annotations

from array import array
from typing import Any

import numpy as np

from kd_core.errors import InvalidPlan
from kd_core.plan import ContactPhase, ContactPlan, FeedbackGains, MotionPlan, PlanStats
from kd_core.terrain import Surface, Terrain


def _msg():  # type: ignore[no-untyped-def]
    import kd_msgs.msg as m

    return m


def _geometry():  # type: ignore[no-untyped-def]
    import geometry_msgs.msg as g

    return g


def _buffer(values: np.ndarray) -> array:
    out = array("d")
    out.frombytes(np.ascontiguousarray(values, dtype=np.float64).tobytes())
    return out


def _array(values: Any, shape: tuple[int, ...], field: str) -> np.ndarray:
    flat = (
        np.frombuffer(values, dtype=np.float64)
        if isinstance(values, array)
        else np.asarray(values, dtype=np.float64)
    )
    expected = int(np.prod(shape))
    if flat.size != expected:
        raise InvalidPlan(f"{field}: has {flat.size} values, expected {expected} for shape {shape}")
    return flat.reshape(shape).copy()


def point_to_msg(p: np.ndarray) -> Any:
    return _geometry().Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def quaternion_to_msg(q: np.ndarray) -> Any:
    return _geometry().Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))


def contact_phase_to_msg(phase: ContactPhase) -> Any:
    return _msg().ContactPhase(
        effector=phase.effector,
        t_start_sec=float(phase.t_start),
        t_end_sec=float(phase.t_end),
        position=point_to_msg(phase.position),
        orientation=quaternion_to_msg(phase.orientation),
        surface=phase.surface,
    )


def contact_phase_from_msg(msg: Any) -> ContactPhase:
    p, o = msg.position, msg.orientation
    return ContactPhase(
        effector=msg.effector,
        t_start=msg.t_start_sec,
        t_end=msg.t_end_sec,
        position=np.array([p.x, p.y, p.z]),
        orientation=np.array([o.x, o.y, o.z, o.w]),
        surface=msg.surface,
    )


def contact_plan_to_msg(plan: ContactPlan) -> Any:
    return _msg().ContactPlan(robot=plan.robot, phases=[contact_phase_to_msg(p) for p in plan.phases])


def contact_plan_from_msg(msg: Any) -> ContactPlan:
    return ContactPlan(phases=tuple(contact_phase_from_msg(p) for p in msg.phases), robot=msg.robot)


def surface_to_msg(surface: Surface) -> Any:
    return _msg().Surface(
        name=surface.name,
        vertices=[point_to_msg(v) for v in surface.vertices],
        friction=float(surface.friction),
    )


def surface_from_msg(msg: Any) -> Surface:
    vertices = np.array([[v.x, v.y, v.z] for v in msg.vertices], dtype=float).reshape(-1, 3)
    return Surface(name=msg.name, vertices=vertices, friction=msg.friction)


def terrain_to_msg(terrain: Terrain) -> Any:
    return _msg().Terrain(surfaces=[surface_to_msg(s) for s in terrain.surfaces])


def terrain_from_msg(msg: Any) -> Terrain:
    """Raises ``InvalidSurface`` naming the bad surface."""
    return Terrain(tuple(surface_from_msg(s) for s in msg.surfaces))


def plan_stats_to_msg(stats: PlanStats) -> Any:
    return _msg().PlanStats(
        status=stats.status,
        kd_iterations=int(stats.kd_iterations),
        dynamics_iterations=int(stats.dynamics_iterations),
        dynamics_sec=float(stats.dynamics_sec),
        kinematics_sec=float(stats.kinematics_sec),
        total_sec=float(stats.total_sec),
        dynamics_residual=float(stats.dynamics_residual),
        objective=float(stats.objective),
        com_error_max_m=float(stats.com_error_max_m),
        lmom_error_max=float(stats.lmom_error_max),
        amom_error_max=float(stats.amom_error_max),
        extra_names=list(stats.extra.keys()),
        extra_values=[float(v) for v in stats.extra.values()],
    )


def plan_stats_from_msg(msg: Any) -> PlanStats:
    if len(msg.extra_names) != len(msg.extra_values):
        raise InvalidPlan("stats: extra_names and extra_values must have the same length")
    return PlanStats(
        status=msg.status,
        kd_iterations=msg.kd_iterations,
        dynamics_iterations=msg.dynamics_iterations,
        dynamics_sec=msg.dynamics_sec,
        kinematics_sec=msg.kinematics_sec,
        total_sec=msg.total_sec,
        dynamics_residual=msg.dynamics_residual,
        objective=msg.objective,
        com_error_max_m=msg.com_error_max_m,
        lmom_error_max=msg.lmom_error_max,
        amom_error_max=msg.amom_error_max,
        extra=dict(zip(msg.extra_names, (float(v) for v in msg.extra_values), strict=True)),
    )


def motion_plan_to_msg(plan: MotionPlan) -> Any:
    m = _msg()
    msg = m.MotionPlan()
    msg.header.frame_id = "world"
    msg.plan_id = plan.plan_id
    msg.robot = plan.robot
    msg.motion_name = plan.motion_name
    msg.times_sec = _buffer(plan.times)
    for name in ("com", "lmom", "amom", "forces", "torques", "cops", "effector_positions",
                 "effector_orientations", "q", "v", "a"):  # fmt: skip
        setattr(msg, name, _buffer(getattr(plan, name)))
    msg.times_sec = _buffer(plan.times)
    msg.effectors = list(plan.effectors)
    msg.contact_active = [bool(b) for b in np.asarray(plan.contact_active, dtype=bool).ravel()]
    msg.joint_names = list(plan.joint_names)
    msg.nq = int(plan.q.shape[1])
    msg.nv = int(plan.v.shape[1])
    msg.contact_plan = contact_plan_to_msg(plan.contact_plan)
    msg.terrain = terrain_to_msg(plan.terrain)
    msg.stats = plan_stats_to_msg(plan.stats)
    return msg


def motion_plan_from_msg(msg: Any) -> MotionPlan:
    """Raises ``InvalidPlan`` naming the field whose size does not match N, E, nq, nv."""
    times = _array(msg.times_sec, (len(msg.times_sec),), "times_sec")
    n, e, nq, nv = times.shape[0], len(msg.effectors), int(msg.nq), int(msg.nv)
    active = np.asarray(list(msg.contact_active), dtype=bool)
    if active.size != n * e:
        raise InvalidPlan(f"contact_active: has {active.size} values, expected {n * e} for shape ({n}, {e})")
    return MotionPlan(
        robot=msg.robot,
        times=times,
        com=_array(msg.com, (n, 3), "com"),
        lmom=_array(msg.lmom, (n, 3), "lmom"),
        amom=_array(msg.amom, (n, 3), "amom"),
        effectors=tuple(msg.effectors),
        forces=_array(msg.forces, (n, e, 3), "forces"),
        torques=_array(msg.torques, (n, e, 3), "torques"),
        cops=_array(msg.cops, (n, e, 3), "cops"),
        effector_positions=_array(msg.effector_positions, (n, e, 3), "effector_positions"),
        effector_orientations=_array(msg.effector_orientations, (n, e, 4), "effector_orientations"),
        contact_active=active.reshape(n, e),
        joint_names=tuple(msg.joint_names),
        q=_array(msg.q, (n, nq), "q"),
        v=_array(msg.v, (n, nv), "v"),
        a=_array(msg.a, (n, nv), "a"),
        contact_plan=contact_plan_from_msg(msg.contact_plan),
        terrain=terrain_from_msg(msg.terrain),
        stats=plan_stats_from_msg(msg.stats),
        motion_name=msg.motion_name,
        plan_id=msg.plan_id,
    )


def gains_to_msg(gains: FeedbackGains) -> Any:
    m = _msg()
    out = m.FeedbackGains(plan_id=gains.plan_id, times_sec=_buffer(gains.times))
    for name, value in gains.gains.items():
        out.gains.append(
            m.GainMatrix(
                name=name,
                description=gains.descriptions.get(name, ""),
                rows=int(value.shape[1]),
                cols=int(value.shape[2]),
                data=_buffer(value),
            )
        )
    return out


def gains_from_msg(msg: Any) -> FeedbackGains:
    """Raises ``InvalidPlan`` naming the gain whose size does not match (N, rows, cols)."""
    times = _array(msg.times_sec, (len(msg.times_sec),), "times_sec")
    n = times.shape[0]
    gains: dict[str, np.ndarray] = {}
    descriptions: dict[str, str] = {}
    for g in msg.gains:
        if g.name in gains:
            raise InvalidPlan(f"gains: name {g.name!r} appears twice")
        gains[g.name] = _array(g.data, (n, int(g.rows), int(g.cols)), f"gains[{g.name}]")
        descriptions[g.name] = g.description
    return FeedbackGains(plan_id=msg.plan_id, times=times, gains=gains, descriptions=descriptions)
