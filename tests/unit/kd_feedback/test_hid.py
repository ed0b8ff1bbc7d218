"""Tests of kd_feedback.hid: dynamics terms, hard rows, the strict cascade, torque recovery."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg

import kd_feedback.hid as hid_pkg
from kd_core.errors import KdError
from kd_core.robots import load_robot
from kd_feedback.hid import (
    Contact,
    DynamicsState,
    HidSettings,
    HierarchicalInverseDynamics,
)

ROBOTS = ["solo12", "talos"]


def test_all_names_import():
    for name in hid_pkg.__all__:
        assert hasattr(hid_pkg, name), name
    assert hid_pkg.__all__ == sorted(hid_pkg.__all__)


def feet_contacts(robot, names=None, friction=0.7):
    feet = [e for e in robot.end_effectors if e.role == "foot" and (names is None or e.name in names)]
    return tuple(Contact(e.name, e.contact, np.eye(3), friction, e.half_size) for e in feet)


def random_state(robot, rng, joint_noise=0.05, velocity_noise=0.2):
    q = robot.standing_configuration()
    q[7:] += rng.uniform(-joint_noise, joint_noise, robot.num_joints)
    v = rng.normal(0.0, velocity_noise, robot.nv)
    return q, v


def set_references(hid, robot, q, rng, momentum_scale=0.2):
    mass = robot.mass
    hid.momentum.set_reference(
        np.concatenate([mass * rng.normal(0, momentum_scale, 3), rng.normal(0, 0.05, 3)])
    )
    hid.base_orientation.set_reference(np.eye(3), np.zeros(3), rng.normal(0, 0.1, 3))
    n = robot.num_joints
    hid.posture.set_reference(q[7:] + rng.normal(0, 0.02, n), np.zeros(n), rng.normal(0, 0.1, n))


def make_hid(name, seed=0, settings=None, noise=None):
    """(robot, rng, hid, state, q, v): a fresh HID and dynamics state of robot ``name``; with
    ``noise`` = (joint, velocity) the state is updated at a random state and random references are
    set (``random_state``, ``set_references``), else q, v are None and nothing is updated."""
    robot = load_robot(name)
    rng = np.random.default_rng(seed)
    hid = HierarchicalInverseDynamics(robot, settings)
    state = DynamicsState(robot)
    q = v = None
    if noise is not None:
        q, v = random_state(robot, rng, *noise)
        state.update(q, v)
        set_references(hid, robot, q, rng)
    return robot, rng, hid, state, q, v


def hold_references(hid, q, momentum_rate=None):
    """References that hold the configuration q: momentum rate (zero unless given), upright base,
    posture q with zero velocity and acceleration."""
    hid.momentum.set_reference(np.zeros(6) if momentum_rate is None else momentum_rate)
    hid.base_orientation.set_reference(np.eye(3), np.zeros(3), np.zeros(3))
    n = q.shape[0] - 7
    hid.posture.set_reference(q[7:], np.zeros(n), np.zeros(n))


def hard_violation(hid, state, contacts, solution):
    """Largest violation of every hard row, recomputed from the constraint classes."""
    layout = hid.layout_for(contacts, solution.swing)
    x = np.concatenate([solution.qdd, solution.wrenches])
    worst = hid.floating_base.compute_violation(state, layout, x)
    for constraint in hid.hard:
        worst = max(worst, constraint.compute_violation(state, layout, x))
    return worst


@pytest.mark.parametrize("name", ROBOTS)
def test_bias_terms_match_finite_differences(name):
    """J̇ q̇ and Ȧ q̇ against finite differences of J(q) q̇ and A(q) q̇ along q̇ (step 1e-6, tol 1e-4)."""
    robot = load_robot(name)
    rng = np.random.default_rng(1)
    q, v = random_state(robot, rng)
    state = DynamicsState(robot)
    state.update(q, v)
    effector = robot.end_effectors[0].name
    J0 = state.jacobian(effector).copy()
    bias = state.bias_acceleration(effector).copy()
    A0, dA_v, M0 = state.A.copy(), state.dA_v.copy(), state.M.copy()
    step = 1e-6
    state.update(pin.integrate(robot.model, q, v * step), v)
    fd_bias = (state.jacobian(effector) @ v - J0 @ v) / step
    fd_dA = (state.A @ v - A0 @ v) / step
    np.testing.assert_allclose(bias, fd_bias, atol=1e-4 * max(1.0, np.abs(bias).max()))
    np.testing.assert_allclose(dA_v, fd_dA, atol=1e-4 * max(1.0, np.abs(dA_v).max()))
    # M is symmetric and matches crba
    M = pin.crba(robot.model, robot.model.createData(), q)
    np.testing.assert_allclose(M0, np.triu(M) + np.triu(M, 1).T, atol=1e-12)


@pytest.mark.parametrize("name", ROBOTS)
def test_rank1_holds_for_random_feasible_states(name):
    robot, rng, hid, state, _, _ = make_hid(name, 2)
    contacts = feet_contacts(robot)
    for _ in range(10):
        q, v = random_state(robot, rng)
        state.update(q, v)
        set_references(hid, robot, q, rng)
        sol = hid.solve(state, contacts)
        assert sol.success, sol.status
        assert hard_violation(hid, state, contacts, sol) <= 1e-6
        assert sol.stance_residual <= 1e-6
        layout = hid.layout_for(contacts)
        x = np.concatenate([sol.qdd, sol.wrenches])
        np.testing.assert_allclose(hid.stance_acceleration.compute_error(state, layout, x), 0.0, atol=1e-6)
        # Torques reproduce the dynamics: M q̈ + n = Sᵀτ + J_cᵀλ (all rows).
        generalized = np.zeros(robot.nv)
        generalized[6:] = sol.tau
        residual = state.M @ sol.qdd + state.nle - generalized - layout.Jc.T @ sol.wrenches
        assert np.abs(residual).max() <= 1e-6 * max(1.0, robot.mass)


def independent_cascade(hid, state, contacts, swing=()):
    """The lexicographic problem solved by null-space projection (numpy/scipy, no QP).

    Valid when no inequality is active at the optimum (checked by the caller):
    level 1 J_c q̈ = b_c is feasible, so its optimal set is the affine set
    {x : A0 x = b0, J_c q̈ = b_c}; level 2 is least squares on that set.
    """
    layout = hid.layout_for(contacts, swing)
    nv, nx = layout.nv, layout.nx
    A0, b0 = hid.floating_base.compute_qp_equalities(state, layout)
    J1 = hid.stance_acceleration.compute_jacobian(state, layout)
    b1 = hid.stance_acceleration.compute_target(state, layout)
    E = np.vstack([A0, J1])
    d = np.concatenate([b0, b1])
    x_particular = np.linalg.lstsq(E, d, rcond=None)[0]
    N = scipy.linalg.null_space(E)
    rows, targets = [], []
    for task in hid.rank2:
        if task.dimension(layout) == 0:
            continue
        w = np.sqrt(task.weights(layout))[:, None]
        rows.append(w * task.compute_jacobian(state, layout))
        targets.append(w[:, 0] * task.compute_target(state, layout))
    reg = np.full(nx, hid.settings.regularization)
    reg[nv:] /= hid.mass**2
    rows.append(np.diag(np.sqrt(reg)))
    targets.append(np.zeros(nx))
    W = np.vstack(rows)
    t = np.concatenate(targets)
    z = np.linalg.lstsq(W @ N, t - W @ x_particular, rcond=None)[0]
    return x_particular + N @ z


@pytest.mark.parametrize("name", ROBOTS)
def test_rank2_matches_independent_lexicographic_solution(name):
    """Tolerance: 1e-5 relative on x (proxsuite eps_abs = 1e-9, condition of the KKT system)."""
    robot, rng, hid, state, _, _ = make_hid(name, 3)
    contacts = feet_contacts(robot)
    checked = 0
    for _ in range(8):
        q, v = random_state(robot, rng, joint_noise=0.03, velocity_noise=0.05)
        state.update(q, v)
        set_references(hid, robot, q, rng, momentum_scale=0.05)
        hid.force.set_reference(np.zeros(hid.layout_for(contacts).n_force))
        sol = hid.solve(state, contacts)
        assert sol.success
        layout = hid.layout_for(contacts)
        x = np.concatenate([sol.qdd, sol.wrenches])
        _, lo, hi = hid.torque_limits.compute_qp_inequalities(state, layout)
        slack = [hid.friction_cone, hid.center_of_pressure, hid.torque_limits]
        inactive = True
        for c in slack:
            if c.num_inequalities(layout):
                C, lo, hi = c.compute_qp_inequalities(state, layout)
                Cx = C @ x
                inactive &= bool(np.min(np.minimum(Cx - lo, hi - Cx)) > 1e-6)
        assert inactive, "test premise: references chosen so that no inequality is active"
        reference = independent_cascade(hid, state, contacts)
        scale = max(1.0, np.abs(reference).max())
        np.testing.assert_allclose(x, reference, atol=1e-5 * scale)
        checked += 1
    assert checked == 8


def test_swing_configuration_matches_independent_solution():
    robot, rng, hid, state, _, _ = make_hid("solo12", 4)
    q, v = random_state(robot, rng, 0.02, 0.05)
    state.update(q, v)
    contacts = feet_contacts(robot, ["FL_FOOT", "FR_FOOT", "HL_FOOT"])
    set_references(hid, robot, q, rng, momentum_scale=0.0)
    ref = hid.swing.references["HR_FOOT"]
    ref.position[:] = state.placement("HR_FOOT").translation + np.array([0.0, 0.0, 0.01])
    sol = hid.solve(state, contacts, ("HR_FOOT",))
    assert sol.success and sol.wrenches.shape == (9,)
    x = np.concatenate([sol.qdd, sol.wrenches])
    reference = independent_cascade(hid, state, contacts, ("HR_FOOT",))
    # With three feet the CoM may sit near an edge: compare only if no inequality is active.
    layout = hid.layout_for(contacts, ("HR_FOOT",))
    C, lo, hi = hid.friction_cone.compute_qp_inequalities(state, layout)
    if np.min(np.minimum(C @ x - lo, hi - C @ x)) > 1e-6:
        np.testing.assert_allclose(x, reference, atol=1e-5 * max(1.0, np.abs(reference).max()))
    assert hard_violation(hid, state, contacts, sol) <= 1e-6


@pytest.mark.parametrize("name", ROBOTS)
def test_no_contact_torques_reproduce_qdd_through_forward_dynamics(name):
    robot, _, hid, state, q, v = make_hid(name, 5, noise=(0.05, 0.2))
    sol = hid.solve(state, ())
    assert sol.success and sol.wrenches.shape == (0,)
    tau = np.zeros(robot.nv)
    tau[6:] = sol.tau
    qdd = pin.aba(robot.model, robot.model.createData(), q, v, tau)
    np.testing.assert_allclose(qdd, sol.qdd, atol=1e-6 * max(1.0, np.abs(qdd).max()))
    # in flight the linear momentum rate can only be m g, whatever the reference says
    rate = state.A @ sol.qdd + state.dA_v
    np.testing.assert_allclose(rate[:3], robot.mass * np.array([0.0, 0.0, -9.81]), atol=1e-6 * robot.mass)


@pytest.mark.parametrize("name", ROBOTS)
def test_infeasible_momentum_rate_keeps_rank1_and_reports_saturation(name):
    robot, _, hid, state, _, _ = make_hid(name)
    q = robot.standing_configuration()
    state.update(q, np.zeros(robot.nv))
    contacts = feet_contacts(robot)
    # 3 g sideways: no friction cone with mu = 0.7 can produce it
    hold_references(hid, q, np.array([3.0 * 9.81 * robot.mass, 0.0, 0.0, 0.0, 0.0, 0.0]))
    sol = hid.solve(state, contacts)
    assert sol.success, sol.status
    assert sol.saturated
    assert sol.momentum_residual > hid.settings.infeasible_momentum_residual
    assert hard_violation(hid, state, contacts, sol) <= 1e-6
    assert sol.stance_residual <= 1e-6


def test_torque_limited_stance_uses_both_levels_and_keeps_limits():
    # 2 % of the actuator limits and slippery ground: the legs cannot keep the feet still
    robot, _, hid, state, _, _ = make_hid("solo12", settings=HidSettings(torque_limit_scale=0.02))
    q = robot.standing_configuration()
    state.update(q, np.zeros(robot.nv))
    contacts = feet_contacts(robot, friction=0.01)
    hold_references(hid, q)
    sol = hid.solve(state, contacts)
    assert sol.levels == 2
    assert sol.torque_saturated and sol.saturated
    assert np.all(np.abs(sol.tau) <= 0.02 * robot.tau_max + 1e-6)
    assert hard_violation(hid, state, contacts, sol) <= 1e-6
    assert sol.stance_residual > 1e-3  # rank 1 cannot be met; reported, not hidden


def test_friction_cone_rows_are_an_inscribed_pyramid():
    from kd_feedback.hid import FrictionCone, VariableLayout

    robot = load_robot("solo12")
    cone = FrictionCone(facets=8)
    contact = Contact("FL_FOOT", "point", np.eye(3), 0.5)
    cone.set_contacts((contact,))
    layout = VariableLayout(robot.nv, ("FL_FOOT",), ("point",), ())
    state = DynamicsState(robot)
    C, lo, hi = cone.compute_qp_inequalities(state, layout)
    rng = np.random.default_rng(6)
    for _ in range(200):
        f = rng.normal(size=3)
        x = np.zeros(layout.nx)
        x[robot.nv :] = f
        inside = bool(np.all(C @ x <= hi + 1e-12) and np.all(C @ x >= lo - 1e-12))
        if inside:  # inscribed: feasible for the pyramid implies inside the true cone
            assert np.hypot(f[0], f[1]) <= 0.5 * f[2] + 1e-9
        if np.hypot(f[0], f[1]) <= 0.5 * np.cos(np.pi / 8) * f[2]:  # the inscribed circle is inside
            assert inside


def test_center_of_pressure_rows_bound_the_cop():
    from kd_feedback.hid import CenterOfPressure, VariableLayout

    robot = load_robot("talos")
    cop = CenterOfPressure()
    contact = Contact("left_sole", "flat", np.eye(3), 0.7, (0.1, 0.065))
    cop.set_contacts((contact,))
    layout = VariableLayout(robot.nv, ("left_sole",), ("flat",), ())
    C, lo, hi = cop.compute_qp_inequalities(DynamicsState(robot), layout)
    for px, py, ok in [(0.09, 0.06, True), (0.11, 0.0, False), (0.0, -0.07, False), (-0.099, -0.064, True)]:
        fz = 300.0
        wrench = np.array([0.0, 0.0, fz, py * fz, -px * fz, 0.0])  # τ = p × f
        x = np.zeros(layout.nx)
        x[robot.nv :] = wrench
        assert bool(np.all(C @ x <= hi + 1e-9)) == ok, (px, py)


def test_bad_inputs_raise_helpful_errors():
    with pytest.raises(KdError, match="kind"):
        Contact("FL_FOOT", "line")
    with pytest.raises(KdError, match="friction"):
        Contact("FL_FOOT", "point", friction=0.0)
    with pytest.raises(KdError, match="regularization"):
        HidSettings(regularization=0.0)
    with pytest.raises(KdError, match="friction_facets"):
        HidSettings(friction_facets=2)
    robot, _, hid, state, _, _ = make_hid("solo12")
    state.update(robot.standing_configuration(), np.zeros(robot.nv))
    with pytest.raises(KdError, match="not an effector"):
        hid.solve(state, (Contact("left_sole", "flat"),))
    with pytest.raises(KdError, match="twice"):
        hid.solve(state, feet_contacts(robot), ("FL_FOOT",))


@pytest.mark.parametrize("name", ROBOTS)
def test_fast_objective_matches_generic_objective(name):
    """Every task's in-place add_qp_objective equals its compute_qp_objective (tol 1e-9)."""
    robot, rng, hid, state, q, v = make_hid(name, 7, noise=(0.05, 0.2))
    feet = feet_contacts(robot)
    contacts, swing = feet[:-1], (feet[-1].effector,)
    layout = hid.layout_for(contacts, swing)
    layout.update(state)
    hid.force.set_reference(rng.normal(0.0, 10.0, layout.n_force))
    for task in hid.rank2:
        H = np.zeros((layout.nx, layout.nx))
        g = np.zeros(layout.nx)
        task.add_qp_objective(state, layout, H, g)
        H_ref, g_ref = task.compute_qp_objective(state, layout)
        np.testing.assert_allclose(H, H_ref, atol=1e-9, err_msg=task.name)
        np.testing.assert_allclose(g, g_ref, atol=1e-9, err_msg=task.name)


def _shortcut_cases(robot):
    """(contacts, swing) configurations: all feet; one foot lifted (on Solo12 the CoM then sits on
    the diagonal of the three others: one of them is unloaded, its whole cone active); all feet with
    a normal-force bound that binds (touch-down blend)."""
    feet = feet_contacts(robot)
    light = tuple(
        Contact(c.effector, c.kind, c.rotation, c.friction, c.half_size, max_normal_force=0.1 * robot.mass)
        for c in feet
    )
    return [(feet, ()), (feet[:-1], (feet[-1].effector,)), (light, ())]


@pytest.mark.parametrize("name", ROBOTS)
def test_active_set_shortcut_equals_proxsuite_solution(name):
    """Over a smooth sequence of ticks the shortcut (KKT of the last active set) returns the optimum
    of the fast-path QP: feasible, and its objective ½xᵀHx + gᵀx is never above the proxsuite one
    (tol 1e-9 relative). x itself is not compared: the objective is so flat along some wrench
    directions (weights 1e-6/m²) that proxsuite at eps_abs 1e-9 lands up to ~1 N away."""
    robot, rng, fast, state, _, _ = make_hid(name, 8)
    reference = HierarchicalInverseDynamics(robot, HidSettings(active_set_shortcut=False))
    q0 = robot.standing_configuration()
    n = robot.num_joints
    used_with_active_rows = 0
    for contacts, swing in _shortcut_cases(robot):
        phase = rng.uniform(0.0, 2.0 * np.pi, n)
        for k in range(12):
            q = q0.copy()
            q[7:] += 0.01 * np.sin(phase + 0.2 * k)
            v = np.zeros(robot.nv)
            v[6:] = 0.05 * np.cos(phase + 0.2 * k)
            state.update(q, v)
            for hid in (fast, reference):
                hold_references(hid, q0)
                hid.force.set_reference(np.zeros(hid.layout_for(contacts, swing).n_force))
            a = fast.solve(state, contacts, swing)
            b = reference.solve(state, contacts, swing)
            assert a.success and b.success, (a.status, b.status)
            assert not b.shortcut
            xa = np.concatenate([a.qdd, a.wrenches])
            xb = np.concatenate([b.qdd, b.wrenches])
            problem = fast._problem(contacts, swing)
            H, g = problem.H, problem.g
            fa, fb = 0.5 * xa @ H @ xa + g @ xa, 0.5 * xb @ H @ xb + g @ xb
            assert fa <= fb + 1e-9 * max(1.0, abs(fb)), (fa, fb)
            assert hard_violation(fast, state, contacts, a) <= 1e-6
            assert a.stance_residual <= 1e-6
            if a.shortcut and problem.active.size:
                used_with_active_rows += 1
    assert used_with_active_rows >= 10, "test premise: the shortcut ran with active inequality rows"


def test_momentum_weights_per_robot_table():
    """None momentum weights take the robot's row of ROBOT_MOMENTUM_WEIGHTS (unknown robot: the
    default row), explicit ones are kept, the task gets them, and negative ones are refused."""
    from kd_feedback.hid.cascade import ROBOT_MOMENTUM_WEIGHTS

    for name in ("solo12", "talos"):
        robot = load_robot(name)
        expected = ROBOT_MOMENTUM_WEIGHTS.get(name, ROBOT_MOMENTUM_WEIGHTS["default"])
        hid = HierarchicalInverseDynamics(robot)
        assert (hid.settings.weight_momentum_linear, hid.settings.weight_momentum_angular) == expected
        np.testing.assert_array_equal(hid.momentum.row_weights, [expected[0]] * 3 + [expected[1]] * 3)
        explicit = HierarchicalInverseDynamics(robot, HidSettings(weight_momentum_angular=0.25))
        np.testing.assert_array_equal(explicit.momentum.row_weights, [expected[0]] * 3 + [0.25] * 3)
    assert (
        HidSettings().for_robot("no_such_robot").weight_momentum_linear
        == ROBOT_MOMENTUM_WEIGHTS["default"][0]
    )
    assert ROBOT_MOMENTUM_WEIGHTS["solo12"] != ROBOT_MOMENTUM_WEIGHTS["default"]
    with pytest.raises(KdError, match="weight_momentum_linear"):
        HidSettings(weight_momentum_linear=-1.0)
