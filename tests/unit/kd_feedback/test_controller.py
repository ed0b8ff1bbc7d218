"""Closed-loop tests of kd_feedback.controller against the library MuJoCo Simulator (no ROS)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from kd_core.errors import InvalidPlan, KdError
from kd_core.plan import FeedbackGains
from kd_core.robots import load_robot
from kd_feedback.controller import (
    Controller,
    ControllerSettings,
    MeasuredState,
    SimulatorInterface,
    run_closed_loop,
    validate_execution,
)
from kd_feedback.hid import HidSolution

sys.path.insert(0, str(Path(__file__).parent))
from test_controller_plans import sway_plan, swing_plan, trot_plan

simulator_module = pytest.importorskip("kd_mujoco_bridge.simulator")
Simulator = simulator_module.Simulator


def make_loop(name, q=None, v=None):
    robot = load_robot(name)
    sim = Simulator(robot)
    if q is not None:
        sim.reset(q, v)
    return robot, sim, SimulatorInterface(sim, robot), Controller(robot)


@pytest.mark.parametrize(("name", "impulse"), [("solo12", 0.5), ("talos", 20.0)])
def test_balance_ten_seconds_then_lateral_push(name, impulse):
    """Balance 10 s from standing_configuration (base drift <= 1 cm), then a lateral push."""
    robot, sim, interface, controller = make_loop(name)
    q0, _ = sim.state()
    run_closed_loop(controller, interface, 10.0)
    q, _ = sim.state()
    assert np.linalg.norm(q[:3] - q0[:3]) <= 0.01
    assert controller.failures == 0
    sim.apply_external_wrench("", np.array([0.0, impulse / 0.1, 0.0]), np.zeros(3), 0.1)
    reports = run_closed_loop(controller, interface, 3.0)
    q, v = sim.state()
    assert controller.failures == 0
    assert max(r.com_error_m for r in reports) > 1e-3  # the push did move the robot
    assert q[2] > 0.9 * q0[2]  # still standing
    assert reports[-1].com_error_m < 0.01  # and back near the captured CoM
    assert np.linalg.norm(v[:3]) < 0.05


def test_sway_plan_without_gains_tracks_and_ends_in_balance():
    robot = load_robot("solo12")
    plan = sway_plan(robot)
    _, sim, interface, controller = make_loop("solo12", plan.q[0], plan.v[0])
    run_closed_loop(controller, interface, 0.1)
    controller.execute(plan)
    assert controller.executing
    with pytest.raises(KdError, match="already executing"):
        controller.execute(plan)
    reports = run_closed_loop(controller, interface, plan.duration + 0.3)
    executing = [r for r in reports if r.mode == "execute"]
    assert len(executing) >= int(plan.duration / 1e-3) - 2
    assert max(r.com_error_m for r in executing) < 0.01
    assert reports[-1].mode == "balance" and not controller.executing
    assert controller.failures == 0
    # the plan moved the CoM by +-2 cm: the measured CoM must have followed it
    swing = max(abs(r.momentum_measured[1]) for r in executing)
    assert swing > 0.5 * np.max(np.abs(plan.lmom[:, 1]))


def test_swing_foot_plan_lifts_the_foot_with_zero_force():
    robot = load_robot("solo12")
    plan = swing_plan(robot)
    _, sim, interface, controller = make_loop("solo12", plan.q[0], plan.v[0])
    controller.execute(plan)
    swing_errors, heights, forces = [], [], []
    bounds = []  # (plan time, normal-force bound of HR_FOOT) after it is back in stance
    solve = controller.hid.solve

    def recording_solve(state, contacts, swing=()):
        for c in contacts:
            in_plan = controller.mode == "execute"
            if in_plan and c.effector == "HR_FOOT" and controller._stance_since.get("HR_FOOT", 0.0) > 0.0:
                bounds.append((state.q[0], c.max_normal_force))
        return solve(state, contacts, swing)

    controller.hid.solve = recording_solve  # type: ignore[method-assign]

    def on_tick(state, report):
        if report.mode == "execute" and "HR_FOOT" not in report.stance:
            position = sim.effector_positions()["HR_FOOT"]
            reference = plan.sample(report.plan_time_sec).effector_positions[3]
            swing_errors.append(np.linalg.norm(position - reference))
            heights.append(position[2])
            forces.append(np.linalg.norm(sim.contact_wrenches()["HR_FOOT"].force))

    reports = run_closed_loop(controller, interface, plan.duration + 0.2, on_tick)
    assert len(swing_errors) > 500
    assert max(swing_errors) < 0.01
    assert max(heights) - min(heights) > 0.02  # lifted about 3 cm
    assert np.median(forces) < 1e-6  # in the air, nothing pushes on it
    assert {len(r.stance) for r in reports} == {3, 4}
    assert controller.failures == 0
    # touch-down blend: the normal-force bound ramps from 5 % to full over touchdown_blend_sec
    full = 3.0 * robot.mass * 9.81
    blend_ticks = int(controller.settings.touchdown_blend_sec / controller.settings.dt)
    assert bounds and bounds[0][1] <= 0.1 * full
    assert all(b <= full + 1e-9 for _, b in bounds)
    assert bounds[blend_ticks + 1][1] == pytest.approx(full)
    assert all(b1 >= b0 for (_, b0), (_, b1) in zip(bounds[: blend_ticks + 2], bounds[1 : blend_ticks + 2]))


def test_plan_with_gains_uses_them():
    robot = load_robot("solo12")
    plan = sway_plan(robot)
    n = plan.num_knots
    mass = robot.mass
    K_h = np.zeros((n, 6, 9))
    K_h[:, 0:3, 0:3] = -mass * 60.0 * np.eye(3)
    K_h[:, 0:3, 3:6] = -15.0 * np.eye(3)
    K_h[:, 3:6, 6:9] = -10.0 * np.eye(3)
    gains = FeedbackGains(
        plan_id=plan.plan_id,
        times=plan.times.copy(),
        gains={
            "K_lambda": np.zeros((n, 24, 9)),
            "K_h": K_h,
            "K_q": np.zeros((n, 12, 36)),
        },
    )
    _, sim, interface, controller = make_loop("solo12", plan.q[0], plan.v[0])
    controller.execute(plan, gains)
    reports = run_closed_loop(controller, interface, plan.duration)
    assert controller.gains is gains or reports[-1].mode == "balance"
    assert max(r.com_error_m for r in reports) < 0.01
    assert controller.failures == 0


def test_validate_execution_rejects_bad_plans_and_gains():
    solo = load_robot("solo12")
    plan = sway_plan(solo, knots=21)
    validate_execution(plan, None, solo)
    talos = load_robot("talos")
    with pytest.raises(InvalidPlan, match="robot"):
        validate_execution(plan, None, talos)
    shuffled = sway_plan(solo, knots=21)
    shuffled.times = shuffled.times[::-1].copy()
    with pytest.raises(InvalidPlan, match="strictly increasing"):
        validate_execution(shuffled, None, solo)
    n = plan.num_knots
    wrong_id = FeedbackGains("other", plan.times.copy(), {"K_h": np.zeros((n, 6, 9))})
    with pytest.raises(InvalidPlan, match="plan_id"):
        validate_execution(plan, wrong_id, solo)
    wrong_shape = FeedbackGains(plan.plan_id, plan.times.copy(), {"K_lambda": np.zeros((n, 12, 9))})
    with pytest.raises(InvalidPlan, match="K_lambda"):
        validate_execution(plan, wrong_shape, solo)
    wrong_q = FeedbackGains(plan.plan_id, plan.times.copy(), {"K_q": np.zeros((n, 12, 18))})
    with pytest.raises(InvalidPlan, match="K_q"):
        validate_execution(plan, wrong_q, solo)
    nan_plan = sway_plan(solo, knots=21)
    nan_plan.com[3, 0] = np.nan
    with pytest.raises(InvalidPlan, match="NaN"):
        validate_execution(nan_plan, None, solo)
    controller = Controller(solo)
    with pytest.raises(KdError, match="start_delay_sec"):
        controller.execute(plan, None, -1.0)


def test_qp_failure_falls_back_to_safe_command_and_is_counted():
    robot, sim, interface, controller = make_loop("solo12")
    run_closed_loop(controller, interface, 0.05)
    good = controller._last_tau.copy()
    original = controller.hid.solve

    def failing(state, contacts, swing=()):
        sol = original(state, contacts, swing)
        return HidSolution(**{**sol.__dict__, "success": False, "status": "forced failure"})

    controller.hid.solve = failing  # type: ignore[method-assign]
    reports = run_closed_loop(controller, interface, 0.01)
    assert all(r.fallback and not r.success for r in reports)
    assert controller.failures == 10
    assert all(np.all(np.isfinite(r.tau)) and np.all(np.abs(r.tau) <= robot.tau_max) for r in reports)
    assert np.linalg.norm(reports[0].tau - good) < np.linalg.norm(good)  # near the last valid torques

    def raising(state, contacts, swing=()):
        raise RuntimeError("boom")

    controller.hid.solve = raising  # type: ignore[method-assign]
    report = controller.tick(interface.read_state())
    assert report.fallback and "boom" in report.status
    controller.hid.solve = original  # type: ignore[method-assign]
    report = controller.tick(interface.read_state())
    assert report.success and not report.fallback


def test_bad_state_never_raises():
    robot = load_robot("solo12")
    controller = Controller(robot)
    report = controller.tick(MeasuredState(0.0, np.zeros(3), np.zeros(2)))
    assert report.fallback and np.all(np.isfinite(report.tau))
    q = robot.standing_configuration()
    q[8] = np.nan
    report = controller.tick(MeasuredState(0.0, q, np.zeros(robot.nv)))
    assert report.fallback and "NaN" in report.status


def test_infeasible_plan_reports_saturation():
    """A plan whose CoM jumps 30 cm sideways in 0.3 s: no friction cone can follow it."""
    robot = load_robot("solo12")
    plan = sway_plan(robot, amplitude=0.02, duration=2.0, knots=21)
    plan.lmom[:, 1] += robot.mass * 5.0  # 5 m/s sideways, inconsistent with the forces
    plan.forces[:, :, 1] += 10.0
    _, sim, interface, controller = make_loop("solo12", plan.q[0], plan.v[0])
    controller.execute(plan)
    run_closed_loop(controller, interface, 0.3)
    assert controller.saturations > 0
    assert controller.failures == 0


def test_settings_are_validated():
    with pytest.raises(KdError, match="dt"):
        ControllerSettings(dt=0.0)
    with pytest.raises(KdError, match="fallback_decay"):
        ControllerSettings(fallback_decay=2.0)


def test_joint_correction_is_the_contact_consistent_acceleration():
    """δq̈ of K_q δτ equals the KKT solution of M q̈ = Sᵀδτ + J_cᵀλ, J_c q̈ = 0 (tol 1e-8)."""
    from kd_feedback.hid import Contact

    robot = load_robot("solo12")
    controller = Controller(robot, ControllerSettings(joint_correction_limit=0.0))
    q = robot.standing_configuration()
    controller.state.update(q, np.zeros(robot.nv))
    contacts = tuple(Contact(e.name, e.contact) for e in robot.end_effectors)
    rng = np.random.default_rng(8)
    dtau = rng.normal(0.0, 0.1, robot.num_joints)
    correction = controller._joint_correction(dtau, contacts)
    M = controller.state.M
    J = np.vstack([controller.state.jacobian(c.effector)[:3] for c in contacts])
    K = np.block([[M, J.T], [J, np.zeros((12, 12))]])
    rhs = np.concatenate([np.concatenate([np.zeros(6), dtau]), np.zeros(12)])
    reference = np.linalg.lstsq(K, rhs, rcond=None)[0][: robot.nv]
    np.testing.assert_allclose(correction, reference[6:], atol=1e-8)
    free = controller._joint_correction(dtau, ())
    generalized = np.concatenate([np.zeros(6), dtau])
    np.testing.assert_allclose(free, np.linalg.solve(M, generalized)[6:], atol=1e-10)
    bounded = Controller(robot, ControllerSettings(joint_correction_limit=0.5))
    bounded.state.update(q, np.zeros(robot.nv))
    assert np.all(np.abs(bounded._joint_correction(100.0 * dtau, ())) <= 0.5)


class _NoContactFlags(SimulatorInterface):
    """The simulator without contact sensing: the controller must estimate touch-downs from heights."""

    def read_state(self) -> MeasuredState:
        return super().read_state()._replace(contacts=None)


@pytest.mark.parametrize("flags", [True, False])
def test_stop_mid_trot_swing_lands_the_airborne_feet_and_balances(flags):
    """stop() with FR+HL at the top of their swing: both land, then the robot balances on four feet."""
    robot = load_robot("solo12")
    plan = trot_plan(robot)
    sim = Simulator(robot)
    sim.reset(plan.q[0], plan.v[0])
    interface = SimulatorInterface(sim, robot) if flags else _NoContactFlags(sim, robot)
    controller = Controller(robot)
    controller.execute(plan)
    z_nominal = plan.q[0][2]
    stop_time = 0.675 * plan.duration  # middle of the FR+HL swing
    log = {"stop": None, "landed": None, "min_z": np.inf, "apex": None}

    def on_tick(state, report):
        if log["stop"] is None and report.mode == "execute" and report.plan_time_sec >= stop_time:
            log["apex"] = {n: p[2] for n, p in sim.effector_positions().items()}
            controller.stop()
            log["stop"] = report.t
        if log["stop"] is not None:
            log["min_z"] = min(log["min_z"], sim.state()[0][2])
            touching = {n for n, w in sim.contact_wrenches().items() if np.linalg.norm(w.force) > 1e-3}
            if log["landed"] is None and len(touching) == 4:
                log["landed"] = report.t - log["stop"]

    reports = run_closed_loop(controller, interface, stop_time + 1.2, on_tick)
    assert log["apex"]["FR_FOOT"] > 0.03 and log["apex"]["HL_FOOT"] > 0.03  # really stopped mid-swing
    assert log["landed"] is not None and log["landed"] < 0.5
    assert controller.failures == 0
    assert reports[-1].mode == "balance" and len(reports[-1].stance) == 4
    q, v = sim.state()
    assert log["min_z"] > 0.9 * z_nominal
    assert abs(q[2] - z_nominal) < 0.01  # back up at the nominal height
    assert reports[-1].com_error_m < 0.01
    assert np.linalg.norm(v[:6]) < 0.05
    feet = sim.effector_positions()
    assert all(abs(p[2] - robot.effector(n).radius) < 0.01 for n, p in feet.items())  # on the ground


def test_joint_gain_trust_fades_k_q_out_far_from_the_plan():
    controller = Controller(load_robot("solo12"), ControllerSettings(joint_gain_trust_m=(0.02, 0.04)))
    assert controller._joint_gain_trust(0.0) == 1.0
    assert controller._joint_gain_trust(0.02) == 1.0
    assert controller._joint_gain_trust(0.03) == pytest.approx(0.5)
    assert controller._joint_gain_trust(0.04) == 0.0
    assert controller._joint_gain_trust(0.5) == 0.0
    with pytest.raises(KdError, match="joint_gain_trust_m"):
        ControllerSettings(joint_gain_trust_m=(0.04, 0.02))
    with pytest.raises(KdError, match="landing_speed"):
        ControllerSettings(landing_speed=0.0)


def test_reset_during_balance_recaptures_at_the_new_state():
    """A simulator reset (state jump not explained by the velocity) re-captures balance there.

    Before the fix the balance reference stayed at the pre-reset (sagged) CoM and the
    controller pulled the freshly reset robot 3 cm down again.
    """
    robot, sim, interface, controller = make_loop("solo12")
    standing = robot.standing_configuration()
    for _ in range(300):  # no controller yet: the robot sags under joint damping
        sim.step(-0.5 * sim.state()[1][6:])
    run_closed_loop(controller, interface, 0.2)
    sagged_com = robot.com(sim.state()[0])
    assert robot.com(standing)[2] - sagged_com[2] > 0.01
    sim.reset(standing)
    reports = run_closed_loop(controller, interface, 0.5)
    com = robot.com(sim.state()[0])
    assert abs(com[2] - robot.com(standing)[2]) < 0.005
    assert reports[-1].com_error_m < 0.005
    assert controller.failures == 0


def test_real_motion_is_not_a_state_jump():
    """A fast but physical base motion (1.5 m/s) never triggers the jump detector."""
    robot = load_robot("solo12")
    controller = Controller(robot)
    q = robot.standing_configuration()
    v = np.zeros(robot.nv)
    v[2] = 1.5
    controller.tick(MeasuredState(0.0, q, v))
    q2 = q.copy()
    q2[2] += 1.5e-3
    assert not controller._base_jumped(q2, v, 1e-3)
    q2[2] += 0.02
    assert controller._base_jumped(q2, v, 1e-3)


@pytest.mark.parametrize("name", ["solo12", "talos"])
def test_packed_plan_sampling_equals_motion_plan_sample(name):
    """The controller's packed plan sampling gives ``MotionPlan.sample`` (every field, tol 1e-12),
    inside the plan, at the knots and clamped outside; flat soles get random orientations (slerp)."""
    import dataclasses

    from kd_feedback.controller import _PlanData

    robot = load_robot(name)
    rng = np.random.default_rng(9)
    plan = trot_plan(robot, knots=21) if name == "solo12" else sway_plan(robot, knots=11)
    quaternions = rng.normal(size=plan.effector_orientations.shape)
    quaternions /= np.linalg.norm(quaternions, axis=-1, keepdims=True)
    plan = dataclasses.replace(
        plan, effector_orientations=quaternions, torques=rng.normal(size=plan.forces.shape)
    )
    data = _PlanData(plan, robot, 0.7)
    times = np.concatenate([rng.uniform(-0.1, plan.times[-1] + 0.1, 40), plan.times[[0, 3, -1]]])
    for t in times:
        expected = plan.sample(float(t))
        got = data.sample(float(t))
        for field in expected._fields:
            a, b = np.asarray(getattr(got, field)), np.asarray(getattr(expected, field))
            if field == "effector_orientations":  # only flat effectors are interpolated
                flat = [robot.effector(e).contact == "flat" for e in plan.effectors]
                a, b = a[flat], b[flat]
            np.testing.assert_allclose(a, b, atol=1e-12, err_msg=f"{field} at t={t}")


def _backward_euler_plan(robot, plan):
    """``plan`` with a, lmom (and the CoM) rebuilt by the planner's backward Euler:
    a_{k+1} = (v_{k+1} − v_k)/Δ_k, l_{k+1} = l_k + Δ_k (m g + Σ f_{k+1})."""
    import dataclasses

    dts = np.diff(plan.times)
    a = plan.a.copy()
    a[1:] = np.diff(plan.v, axis=0) / dts[:, None]
    total = robot.mass * np.array([0.0, 0.0, -9.81]) + (plan.forces * plan.contact_active[..., None]).sum(1)
    lmom = plan.lmom.copy()
    lmom[1:] = plan.lmom[0] + np.cumsum(total[1:] * dts[:, None], axis=0)
    return dataclasses.replace(plan, a=a, lmom=lmom)


def test_feedforward_hold_is_the_derivative_of_the_interpolated_plan():
    """With ``hold`` the sampled q̈ and the momentum rate of the sampled wrenches are the time
    derivatives of the linearly interpolated v and l of a backward-Euler plan inside every
    interval (the linear blend of two knots is not: it lags by half a knot), the knot values at
    the knots, and the same as without ``hold`` for every interpolated (non-control) field."""
    from kd_feedback.controller import _plan_momentum_rate, _PlanData

    robot = load_robot("solo12")
    plan = _backward_euler_plan(robot, trot_plan(robot, knots=21))
    data = _PlanData(plan, robot, 0.7)
    rng = np.random.default_rng(3)
    h = 1e-6
    worst_hold = worst_blend = 0.0
    for i in range(plan.num_knots - 1):
        t0, t1 = plan.times[i], plan.times[i + 1]
        for t in rng.uniform(t0 + 2 * h, t1 - 2 * h, 3):
            held = data.sample_all(float(t), hold=True)[0]
            blend = data.sample(float(t))
            dv = (data.sample(t + h).v - data.sample(t - h).v) / (2 * h)
            dl = (data.sample(t + h).lmom - data.sample(t - h).lmom) / (2 * h)
            np.testing.assert_allclose(held.a, dv, atol=1e-5)
            if np.array_equal(held.contact_active, plan.contact_active[i + 1]):  # phase ends on a knot
                np.testing.assert_allclose(_plan_momentum_rate(held, robot.mass)[:3], dl, atol=1e-5)
            np.testing.assert_allclose(held.forces, plan.forces[i + 1], atol=1e-12)
            for field in ("q", "v", "com", "lmom", "amom", "effector_positions"):
                np.testing.assert_allclose(getattr(held, field), getattr(blend, field), atol=1e-12)
            worst_hold = max(worst_hold, float(np.abs(held.a - dv).max()))
            worst_blend = max(worst_blend, float(np.abs(blend.a - dv).max()))
    assert worst_blend > 100.0 * max(worst_hold, 1e-9)  # the plan does accelerate: the test can fail
    for k in (0, 5, plan.num_knots - 1):
        np.testing.assert_allclose(
            data.sample_all(float(plan.times[k]), hold=True)[0].a, plan.a[k], atol=1e-12
        )


def test_joint_correction_limit_per_robot_table():
    """None takes the robot's row of ROBOT_JOINT_CORRECTION_LIMITS (unknown robot: the default
    row), an explicit value is kept, and the bound is what clips the K_q correction."""
    from kd_feedback.controller import ROBOT_JOINT_CORRECTION_LIMITS

    assert (
        ControllerSettings().for_robot("talos").joint_correction_limit
        == ROBOT_JOINT_CORRECTION_LIMITS["talos"]
    )
    assert (
        ControllerSettings().for_robot("no_such_robot").joint_correction_limit
        == ROBOT_JOINT_CORRECTION_LIMITS["default"]
    )
    assert ControllerSettings(joint_correction_limit=3.0).for_robot("talos").joint_correction_limit == 3.0
    assert ROBOT_JOINT_CORRECTION_LIMITS["talos"] < ROBOT_JOINT_CORRECTION_LIMITS["default"]
    for name in ("solo12", "talos"):
        robot = load_robot(name)
        controller = Controller(robot)
        limit = ROBOT_JOINT_CORRECTION_LIMITS.get(name, ROBOT_JOINT_CORRECTION_LIMITS["default"])
        assert controller.settings.joint_correction_limit == limit
        q = robot.standing_configuration()
        controller.tick(MeasuredState(0.0, q, np.zeros(robot.nv), None))  # fills the state
        dtau = np.full(robot.num_joints, 1e4)  # a torque correction far beyond any bound
        correction = controller._joint_correction(dtau, ())  # free inertia: M⁻¹ Sᵀ δτ
        assert np.max(np.abs(correction)) == pytest.approx(limit)
