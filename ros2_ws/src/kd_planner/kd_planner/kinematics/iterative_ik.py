r"""Per-timestep iterative inverse kinematics, problem (17).

Knot after knot (t = 1 ... N-1), starting from q_t^0 = q_{t-1} (+) v_{t-1} Delta_t
(the previous solution moved by its velocity; the thesis starts from q_{t-1},
the extrapolation only saves iterations), iterate k = 1, 2, ...:

    min_{dq}  sum_b ||rho_b,t(q_t^{k-1}) + J_b,t dq||^2 + lambda ||dq||^2        (17a)
    s.t.      q_min - q_t,j <= dq_j <= q_max - q_t,j                          (17f)
              |q_t,j + dq_j - q_{t-1},j| <= v_max Delta_t   (joint speed limits)
    q_t^k = q_t^{k-1} (+) dq                                                (17b)

with q_{t-1}, v_{t-1} fixed, so only the Jacobians with respect to knot t enter,
solved as a dense QP by proxsuite. Iterations stop when ||dq||_inf or the
decrease of the cost is below the tolerance (the convergence test of Sec. 4.2.1).
The step dq here plays the role of v_t delta_t in (17b).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import proxsuite

from kd_planner.kinematics.problem import KinematicProblem
from kd_planner.kinematics.tasks import integrate


@dataclass(frozen=True)
class IterativeIkReport:
    """Iterations per knot and QP failures of problem (17)."""

    iterations: np.ndarray  # (N,) int
    qp_failures: int


def solve_knot_qp(
    H: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray, n_base: int = 6
) -> tuple[np.ndarray, bool]:
    """min 1/2 x^T H x + g^T x, lower <= x[n_base:] <= upper (proxsuite dense)."""
    n = H.shape[0]
    n_in = n - n_base
    C = np.zeros((n_in, n))
    C[:, n_base:] = np.eye(n_in)
    qp = proxsuite.proxqp.dense.QP(n, 0, n_in)
    qp.settings.eps_abs = 1e-9
    qp.settings.eps_rel = 0.0
    qp.settings.verbose = False
    qp.init(H, g, None, None, C, lower, upper)
    qp.solve()
    ok = qp.results.info.status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
    return np.array(qp.results.x), bool(ok)


def project_to_limits(problem: KinematicProblem, q: np.ndarray) -> np.ndarray:
    """Clip the joint coordinates into [q_min, q_max] (removes QP round-off only)."""
    out = q.copy()
    out[7:] = np.clip(out[7:], problem.robot.q_lower, problem.robot.q_upper)
    return out


def solve_iterative_ik(
    problem: KinematicProblem, q_init: np.ndarray | None = None
) -> tuple[np.ndarray, IterativeIkReport]:
    """Problem (17) knot by knot; returns q (N, nq) and the report.

    Args:
        q_init: optional (N, nq) warm start (e.g. the previous kino-dynamic
            iteration); otherwise each knot starts from the extrapolated previous knot.
    """
    s = problem.settings
    n = problem.num_knots
    nv = problem.nv
    q = np.zeros((n, problem.robot.nq))
    q[0] = problem.q0
    iterations = np.zeros(n, dtype=int)
    failures = 0
    v_prev = problem.v0
    for t in range(1, n):
        if q_init is not None:
            q[t] = q_init[t]
        else:
            q[t] = integrate(problem.robot, q[t - 1], v_prev * problem.dts[t - 1])
        q[t] = project_to_limits(problem, q[t])
        vlim = problem.velocity_limit(t) if s.enforce_velocity_limits else None
        previous_cost = np.inf
        for k in range(s.ik_max_iterations):
            v_t = problem.velocity(q[t - 1], q[t], t)
            kin = problem.evaluator.evaluate(q[t], v_t)
            blocks = problem.blocks(t, q, kin)
            H = s.damping * np.eye(nv)
            g = np.zeros(nv)
            cost = 0.0
            for b in blocks:
                J = b.jacobians.get(t)
                cost += float(b.residual @ b.residual)
                if J is None:
                    continue
                H += J.T @ J
                g += J.T @ b.residual
            # Stop when the cost no longer decreases. The last step is kept even if it went
            # slightly uphill: undoing it measurably hurt the following knots (Talos stairs_up).
            if previous_cost - cost < 1e-10 * max(cost, 1e-12) and k > 0:
                iterations[t] = k
                break
            previous_cost = cost
            lower, upper = problem.joint_bounds(q, t)
            if vlim is not None:
                dj = q[t, 7:] - q[t - 1, 7:]
                lower = np.maximum(lower, np.minimum(-vlim - dj, 0.0))
                upper = np.minimum(upper, np.maximum(vlim - dj, 0.0))
            dq, ok = solve_knot_qp(H, g, lower, upper)
            if not ok:
                failures += 1
            q[t] = project_to_limits(problem, integrate(problem.robot, q[t], dq))
            iterations[t] = k + 1
            if np.max(np.abs(dq)) < s.ik_tolerance:
                break
        v_prev = problem.velocity(q[t - 1], q[t], t)
    return q, IterativeIkReport(iterations=iterations, qp_failures=failures)
