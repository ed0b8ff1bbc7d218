r"""Time-horizon optimization of the whole trajectory, problem (18), as sequential convex QPs.

Starting from a trajectory q^{k-1} (problem (17)'s), each iteration linearizes
every residual block of ``KinematicProblem`` around q^{k-1} in the steps
dq = (dq_1, ..., dq_{N-1}) and solves one sparse QP

    min_dq  sum_t sum_b ||rho_b,t + sum_{s in {t-2, t-1, t}} J_b,t,s dq_s||^2 + lambda ||dq||^2   (18a)
    s.t.    q_min - q_t,j <= dq_t,j <= q_max - q_t,j                                      (18f)
            -v_max Delta_t <= q_t,j - q_{t-1},j + dq_t,j - dq_{t-1},j <= v_max Delta_t

then sets q^k_t = q^{k-1}_t (+) alpha dq_t with a backtracking alpha in {1, 1/2, 1/4}
on the true (nonlinear) cost; lambda is raised when no alpha decreases the cost.
Each residual touches at most three consecutive knots (accelerations), so the
Hessian J^T J is block-banded with bandwidth 2 knots: it is assembled sparse
(scipy CSC) and solved by a banded Cholesky factorization inside a primal
active-set loop on the bound rows (exact when it settles; cost linear in N),
falling back to a sparse interior-point method (Clarabel) when general rows
(joint-speed limits) are active, see ``solve_sparse_qp``. Iterations stop when
the relative cost decrease falls below ``horizon_tolerance`` (the sequential
convex method of Sec. 4.2.2).
"""

from __future__ import annotations

from dataclasses import dataclass

import clarabel
import numpy as np
import scipy.sparse as sp
from scipy.linalg import LinAlgError, solveh_banded

from kd_planner.kinematics.iterative_ik import project_to_limits
from kd_planner.kinematics.problem import KinematicProblem, evaluate_trajectory
from kd_planner.kinematics.tasks import integrate


@dataclass(frozen=True)
class HorizonReport:
    """Sequential convex iterations of problem (18)."""

    iterations: int
    cost_initial: float
    cost_final: float
    qp_failures: int


def build_horizon_qp(
    problem: KinematicProblem, q: np.ndarray
) -> tuple[sp.csc_matrix, np.ndarray, sp.csc_matrix, np.ndarray, np.ndarray, float]:
    """Linearize (18) at q: returns (H, g, C, l, u, cost) for min 1/2 x^T H x + g^T x, l <= C x <= u.

    The variable x stacks dq_1 ... dq_{N-1} (each nv).
    """
    s = problem.settings
    n = problem.num_knots
    nv = problem.nv
    nx = (n - 1) * nv
    rows: list[np.ndarray] = []
    cols: list[np.ndarray] = []
    vals: list[np.ndarray] = []
    residuals: list[np.ndarray] = []
    offset = 0
    cost = 0.0
    for t in range(1, n):
        v_t = problem.velocity(q[t - 1], q[t], t)
        kin = problem.evaluator.evaluate(q[t], v_t)
        for b in problem.blocks(t, q, kin):
            m = b.residual.shape[0]
            residuals.append(b.residual)
            cost += float(b.residual @ b.residual)
            for knot, J in b.jacobians.items():
                r_idx, c_idx = np.nonzero(J)
                rows.append(r_idx + offset)
                cols.append(c_idx + (knot - 1) * nv)
                vals.append(J[r_idx, c_idx])
            offset += m
    J_all = sp.csc_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(offset, nx)
    )
    r_all = np.concatenate(residuals)
    H = (J_all.T @ J_all + s.damping * sp.identity(nx, format="csc")).tocsc()
    g = J_all.T @ r_all
    C, lower, upper = _constraints(problem, q)
    return H, g, C, lower, upper, cost


def _constraints(problem: KinematicProblem, q: np.ndarray) -> tuple[sp.csc_matrix, np.ndarray, np.ndarray]:
    n = problem.num_knots
    nv = problem.nv
    nj = nv - 6
    nx = (n - 1) * nv
    blocks = []
    lowers = []
    uppers = []
    joint_rows = sp.hstack([sp.csc_matrix((nj, 6)), sp.identity(nj)]).tocsc()
    # Joint limits (18f).
    blocks.append(sp.kron(sp.identity(n - 1), joint_rows))
    for t in range(1, n):
        lo, hi = problem.joint_bounds(q, t)
        lowers.append(lo)
        uppers.append(hi)
    if problem.settings.enforce_velocity_limits:
        # Joint speed: dq_t - dq_{t-1} on the joints (the t=1 row only has dq_1).
        diff = sp.identity(n - 1) - sp.eye(n - 1, k=-1)
        blocks.append(sp.kron(diff, joint_rows))
        for t in range(1, n):
            vlim = problem.velocity_limit(t)
            dj = q[t, 7:] - q[t - 1, 7:]
            lowers.append(np.minimum(-vlim - dj, 0.0))
            uppers.append(np.maximum(vlim - dj, 0.0))
    C = sp.vstack(blocks).tocsc()
    assert C.shape[1] == nx
    return C, np.concatenate(lowers), np.concatenate(uppers)


def solve_banded_spd(H: sp.spmatrix, rhs: np.ndarray) -> np.ndarray:
    """Solve H x = rhs for the banded symmetric positive definite H by banded Cholesky.

    With knot-major variables the bandwidth is below 3 nv, so this costs
    O(N nv^3), linear in the horizon.
    """
    upper = sp.triu(H, format="coo")
    bandwidth = int(np.max(upper.col - upper.row)) if upper.nnz else 0
    ab = np.zeros((bandwidth + 1, H.shape[0]))
    ab[bandwidth + upper.row - upper.col, upper.col] = upper.data
    return np.asarray(solveh_banded(ab, rhs, lower=False, check_finite=False))


def _box_active_set(
    H: sp.csc_matrix,
    g: np.ndarray,
    C: sp.csc_matrix,
    lower: np.ndarray,
    upper: np.ndarray,
    max_rounds: int = 12,
) -> np.ndarray | None:
    """Primal active-set method on the rows of C that are plain bounds (a single 1).

    Most (18) iterations have no active constraint, or only joints resting on a
    limit (e.g. grippers at their stop): fix the violated bounded variables at
    their bound, re-solve the reduced banded system, release the fixed ones
    whose multiplier has the wrong sign, and repeat. Returns the exact QP
    solution when the active set settles and every row of C holds, else None
    (then the interior point handles the general rows).
    """
    n = H.shape[0]
    Cr = C.tocsr()
    counts = np.diff(Cr.indptr)
    single = np.nonzero(counts == 1)[0]
    single = single[Cr.data[Cr.indptr[single]] == 1.0]
    var = Cr.indices[Cr.indptr[single]]
    lo = np.full(n, -np.inf)
    hi = np.full(n, np.inf)
    np.maximum.at(lo, var, lower[single])
    np.minimum.at(hi, var, upper[single])
    at_lower = np.zeros(n, dtype=bool)
    at_upper = np.zeros(n, dtype=bool)
    Hc = H.tocsc()
    x = np.zeros(n)
    for _ in range(max_rounds):
        fixed = at_lower | at_upper
        free = ~fixed
        x[:] = 0.0
        x[at_lower] = lo[at_lower]
        x[at_upper] = hi[at_upper]
        rhs = -(g[free] + (Hc[free][:, fixed] @ x[fixed] if np.any(fixed) else 0.0))
        try:
            x[free] = solve_banded_spd(Hc[free][:, free], rhs)
        except (LinAlgError, ValueError):
            return None
        if not np.all(np.isfinite(x)):
            return None
        grad = Hc @ x + g
        release_lower = at_lower & (grad < -1e-9)
        release_upper = at_upper & (grad > 1e-9)
        new_lower = free & (x < lo - 1e-12)
        new_upper = free & (x > hi + 1e-12)
        if not (release_lower.any() or release_upper.any() or new_lower.any() or new_upper.any()):
            r = Cr @ x
            if np.all(r <= upper + 1e-9) and np.all(r >= lower - 1e-9):
                return x
            return None
        at_lower = (at_lower & ~release_lower) | new_lower
        at_upper = (at_upper & ~release_upper) | new_upper
    return None


def solve_sparse_qp(
    H: sp.csc_matrix, g: np.ndarray, C: sp.csc_matrix, lower: np.ndarray, upper: np.ndarray
) -> tuple[np.ndarray, bool]:
    """min 1/2 x^T H x + g^T x s.t. lower <= C x <= upper.

    First the banded active-set solve (``_box_active_set``); if it does not
    settle or a general row is violated, Clarabel's sparse interior point.
    Why not proxsuite here: on the banded (18) QPs of Talos (2280 variables,
    265k Hessian non-zeros) proxsuite 0.8's sparse backend did not finish in
    minutes in our trials, while Clarabel (interior point, as the thesis used
    for (18)) solves them in about 20 iterations. The dense per-knot QPs of (17)
    use proxsuite.
    """
    n = H.shape[0]
    g = np.asarray(g, dtype=float)
    x_active = _box_active_set(H, g, C, lower, upper)
    if x_active is not None:
        return x_active, True
    P = sp.triu(H, format="csc")
    A = sp.vstack([C, -C]).tocsc()
    b = np.concatenate([upper, -lower])
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.max_iter = 100
    solver = clarabel.DefaultSolver(
        P, np.asarray(g, dtype=float), A, b, [clarabel.NonnegativeConeT(A.shape[0])], settings
    )
    solution = solver.solve()
    ok = str(solution.status) in ("Solved", "AlmostSolved")
    x = np.array(solution.x) if len(solution.x) == n else np.zeros(n)
    if not np.all(np.isfinite(x)):
        return np.zeros(n), False
    return x, ok


def apply_step(problem: KinematicProblem, q: np.ndarray, x: np.ndarray, alpha: float) -> np.ndarray:
    nv = problem.nv
    out = q.copy()
    for t in range(1, problem.num_knots):
        out[t] = project_to_limits(problem, integrate(problem.robot, q[t], alpha * x[(t - 1) * nv : t * nv]))
    return out


def solve_horizon(problem: KinematicProblem, q: np.ndarray) -> tuple[np.ndarray, HorizonReport]:
    """Problem (18) from the trajectory q (N, nq); returns the improved q and the report."""
    s = problem.settings
    damping_scale = 1.0
    cost0 = None
    failures = 0
    iterations = 0
    cost = np.inf
    if problem.num_knots < 2:
        return q, HorizonReport(0, 0.0, 0.0, 0)
    for _ in range(s.horizon_max_iterations):
        H, g, C, lower, upper, cost = build_horizon_qp(problem, q)
        if cost0 is None:
            cost0 = cost
        if damping_scale != 1.0:
            H = (H + (damping_scale - 1.0) * s.damping * sp.identity(H.shape[0], format="csc")).tocsc()
        x, ok = solve_sparse_qp(H, g, C, lower, upper)
        if not ok:
            failures += 1
        iterations += 1
        accepted = False
        for alpha in (1.0, 0.5, 0.25):
            candidate = apply_step(problem, q, x, alpha)
            _, new_cost = evaluate_trajectory(problem, candidate, derivatives=False)
            if new_cost < cost:
                accepted = True
                break
        if not accepted:
            damping_scale *= 1e3
            continue
        decrease = (cost - new_cost) / max(cost, 1e-12)
        q, cost = candidate, new_cost
        if decrease < s.horizon_tolerance:
            break
    return q, HorizonReport(iterations, float(cost0 or 0.0), float(cost), failures)
