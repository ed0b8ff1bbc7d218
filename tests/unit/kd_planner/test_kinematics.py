"""solve_kinematics on hand-built centroidal trajectories (no dependency on the dynamics optimizer).

Trajectories: a CoM squat/shift with all feet in stance (Solo12, Talos), with
l = m * backward-difference CoM velocity and k = 0; a short swing of one foot;
a swing that must clear a box (consensus, Sec. 4.2.3); bad inputs.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from kd_core import ContactPhase, ContactPlan, InfeasibleProblem, InvalidMotion, load_robot
from kd_planner.dynamics.trajectory import CentroidalTrajectory
from kd_planner.kinematics import (
    KinematicsSettings,
    Obstacle,
    build_kinematic_problem,
    solve_kinematics,
)
from kd_planner.kinematics.consensus import effector_clearance
from kd_planner.kinematics.solve import check_reachability
from kd_planner.kinematics.swing import STANCE, SWING
from kd_planner.kinematics.tasks import integrate

COM_TOL = 0.01  # [m] CoM error allowed by the issue
SLIP_TOL = 0.005  # [m] stance slip allowed by the issue


def _quat(rotation: np.ndarray) -> np.ndarray:
    return np.array(pin.Quaternion(rotation).coeffs())


def _squat(robot_name: str, n: int = 41, duration: float = 1.0, amplitude: float = 0.03):
    robot = load_robot(robot_name)
    q0 = robot.standing_configuration()
    times = np.linspace(0.0, duration, n)
    com = np.tile(robot.com(q0), (n, 1))
    phase = 2 * np.pi * times / duration
    com[:, 2] -= amplitude * (1 - np.cos(phase)) / 2
    com[:, 1] += 0.5 * amplitude * np.sin(phase)
    lmom = np.zeros((n, 3))
    lmom[1:] = robot.mass * np.diff(com, axis=0) / np.diff(times)[:, None]
    feet = tuple(e.name for e in robot.end_effectors if e.role == "foot")
    placements = robot.effector_placements(q0)
    pos = np.array([[placements[f].translation for f in feet]] * n)
    quat = np.array([[_quat(placements[f].rotation) for f in feet]] * n)
    e = len(feet)
    active = np.ones((n, e), dtype=bool)
    centroidal = CentroidalTrajectory(
        times, com, lmom, np.zeros((n, 3)), feet, np.zeros((n, e, 3)), pos.copy(), np.zeros((n, e, 3)),
        pos, quat, active, robot.mass,
    )  # fmt: skip
    plan = ContactPlan(
        tuple(ContactPhase(f, 0.0, duration, pos[0, i], quat[0, i]) for i, f in enumerate(feet)), robot_name
    )
    return robot, q0, centroidal, plan


def _with_swing(robot, q0, centroidal, plan, foot: str, k0: int, k1: int, step=(0.05, 0.0, 0.0)):
    """Lift ``foot`` after knot k0 and put it down ``step`` further at knot k1."""
    e = centroidal.effectors.index(foot)
    centroidal.contact_active[k0 + 1 : k1, e] = False
    centroidal.effector_positions[k1:, e] += np.asarray(step)
    t0, t1, t_end = centroidal.times[k0], centroidal.times[k1], centroidal.times[-1]
    phases = [p for p in plan.phases if p.effector != foot]
    p0 = plan.phases_of(foot)[0]
    phases += [
        ContactPhase(foot, 0.0, t0, p0.position, p0.orientation),
        ContactPhase(foot, t1, t_end, p0.position + np.asarray(step), p0.orientation),
    ]
    return ContactPlan(tuple(phases), plan.robot)


def _check_common(robot, result, centroidal) -> None:
    r = result.report
    assert r.com_error_max_m <= COM_TOL
    assert r.contact_slip_max_m <= SLIP_TOL
    assert r.joint_limit_violation_max == 0.0
    assert np.all(result.q[:, 7:] >= robot.q_lower) and np.all(result.q[:, 7:] <= robot.q_upper)
    assert r.velocity_limit_violation_max <= 1e-6
    # v is the manifold finite difference of q, a that of v.
    dts = np.diff(result.times)
    for t in range(1, result.q.shape[0]):
        np.testing.assert_allclose(
            integrate(robot, result.q[t - 1], result.v[t] * dts[t - 1]), result.q[t], atol=1e-9
        )
        np.testing.assert_allclose(result.a[t], (result.v[t] - result.v[t - 1]) / dts[t - 1], atol=1e-9)
    # kinematic momentum = A(q) v from pinocchio
    data = robot.model.createData()
    for t in (1, result.q.shape[0] // 2):
        pin.ccrba(robot.model, data, result.q[t], result.v[t])
        np.testing.assert_allclose(result.lmom[t], data.hg.linear, atol=1e-9)
        np.testing.assert_allclose(result.amom[t], data.hg.angular, atol=1e-9)
        np.testing.assert_allclose(result.com[t], data.com[0], atol=1e-12)


@pytest.mark.parametrize("robot_name", ["solo12", "talos"])
def test_squat_tracks_com_and_momentum_without_slip(robot_name: str) -> None:
    robot, q0, centroidal, plan = _squat(robot_name)
    result = solve_kinematics(robot, centroidal, plan, q0)
    _check_common(robot, result, centroidal)
    assert result.report.com_error_max_m <= 1e-3
    assert result.report.lmom_error_max <= 0.02  # [m/s]
    assert result.report.amom_error_max <= 0.02  # [m^2/s]
    if robot_name == "talos":
        assert result.report.contact_orientation_error_max_rad <= 1e-2
    # the CoM really moved (the test is not trivially satisfied by q0)
    assert np.ptp(result.com[:, 2]) >= 0.02


def test_warm_start_outside_the_speed_limits_ends_within_them() -> None:
    """q_init (e.g. the last kino-dynamic pass) whose joints jump faster than v_max between two knots:
    the result still respects |v| <= v_max (the start is moved inside the limits first)."""
    robot, q0, centroidal, plan = _squat("solo12", n=31)
    first = solve_kinematics(robot, centroidal, plan, q0)
    q_init = first.q.copy()
    dt = float(centroidal.times[1] - centroidal.times[0])
    q_init[15:, 7] += 3.0 * robot.v_max[0] * dt  # a step of 3 v_max dt in one joint at knot 15
    q_init[15:, 7] = np.clip(q_init[15:, 7], robot.q_lower[0], robot.q_upper[0])
    assert np.max(np.abs(q_init[15, 7] - q_init[14, 7])) > robot.v_max[0] * dt  # it really starts outside
    result = solve_kinematics(robot, centroidal, plan, q0, q_init=q_init)
    assert result.report.velocity_limit_violation_max <= 1e-9
    assert np.all(np.abs(result.v[:, 6:]) <= robot.v_max + 1e-6)
    _check_common(robot, result, centroidal)


def test_horizon_does_not_increase_cost_of_per_knot_ik() -> None:
    robot, q0, centroidal, plan = _squat("solo12", n=31)
    result = solve_kinematics(robot, centroidal, plan, q0)
    assert result.report.horizon_iterations >= 1
    assert result.report.cost_final <= result.report.cost_ik + 1e-12


def test_swing_foot_lifts_to_the_apex_and_lands_on_its_new_contact() -> None:
    robot, q0, centroidal, plan = _squat("solo12", n=41, amplitude=0.01)
    plan = _with_swing(robot, q0, centroidal, plan, "FL_FOOT", 10, 30)
    settings = KinematicsSettings(swing_height_m=0.05)
    result = solve_kinematics(robot, centroidal, plan, q0, settings)
    _check_common(robot, result, centroidal)
    e = result.effectors.index("FL_FOOT")
    assert result.modes[11:30, e].tolist() == [SWING] * 19
    assert result.modes[30, e] == STANCE
    z0 = centroidal.effector_positions[0, e, 2]
    z = result.effector_positions[:, e, 2]
    assert z[20] - z0 == pytest.approx(0.05, abs=0.005)  # apex at mid-swing
    assert np.all(z[11:30] > z0 + 1e-4)  # clears the ground during the whole swing
    np.testing.assert_allclose(
        result.effector_positions[30:, e], centroidal.effector_positions[30:, e], atol=SLIP_TOL
    )
    assert result.report.swing_error_max_m <= 0.01


def test_obstacle_is_avoided_by_consensus_and_the_foot_follows_the_moved_waypoints() -> None:
    robot, q0, centroidal, plan = _squat("solo12", n=41, amplitude=0.005)
    plan = _with_swing(robot, q0, centroidal, plan, "FL_FOOT", 8, 32, step=(0.10, 0.0, 0.0))
    e = centroidal.effectors.index("FL_FOOT")
    foot = centroidal.effector_positions[0, e]
    # A box across the nominal swing path at mid-stride, lower than the apex.
    box = Obstacle("box", (foot[0] + 0.05, foot[1], 0.02), half_size=(0.015, 0.05, 0.02))
    plain = solve_kinematics(robot, centroidal, plan, q0, KinematicsSettings(swing_height_m=0.03))
    problem = build_kinematic_problem(robot, centroidal, plan, q0, KinematicsSettings(obstacles=(box,)))
    radius = np.array([robot.effector(n).radius for n in plain.effectors])
    before = effector_clearance(problem, plain.effector_positions, radius)
    assert np.min(before[:, e]) < 0.0  # the nominal swing collides
    settings = KinematicsSettings(swing_height_m=0.03, obstacles=(box,), obstacle_margin_m=0.005)
    result = solve_kinematics(robot, centroidal, plan, q0, settings)
    assert result.report.consensus_iterations >= 1
    assert result.report.obstacle_clearance_min_m >= 0.0  # collision-free
    after = effector_clearance(problem, result.effector_positions, radius)
    assert np.all(after[:, e] >= 0.0)
    _check_common(robot, result, centroidal)
    # The whole body followed: the foot is displaced from its original swing only near the box.
    moved = np.linalg.norm(result.effector_positions[:, e] - plain.effector_positions[:, e], axis=1)
    assert np.max(moved) > 0.005
    assert np.max(moved[:9]) < 1e-3 and np.max(moved[32:]) < SLIP_TOL


def test_unreachable_contact_raises_infeasible_naming_effector_and_knot() -> None:
    robot, q0, centroidal, plan = _squat("solo12", n=21)
    e = centroidal.effectors.index("HR_FOOT")
    centroidal.contact_active[5:9, e] = False
    centroidal.effector_positions[9:, e] += [0.6, 0.0, 0.0]  # 60 cm step: far beyond the leg
    with pytest.raises(InfeasibleProblem, match=r"'HR_FOOT'.*knot \d+"):
        solve_kinematics(robot, centroidal, plan, q0)
    # The kino-dynamic loop defers the check to its final pass; the message names the first
    # violating knot and the worst effector (the swing toward the far target drags the body).
    result = solve_kinematics(robot, centroidal, plan, q0, check_reach=False)
    with pytest.raises(
        InfeasibleProblem, match=r"effector 'HR_FOOT' .* at knot 9 .*; worst: '\w+_FOOT' at knot \d+"
    ):
        check_reachability(result, result.times, 0.02)


def test_inconsistent_inputs_raise_invalid_motion() -> None:
    robot, q0, centroidal, plan = _squat("solo12", n=11)
    with pytest.raises(InvalidMotion, match=r"q0 has shape \(12,\).*\(19,\)"):
        solve_kinematics(robot, centroidal, plan, q0[:12])
    bad_plan = ContactPlan((ContactPhase("left_sole", 0.0, 1.0),), "solo12")
    with pytest.raises(InvalidMotion, match="unknown effector 'left_sole'"):
        solve_kinematics(robot, centroidal, bad_plan, q0)
    q_bad = q0.copy()
    q_bad[7] = robot.q_upper[0] + 0.5
    with pytest.raises(InvalidMotion, match="outside its limits"):
        solve_kinematics(robot, centroidal, plan, q_bad)
    with pytest.raises(InvalidMotion, match="unknown effector"):
        solve_kinematics(
            robot, centroidal, plan, q0, KinematicsSettings(via_points={"paw": ((0.5, 0, 0, 0),)})
        )
