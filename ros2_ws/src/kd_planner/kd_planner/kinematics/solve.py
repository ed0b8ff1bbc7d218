r"""``solve_kinematics``: centroidal trajectory -> whole-body trajectory (thesis Ch. 4, Fig. 21).

1. references: stance poses held, smooth swings (``swing``);
2. per-timestep iterative IK, problem (17) (``iterative_ik``);
3. time-horizon sequential convex optimization, problem (18) (``horizon``);
4. obstacles by consensus (19a)-(19c) (``consensus``), if the settings have any;
5. v, a by finite differences on the Lie group, the kinematic momentum A(q) v,
   forward kinematics of the effectors and the report.

Stance knots are those with ``contact_active`` in the centroidal trajectory,
i.e. where the dynamics optimizer placed contact wrenches, so that the two
sides of the kino-dynamic problem agree even when the dynamics optimized the
timings. Effectors that appear only in the contact plan get their activity
from the plan at the knot times.
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin

from kd_core.errors import InfeasibleProblem, InvalidMotion
from kd_core.plan import ContactPlan
from kd_core.robots import RobotModel
from kd_planner.dynamics.trajectory import CentroidalTrajectory
from kd_planner.kinematics.consensus import effector_clearance, solve_consensus
from kd_planner.kinematics.horizon import solve_horizon
from kd_planner.kinematics.iterative_ik import solve_iterative_ik
from kd_planner.kinematics.linearization import trajectory_cost
from kd_planner.kinematics.problem import KinematicProblem
from kd_planner.kinematics.result import KinematicsReport, KinematicsResult
from kd_planner.kinematics.settings import KinematicsSettings
from kd_planner.kinematics.swing import FREE, STANCE, SWING, build_effector_references
from kd_planner.kinematics.tasks import KinematicsEvaluator, configuration_difference


def _quat_xyzw(rotation: np.ndarray) -> np.ndarray:
    quat = pin.Quaternion(rotation)
    quat.normalize()
    return np.array([quat.x, quat.y, quat.z, quat.w])


def _validate(
    robot: RobotModel, centroidal: CentroidalTrajectory, contact_plan: ContactPlan, q0: np.ndarray
) -> None:
    valid = robot.effector_names
    for name in list(centroidal.effectors) + contact_plan.effectors():
        if name not in valid:
            raise InvalidMotion(f"unknown effector {name!r} for robot {robot.name!r}; valid: {valid}")
    if q0.shape != (robot.nq,):
        raise InvalidMotion(
            f"initial configuration q0 has shape {q0.shape}, robot {robot.name!r} needs ({robot.nq},)"
        )
    if not np.all(np.isfinite(q0)):
        raise InvalidMotion("initial configuration q0 holds NaN or inf")
    if abs(np.linalg.norm(q0[3:7]) - 1.0) > 1e-6:
        raise InvalidMotion(f"initial base quaternion {q0[3:7].tolist()} must have unit norm")
    for i, name in enumerate(robot.joint_names):
        if not (robot.q_lower[i] - 1e-9 <= q0[7 + i] <= robot.q_upper[i] + 1e-9):
            raise InvalidMotion(
                f"initial joint {name}={q0[7 + i]:.4f} rad is outside its limits "
                f"[{robot.q_lower[i]:.4f}, {robot.q_upper[i]:.4f}]"
            )
    n = centroidal.num_knots
    e = len(centroidal.effectors)
    if n < 2:
        raise InvalidMotion(f"centroidal trajectory has {n} knots; kinematics needs at least 2")
    if np.any(np.diff(centroidal.times) <= 0.0):
        raise InvalidMotion("centroidal trajectory times must be strictly increasing")
    shapes = {
        "com": (n, 3), "lmom": (n, 3), "amom": (n, 3), "effector_positions": (n, e, 3),
        "effector_orientations": (n, e, 4), "contact_active": (n, e),
    }  # fmt: skip
    for name, shape in shapes.items():
        value = np.asarray(getattr(centroidal, name))
        if value.shape != shape:
            raise InvalidMotion(f"centroidal trajectory: {name} has shape {value.shape}, expected {shape}")


def build_kinematic_problem(
    robot: RobotModel,
    centroidal: CentroidalTrajectory,
    contact_plan: ContactPlan,
    q0: np.ndarray,
    settings: KinematicsSettings,
    v0: np.ndarray | None = None,
) -> KinematicProblem:
    """Assemble the references and weights of problems (17)/(18) (inspectable, nothing solved)."""
    q0 = np.asarray(q0, dtype=float)
    _validate(robot, centroidal, contact_plan, q0)
    v0 = np.zeros(robot.nv) if v0 is None else np.asarray(v0, dtype=float)
    if v0.shape != (robot.nv,):
        raise InvalidMotion(
            f"initial velocity v0 has shape {v0.shape}, robot {robot.name!r} needs ({robot.nv},)"
        )
    for name in settings.via_points:
        if name not in robot.effector_names:
            raise InvalidMotion(
                f"kinematics.via_points: unknown effector {name!r}; valid: {robot.effector_names}"
            )
    times = np.asarray(centroidal.times, dtype=float)
    n = times.shape[0]
    effectors = tuple(centroidal.effectors) + tuple(
        e for e in contact_plan.effectors() if e not in centroidal.effectors
    )
    e_count = len(effectors)
    evaluator = KinematicsEvaluator(robot, effectors)
    kin0 = evaluator.evaluate(q0, derivatives=False)
    active = np.zeros((n, e_count), dtype=bool)
    positions = np.zeros((n, e_count, 3))
    orientations = np.zeros((n, e_count, 4))
    ne = len(centroidal.effectors)
    active[:, :ne] = np.asarray(centroidal.contact_active, dtype=bool)
    positions[:, :ne] = centroidal.effector_positions
    orientations[:, :ne] = centroidal.effector_orientations
    for j, name in enumerate(effectors[ne:], start=ne):
        for k, t in enumerate(times):
            phase = contact_plan.active_phase(name, float(t))
            if phase is not None:
                active[k, j] = True
                positions[k, j] = phase.position
                orientations[k, j] = phase.orientation
    # Orientation of point contacts is free: keep the one at q0 so references are valid.
    initial_quats = np.array([_quat_xyzw(R) for R in kin0.rotations])
    flat = np.array([robot.effector(e).contact == "flat" for e in effectors], dtype=bool)
    for j in range(e_count):
        norms = np.linalg.norm(orientations[:, j], axis=1)
        bad = ~np.isfinite(norms) | (norms < 1e-9)
        if not flat[j]:
            orientations[:, j] = initial_quats[j]
        elif np.any(bad & active[:, j]):
            k = int(np.argmax(bad & active[:, j]))
            raise InvalidMotion(
                f"effector {effectors[j]!r}: contact orientation at knot {k} is not a quaternion"
            )
        else:
            orientations[bad, j] = initial_quats[j]
    heights = np.array(
        [
            settings.hand_swing_height_m if robot.effector(e).role == "hand" else settings.swing_height_m
            for e in effectors
        ]
    )
    references = build_effector_references(
        effectors,
        times,
        active,
        positions,
        orientations,
        kin0.positions,
        initial_quats,
        heights,
        settings.via_points,
    )
    momentum_des = np.hstack(
        [np.asarray(centroidal.lmom, dtype=float), np.asarray(centroidal.amom, dtype=float)]
    )
    return KinematicProblem(
        robot=robot,
        evaluator=evaluator,
        times=times,
        dts=np.diff(times),
        com_des=np.asarray(centroidal.com, dtype=float),
        momentum_des=momentum_des,
        references=references,
        flat=flat,
        q0=q0.copy(),
        v0=v0,
        q_ref=q0.copy(),
        settings=settings,
    )


def _effector_radii(robot: RobotModel, effectors: tuple[str, ...]) -> np.ndarray:
    """Collision sphere radius per effector: the contact radius, or the sole half-diagonal (flat)."""
    out = []
    for name in effectors:
        e = robot.effector(name)
        out.append(e.radius if e.contact == "point" else float(np.hypot(*e.half_size)))
    return np.array(out)


def _forward(problem: KinematicProblem, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = q.shape[0]
    e_count = len(problem.references.effectors)
    pos = np.zeros((n, e_count, 3))
    rot = np.zeros((n, e_count, 3, 3))
    for k in range(n):
        kin = problem.evaluator.evaluate(q[k], derivatives=False)
        pos[k] = kin.positions
        rot[k] = kin.rotations
    return pos, rot


def _first_violation(err: np.ndarray, modes: np.ndarray, tolerance: float) -> tuple[int, int]:
    """(knot, effector) that names an unreachable stance target.

    An unreachable target shows its error from the touch-down knot of its stance
    segment on, while the effectors dragged along with the body drift mid-stance;
    so the earliest touch-down knot whose error exceeds ``tolerance`` is named,
    else the first knot that does (its worst effector).
    """
    stance = modes == STANCE
    touchdown = stance.copy()
    touchdown[1:] &= ~stance[:-1]
    bad = err > tolerance
    candidates = np.argwhere(bad & touchdown)
    if candidates.size:
        k = int(candidates[:, 0].min())
        row = np.where(touchdown[k], err[k], 0.0)
        return k, int(np.argmax(row))
    k = int(np.argmax(np.max(err, axis=1) > tolerance))
    return k, int(np.argmax(err[k]))


def _check_reachability(problem: KinematicProblem, positions: np.ndarray, tolerance: float) -> None:
    modes = problem.references.modes
    err = np.linalg.norm(positions - problem.references.positions, axis=2)
    err = np.where(modes == STANCE, err, 0.0)
    if np.max(err, initial=0.0) > tolerance:
        k, e = _first_violation(err, modes, tolerance)
        name = problem.references.effectors[e]
        target = problem.references.positions[k, e]
        raise InfeasibleProblem(
            f"effector {name!r} cannot reach its contact target {np.round(target, 4).tolist()} at knot {k} "
            f"(t={problem.times[k]:.3f} s): closest whole-body solution is {err[k, e]:.4f} m away "
            f"(tolerance reach_tolerance_m={tolerance} m)",
            status="unreachable",
        )


def solve_kinematics(
    robot: RobotModel,
    centroidal: CentroidalTrajectory,
    contact_plan: ContactPlan,
    q0: np.ndarray,
    settings: KinematicsSettings | None = None,
    *,
    v0: np.ndarray | None = None,
    q_init: np.ndarray | None = None,
    check_reach: bool = True,
) -> KinematicsResult:
    """Whole-body trajectory tracking a centroidal trajectory (problems (17), (18), (19)).

    Args:
        robot: the robot; centroidal: the dynamic plan (N knots) to track.
        contact_plan: contact phases (names checked; effectors absent from the
            centroidal trajectory take their stance knots from it).
        q0: (nq,) initial configuration (knot 0, held fixed); v0: (nv,) initial
            velocity (default zero); q_init: (N, nq) warm start for (17).
        check_reach: raise ``InfeasibleProblem`` for unreachable stance targets; the
            kino-dynamic loop turns it off on intermediate passes (the consensus may
            still move the dynamic plan into reach) and checks the final result with
            ``check_reachability``.
        settings: weights and limits (defaults if None).

    Raises:
        InvalidMotion: unknown effector, wrong q0/v0 size, q0 outside joint limits,
            malformed centroidal trajectory.
        InfeasibleProblem: a stance effector cannot reach its contact (names the
            effector and knot).
    """
    start = time.perf_counter()
    settings = settings or KinematicsSettings()
    problem = build_kinematic_problem(robot, centroidal, contact_plan, q0, settings, v0)
    if q_init is not None and np.asarray(q_init).shape != (problem.num_knots, robot.nq):
        q_init = None
    horizon_follows = settings.horizon and settings.horizon_max_iterations > 0
    # With the horizon problem after it, (17) only provides its starting point. Not with
    # obstacles: the consensus (19) is sensitive to where its first whole-body solve starts
    # (solo12/step_over_box ends with a lower cost, CoM error and slip from the precise start).
    loose = horizon_follows and not settings.obstacles
    # Only its starting point matters to (18): the final cost of (18) on the shipped motions is the
    # same to 5 digits with a third fewer IK iterations.
    ik_tolerance = settings.ik_cost_tolerance_before_horizon if loose else settings.ik_cost_tolerance
    q, ik_report = solve_iterative_ik(problem, q_init, cost_tolerance=ik_tolerance)
    if check_reach:
        positions, _ = _forward(problem, q)
        _check_reachability(problem, positions, 3.0 * settings.reach_tolerance_m)
    cost_ik = trajectory_cost(problem, q)
    horizon_iterations = 0
    failures = ik_report.qp_failures

    # Bounds active at the starting point of each (18) solve: the IK's, then the previous solve's.
    active = None
    if ik_report.active_lower is not None and ik_report.active_upper is not None:
        active = (ik_report.active_lower[1:], ik_report.active_upper[1:])

    def whole_body(p: KinematicProblem, q_start: np.ndarray) -> np.ndarray:
        nonlocal horizon_iterations, failures, active
        if settings.horizon and settings.horizon_max_iterations > 0:
            q_new, rep = solve_horizon(p, q_start, active)
            horizon_iterations += rep.iterations
            failures += rep.qp_failures
            if rep.active_lower is not None and rep.active_upper is not None:
                active = (rep.active_lower, rep.active_upper)
            return q_new
        q_new, rep_ik = solve_iterative_ik(p, q_start)
        failures += rep_ik.qp_failures
        return q_new

    if settings.horizon and settings.horizon_max_iterations > 0:
        q = whole_body(problem, q)
    radii = _effector_radii(robot, problem.references.effectors)
    consensus_iterations = 0
    if settings.obstacles:
        q, creport = solve_consensus(problem, q, radii, whole_body, lambda qq: _forward(problem, qq)[0])
        consensus_iterations = creport.iterations
    cost_final = trajectory_cost(problem, q)
    result = _finish(problem, q, radii, ik_report.iterations, horizon_iterations, consensus_iterations,
                     failures, cost_ik, cost_final, start)  # fmt: skip
    if check_reach:
        check_reachability(result, problem.times, settings.reach_tolerance_m)
    return result


def check_reachability(result: KinematicsResult, times: np.ndarray, tolerance: float) -> None:
    """Raise ``InfeasibleProblem`` naming the effector and knot whose stance error exceeds ``tolerance`` [m]."""
    err = np.linalg.norm(result.effector_positions - result.reference_positions, axis=2)
    err = np.where(result.modes == STANCE, err, 0.0)
    if np.max(err, initial=0.0) > tolerance:
        k, e = _first_violation(err, result.modes, tolerance)
        kw = np.unravel_index(int(np.argmax(err)), err.shape)
        target = result.reference_positions[k, e]
        raise InfeasibleProblem(
            f"effector {result.effectors[e]!r} cannot reach its contact target "
            f"{np.round(target, 4).tolist()} at knot {k} (t={times[k]:.3f} s): the closest whole-body "
            f"solution is {err[k, e]:.4f} m away (tolerance reach_tolerance_m={tolerance} m); worst: "
            f"{result.effectors[kw[1]]!r} at knot {kw[0]}, {err[kw]:.4f} m",
            status="unreachable",
        )


def _finish(
    problem: KinematicProblem,
    q: np.ndarray,
    radii: np.ndarray,
    ik_iterations: np.ndarray,
    horizon_iterations: int,
    consensus_iterations: int,
    failures: int,
    cost_ik: float,
    cost_final: float,
    start: float,
) -> KinematicsResult:
    robot = problem.robot
    n = problem.num_knots
    nv = robot.nv
    v = np.zeros((n, nv))
    v[0] = problem.v0
    for t in range(1, n):
        v[t] = configuration_difference(robot, q[t - 1], q[t]) / problem.dts[t - 1]
    a = np.zeros((n, nv))
    a[1:] = np.diff(v, axis=0) / problem.dts[:, None]
    a[0] = a[1]
    com = np.zeros((n, 3))
    h = np.zeros((n, 6))
    for t in range(n):
        kin = problem.evaluator.evaluate(q[t], derivatives=False)
        com[t] = kin.com
        h[t] = kin.A @ v[t]
    positions, rotations = _forward(problem, q)
    e_count = len(problem.references.effectors)
    quats = np.array([[_quat_xyzw(rotations[k, e]) for e in range(e_count)] for k in range(n)]).reshape(
        n, e_count, 4
    )
    modes = problem.references.modes
    m = robot.mass
    err = np.linalg.norm(positions - problem.references.positions, axis=2)
    slip = float(np.max(np.where(modes == STANCE, err, 0.0), initial=0.0))
    swing_err = float(np.max(np.where(modes == SWING, err, 0.0), initial=0.0))
    orient_err = 0.0
    for k in range(n):
        for e in range(e_count):
            if modes[k, e] == STANCE and problem.flat[e]:
                R_ref = problem._reference_rotations[k, e]
                orient_err = max(orient_err, float(np.linalg.norm(pin.log3(R_ref.T @ rotations[k, e]))))
    qj = q[:, 7:]
    joint_violation = float(
        np.max(np.maximum(np.maximum(robot.q_lower - qj, qj - robot.q_upper), 0.0), initial=0.0)
    )
    vel_violation = float(np.max(np.maximum(np.abs(v[:, 6:]) - robot.v_max, 0.0), initial=0.0))
    if problem.settings.obstacles:
        gap = effector_clearance(problem, positions, radii)
        clearance_min = float(np.min(np.where(modes != FREE, gap, np.inf), initial=np.inf))
    else:
        clearance_min = float("inf")
    report = KinematicsReport(
        ik_iterations=int(np.sum(ik_iterations)),
        horizon_iterations=horizon_iterations,
        consensus_iterations=consensus_iterations,
        qp_failures=failures,
        cost_ik=float(cost_ik),
        cost_final=float(cost_final),
        com_error_max_m=float(np.max(np.linalg.norm(com - problem.com_des, axis=1))),
        lmom_error_max=float(np.max(np.linalg.norm(h[:, :3] - problem.momentum_des[:, :3], axis=1)) / m),
        amom_error_max=float(np.max(np.linalg.norm(h[:, 3:] - problem.momentum_des[:, 3:], axis=1)) / m),
        contact_slip_max_m=slip,
        contact_orientation_error_max_rad=orient_err,
        swing_error_max_m=swing_err,
        joint_limit_violation_max=joint_violation,
        velocity_limit_violation_max=vel_violation,
        obstacle_clearance_min_m=clearance_min,
        seconds=time.perf_counter() - start,
    )
    return KinematicsResult(
        times=problem.times.copy(),
        q=q,
        v=v,
        a=a,
        com=com,
        lmom=h[:, :3].copy(),
        amom=h[:, 3:].copy(),
        effectors=problem.references.effectors,
        effector_positions=positions,
        effector_orientations=quats,
        reference_positions=problem.references.positions,
        reference_orientations=problem.references.orientations,
        modes=modes,
        report=report,
    )
