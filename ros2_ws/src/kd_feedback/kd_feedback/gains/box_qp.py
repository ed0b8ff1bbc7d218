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
    grad = H @ x + g
    span = np.maximum(1.0, np.abs(upper - lower))
    at_lower = x <= lower + 1e-7 * span
    at_upper = x >= upper - 1e-7 * span
    clamped = (at_lower & (grad > 0.0)) | (at_upper & (grad < 0.0))
    return BoxQpResult(x=x, free=~clamped)
