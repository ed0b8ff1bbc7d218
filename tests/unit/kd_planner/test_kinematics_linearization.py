"""The batched fast path of (17)/(18) against the readable per-block definition, and its QP solvers.

``linearize`` must give the residuals and Gauss-Newton normal equations of
``KinematicProblem.blocks`` (including consensus targets and knot 0 fixed);
the per-knot and banded active-set QP solvers must reach the KKT point that an
independent solver (proxsuite, Clarabel) finds.
"""

from __future__ import annotations

import clarabel
import numpy as np
import pytest
import scipy.sparse as sp

from kd_core import ContactPhase, ContactPlan, load_robot
from kd_planner.kinematics import KinematicsSettings, build_kinematic_problem, centroidal_from_configurations
from kd_planner.kinematics.horizon import (
    SPEED_ROW,
    BandedNormalEquations,
    apply_step,
    normal_equations,
    solve_banded_box_qp,
    solve_banded_qp,
    solve_horizon,
)
from kd_planner.kinematics.iterative_ik import KnotQpSolver
from kd_planner.kinematics.linearization import linearize, linearize_knot, trajectory_cost
from kd_planner.kinematics.problem import evaluate_trajectory
from kd_planner.kinematics.swing import SWING
from kd_planner.kinematics.tasks import integrate


def _problem(robot_name: str, n: int = 9, consensus: bool = False):
    robot = load_robot(robot_name)
    rng = np.random.default_rng(11)
    times = np.linspace(0.0, 0.4, n)
    q = np.array([robot.standing_configuration()] * n)
    for k in range(1, n):
        q[k] = integrate(robot, q[k - 1], 0.02 * rng.normal(size=robot.nv))
        q[k, 7:] = np.clip(q[k, 7:], robot.q_lower, robot.q_upper)
    e_count = len(robot.effector_names)
    active = np.ones((n, e_count), dtype=bool)
    active[3:6, 0] = False  # a swing
    if robot_name == "talos":
        active[:, 2:] = False  # hands never in contact: FREE rows
    centroidal = centroidal_from_configurations(robot, times, q, active)
    centroidal.com[:] += 0.01
    centroidal.lmom[:] += 0.5
    feet = [e for i, e in enumerate(robot.effector_names) if active[0, i]]
    plan = ContactPlan(tuple(ContactPhase(e, 0.0, 0.4) for e in feet), robot_name)
    settings = KinematicsSettings(weight_acceleration=1e-2, weight_velocity=1e-1)
    problem = build_kinematic_problem(
        robot, centroidal, plan, q[0], settings, v0=0.1 * rng.normal(size=robot.nv)
    )
    q_lin = q.copy()
    q_lin[1:] = [integrate(robot, x, 0.03 * rng.normal(size=robot.nv)) for x in q[1:]]
    q_lin[1:, 7:] = np.clip(q_lin[1:, 7:], robot.q_lower, robot.q_upper)
    if consensus:
        problem.consensus_positions = problem.references.positions + 0.02 * rng.normal(
            size=problem.references.positions.shape
        )
        problem.consensus_mask = problem.references.modes == SWING
    return robot, problem, q_lin


def _reference_normal_equations(problem, q):
    """J^T J + lambda I and J^T rho assembled from ``blocks`` (dictionary Jacobians)."""
    n, nv = problem.num_knots, problem.nv
    H = np.zeros(((n - 1) * nv, (n - 1) * nv))
    g = np.zeros((n - 1) * nv)
    cost = 0.0
    for t in range(1, n):
        kin = problem.evaluator.evaluate(q[t], problem.velocity(q[t - 1], q[t], t))
        for b in problem.blocks(t, q, kin):
            cost += float(b.residual @ b.residual)
            for a, Ja in b.jacobians.items():
                g[(a - 1) * nv : a * nv] += Ja.T @ b.residual
                for c, Jc in b.jacobians.items():
                    H[(a - 1) * nv : a * nv, (c - 1) * nv : c * nv] += Ja.T @ Jc
    H += problem.settings.damping * np.eye(H.shape[0])
    return H, g, cost


@pytest.mark.parametrize("robot_name", ["solo12", "talos"])
@pytest.mark.parametrize("consensus", [False, True])
@pytest.mark.parametrize("structured", [False, True])
def test_batched_normal_equations_equal_those_of_the_residual_blocks(
    robot_name: str, consensus: bool, structured: bool
) -> None:
    robot, problem, q = _problem(robot_name, consensus=consensus)
    H_ref, g_ref, cost_ref = _reference_normal_equations(problem, q)
    lin = linearize(problem, q, np.arange(1, problem.num_knots), structured=structured)
    # Free-flyer + revolute joints: the factored form applies (else the dense one is returned).
    assert (lin.structured is not None) == structured and (lin.J0 is None) == structured
    ne = normal_equations(lin, robot.nv, problem.settings.damping)
    assert ne.cost == pytest.approx(cost_ref, rel=1e-12)
    H = ne.to_sparse().toarray()
    np.testing.assert_allclose(H, H_ref, rtol=0.0, atol=1e-9 * np.max(np.abs(H_ref)))
    np.testing.assert_allclose(ne.g.ravel(), g_ref, rtol=0.0, atol=1e-9 * np.max(np.abs(g_ref)))
    x = np.random.default_rng(3).normal(size=ne.g.shape)
    np.testing.assert_allclose(ne.matvec(x).ravel(), H_ref @ x.ravel(), atol=1e-8 * np.max(np.abs(H_ref)))
    # Per-knot costs (the line search) and the residual-only evaluation.
    _, cost_eval = evaluate_trajectory(problem, q, derivatives=False)
    assert trajectory_cost(problem, q) == pytest.approx(cost_eval, rel=1e-12)
    lin_r = linearize(problem, q, np.arange(1, problem.num_knots), derivatives=False)
    np.testing.assert_allclose(lin_r.residual, lin.residual, atol=1e-12)


@pytest.mark.parametrize("robot_name", ["solo12", "talos"])
def test_single_knot_linearization_equals_the_batched_one(robot_name: str) -> None:
    _, problem, q = _problem(robot_name, consensus=True)
    for t in (1, 2, 4, problem.num_knots - 1):
        r, J, cost = linearize_knot(problem, q, t)
        lin = linearize(problem, q, [t], neighbours=False)
        assert lin.J0 is not None and lin.J1 is None
        np.testing.assert_allclose(r, lin.residual[0], atol=1e-12)
        np.testing.assert_allclose(J, lin.J0[0], atol=1e-9)
        assert cost == pytest.approx(float(lin.cost[0]), rel=1e-12)


def test_layout_follows_a_new_consensus_target() -> None:
    _, problem, q = _problem("solo12", consensus=True)
    before = trajectory_cost(problem, q)
    problem.consensus_positions = problem.consensus_positions + 0.05  # a new array (as the ADMM does)
    after = trajectory_cost(problem, q)
    _, reference = evaluate_trajectory(problem, q, derivatives=False)
    assert after == pytest.approx(reference, rel=1e-12)
    assert after != pytest.approx(before, rel=1e-6)


def _random_qp(n: int, seed: int):
    rng = np.random.default_rng(seed)
    M = rng.normal(size=(2 * n, n))
    H = M.T @ M + 1e-3 * np.eye(n)
    g = 5.0 * rng.normal(size=n)
    x_free = np.linalg.solve(H, -g)
    lower = -0.5 * np.abs(x_free[6:])
    upper = 0.5 * np.abs(x_free[6:]) + 1e-3
    lower[:2] = 0.0  # joints resting on a limit (a zero-width side)
    return H, g, lower, upper


def _kkt_residual(H, g, x, lo, hi):
    """Projected-gradient residual of min 1/2 x'Hx + g'x on the box (0 at the solution)."""
    grad = H @ x + g
    return np.max(np.abs(x - np.clip(x - grad, lo, hi)))


def test_knot_qp_active_set_finds_the_kkt_point_with_a_warm_start() -> None:
    solver = KnotQpSolver(20)
    for seed in range(6):
        H, g, lower, upper = _random_qp(20, seed)
        x, ok = solver.solve(H, g, lower, upper)
        assert ok
        lo = np.concatenate([np.full(6, -np.inf), lower])
        hi = np.concatenate([np.full(6, np.inf), upper])
        assert np.all(x >= lo - 1e-12) and np.all(x <= hi + 1e-12)
        assert _kkt_residual(H, g, x, lo, hi) <= 1e-8
        # the fallback (proxsuite) agrees
        xp, okp = solver._proxsuite(H, g, lower, upper)
        assert okp
        np.testing.assert_allclose(x, xp, atol=1e-6)


def _random_banded(t_count: int, nv: int, seed: int) -> BandedNormalEquations:
    rng = np.random.default_rng(seed)
    # J with residual rows touching 3 consecutive knots.
    J = np.zeros((t_count * 2 * nv, t_count * nv))
    for k in range(t_count):
        for s in range(3):
            c = k - s
            if c >= 0:
                J[k * 2 * nv : (k + 1) * 2 * nv, c * nv : (c + 1) * nv] = rng.normal(size=(2 * nv, nv)) / (
                    1 + s
                )
    H = J.T @ J + 1e-3 * np.eye(J.shape[1])
    g = 3.0 * rng.normal(size=t_count * nv)
    blk = lambda i, j: H[i * nv : (i + 1) * nv, j * nv : (j + 1) * nv]  # noqa: E731
    diag = np.array([blk(i, i) for i in range(t_count)])
    sub1 = np.array([blk(i, i - 1) if i >= 1 else np.zeros((nv, nv)) for i in range(t_count)])
    sub2 = np.array([blk(i, i - 2) if i >= 2 else np.zeros((nv, nv)) for i in range(t_count)])
    return BandedNormalEquations(diag, sub1, sub2, g.reshape(t_count, nv), 0.0)


def test_banded_box_qp_matches_the_interior_point_and_reuses_its_factor() -> None:
    t_count, nv = 7, 9
    ne = _random_banded(t_count, nv, 5)
    H = ne.to_sparse()
    g = ne.g.ravel()
    x_free = sp.linalg.spsolve(H.tocsc(), -g).reshape(t_count, nv)
    lo = np.full((t_count, nv), -np.inf)
    hi = np.full((t_count, nv), np.inf)
    lo[:, 6:] = -0.5 * np.abs(x_free[:, 6:])
    hi[:, 6:] = 0.5 * np.abs(x_free[:, 6:]) + 1e-3
    cold = solve_banded_box_qp(ne, lo, hi)
    assert cold is not None and cold.fixed.any()
    # Reference: Clarabel on the same QP.
    rows = np.nonzero(np.isfinite(lo.ravel()))[0]
    C = sp.identity(t_count * nv, format="csr")[rows]
    A = sp.vstack([C, -C]).tocsc()
    st = clarabel.DefaultSettings()
    st.verbose = False
    b = np.concatenate([hi.ravel()[rows], -lo.ravel()[rows]])
    ref = clarabel.DefaultSolver(
        sp.triu(H, format="csc"), g, A, b, [clarabel.NonnegativeConeT(A.shape[0])], st
    )
    x_ref = np.array(ref.solve().x)
    np.testing.assert_allclose(cold.x.ravel(), x_ref, atol=1e-5 * max(1.0, np.max(np.abs(x_ref))))
    # A wrong warm start (every bound active) settles on the same point.
    warm = solve_banded_box_qp(ne, lo, hi, np.isfinite(lo), np.zeros_like(cold.at_upper))
    assert warm is not None
    np.testing.assert_allclose(warm.x, cold.x, atol=1e-9)
    # The stored factor solves the reduced system (free rows of H, fixed variables at zero).
    rhs = np.random.default_rng(2).normal(size=(t_count, nv))
    y = cold.solve_reduced(rhs)
    assert y is not None
    free = ~cold.fixed.ravel()
    Hd = H.toarray()
    np.testing.assert_allclose((Hd[np.ix_(free, free)] @ y.ravel()[free]), rhs.ravel()[free], atol=1e-8)
    assert np.all(y[cold.fixed] == 0.0)


@pytest.mark.parametrize("robot_name", ["solo12", "talos"])
def test_horizon_decreases_the_true_cost_within_joint_limits(robot_name: str) -> None:
    robot, problem, q = _problem(robot_name, n=12)
    cost_start = trajectory_cost(problem, q)
    q_new, report = solve_horizon(problem, q)
    assert report.iterations >= 1 and report.qp_failures == 0
    assert report.cost_initial == pytest.approx(cost_start, rel=1e-12)
    assert report.cost_final == pytest.approx(trajectory_cost(problem, q_new), rel=1e-12)
    assert report.cost_final < 0.5 * cost_start
    assert np.all(q_new[:, 7:] >= robot.q_lower) and np.all(q_new[:, 7:] <= robot.q_upper)
    np.testing.assert_array_equal(q_new[0], q[0])
    # a zero step leaves the trajectory unchanged (knot 0 included)
    np.testing.assert_allclose(
        apply_step(problem, q_new, np.zeros((problem.num_knots - 1) * robot.nv), 1.0), q_new
    )


def test_banded_qp_with_active_joint_speed_rows_matches_the_interior_point() -> None:
    t_count, nv = 8, 9
    nj = nv - 6
    ne = _random_banded(t_count, nv, 9)
    H = ne.to_sparse()
    g = ne.g.ravel()
    lo = np.full((t_count, nv), -np.inf)
    hi = np.full((t_count, nv), np.inf)
    lo[:, 6:] = -1.0
    hi[:, 6:] = 1.0
    free = solve_banded_qp(ne, lo, hi)
    assert free is not None
    speed = free.x[:, 6:].copy()
    speed[1:] -= free.x[:-1, 6:]
    limit = 0.5 * np.max(np.abs(speed))  # cuts the speed of the unconstrained-in-speed solution
    vlo, vhi = np.full((t_count, nj), -limit), np.full((t_count, nj), limit)
    vlo[:, 0] = 0.0  # a zero-width side, as for a joint resting on its speed bound
    sol = solve_banded_qp(ne, lo, hi, vlo, vhi)
    assert sol is not None and len(sol.rows) >= 1
    # Reference: Clarabel with the bounds and the difference rows.
    joint = sp.hstack([sp.csc_matrix((nj, 6)), sp.identity(nj)]).tocsc()
    B = sp.kron(sp.identity(t_count), joint)
    D = sp.kron(sp.identity(t_count) - sp.eye(t_count, k=-1), joint)
    C = sp.vstack([B, D]).tocsc()
    lower = np.concatenate([lo[:, 6:].ravel(), vlo.ravel()])
    upper = np.concatenate([hi[:, 6:].ravel(), vhi.ravel()])
    A = sp.vstack([C, -C]).tocsc()
    st = clarabel.DefaultSettings()
    st.verbose = False
    ref = clarabel.DefaultSolver(
        sp.triu(H, format="csc"),
        g,
        A,
        np.concatenate([upper, -lower]),
        [clarabel.NonnegativeConeT(A.shape[0])],
        st,
    )
    x_ref = np.array(ref.solve().x)
    r = C @ sol.x.ravel()
    assert np.all(r <= upper + 1e-9) and np.all(r >= lower - 1e-9)
    np.testing.assert_allclose(sol.x.ravel(), x_ref, atol=1e-5 * max(1.0, np.max(np.abs(x_ref))))
    # The reduced solve keeps the active rows and the fixed variables unchanged.
    y = sol.solve_reduced(np.random.default_rng(4).normal(size=(t_count, nv)))
    assert y is not None
    dy = y[:, 6:].copy()
    dy[1:] -= y[:-1, 6:]
    for t, j, _, kind in sol.rows:
        assert abs(dy[t, j] if kind == SPEED_ROW else y[t, j]) <= 1e-9
    assert np.all(y[sol.fixed] == 0.0)
