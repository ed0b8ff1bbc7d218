r"""Per-timestep iterative inverse kinematics, problem (17).

Knot after knot (t = 1 ... N-1), starting from q_t^0 = q_{t-1} (+) v_{t-1} Delta_t
(the previous solution moved by its velocity; the thesis starts from q_{t-1},
the extrapolation only saves iterations), iterate k = 1, 2, ...:

    min_{dq}  sum_b ||rho_b,t(q_t^{k-1}) + J_b,t dq||^2 + lambda ||dq||^2        (17a)
    s.t.      q_min - q_t,j <= dq_j <= q_max - q_t,j                          (17f)
              |q_t,j + dq_j - q_{t-1},j| <= v_max Delta_t   (joint speed limits)
    q_t^k = q_t^{k-1} (+) dq                                                (17b)

with q_{t-1}, v_{t-1} fixed, so only the Jacobians with respect to knot t enter
(``linearization.linearize_knot``), solved as a dense bound-constrained QP by a
primal active-set method (exact; proxsuite as the fallback, ``KnotQpSolver``).
Iterations stop when ||dq||_inf or the decrease of the cost (measured, or
predicted by the Gauss-Newton model for the last step) is below the tolerance
(the convergence test of Sec. 4.2.1).
The step dq here plays the role of v_t delta_t in (17b).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import proxsuite
from scipy.linalg import lapack

from kd_planner.kinematics.linearization import linearize_knot
from kd_planner.kinematics.problem import KinematicProblem


@dataclass(frozen=True)
class IterativeIkReport:
    """Iterations per knot and QP failures of problem (17)."""

    iterations: np.ndarray  # (N,) int
    qp_failures: int
    # (N, nv) bounds active in the last QP of each knot (row 0: none), a warm start for (18).
    active_lower: np.ndarray | None = None
    active_upper: np.ndarray | None = None


class KnotQpSolver:
    """min 1/2 x^T H x + g^T x, lower <= x[n_base:] <= upper, for one problem size.

    A primal active-set method on the bounds (a few small Cholesky solves; the
    active set of the previous call, e.g. joints resting on a limit, is the
    first guess) gives the exact solution when it settles, which is the common
    case; otherwise one proxsuite dense QP, created once and updated with the new
    data (``QP.update``) afterwards.
    """

    def __init__(self, n: int, n_base: int = 6) -> None:
        self.n = n
        self.n_base = n_base
        n_in = n - n_base
        self.C = np.zeros((n_in, n))
        self.C[:, n_base:] = np.eye(n_in)
        self._qp: proxsuite.proxqp.dense.QP | None = None
        self._at_lower = np.zeros(n, dtype=bool)
        self._at_upper = np.zeros(n, dtype=bool)
        self._lo = np.full(n, -np.inf)
        self._hi = np.full(n, np.inf)

    def _proxsuite(
        self, H: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray
    ) -> tuple[np.ndarray, bool]:
        if self._qp is None:
            qp = proxsuite.proxqp.dense.QP(self.n, 0, self.n - self.n_base)
            qp.settings.eps_abs = 1e-9
            qp.settings.eps_rel = 0.0
            qp.settings.verbose = False
            qp.init(H, g, None, None, self.C, lower, upper)
            self._qp = qp
        else:
            self._qp.update(H=H, g=g, l=lower, u=upper, update_preconditioner=True)
        self._qp.solve()
        ok = self._qp.results.info.status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
        return np.array(self._qp.results.x), bool(ok)

    @property
    def active_lower(self) -> np.ndarray:
        """(n,) variables at their lower bound in the last active-set solution."""
        return self._at_lower.copy()

    @property
    def active_upper(self) -> np.ndarray:
        return self._at_upper.copy()

    def solve(
        self, H: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray
    ) -> tuple[np.ndarray, bool]:
        x = self._active_set(H, g, lower, upper)
        if x is not None:
            return x, True
        return self._proxsuite(H, g, lower, upper)

    def _active_set(
        self, H: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray, max_rounds: int = 10
    ) -> np.ndarray | None:
        """Primal active-set method on the bounds (exact at its fixed point), warm-started with the
        previous call's active set; None when it does not settle (then proxsuite decides)."""
        nb = self.n_base
        lo, hi = self._lo, self._hi
        lo[nb:] = lower
        hi[nb:] = upper
        at_lower = self._at_lower.copy()
        at_upper = self._at_upper & ~at_lower
        for _ in range(max_rounds):
            fixed = at_lower | at_upper
            any_fixed = bool(fixed.any())
            if any_fixed:
                # Eliminate the fixed variables: identity rows/columns, their values in the rhs.
                x_fixed = np.where(at_lower, lo, np.where(at_upper, hi, 0.0))
                free = ~fixed
                Hm = H * np.outer(free, free)
                Hm[fixed, fixed] = 1.0
                rhs = np.where(fixed, x_fixed, -(g + H @ x_fixed))
            else:
                Hm, rhs = H, -g
            _, x, info = lapack.dposv(Hm, rhs)
            if info != 0 or not np.all(np.isfinite(x)):
                return None
            if any_fixed:
                x = np.where(fixed, x_fixed, x)
            grad = H @ x + g
            release_lower = at_lower & (grad < -1e-9)
            release_upper = at_upper & (grad > 1e-9)
            new_lower = ~fixed & (x < lo)
            new_upper = ~fixed & (x > hi)
            if not (release_lower | release_upper | new_lower | new_upper).any():
                self._at_lower, self._at_upper = at_lower, at_upper
                return x
            at_lower = (at_lower & ~release_lower) | new_lower
            at_upper = (at_upper & ~release_upper) | new_upper
        return None


def solve_knot_qp(
    H: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray, n_base: int = 6
) -> tuple[np.ndarray, bool]:
    """min 1/2 x^T H x + g^T x, lower <= x[n_base:] <= upper (see ``KnotQpSolver``)."""
    return KnotQpSolver(H.shape[0], n_base).solve(H, g, lower, upper)


def project_to_limits(problem: KinematicProblem, q: np.ndarray) -> np.ndarray:
    """Clip the joint coordinates into [q_min, q_max] (removes QP round-off only)."""
    out = q.copy()
    out[7:] = np.clip(out[7:], problem.robot.q_lower, problem.robot.q_upper)
    return out


def solve_iterative_ik(
    problem: KinematicProblem, q_init: np.ndarray | None = None, cost_tolerance: float = 1e-10
) -> tuple[np.ndarray, IterativeIkReport]:
    """Problem (17) knot by knot; returns q (N, nq) and the report.

    Args:
        q_init: optional (N, nq) warm start (e.g. the previous kino-dynamic
            iteration); otherwise each knot starts from the extrapolated previous knot.
    """
    s = problem.settings
    n = problem.num_knots
    nv = problem.nv
    model = problem.robot.model
    q = np.zeros((n, problem.robot.nq))
    q[0] = problem.q0
    iterations = np.zeros(n, dtype=int)
    failures = 0
    v_prev = problem.v0
    damping = s.damping * np.eye(nv)
    qp = KnotQpSolver(nv)
    active_lower = np.zeros((n, nv), dtype=bool)
    active_upper = np.zeros((n, nv), dtype=bool)
    for t in range(1, n):
        if q_init is not None:
            q[t] = q_init[t]
        else:
            q[t] = pin.integrate(model, q[t - 1], v_prev * problem.dts[t - 1])
        vlim = problem.velocity_limit(t) if s.enforce_velocity_limits else None
        if vlim is not None:
            # Start within the joint-speed limits of this knot: the bounds below only keep a start
            # outside them feasible (step 0 allowed), they would not bring it back inside.
            q[t, 7:] = q[t - 1, 7:] + np.clip(q[t, 7:] - q[t - 1, 7:], -vlim, vlim)
        q[t] = project_to_limits(problem, q[t])
        previous_cost = np.inf
        for k in range(s.ik_max_iterations):
            r, J, cost = linearize_knot(problem, q, t)
            # Stop when the cost no longer decreases. The last step is kept even if it went
            # slightly uphill: undoing it measurably hurt the following knots (Talos stairs_up).
            if previous_cost - cost < cost_tolerance * max(cost, 1e-12) and k > 0:
                iterations[t] = k
                break
            previous_cost = cost
            H = J.T @ J + damping
            g = J.T @ r
            lower, upper = problem.joint_bounds(q, t)
            if vlim is not None:
                dj = q[t, 7:] - q[t - 1, 7:]
                lower = np.maximum(lower, np.minimum(-vlim - dj, 0.0))
                upper = np.minimum(upper, np.maximum(vlim - dj, 0.0))
            dq, ok = qp.solve(H, g, lower, upper)
            if not ok:
                failures += 1
            q[t] = project_to_limits(problem, pin.integrate(model, q[t], dq))
            iterations[t] = k + 1
            if np.max(np.abs(dq)) < s.ik_tolerance:
                break
            # The same test on the decrease the Gauss-Newton model predicts for this step: when
            # it is below the tolerance, the next linearization would only confirm the stop.
            predicted = -(2.0 * float(g @ dq) + float(dq @ (H @ dq)))
            if predicted < cost_tolerance * max(cost - predicted, 1e-12):
                break
        v_prev = problem.velocity(q[t - 1], q[t], t)
        active_lower[t], active_upper[t] = qp.active_lower, qp.active_upper
    return q, IterativeIkReport(iterations, failures, active_lower, active_upper)
