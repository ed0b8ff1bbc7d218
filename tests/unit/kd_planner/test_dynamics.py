"""Tests of kd_planner.dynamics: problem (4) by sequential convex approximation.

Tolerances: the residual tolerance of (12a) is the motion's (1e-4 by default);
constraint checks use 1e-5 relative to the robot weight (Clarabel tolerances 1e-7).
"""

from __future__ import annotations

import copy
import dataclasses
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
import scipy.sparse as sp
import yaml

import kd_planner.dynamics as dyn
from kd_core import InfeasibleProblem, InvalidMotion, KdError, load_robot
from kd_planner.dynamics import (
    ConsensusTarget,
    build_dynamics_problem,
    build_torque_limit_rows,
    dynamics_residual,
    integrate_wrenches,
    solve_dynamics,
)
from kd_planner.dynamics.bilinear import BilinearTerms
from kd_planner.dynamics.sparse import Affine, PatternAssembler
from kd_planner.motion_file import MotionSpec, list_motions, load_motion, parse_motion

FEET = ("FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT")
G = np.array([0.0, 0.0, -9.81])

JUMP: dict[str, Any] = {
    "robot": "solo12",
    "name": "small_jump",
    "knots": {"count": 20, "dt": 0.05, "dt_min": 0.03, "dt_max": 0.08},
    "terrain": [{"name": "ground", "center": [0.0, 0.0, 0.0], "size": [4.0, 4.0], "friction": 0.7}],
    "contacts": {e: [{"t_start": 0.0, "t_end": 0.4}, {"t_start": 0.6, "t_end": 1.0}] for e in FEET},
    "targets": {"com_offset": [0.0, 0.0, 0.0], "lmom": [0, 0, 0], "amom": [0, 0, 0]},
    "dynamics": {"max_effector_com_distance": 0.34, "max_normal_force": 2.5, "weights": {"com_height": 10.0}},
}

WALK: dict[str, Any] = {
    "robot": "talos",
    "name": "small_walk",
    "knots": {"count": 24, "dt": 0.1, "dt_min": 0.05, "dt_max": 0.2},
    "terrain": [{"name": "ground", "center": [0.5, 0.0, 0.0], "size": [4.0, 3.0], "friction": 0.7}],
    "contacts": {
        "right_sole": [
            {"t_start": 0.0, "t_end": 0.6},
            {"t_start": 1.2, "t_end": 2.4, "offset": [0.2, 0.0]},
        ],
        "left_sole": [
            {"t_start": 0.0, "t_end": 1.6},
            {"t_start": 2.0, "t_end": 2.4, "offset": [0.2, 0.0]},
        ],
    },
    "targets": {"com_offset": [0.2, 0.0, 0.0], "lmom": [0, 0, 0], "amom": [0, 0, 0]},
    "dynamics": {
        "cop_box_scale": 0.8,
        "max_effector_com_distance": 0.95,
        "max_normal_force": 2.0,
        "weights": {"com_height": 100.0},
    },
}


def spec_from(data: dict, **dynamics: object) -> MotionSpec:
    data = copy.deepcopy(data)
    data["dynamics"].update(dynamics)
    return parse_motion(yaml.safe_dump(data), source=f"{data['name']}.yaml")


def solve(data: dict, **dynamics: object) -> tuple[MotionSpec, dyn.DynamicsResult]:
    spec = spec_from(data, **dynamics)
    return spec, solve_dynamics(spec, load_robot(spec.robot))


# ---------------------------------------------------------------- building blocks


def test_public_names_import() -> None:
    for name in dyn.__all__:
        assert getattr(dyn, name) is not None
    assert dyn.__all__ == sorted(dyn.__all__)


def test_pattern_assembler_matches_scipy_with_duplicates() -> None:
    rng = np.random.default_rng(0)
    rows, cols = rng.integers(0, 7, 40), rng.integers(0, 5, 40)
    asm = PatternAssembler()
    b0 = asm.add(rows[:25], cols[:25], rng.normal(size=25))
    asm.add(rows[25:], cols[25:], rng.normal(size=15))
    asm.finalize(7, 5)
    for _ in range(2):
        vals = rng.normal(size=25)
        asm.set_values(b0, vals)
        all_vals = np.concatenate([vals, asm._values[25:]])  # type: ignore[index]
        expected = sp.csc_matrix((all_vals, (rows, cols)), shape=(7, 5)).toarray()
        np.testing.assert_allclose(asm.csc().toarray(), expected, atol=1e-14)


def random_terms(rng: np.random.Generator, d: int, m: int, n: int) -> tuple[BilinearTerms, int]:
    def random_affine() -> Affine:
        rows = np.repeat(np.arange(m * d), 3)
        return Affine(rows, rng.integers(0, n, rows.size), rng.normal(size=rows.size), rng.normal(size=m * d))

    idx = np.arange(n, n + 4 * m).reshape(4, m)
    return BilinearTerms(random_affine(), random_affine(), d, *idx), n + 4 * m


@pytest.mark.parametrize("d", [1, 2])
def test_dc_split_is_exact_on_the_boundary(d: int) -> None:
    """(6)-(11): a.b = (a_bar - b_bar)/4 with a_bar = ||a+b||^2, b_bar = ||a-b||^2."""
    rng = np.random.default_rng(d)
    terms, n = random_terms(rng, d, 5, 8)
    x = rng.normal(size=n)
    terms.complete(x)
    np.testing.assert_allclose(terms.product().evaluate(x), terms.exact_product(x), atol=1e-12)
    # the cones hold (on their boundary) at the completed point
    cones = terms.cones().evaluate(x).reshape(2 * 5, d + 2)
    np.testing.assert_allclose(cones[:, 0], np.linalg.norm(cones[:, 1:], axis=1), rtol=1e-9)


@pytest.mark.parametrize("d", [1, 2])
def test_linearization_is_the_supporting_hyperplane(d: int) -> None:
    """lin(p) = Q(p_val) + grad Q . (p - p_val): finite differences (step 1e-6, tol 1e-6)."""
    rng = np.random.default_rng(10 + d)
    terms, n = random_terms(rng, d, 4, 6)
    x_val = rng.normal(size=n)
    rows = terms.linearization(x_val)  # eps + a_bar - lin(p(x)) = 0

    def q_plus(x: np.ndarray) -> np.ndarray:
        return (terms.plus.evaluate(x) ** 2).reshape(4, d).sum(axis=1)

    x = rng.normal(size=n)
    x[terms.a_bar] = 0.0
    x[terms.eps_a] = 0.0
    lin_at_x = -rows.evaluate(x)[:4]
    x_val_clean = x_val.copy()
    grad_fd = np.zeros((4, n))
    for i in range(n):
        e = np.zeros(n)
        e[i] = 1e-6
        grad_fd[:, i] = (q_plus(x_val_clean + e) - q_plus(x_val_clean - e)) / 2e-6
    expected = q_plus(x_val_clean) + grad_fd @ (x - x_val_clean)
    np.testing.assert_allclose(lin_at_x, expected, atol=1e-6)
    # tangent underestimates the convex quadratic
    assert np.all(lin_at_x <= q_plus(x) + 1e-12)


def test_first_order_product_is_exact_at_the_linearization_point() -> None:
    rng = np.random.default_rng(3)
    terms, n = random_terms(rng, 1, 6, 5)
    x = rng.normal(size=n)
    np.testing.assert_allclose(terms.first_order_product(x).evaluate(x), terms.exact_product(x), atol=1e-12)


# ---------------------------------------------------------------- physics


def check_physics(spec: MotionSpec, result: dyn.DynamicsResult) -> None:
    robot = load_robot(spec.robot)
    traj, report = result.trajectory, result.report
    m, weight = traj.mass, traj.mass * 9.81
    assert report.converged, report
    assert report.residual <= spec.dynamics.tolerance
    # (12): integrating the planned wrenches reproduces the planned r, l, k
    seq = integrate_wrenches(traj)
    assert dynamics_residual(traj).value <= spec.dynamics.tolerance
    n = traj.num_knots - 1
    assert np.sqrt(np.sum((traj.com - seq.com) ** 2) / n) <= 2 * np.sqrt(spec.dynamics.tolerance)
    assert np.sqrt(np.sum((traj.amom - seq.amom) ** 2) / n) / m <= 2 * np.sqrt(spec.dynamics.tolerance)
    tol = 1e-5 * weight
    for ei, name in enumerate(traj.effectors):
        ee = robot.effector(name)
        for t in range(1, traj.num_knots):
            f = traj.forces[t, ei]
            if not traj.contact_active[t, ei]:
                assert np.all(f == 0.0)
                continue
            phase = spec.contact_plan.active_phase(name, (t - 0.5) * spec.dt)  # nominal knot time
            assert phase is not None
            surface = spec.terrain.surface(phase.surface)
            fn = surface.normal @ f
            ft = f - fn * surface.normal
            assert np.linalg.norm(ft) <= surface.friction * fn + tol  # (4i)
            limit = spec.dynamics.distance_limit(name)
            if limit is not None:
                assert np.linalg.norm(traj.effector_positions[t, ei] - traj.com[t]) <= limit + 1e-5  # (4h)
            if ee.contact == "flat":
                R = np.array(pin.Quaternion(traj.effector_orientations[t, ei]).toRotationMatrix())
                z = R.T @ (traj.cops[t, ei] - traj.effector_positions[t, ei])
                half = np.asarray(ee.half_size) * spec.dynamics.cop_box_scale
                assert np.all(np.abs(z[:2]) <= half + 1e-6) and abs(z[2]) < 1e-9  # (4g)
                assert np.linalg.norm(np.cross(traj.torques[t, ei], R[:, 2])) < 1e-6 * weight
            else:
                np.testing.assert_allclose(traj.torques[t, ei], 0.0)
                np.testing.assert_allclose(
                    traj.cops[t, ei], traj.effector_positions[t, ei] - ee.radius * surface.normal, atol=1e-9
                )
    assert traj.times[0] == 0.0 and np.all(np.diff(traj.times) > 0)
    if spec.fixed_duration:
        assert traj.times[-1] == pytest.approx(spec.duration, abs=1e-6)  # sum of Delta_t = horizon
    if report.time_optimization:
        dts = np.diff(traj.times)
        assert np.all(dts >= spec.dt_min - 1e-6) and np.all(dts <= spec.dt_max + 1e-6)  # (4f)


@pytest.mark.parametrize("heuristic", ["trust_region", "soft_constraint"])
@pytest.mark.parametrize("time_optimization", [False, True])
def test_jump_physics(heuristic: str, time_optimization: bool) -> None:
    spec, result = solve(JUMP, heuristic=heuristic, time_optimization=time_optimization)
    check_physics(spec, result)
    traj = result.trajectory
    flight = np.array(~traj.contact_active.any(axis=1), dtype=bool)
    flight[0] = False
    assert flight.sum() >= 3
    knots = np.nonzero(flight)[0]
    for t in knots:
        # flight: zero forces, l_dot = m g, k constant
        assert np.all(traj.forces[t] == 0.0)
        dt = traj.times[t] - traj.times[t - 1]
        np.testing.assert_allclose((traj.lmom[t] - traj.lmom[t - 1]) / dt, traj.mass * G, atol=1e-6)
        np.testing.assert_allclose(traj.amom[t], traj.amom[t - 1], atol=1e-9)
    assert traj.com[:, 2].max() > spec.com0[2] + 0.02  # it does leave the ground
    # inactive effectors hold their last contact location (the take-off footholds)
    takeoff = traj.effector_positions[knots[0] - 1]
    np.testing.assert_allclose(traj.effector_positions[knots], np.broadcast_to(takeoff, (knots.size, 4, 3)))
    # and the first knot holds the initial stance
    for ei, name in enumerate(traj.effectors):
        np.testing.assert_allclose(
            traj.effector_positions[0, ei], spec.contact_plan.phases_of(name)[0].position
        )


@pytest.mark.parametrize("heuristic", ["trust_region", "soft_constraint"])
@pytest.mark.parametrize("time_optimization", [False, True])
def test_walk_physics(heuristic: str, time_optimization: bool) -> None:
    spec, result = solve(WALK, heuristic=heuristic, time_optimization=time_optimization)
    check_physics(spec, result)


@pytest.mark.parametrize("friction_cone", ["linear"])
def test_linear_friction_cone(friction_cone: str) -> None:
    spec, result = solve(WALK, friction_cone=friction_cone)
    check_physics(spec, result)
    traj = result.trajectory
    mu = 0.7 / np.sqrt(2.0)
    active = traj.contact_active[1:]
    f = traj.forces[1:][active]
    assert np.all(np.abs(f[:, :2]) <= mu * f[:, 2:3] + 1e-6)


def test_contact_optimization_on_surfaces_and_lowers_the_objective() -> None:
    spec0, fixed = solve(WALK)
    spec1, free = solve(WALK, contact_optimization=True)
    check_physics(spec1, free)
    robot = load_robot("talos")
    traj = free.trajectory
    for t in range(1, traj.num_knots):
        for ei, name in enumerate(traj.effectors):
            if traj.contact_active[t, ei]:
                phase = spec1.contact_plan.active_phase(name, (t - 0.5) * spec1.dt)
                assert phase is not None
                surface = spec1.terrain.surface(phase.surface)
                assert surface.contains(traj.effector_positions[t, ei].tolist(), 1e-6)  # (13)
                half = robot.effector(name).half_size
                assert half[0] > 0
    assert free.report.objective < fixed.report.objective


def test_warm_start_converges_at_once() -> None:
    spec, first = solve(WALK)
    again = solve_dynamics(spec, load_robot("talos"), warm_start=first.trajectory)
    assert again.report.converged and again.report.iterations <= 2
    np.testing.assert_allclose(again.trajectory.com, first.trajectory.com, atol=2e-2)


def test_consensus_pulls_toward_the_kinematic_trajectory() -> None:
    spec, first = solve(WALK)
    robot = load_robot("talos")
    traj = first.trajectory
    target = traj.com + np.array([0.0, 0.0, -0.03])
    consensus = ConsensusTarget(target, traj.lmom, traj.amom, com_weight=1e4)
    pulled = solve_dynamics(spec, robot, consensus=consensus)
    assert pulled.report.converged
    before = np.abs(traj.com[1:, 2] - target[1:, 2]).mean()
    after = np.abs(pulled.trajectory.com[1:, 2] - target[1:, 2]).mean()
    assert after < 0.5 * before
    with pytest.raises(InvalidMotion, match="expected"):
        solve_dynamics(spec, robot, consensus=ConsensusTarget(target[:-1], traj.lmom, traj.amom))


def test_external_force_is_balanced() -> None:
    data = copy.deepcopy(WALK)
    spec, result = solve(data, external_forces=[{"t_start": 0.0, "t_end": 2.4, "force": [30.0, 0.0, 0.0]}])
    assert result.report.converged
    traj = result.trajectory
    f_ext = np.tile([30.0, 0.0, 0.0], (spec.knots, 1))
    assert dynamics_residual(traj, f_ext).value <= spec.dynamics.tolerance
    assert dynamics_residual(traj).value > spec.dynamics.tolerance  # the force is really in (4b)


def _standing_torque_rows(robot, spec, effectors, scale: float = 1.0):
    """Torque-limit rows linearized around the initial posture held still at every knot."""
    q = np.tile(spec.q0, (spec.knots + 1, 1))
    v = np.zeros((spec.knots + 1, robot.nv))
    return build_torque_limit_rows(robot, q, v, v, effectors, scale=scale)


def test_torque_limit_rows_match_inverse_dynamics() -> None:
    robot = load_robot("solo12")
    spec = spec_from(JUMP)
    rows = _standing_torque_rows(robot, spec, FEET)
    rng = np.random.default_rng(0)
    forces = rng.normal(size=(spec.knots + 1, 4, 3))
    moments = np.zeros_like(forces)
    tau = rows.joint_torques(forces, moments)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, spec.q0)
    fext = pin.StdVec_Force()
    for _ in range(robot.model.njoints):
        fext.append(pin.Force.Zero())
    for k, e in enumerate(FEET):
        fid = robot.frame_id(e)
        frame = robot.model.frames[fid]
        oMf = data.oMf[fid]
        world_force = pin.Force(forces[3, k], np.zeros(3))
        local = pin.SE3(oMf.rotation, oMf.translation).actInv(
            pin.SE3(np.eye(3), oMf.translation).act(world_force)
        )
        fext[frame.parentJoint] += frame.placement.act(local)
    expected = pin.rnea(robot.model, data, spec.q0, np.zeros(robot.nv), np.zeros(robot.nv), fext)[6:]
    np.testing.assert_allclose(tau[3], expected, atol=1e-8)


def test_torque_limits_hold_in_the_plan() -> None:
    robot = load_robot("solo12")
    spec = spec_from(JUMP)
    rows = _standing_torque_rows(robot, spec, FEET, scale=0.5)
    result = solve_dynamics(spec, robot, torque_limits=rows)
    traj = result.trajectory
    moments = traj.frame_moments()
    tau = rows.joint_torques(traj.forces, moments)
    assert np.all(np.abs(tau[1:]) <= rows.tau_max + 1e-4)
    assert result.report.converged


def test_torque_rows_no_contact_enters_do_not_make_the_problem_infeasible() -> None:
    """In flight no wrench acts on the joints: an over-limit [M qdd + N]^a there is the kinematics'."""
    robot = load_robot("solo12")
    spec = spec_from(JUMP)
    rows = _standing_torque_rows(robot, spec, FEET, scale=0.5)
    flight = [
        k
        for k in range(1, spec.knots + 1)
        if all(abs(k * spec.dt - 0.5 * (p.t_start + p.t_end)) > 0.5 * (p.t_end - p.t_start) + spec.dt
               for p in spec.contact_plan.phases)
    ]  # fmt: skip
    assert flight, "the jump has knots with every foot off the ground"
    bias = rows.bias.copy()
    bias[flight, 0] = 3.0 * rows.tau_max[0]
    result = solve_dynamics(spec, robot, torque_limits=dataclasses.replace(rows, bias=bias))
    assert result.report.converged
    traj = result.trajectory
    moments = traj.frame_moments()
    tau = dataclasses.replace(rows, bias=bias).joint_torques(traj.forces, moments)
    stance = [k for k in range(1, spec.knots + 1) if k not in flight and np.any(traj.contact_active[k])]
    assert np.all(np.abs(tau[stance]) <= rows.tau_max + 1e-4)  # the rows forces enter still hold


# ---------------------------------------------------------------- bad input, limits


def test_impossible_task_is_infeasible_with_status() -> None:
    spec = spec_from(WALK, max_effector_com_distance=0.3)
    with pytest.raises(InfeasibleProblem) as info:
        solve_dynamics(spec, load_robot("talos"))
    assert info.value.status in ("PrimalInfeasible", "AlmostPrimalInfeasible", "DualInfeasible")
    assert "infeasible" in str(info.value)


def test_iteration_and_time_limits_never_hang() -> None:
    spec, result = solve(WALK, max_iterations=1, time_optimization=True, heuristic="trust_region")
    assert result.report.iterations == 1
    assert result.report.status in ("max_iterations", "converged")
    spec = spec_from(WALK, time_limit_sec=1e-4)
    try:
        r = solve_dynamics(spec, load_robot("talos"))
    except KdError as exc:  # a solver stopped by the time limit without any iterate
        assert "MaxTime" in str(exc) or "time" in str(exc).lower()
    else:
        assert r.report.status in ("time_limit", "converged", "max_iterations")


def test_phase_shorter_than_dt_is_rejected() -> None:
    data = copy.deepcopy(JUMP)
    data["contacts"]["FL_FOOT"][1] = {"t_start": 0.6, "t_end": 0.62}
    data["contacts"]["FL_FOOT"].append({"t_start": 0.7, "t_end": 1.0})
    spec = parse_motion(yaml.safe_dump(data))
    with pytest.raises(InvalidMotion, match="shorter than one timestep"):
        build_dynamics_problem(spec, load_robot("solo12"))


# ---------------------------------------------------------------- shipped motions


@pytest.mark.parametrize("motion", list_motions())
@pytest.mark.parametrize("heuristic", ["trust_region", "soft_constraint"])
def test_every_shipped_motion_converges(motion: str, heuristic: str) -> None:
    robot_name, name = motion.split("/")
    spec = load_motion(robot_name, name)
    settings = dataclasses.replace(spec.dynamics, heuristic=heuristic)
    result = solve_dynamics(spec, load_robot(robot_name), settings=settings)
    assert result.report.converged, (motion, heuristic, result.report.residual_history)
    assert result.report.residual <= spec.dynamics.tolerance


def test_retimed_contact_plan_follows_the_optimized_knots() -> None:
    spec, result = solve(JUMP, time_optimization=True)
    traj = result.trajectory
    assert traj.nominal_times is not None
    np.testing.assert_allclose(traj.nominal_times, np.arange(spec.knots + 1) * spec.dt)
    plan = traj.retimed_contact_plan(spec.contact_plan)
    for nominal, retimed in zip(spec.contact_plan.phases, plan.phases):
        k_start, k_end = round(nominal.t_start / spec.dt), round(nominal.t_end / spec.dt)
        assert retimed.t_start == pytest.approx(traj.times[k_start])
        assert retimed.t_end == pytest.approx(traj.times[k_end])
        assert retimed.effector == nominal.effector and retimed.surface == nominal.surface


def harsh_tilted_stairs() -> MotionSpec:
    """The mu = 0.25 tilted stair with a steeper tread (0.5 rad) and 2 s single supports."""
    data = yaml.safe_load(load_motion("talos", "stairs_tilted_low_friction").text)
    data["knots"]["count"] = 72
    for surface in data["terrain"]:
        if "roll" in surface:
            surface["roll"] = 0.5
    right, left = data["contacts"]["right_sole"], data["contacts"]["left_sole"]
    right[1].update(t_start=1.8, t_end=3.8)
    right[2].update(t_start=5.0, t_end=7.2)
    left[1].update(t_start=3.4, t_end=5.4)
    left[2].update(t_start=6.6, t_end=7.2)
    data["dynamics"].update(
        heuristic="soft_constraint", max_iterations=60, time_limit_sec=600.0, weights={"com_height": 100.0}
    )
    return parse_motion(yaml.safe_dump(data), source="harsh_tilted_stairs")


def test_time_optimization_finds_the_tilted_stairs_motion_fixed_time_cannot() -> None:
    """Thesis Fig. 12: on tilted treads with mu = 0.25 only the time-optimal problem is feasible."""
    spec = harsh_tilted_stairs()
    robot = load_robot("talos")
    with pytest.raises(InfeasibleProblem) as info:
        solve_dynamics(spec, robot, settings=dataclasses.replace(spec.dynamics, time_optimization=False))
    assert "Infeasible" in info.value.status
    result = solve_dynamics(spec, robot)
    assert result.report.residual <= spec.dynamics.tolerance  # dynamically consistent (12a)
    traj = result.trajectory
    on_tread = traj.times[int(round(4.6 / spec.dt))] - traj.times[int(round(2.2 / spec.dt))]
    assert on_tread < 0.8 * 2.4  # it crosses the tread faster than the nominal 2.4 s
    assert spec.targets.com is not None
    np.testing.assert_allclose(traj.com[-1], spec.targets.com, atol=0.02)


def test_contact_plan_from_elsewhere_is_checked() -> None:
    """A plan handed over by the contact planner: surfaces by name or by position, names valid."""
    from kd_core import ContactPhase, ContactPlan

    spec = spec_from(WALK)
    robot = load_robot("talos")
    anonymous = ContactPlan(tuple(dataclasses.replace(p, surface="") for p in spec.contact_plan.phases))
    problem = build_dynamics_problem(dataclasses.replace(spec, contact_plan=anonymous), robot)
    assert all(s.name == "ground" for s in problem.phase_surface)
    phase = spec.contact_plan.phases[0]
    for bad, needle in [
        (dataclasses.replace(phase, surface="lava"), "surface 'lava' is not in the terrain"),
        (
            dataclasses.replace(phase, surface="", position=phase.position + [0, 0, 0.3]),
            "contains its contact",
        ),
        (ContactPhase("tail", 0.0, 1.0), "unknown effectors ['tail']"),
    ]:
        plan = ContactPlan((bad, *spec.contact_plan.phases[1:]))
        with pytest.raises(InvalidMotion, match=needle.replace("[", r"\[").replace("]", r"\]")):
            build_dynamics_problem(dataclasses.replace(spec, contact_plan=plan), robot)


def test_torque_limits_with_flat_feet_hold_after_convergence() -> None:
    """Flat contacts: the z x f term of the moment is linearized; at convergence the limits hold."""
    robot = load_robot("talos")
    spec = spec_from(WALK)
    effectors = ("left_sole", "right_sole")
    free = _standing_torque_rows(robot, spec, effectors)
    reference = solve_dynamics(spec, robot).trajectory
    moments = reference.frame_moments()
    peak = np.abs(free.joint_torques(reference.forces, moments)[1:]).max(axis=0)
    scale = float(np.min(0.9 * peak.max() / robot.tau_max[free.joints]))
    rows = _standing_torque_rows(robot, spec, effectors, scale=min(1.0, scale))
    assert np.any(peak > rows.tau_max)  # the unconstrained plan violates the limits
    result = solve_dynamics(spec, robot, torque_limits=rows)
    assert result.report.converged
    traj = result.trajectory
    moments = traj.frame_moments()
    tau = rows.joint_torques(traj.forces, moments)[1:]
    assert np.all(np.abs(tau) <= rows.tau_max + 1e-3 * rows.tau_max.max())
