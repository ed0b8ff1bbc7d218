r"""The kino-dynamic alternation of thesis Fig. 3 (Sec. 1.6.3): dynamics <-> kinematics.

    1. dynamics (problem (4)) without consensus -> centroidal h^dyn, wrenches;
    2. kinematics (problems (17), (18), (19)) tracking h^dyn -> q, v, a and h^kin;
    3. mismatch e = (max_t ||r^kin - r^dyn||, max_t ||l^kin - l^dyn|| / m,
       max_t ||k^kin - k^dyn|| / m); stop when every component is below its
       tolerance or after ``iterations`` passes;
    4. otherwise dynamics again with the consensus cost phi_consensus of (4a)
       toward h^kin (``ConsensusTarget``), warm-started from the last dynamic
       solution, and back to 2 (problem (17) warm-started from the last whole-body
       trajectory q).

The plan returned carries the dynamic centroidal trajectory and wrenches (what
the controller tracks) together with the whole-body trajectory of the last
kinematics pass, which tracked exactly that dynamic trajectory. Statistics
(iterations, seconds, residual (12a), mismatches) go to ``PlanStats``.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from kd_core.errors import InvalidMotion
from kd_core.plan import ContactPlan, MotionPlan, PlanStats
from kd_core.robots import RobotModel
from kd_planner.kinematics import KinematicsResult, KinematicsSettings, solve_kinematics
from kd_planner.kinematics.solve import check_reachability

if TYPE_CHECKING:
    from kd_planner.motion_file import MotionSpec


@dataclass(frozen=True)
class KinodynamicSettings:
    """Settings of the alternation (the ``kinodynamic:`` section of a motion file).

    Attributes:
        iterations: maximum kino-dynamic passes (dynamics + kinematics) >= 1.
        com_tolerance_m: CoM mismatch tolerance [m].
        lmom_tolerance: linear momentum mismatch tolerance, ||dl|| / m [m/s].
        amom_tolerance: angular momentum mismatch tolerance, ||dk|| / m [m^2/s].
        consensus_com_weight, consensus_lmom_weight, consensus_amom_weight: weights
            of phi_consensus in (4a) (normalized units of the dynamics weights).
        torque_limits: add the joint-torque rows of Sec. 3.4.1.4, linearized around the
            last whole-body trajectory, to every dynamics pass after the first; the
            loop then also requires the planned joint torques within the limits.
        torque_limit_scale: fraction of robot.tau_max used by those rows, in (0, 1].
    """

    iterations: int = 6
    com_tolerance_m: float = 0.01
    lmom_tolerance: float = 0.1
    amom_tolerance: float = 0.05
    consensus_com_weight: float = 1e2
    consensus_lmom_weight: float = 1e2
    consensus_amom_weight: float = 1e3
    torque_limits: bool = False
    torque_limit_scale: float = 0.9

    def __post_init__(self) -> None:
        if isinstance(self.iterations, bool) or not isinstance(self.iterations, int):
            raise InvalidMotion(f"kinodynamic.iterations={self.iterations!r} must be an integer in [1, 50]")
        if not 1 <= self.iterations <= 50:
            raise InvalidMotion(f"kinodynamic.iterations={self.iterations} is out of range [1, 50]")
        for name in ("com_tolerance_m", "lmom_tolerance", "amom_tolerance"):
            value = getattr(self, name)
            if not (1e-6 <= value <= 10.0):
                raise InvalidMotion(f"kinodynamic.{name}={value!r} is out of range [1e-06, 10]")
        if not (0.0 < self.torque_limit_scale <= 1.0):
            raise InvalidMotion(
                f"kinodynamic.torque_limit_scale={self.torque_limit_scale!r} is out of range (0, 1]"
            )
        for name in ("consensus_com_weight", "consensus_lmom_weight", "consensus_amom_weight"):
            value = getattr(self, name)
            if not (0.0 <= value <= 1e9):
                raise InvalidMotion(f"kinodynamic.{name}={value!r} is out of range [0, 1e9]")

    @staticmethod
    def from_dict(d: dict[str, Any] | None) -> KinodynamicSettings:
        """Parse the ``kinodynamic:`` section; ``InvalidMotion`` on unknown keys or bad values."""
        if not d:
            return KinodynamicSettings()
        if not isinstance(d, dict):
            raise InvalidMotion(f"kinodynamic: expected a mapping, got {type(d).__name__}")
        names = {f.name: f for f in dataclasses.fields(KinodynamicSettings)}
        kwargs: dict[str, Any] = {}
        for key, value in d.items():
            if key not in names:
                raise InvalidMotion(f"kinodynamic: unknown key {key!r}; valid keys: {sorted(names)}")
            default = names[key].default
            if isinstance(default, bool):
                if not isinstance(value, bool):
                    raise InvalidMotion(f"kinodynamic.{key}: expected true or false, got {value!r}")
            elif isinstance(default, int):
                if isinstance(value, bool) or not isinstance(value, int):
                    raise InvalidMotion(f"kinodynamic.{key}: expected an integer, got {value!r}")
            else:
                if isinstance(value, bool) or not isinstance(value, int | float):
                    raise InvalidMotion(f"kinodynamic.{key}: expected a number, got {value!r}")
                value = float(value)
            kwargs[key] = value
        return KinodynamicSettings(**kwargs)


def mismatch(
    kin: KinematicsResult, com: np.ndarray, lmom: np.ndarray, amom: np.ndarray, mass: float
) -> tuple[float, float, float]:
    """(CoM [m], ||dl||/m [m/s], ||dk||/m [m^2/s]) max over knots, kinematic vs dynamic."""
    return (
        float(np.max(np.linalg.norm(kin.com - com, axis=1))),
        float(np.max(np.linalg.norm(kin.lmom - lmom, axis=1)) / mass),
        float(np.max(np.linalg.norm(kin.amom - amom, axis=1)) / mass),
    )


def plan_motion(
    spec: MotionSpec,
    robot: RobotModel,
    *,
    contact_plan: ContactPlan | None = None,
    progress: Callable[[str], None] | None = None,
) -> MotionPlan:
    """Kino-dynamic motion plan of ``spec`` (module docstring).

    Args:
        spec: the validated motion file; robot: its robot.
        contact_plan: overrides ``spec.contact_plan`` (e.g. from the contact planner).
        progress: receives one human-readable line per stage.

    Raises:
        InvalidMotion: the motion is inconsistent with the robot (robot name, q0 size,
            unknown effector, bad kinematics/kinodynamic section).
        InfeasibleProblem: dynamics infeasible, or an effector target unreachable
            (the message names the effector and knot).
    """
    from kd_planner.dynamics import ConsensusTarget, build_torque_limit_rows, solve_dynamics

    say = progress or (lambda line: None)
    if spec.robot != robot.name:
        raise InvalidMotion(f"motion {spec.name!r} is for robot {spec.robot!r}, got robot {robot.name!r}")
    if np.asarray(spec.q0).shape != (robot.nq,):
        raise InvalidMotion(
            f"motion {spec.name!r}: initial posture has {np.asarray(spec.q0).shape[0]} values, "
            f"robot {robot.name!r} needs nq={robot.nq}"
        )
    kin_settings = KinematicsSettings.from_dict(spec.kinematics)
    kd_settings = KinodynamicSettings.from_dict(spec.kinodynamic)
    if contact_plan is not None:
        unknown = [e for e in contact_plan.effectors() if e not in robot.effector_names]
        if unknown:
            raise InvalidMotion(f"contact plan: unknown effectors {unknown}; valid: {robot.effector_names}")
        spec = dataclasses.replace(spec, contact_plan=contact_plan)
    plan_contacts = spec.contact_plan
    start = time.perf_counter()
    dynamics_sec = 0.0
    kinematics_sec = 0.0
    consensus = None
    torque_rows = None
    torque_excess = 0.0
    previous_slip = np.inf
    dyn = None
    kin: KinematicsResult | None = None
    errors = (np.inf, np.inf, np.inf)
    iterations = 0
    status = "max_iterations"
    m = robot.mass
    for it in range(kd_settings.iterations):
        iterations = it + 1
        t0 = time.perf_counter()
        dyn = solve_dynamics(
            spec,
            robot,
            consensus=consensus,
            torque_limits=torque_rows,
            warm_start=dyn.trajectory if dyn else None,
        )
        dynamics_sec += time.perf_counter() - t0
        traj = dyn.trajectory
        say(
            f"[{spec.name}] pass {iterations}: dynamics {dyn.report.status} in {dyn.report.iterations} "
            f"iterations, residual {dyn.report.residual:.2e}, {time.perf_counter() - t0:.2f} s"
        )
        t0 = time.perf_counter()
        # Time optimization moves the knots: contact phases are mapped to the optimized clock.
        plan_contacts = traj.retimed_contact_plan(spec.contact_plan)
        kin = solve_kinematics(
            robot,
            traj,
            plan_contacts,
            spec.q0,
            kin_settings,
            v0=spec.v0,
            q_init=kin.q if kin is not None else None,  # (17) starts from the last whole-body pass
            check_reach=False,
        )
        kinematics_sec += time.perf_counter() - t0
        errors = mismatch(kin, traj.com, traj.lmom, traj.amom, m)
        say(
            f"[{spec.name}] pass {iterations}: kinematics in {time.perf_counter() - t0:.2f} s, mismatch "
            f"CoM {errors[0] * 100:.2f} cm, l/m {errors[1]:.3f} m/s, k/m {errors[2]:.4f} m^2/s, "
            f"slip {kin.report.contact_slip_max_m * 1000:.2f} mm"
        )
        slip = kin.report.contact_slip_max_m
        if slip > 3.0 * kin_settings.reach_tolerance_m and slip > 0.8 * previous_slip:
            # A stance target far out of reach that the consensus does not bring closer: stop early.
            say(f"[{spec.name}] pass {iterations}: stance error {slip:.3f} m is not decreasing; giving up")
            break
        previous_slip = slip
        if kd_settings.torque_limits:
            torque_rows = build_torque_limit_rows(
                robot, kin.q, kin.v, kin.a, traj.effectors, scale=kd_settings.torque_limit_scale
            )
            torque_excess = _torque_excess(torque_rows, traj, robot)
            say(
                f"[{spec.name}] pass {iterations}: joint torque excess over the limits {torque_excess:.3f} N m"
            )
        if (
            torque_excess <= 1e-6
            and errors[0] <= kd_settings.com_tolerance_m
            and errors[1] <= kd_settings.lmom_tolerance
            and errors[2] <= kd_settings.amom_tolerance
        ):
            status = "converged"
            break
        consensus = ConsensusTarget(
            com=kin.com.copy(),
            lmom=kin.lmom.copy(),
            amom=kin.amom.copy(),
            com_weight=kd_settings.consensus_com_weight,
            lmom_weight=kd_settings.consensus_lmom_weight,
            amom_weight=kd_settings.consensus_amom_weight,
        )
    assert dyn is not None and kin is not None
    check_reachability(kin, kin.times, kin_settings.reach_tolerance_m)
    total = time.perf_counter() - start
    say(f"[{spec.name}] {status} after {iterations} passes in {total:.2f} s")
    return _motion_plan(
        spec, robot, dyn, kin, errors, iterations, status, dynamics_sec, kinematics_sec, total
    )


def _torque_excess(rows: Any, traj: Any, robot: RobotModel) -> float:
    """max_t,j (|tau_j,t| - tau_max,j)_+ [N m] of the plan's wrenches on the whole-body motion (full limits)."""
    forces = np.asarray(traj.forces, dtype=float)
    moments = traj.frame_moments()
    idx = [list(traj.effectors).index(e) for e in rows.effectors]
    tau = rows.joint_torques(forces[:, idx], moments[:, idx])
    limit = robot.tau_max[rows.joints]
    return float(np.max(np.maximum(np.abs(tau) - limit, 0.0), initial=0.0))


def _motion_plan(
    spec: MotionSpec,
    robot: RobotModel,
    dyn: Any,
    kin: KinematicsResult,
    errors: tuple[float, float, float],
    iterations: int,
    status: str,
    dynamics_sec: float,
    kinematics_sec: float,
    total: float,
) -> MotionPlan:
    traj = dyn.trajectory
    effectors = tuple(traj.effectors)
    e_idx = [kin.effectors.index(e) for e in effectors]
    report = kin.report
    stats = PlanStats(
        status=status,
        kd_iterations=iterations,
        dynamics_iterations=int(dyn.report.iterations),
        dynamics_sec=dynamics_sec,
        kinematics_sec=kinematics_sec,
        total_sec=total,
        dynamics_residual=float(dyn.report.residual),
        objective=float(dyn.report.objective),
        com_error_max_m=errors[0],
        lmom_error_max=errors[1],
        amom_error_max=errors[2],
        extra={
            "contact_slip_max_m": report.contact_slip_max_m,
            "contact_orientation_error_max_rad": report.contact_orientation_error_max_rad,
            "swing_error_max_m": report.swing_error_max_m,
            "joint_limit_violation_max": report.joint_limit_violation_max,
            "velocity_limit_violation_max": report.velocity_limit_violation_max,
            "obstacle_clearance_min_m": report.obstacle_clearance_min_m,
            "kinematics_ik_iterations": float(report.ik_iterations),
            "kinematics_horizon_iterations": float(report.horizon_iterations),
            "kinematics_consensus_iterations": float(report.consensus_iterations),
        },
    )
    plan = MotionPlan(
        robot=robot.name,
        times=np.asarray(traj.times, dtype=float).copy(),
        com=np.asarray(traj.com, dtype=float).copy(),
        lmom=np.asarray(traj.lmom, dtype=float).copy(),
        amom=np.asarray(traj.amom, dtype=float).copy(),
        effectors=effectors,
        forces=np.asarray(traj.forces, dtype=float).copy(),
        torques=np.asarray(traj.torques, dtype=float).copy(),
        cops=np.asarray(traj.cops, dtype=float).copy(),
        effector_positions=kin.effector_positions[:, e_idx].copy(),
        effector_orientations=kin.effector_orientations[:, e_idx].copy(),
        contact_active=np.asarray(traj.contact_active, dtype=bool).copy(),
        joint_names=tuple(robot.joint_names),
        q=kin.q.copy(),
        v=kin.v.copy(),
        a=kin.a.copy(),
        contact_plan=traj.retimed_contact_plan(spec.contact_plan),
        terrain=spec.terrain,
        stats=stats,
        motion_name=spec.name,
    )
    plan.validate()
    return plan
