r"""Backward pass of risk-sensitive control with measurement noise, recursion (42)-(43).

Written in block form on the extended state :math:`z = [\delta x; \delta\hat x]` (2n) as in
``shared/RISK_SENSITIVE.md``; expanding the blocks gives the thesis's (42)-(43) term by term.

Extended system (estimator (40)-(41) with fixed gains K_k):

.. math::
    z_{k+1} = \tilde A_k z_k + \tilde B_k \delta u_k + \tilde G_k w_k,\quad
    \tilde A_k = \begin{bmatrix} A_k & 0 \\ K_k F_k & A_k - K_k F_k \end{bmatrix},\quad
    \tilde B_k = \begin{bmatrix} B_k \\ B_k \end{bmatrix},\quad
    \Sigma^w_k = \tilde G_k \tilde G_k^T = \mathrm{blockdiag}(\alpha_k, \beta_k)

with :math:`\alpha_k = C_k\Omega_k C_k^T`, :math:`\beta_k = K_k D_k \Gamma_k D_k^T K_k^T`.
The cost is on the true state: :math:`\tilde Q = \mathrm{blockdiag}(Q, 0)`,
:math:`\tilde q = [q; 0]`, :math:`\tilde P = [P; 0]`.

Value :math:`V_k(z) = \tfrac12 z^T S_k z + z^T s_k + c_k`, from
:math:`S_N = \mathrm{blockdiag}(Q_N, 0)`, :math:`s_N = [q_N; 0]`. At each step:

1. noise-adjusted next value, with :math:`W = \tilde G_k`, :math:`M = W^T S_{k+1} W`:

   - ``form="first_order"`` (the thesis): :math:`\hat S = S + \sigma S \Sigma^w S`,
     :math:`\hat s = s + \sigma S \Sigma^w s`;
   - ``form="exact"`` (linear-exponential-quadratic):
     :math:`\hat S = (I - \sigma S \Sigma^w)^{-1} S = S + \sigma S W (I - \sigma M)^{-1} W^T S`,
     :math:`\hat s = (I - \sigma S \Sigma^w)^{-1} s`.

   Both need :math:`I - \sigma M \succ 0` (for the first-order form it is the radius of
   convergence of the Neumann series whose first term it keeps); otherwise the exponential
   cost (24) is infinite ("breakdown") and ``BreakdownDetected`` is raised with the largest
   sigma admissible at this step, :math:`(1 - \epsilon)/\lambda_{max}(M)`.
2. :math:`H = R + \tilde B^T \hat S \tilde B`, :math:`g = r + \tilde B^T \hat s`,
   :math:`G = \tilde P^T + \tilde B^T \hat S \tilde A = [G^x, G^{\hat x}]`.
3. policy on the estimate only (:math:`E[\delta x | \delta \hat x] = \delta\hat x`), (42):
   :math:`L = -(H + \lambda I)^{-1}(G^x + G^{\hat x})`, :math:`l = -(H+\lambda I)^{-1} g`;
   with bounds, l from the box QP and the rows of clamped controls of L set to zero.
4. exact evaluation of that policy (:math:`\tilde L = [0, L]`):
   :math:`S_k = \tilde Q + \tilde A^T \hat S \tilde A + \tilde L^T H \tilde L + \tilde L^T G + G^T \tilde L`,
   :math:`s_k = \tilde q + \tilde A^T \hat s + \tilde L^T H l + \tilde L^T g + G^T l`.

Two scalars are accumulated: the predicted change of the value for a feedforward step
:math:`\alpha l`, :math:`\Delta V(\alpha) = \alpha \sum l^T g + \alpha^2 \sum \tfrac12 l^T H l`,
and the *merit* of the nominal: the risk-sensitive cost of executing the nominal with the
feedback L and no feedforward, i.e. :math:`c_0` of the same recursion run with l = 0,
:math:`c_k = c_{k+1} + q_k + \kappa_k` with the noise constant
:math:`\kappa = \tfrac12 \mathrm{tr} M + \tfrac\sigma2 \|W^T s\|^2` (first order) or
:math:`-\tfrac1{2\sigma}\log\det(I - \sigma M) + \tfrac\sigma2 (W^Ts)^T(I-\sigma M)^{-1}W^Ts` (exact).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kd_feedback.gains.box_qp import solve_box_qp
from kd_feedback.gains.problem import LinearQuadraticModel

FORMS = ("first_order", "exact")


class BreakdownDetected(Exception):
    """Internal: I - sigma M lost positive definiteness at ``knot``; ``sigma_limit`` is admissible there."""

    def __init__(self, knot: int, sigma_limit: float) -> None:
        super().__init__(f"breakdown at knot {knot}, local sigma limit {sigma_limit:.6g}")
        self.knot = knot
        self.sigma_limit = sigma_limit


class NotPositiveDefinite(Exception):
    """Internal: H + lambda I is not positive definite at ``knot``."""

    def __init__(self, knot: int) -> None:
        super().__init__(f"H + lambda I not positive definite at knot {knot}")
        self.knot = knot


@dataclass(frozen=True)
class BackwardPassResult:
    """Output of ``risk_sensitive_backward_pass``.

    Attributes:
        l: (N, m) feedforward corrections; L: (N, m, n) feedback gains on the estimate.
        S: (N+1, 2n, 2n) value Hessians; s: (N+1, 2n) value gradients (extended state).
        H: (N, m, m) control Hessians (unregularized); free: (N, m) bool, unclamped controls.
        dV: (2,) predicted value change coefficients (sum l^T g, sum l^T H l / 2).
        merit: risk-sensitive cost of the nominal under the feedback L (no feedforward).
    """

    l: np.ndarray
    L: np.ndarray
    S: np.ndarray
    s: np.ndarray
    H: np.ndarray
    free: np.ndarray
    dV: np.ndarray
    merit: float


def extended_noise_factor(model: LinearQuadraticModel, K: np.ndarray, k: int) -> np.ndarray:
    r""":math:`\tilde G_k = \mathrm{blockdiag}(C_k \Omega_k^{1/2}, K_k D_k \Gamma_k^{1/2})` (2n, nw + ng)."""
    n = model.state_dim
    Wp = model.process_factor[k]
    Wm = K[k] @ model.measurement_factor[k]
    out = np.zeros((2 * n, Wp.shape[1] + Wm.shape[1]))
    out[:n, : Wp.shape[1]] = Wp
    out[n:, Wp.shape[1] :] = Wm
    return out


def sigma_limit(S: np.ndarray, W: np.ndarray, margin: float) -> float:
    r"""Largest sigma > 0 with :math:`\lambda_{min}(I - \sigma W^T S W) \ge margin` (inf if none binds)."""
    if W.shape[1] == 0:
        return float("inf")
    top = float(np.linalg.eigvalsh(W.T @ S @ W)[-1])
    return (1.0 - margin) / top if top > 0.0 else float("inf")


def risk_sensitive_backward_pass(
    model: LinearQuadraticModel,
    K: np.ndarray,
    sigma: float,
    form: str = "first_order",
    regularization: float = 0.0,
    controls: np.ndarray | None = None,
    lower: np.ndarray | None = None,
    upper: np.ndarray | None = None,
    breakdown_margin: float = 1e-6,
) -> BackwardPassResult:
    """Run the backward pass of the module docstring.

    Args:
        model: the linear-quadratic model (36)-(39) along the nominal.
        K: (N, n, p) estimation gains from ``compute_estimator_gains``.
        sigma: risk sensitivity (0: risk neutral, > 0: risk averse, < 0: risk seeking).
        form: ``"first_order"`` (thesis) or ``"exact"`` noise adjustment.
        regularization: lambda >= 0 added to H.
        controls, lower, upper: (N, m) nominal controls and (m,) bounds (all or none).
        breakdown_margin: required smallest eigenvalue of I - sigma M.

    Raises:
        BreakdownDetected, NotPositiveDefinite: internal signals for the caller's loops.
    """
    if form not in FORMS:
        raise ValueError(f"form={form!r}; valid: {FORMS}")
    N, n, m = model.horizon, model.state_dim, model.control_dim
    bounded = lower is not None and upper is not None and controls is not None
    n2 = 2 * n
    S = np.zeros((N + 1, n2, n2))
    s = np.zeros((N + 1, n2))
    S[N, :n, :n] = model.Qxx[N]
    s[N, :n] = model.qx[N]
    s0 = s[N].copy()
    merit = float(model.q[N])
    l_out = np.zeros((N, m))
    L_out = np.zeros((N, m, n))
    H_out = np.zeros((N, m, m))
    free_out = np.ones((N, m), dtype=bool)
    dV = np.zeros(2)
    eye_m = np.eye(m)
    for k in range(N - 1, -1, -1):
        A, B = model.A[k], model.B[k]
        KF = K[k] @ model.F[k]
        At = np.zeros((n2, n2))
        At[:n, :n] = A
        At[n:, :n] = KF
        At[n:, n:] = A - KF
        Bt = np.vstack([B, B])
        Snext, snext = S[k + 1], s[k + 1]
        W = extended_noise_factor(model, K, k)
        SW = Snext @ W
        M = W.T @ SW
        Wts, Wts0 = W.T @ snext, W.T @ s0
        if sigma == 0.0 or W.shape[1] == 0:
            Shat, shat, shat0 = Snext, snext, s0
            kappa = 0.5 * float(np.trace(M))
        else:
            mu = np.linalg.eigvalsh(M) if M.size else np.zeros(0)
            if M.size and float(np.min(1.0 - sigma * mu)) < breakdown_margin:
                raise BreakdownDetected(k, sigma_limit(Snext, W, breakdown_margin))
            if form == "first_order":
                Shat = Snext + sigma * SW @ SW.T
                shat = snext + sigma * SW @ Wts
                shat0 = s0 + sigma * SW @ Wts0
                kappa = 0.5 * float(np.trace(M)) + 0.5 * sigma * float(Wts0 @ Wts0)
            else:
                inner = np.linalg.inv(np.eye(M.shape[0]) - sigma * M)
                Shat = Snext + sigma * SW @ inner @ SW.T
                shat = snext + sigma * SW @ (inner @ Wts)
                shat0 = s0 + sigma * SW @ (inner @ Wts0)
                _, logdet = np.linalg.slogdet(np.eye(M.shape[0]) - sigma * M)
                kappa = -0.5 * logdet / sigma + 0.5 * sigma * float(Wts0 @ inner @ Wts0)
            Shat = 0.5 * (Shat + Shat.T)
        ShatB = Shat @ Bt
        H = model.Ruu[k] + Bt.T @ ShatB
        H = 0.5 * (H + H.T)
        g = model.qu[k] + Bt.T @ shat
        g0 = model.qu[k] + Bt.T @ shat0
        G = ShatB.T @ At
        G[:, :n] += model.Pxu[k].T
        Gsum = G[:, :n] + G[:, n:]
        Hreg = H + regularization * eye_m
        try:
            chol = np.linalg.cholesky(Hreg)
        except np.linalg.LinAlgError as exc:
            raise NotPositiveDefinite(k) from exc
        if bounded:
            assert controls is not None and lower is not None and upper is not None
            qp = solve_box_qp(Hreg, g, lower - controls[k], upper - controls[k])
            l = qp.x
            free = qp.free
            L = np.zeros((m, n))
            if np.any(free):
                L[free] = -np.linalg.solve(Hreg[np.ix_(free, free)], Gsum[free])
        else:
            l = -_chol_solve(chol, g)
            L = -_chol_solve(chol, Gsum)
            free = np.ones(m, dtype=bool)
        Lt = np.zeros((m, n2))
        Lt[:, n:] = L
        HLt = H @ Lt
        Snew = At.T @ Shat @ At + Lt.T @ HLt + Lt.T @ G + G.T @ Lt
        Snew[:n, :n] += model.Qxx[k]
        S[k] = 0.5 * (Snew + Snew.T)
        snew = At.T @ shat + Lt.T @ (H @ l) + Lt.T @ g + G.T @ l
        snew[:n] += model.qx[k]
        s[k] = snew
        s0_new = At.T @ shat0 + Lt.T @ g0
        s0_new[:n] += model.qx[k]
        s0 = s0_new
        merit += float(model.q[k]) + kappa
        dV += (float(l @ g), 0.5 * float(l @ H @ l))
        l_out[k], L_out[k], H_out[k], free_out[k] = l, L, H, free
    if not (np.all(np.isfinite(S)) and np.all(np.isfinite(L_out)) and np.isfinite(merit)):
        raise FloatingPointError("backward pass: the value function overflowed (non-finite S or L)")
    return BackwardPassResult(l=l_out, L=L_out, S=S, s=s, H=H_out, free=free_out, dV=dV, merit=merit)


def _chol_solve(chol: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    import scipy.linalg

    return scipy.linalg.cho_solve((chol, True), rhs)


def certainty_equivalent_backward_pass(
    model: LinearQuadraticModel, regularization: float = 0.0
) -> BackwardPassResult:
    r"""The sigma = 0, unbounded special case of ``risk_sensitive_backward_pass`` in n dimensions.

    For sigma = 0 the gains of the extended recursion do not depend on the estimator: with
    :math:`M_k = [I\ I] S_k [I; I]` (sum of the four blocks), :math:`H = R + B^T M B`,
    :math:`G^x + G^{\hat x} = P^T + B^T M A` and M follows the standard Riccati recursion
    (separation principle; ``test_gains_risk_sensitive`` checks the equality to 1e-12). This pass
    runs that recursion directly (O(n^3) instead of O((2n)^3)), with the same regularization.
    S and s hold M_k and the matching gradient (n-dimensional); ``merit`` is the deterministic
    cost of the nominal plus :math:`\tfrac12\sum_k \mathrm{tr}(M_{k+1} C_k\Omega_k C_k^T)`.
    """
    N, n, m = model.horizon, model.state_dim, model.control_dim
    S = np.zeros((N + 1, n, n))
    s = np.zeros((N + 1, n))
    S[N], s[N] = model.Qxx[N], model.qx[N]
    l_out = np.zeros((N, m))
    L_out = np.zeros((N, m, n))
    H_out = np.zeros((N, m, m))
    dV = np.zeros(2)
    merit = float(model.q[N])
    import scipy.linalg

    for k in range(N - 1, -1, -1):
        A, B = model.A[k], model.B[k]
        SB = S[k + 1] @ B
        H = model.Ruu[k] + B.T @ SB
        H = 0.5 * (H + H.T)
        G = model.Pxu[k].T + SB.T @ A
        g = model.qu[k] + B.T @ s[k + 1]
        try:
            chol = scipy.linalg.cho_factor(H + regularization * np.eye(m), lower=True)
        except np.linalg.LinAlgError as exc:
            raise NotPositiveDefinite(k) from exc
        L = -scipy.linalg.cho_solve(chol, G)
        l = -scipy.linalg.cho_solve(chol, g)
        Sk = model.Qxx[k] + A.T @ S[k + 1] @ A + L.T @ H @ L + L.T @ G + G.T @ L
        S[k] = 0.5 * (Sk + Sk.T)
        s[k] = model.qx[k] + A.T @ s[k + 1] + L.T @ H @ l + L.T @ g + G.T @ l
        Wp = model.process_factor[k]
        merit += float(model.q[k]) + 0.5 * float(np.sum(Wp * (S[k + 1] @ Wp)))
        dV += (float(l @ g), 0.5 * float(l @ H @ l))
        l_out[k], L_out[k], H_out[k] = l, L, H
    if not (np.all(np.isfinite(S)) and np.all(np.isfinite(L_out))):
        raise FloatingPointError("backward pass: the value function overflowed (non-finite S or L)")
    return BackwardPassResult(
        l=l_out, L=L_out, S=S, s=s, H=H_out, free=np.ones((N, m), dtype=bool), dV=dV, merit=merit
    )
