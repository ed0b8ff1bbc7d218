"""The kino-dynamic loop (Fig. 3) on shipped motions, the gallop smoothness study and the obstacle case."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from kd_core import ContactPhase, ContactPlan, InvalidMotion, MotionPlan, load_robot
from kd_planner.kinematics import KinematicsSettings, solve_kinematics
from kd_planner.kinematics.tasks import integrate
from kd_planner.kinodynamic import KinodynamicSettings, plan_motion
from kd_planner.motion_file import list_motions, load_motion, parse_motion

COM_TOL = 0.01  # [m]
SLIP_TOL = 0.005  # [m]


def _check_plan(plan: MotionPlan, spec, robot) -> None:
    plan.validate()
    kd = KinodynamicSettings.from_dict(spec.kinodynamic)
    n = spec.knots + 1
    assert plan.num_knots == n and plan.q.shape == (n, robot.nq) and plan.v.shape == (n, robot.nv)
    assert plan.joint_names == robot.joint_names
    assert plan.motion_name == spec.name and plan.robot == robot.name
    s = plan.stats
    assert s.status == "converged"
    assert 1 <= s.kd_iterations <= kd.iterations
    assert (
        s.dynamics_sec > 0.0 and s.kinematics_sec > 0.0 and s.total_sec >= s.dynamics_sec + s.kinematics_sec
    )
    assert s.com_error_max_m <= min(COM_TOL, kd.com_tolerance_m)
    assert s.lmom_error_max <= kd.lmom_tolerance and s.amom_error_max <= kd.amom_tolerance
    assert s.extra["contact_slip_max_m"] <= SLIP_TOL
    assert s.extra["joint_limit_violation_max"] == 0.0
    assert np.all(plan.q[:, 7:] >= robot.q_lower) and np.all(plan.q[:, 7:] <= robot.q_upper)
    assert np.all(np.abs(plan.v[:, 6:]) <= robot.v_max + 1e-6)
    np.testing.assert_allclose(plan.q[0], spec.q0)
    dts = np.diff(plan.times)
    for t in range(1, n):
        np.testing.assert_allclose(
            integrate(robot, plan.q[t - 1], plan.v[t] * dts[t - 1]), plan.q[t], atol=1e-9
        )
    # kinematic CoM of q matches the dynamic CoM the controller tracks
    com_kin = np.array([robot.com(q) for q in plan.q])
    assert np.max(np.linalg.norm(com_kin - plan.com, axis=1)) <= COM_TOL
    # stance effectors are at their contact positions
    for e, name in enumerate(plan.effectors):
        for k in np.nonzero(plan.contact_active[:, e])[0]:
            phase = plan.contact_plan.active_phase(name, float(plan.times[k]))
            if phase is not None and not spec.dynamics.contact_optimization:
                assert np.linalg.norm(plan.effector_positions[k, e] - phase.position) <= SLIP_TOL


def test_plan_motion_solo12_jump_fills_every_field_and_reports_progress() -> None:
    robot = load_robot("solo12")
    spec = load_motion("solo12", "jump")
    lines: list[str] = []
    plan = plan_motion(spec, robot, progress=lines.append)
    _check_plan(plan, spec, robot)
    assert any("dynamics" in line for line in lines) and any("kinematics" in line for line in lines)
    assert plan.forces.shape == (spec.knots + 1, 4, 3)
    # a full flight phase exists and all feet are in the air there
    assert np.any(~plan.contact_active.any(axis=1))


def test_gallop_horizon_is_smoother_than_per_timestep_ik() -> None:
    """Fig. 24: problem (18) gives smoother joint motion than (17) alone.

    Smoothness measure: S = sum_t ||a_t,joints||^2 Delta_t, the integrated squared
    joint acceleration [rad^2/s^3] (lower is smoother).
    """
    from kd_planner.dynamics import solve_dynamics

    robot = load_robot("solo12")
    spec = load_motion("solo12", "gallop")
    traj = solve_dynamics(spec, robot).trajectory
    assert np.any(~traj.contact_active.any(axis=1))  # flight phases with all feet off

    def smoothness(horizon: bool) -> float:
        res = solve_kinematics(robot, traj, spec.contact_plan, spec.q0, KinematicsSettings(horizon=horizon))
        assert res.report.contact_slip_max_m <= SLIP_TOL
        return float(np.sum(np.sum(res.a[1:, 6:] ** 2, axis=1) * np.diff(res.times)))

    s_ik, s_horizon = smoothness(False), smoothness(True)
    assert s_horizon < s_ik


def _obstacle_motion_text(robot) -> str:
    foot = robot.effector_placements(robot.standing_configuration())["FL_FOOT"].translation
    box_x = foot[0] + 0.06
    return f"""
robot: solo12
name: step_over_box
description: the front-left foot steps 0.12 m over a 4 cm box
knots: {{count: 40, dt: 0.03, fixed_duration: true}}
initial_state: {{posture: standing}}
terrain:
  - {{name: ground, center: [0.0, 0.0, 0.0], size: [4.0, 4.0], friction: 0.7}}
contacts:
  FL_FOOT:
    - {{t_start: 0.0, t_end: 0.3, surface: ground}}
    - {{t_start: 0.75, t_end: 1.2, offset: [0.12, 0.0], surface: ground}}
  FR_FOOT: [{{t_start: 0.0, t_end: 1.2, surface: ground}}]
  HL_FOOT: [{{t_start: 0.0, t_end: 1.2, surface: ground}}]
  HR_FOOT: [{{t_start: 0.0, t_end: 1.2, surface: ground}}]
targets: {{com_offset: [0.02, 0.0, 0.0], lmom: [0, 0, 0], amom: [0, 0, 0]}}
dynamics: {{heuristic: trust_region, time_optimization: false, friction_cone: soc,
            max_effector_com_distance: 0.34, max_normal_force: 2.5, max_iterations: 30, tolerance: 1.0e-4}}
kinematics:
  swing_height_m: 0.03
  obstacles: [{{type: box, name: box, center: [{box_x:.4f}, {foot[1]:.4f}, 0.02], half_size: [0.015, 0.05, 0.02]}}]
kinodynamic: {{iterations: 3}}
"""


def test_obstacle_motion_ends_collision_free() -> None:
    robot = load_robot("solo12")
    spec = parse_motion(_obstacle_motion_text(robot))
    plan = plan_motion(spec, robot)
    _check_plan(plan, spec, robot)
    assert plan.stats.extra["kinematics_consensus_iterations"] >= 1
    assert plan.stats.extra["obstacle_clearance_min_m"] >= 0.0
    e = plan.effectors.index("FL_FOOT")
    settings = KinematicsSettings.from_dict(spec.kinematics)
    box = settings.obstacles[0]
    assert np.all(box.distance(plan.effector_positions[:, e]) >= robot.effector("FL_FOOT").radius - 1e-9)
    # without the obstacle, the same swing would have hit the box
    free = solve_kinematics(
        robot, _dynamics(spec, robot), spec.contact_plan, spec.q0, KinematicsSettings(swing_height_m=0.03)
    )
    assert np.min(box.distance(free.effector_positions[:, e])) < robot.effector("FL_FOOT").radius


def _dynamics(spec, robot):
    from kd_planner.dynamics import solve_dynamics

    return solve_dynamics(spec, robot).trajectory


def test_inconsistent_motion_raises_invalid_motion() -> None:
    solo = load_robot("solo12")
    spec = load_motion("solo12", "jump")
    with pytest.raises(InvalidMotion, match="robot 'solo12'.*'talos'"):
        plan_motion(spec, load_robot("talos"))
    with pytest.raises(InvalidMotion, match="initial posture has 12 values.*nq=19"):
        plan_motion(dataclasses.replace(spec, q0=spec.q0[:12]), solo)
    with pytest.raises(InvalidMotion, match="unknown effectors \\['left_sole'\\]"):
        plan_motion(spec, solo, contact_plan=ContactPlan((ContactPhase("left_sole", 0.0, 0.5),)))
    with pytest.raises(InvalidMotion, match="kinematics: unknown key 'swing_hight'"):
        plan_motion(dataclasses.replace(spec, kinematics={"swing_hight": 0.1}), solo)
    with pytest.raises(InvalidMotion, match="kinodynamic.iterations=0 is out of range"):
        plan_motion(dataclasses.replace(spec, kinodynamic={"iterations": 0}), solo)


def test_kinodynamic_settings_validation() -> None:
    assert KinodynamicSettings.from_dict({}) == KinodynamicSettings()
    s = KinodynamicSettings.from_dict({"iterations": 2, "com_tolerance_m": 0.005})
    assert s.iterations == 2 and s.com_tolerance_m == 0.005
    with pytest.raises(InvalidMotion, match="unknown key 'iters'; valid keys"):
        KinodynamicSettings.from_dict({"iters": 2})
    with pytest.raises(InvalidMotion, match="expected an integer"):
        KinodynamicSettings.from_dict({"iterations": 2.5})
    with pytest.raises(InvalidMotion, match=r"amom_tolerance=-1.0 is out of range"):
        KinodynamicSettings.from_dict({"amom_tolerance": -1})


def test_torque_limit_rows_are_wired_into_the_loop() -> None:
    robot = load_robot("solo12")
    spec = dataclasses.replace(load_motion("solo12", "jump"), kinodynamic={"torque_limits": True})
    lines: list[str] = []
    plan = plan_motion(spec, robot, progress=lines.append)
    assert any("joint torque excess" in line for line in lines)
    assert plan.stats.status in ("converged", "max_iterations")
    with pytest.raises(InvalidMotion, match="torque_limit_scale=1.5 is out of range"):
        KinodynamicSettings.from_dict({"torque_limit_scale": 1.5})


@pytest.mark.slow
@pytest.mark.parametrize("full_name", list_motions())
def test_every_shipped_motion_converges(full_name: str) -> None:
    robot_name, name = full_name.split("/")
    robot = load_robot(robot_name)
    spec = load_motion(robot_name, name)
    _check_plan(plan_motion(spec, robot), spec, robot)
