"""Problem (18): assembled gradient vs finite differences of the true cost; the banded QP solvers."""

from __future__ import annotations

import clarabel
import numpy as np
import scipy.sparse as sp

from kd_core import ContactPhase, ContactPlan, load_robot
from kd_planner.kinematics import KinematicsSettings, build_kinematic_problem, centroidal_from_configurations
from kd_planner.kinematics.horizon import apply_step, build_horizon_qp, solve_banded_spd, solve_sparse_qp
from kd_planner.kinematics.problem import evaluate_trajectory
from kd_planner.kinematics.tasks import integrate


def _problem(n: int = 6):
    robot = load_robot("solo12")
    rng = np.random.default_rng(7)
    times = np.linspace(0.0, 0.2, n)
    q = np.array([robot.standing_configuration()] * n)
    for k in range(1, n):
        q[k] = integrate(robot, q[k - 1], 0.02 * rng.normal(size=robot.nv))
    active = np.ones((n, 4), dtype=bool)
    active[2:4, 1] = False
    centroidal = centroidal_from_configurations(robot, times, q, active)
    centroidal.com[:] += 0.005
    plan = ContactPlan(tuple(ContactPhase(e, 0.0, 0.2) for e in robot.effector_names), "solo12")
    settings = KinematicsSettings(weight_acceleration=1e-2)
    problem = build_kinematic_problem(robot, centroidal, plan, q[0], settings)
    q_lin = q.copy()
    q_lin[1:] = [integrate(robot, x, 0.03 * rng.normal(size=robot.nv)) for x in q[1:]]
    return robot, problem, q_lin


def test_assembled_gradient_matches_finite_differences_of_the_cost() -> None:
    robot, problem, q = _problem()
    H, g, C, lower, upper, cost = build_horizon_qp(problem, q)
    _, cost_eval = evaluate_trajectory(problem, q, derivatives=False)
    assert abs(cost - cost_eval) <= 1e-9 * cost
    nx = g.shape[0]
    step = 1e-6
    rng = np.random.default_rng(8)
    for i in rng.choice(nx, size=25, replace=False):
        e = np.zeros(nx)
        e[i] = 1.0
        _, fp = evaluate_trajectory(problem, apply_step(problem, q, e, step), derivatives=False)
        _, fm = evaluate_trajectory(problem, apply_step(problem, q, e, -step), derivatives=False)
        numeric = (fp - fm) / (2 * step)
        assert abs(2.0 * g[i] - numeric) <= 1e-4 * max(1.0, abs(numeric)), i
    # H is the Gauss-Newton Hessian: symmetric positive definite and banded (3 knots).
    assert abs(H - H.T).max() <= 1e-9 * abs(H).max()
    coo = sp.triu(H, format="coo")
    assert np.max(coo.col - coo.row) < 3 * robot.nv


def _random_banded_qp(n: int, bandwidth: int, seed: int):
    rng = np.random.default_rng(seed)
    J = sp.random(3 * n, n, density=0.0, random_state=seed).tolil()
    for r in range(3 * n):
        c0 = rng.integers(0, n - bandwidth)
        J[r, c0 : c0 + bandwidth] = rng.normal(size=bandwidth)
    H = (J.T @ J + 1e-3 * sp.identity(n)).tocsc()
    g = rng.normal(size=n) * 10.0
    return H, g


def test_banded_solve_matches_dense_solve() -> None:
    H, g = _random_banded_qp(60, 5, 1)
    np.testing.assert_allclose(solve_banded_spd(H, g), np.linalg.solve(H.toarray(), g), rtol=1e-8, atol=1e-10)


def test_qp_solution_matches_the_interior_point_with_active_bounds_and_coupled_rows() -> None:
    n = 40
    H, g = _random_banded_qp(n, 4, 2)
    x_free = np.linalg.solve(H.toarray(), -g)
    # bounds that cut the unconstrained minimizer on about half the variables
    bounds = sp.identity(n, format="csc")
    lo, hi = -0.5 * np.abs(x_free), 0.5 * np.abs(x_free) + 1e-3
    for coupled in (False, True):
        C = bounds
        lower, upper = lo, hi
        if coupled:  # difference rows like the joint-speed limits
            D = (sp.identity(n) - sp.eye(n, k=-1)).tocsc()
            C = sp.vstack([bounds, D]).tocsc()
            lower = np.concatenate([lo, np.full(n, -0.05)])
            upper = np.concatenate([hi, np.full(n, 0.05)])
        x, ok = solve_sparse_qp(H, g, C, lower, upper)
        assert ok
        r = C @ x
        assert np.all(r <= upper + 1e-7) and np.all(r >= lower - 1e-7)
        P = sp.triu(H, format="csc")
        A = sp.vstack([C, -C]).tocsc()
        st = clarabel.DefaultSettings()
        st.verbose = False
        ref = clarabel.DefaultSolver(
            P, g, A, np.concatenate([upper, -lower]), [clarabel.NonnegativeConeT(A.shape[0])], st
        ).solve()
        x_ref = np.array(ref.x)
        f = 0.5 * x @ (H @ x) + g @ x
        f_ref = 0.5 * x_ref @ (H @ x_ref) + g @ x_ref
        assert f <= f_ref + 1e-6 * max(1.0, abs(f_ref))
        np.testing.assert_allclose(x, x_ref, atol=1e-4 * max(1.0, np.max(np.abs(x_ref))))
