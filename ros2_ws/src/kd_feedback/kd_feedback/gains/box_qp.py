r"""The control step with box bounds: a small QP solved by proxsuite (Sec. 5.6.2, [31]).

.. math::
    \min_{\delta u} \tfrac12 \delta u^T H \delta u + g^T \delta u
    \quad \text{s.t.} \quad lower \le \delta u \le upper

A control is *clamped* when it sits on a bound and the gradient :math:`H \delta u + g` pushes
outward; the feedback gains of clamped controls are zero and the free ones are
:math:`L_f = -H_{ff}^{-1} G_f` (control-limited DDP, Tassa et al. 2014).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import proxsuite

from kd_core.errors import SolverFailed


@dataclass(frozen=True)
class BoxQpResult:
    """Solution of the box QP: ``x`` (m,), ``free`` (m,) bool mask of unclamped controls."""

    x: np.ndarray
    free: np.ndarray


def solve_box_qp(
    H: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray, tolerance: float = 1e-10
) -> BoxQpResult:
    """Solve the box QP of the module docstring (H positive definite)."""
    m = g.shape[0]
    if np.any(lower > upper):
        raise SolverFailed(f"box QP: lower bound above upper bound ({lower=} {upper=})")
    unconstrained = -np.linalg.solve(H, g)
    if np.all(unconstrained >= lower) and np.all(unconstrained <= upper):
        return BoxQpResult(x=unconstrained, free=np.ones(m, dtype=bool))
    results = proxsuite.proxqp.dense.solve(
        np.ascontiguousarray(H), np.ascontiguousarray(g), None, None,
        np.eye(m), np.ascontiguousarray(lower), np.ascontiguousarray(upper),
        eps_abs=tolerance, eps_rel=0.0, max_iter=1000,
    )  # fmt: skip
    status = str(results.info.status)
    x = np.clip(np.array(results.x), lower, upper)
    if not np.all(np.isfinite(x)) or not status.endswith("PROXQP_SOLVED"):
        raise SolverFailed(f"box QP: proxsuite returned status {status}", status=status)
    # Active set from the multipliers (z < 0 at the lower bound, z > 0 at the upper one in
    # proxsuite's convention), snapped to the bound; the free controls are then re-solved
    # exactly given the clamped ones.
    z = np.array(results.z)
    scale = 1e-9 * (1.0 + float(np.max(np.abs(g))))
    at_lower = (z < -scale) | ((x <= lower + 1e-9) & (H @ x + g > 0.0))
    at_upper = ((z > scale) | ((x >= upper - 1e-9) & (H @ x + g < 0.0))) & ~at_lower
    x = np.where(at_lower, lower, np.where(at_upper, upper, x))
    free = ~(at_lower | at_upper)
    if np.any(free):
        clamped = ~free
        rhs = g[free] + H[np.ix_(free, clamped)] @ x[clamped]
        x[free] = np.clip(-np.linalg.solve(H[np.ix_(free, free)], rhs), lower[free], upper[free])
    return BoxQpResult(x=x, free=free)
