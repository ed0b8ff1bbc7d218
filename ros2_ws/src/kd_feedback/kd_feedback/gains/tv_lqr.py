r"""Finite-horizon time-varying LQR: the standard discrete Riccati recursion (the sigma = 0 reference).

For :math:`x_{k+1} = A_k x_k + B_k u_k` and cost
:math:`\sum_k \tfrac12 (x_k^T Q_k x_k + 2 x_k^T P_k u_k + u_k^T R_k u_k) + \tfrac12 x_N^T Q_N x_N`:

.. math::
    S_N = Q_N,\quad H_k = R_k + B_k^T S_{k+1} B_k,\quad G_k = P_k^T + B_k^T S_{k+1} A_k,\\
    L_k = -H_k^{-1} G_k,\quad S_k = Q_k + A_k^T S_{k+1} A_k - G_k^T H_k^{-1} G_k,

and the optimal policy is :math:`u_k = L_k x_k`.
"""

from __future__ import annotations

import numpy as np


def _stack(value: np.ndarray, horizon: int, name: str) -> np.ndarray:
    value = np.asarray(value, dtype=float)
    if value.ndim == 2:
        return np.broadcast_to(value, (horizon, *value.shape))
    if value.ndim != 3 or value.shape[0] != horizon:
        raise ValueError(f"{name} must be (rows, cols) or ({horizon}, rows, cols); got {value.shape}")
    return value


def tv_lqr(
    A: np.ndarray,
    B: np.ndarray,
    Q: np.ndarray,
    R: np.ndarray,
    Q_N: np.ndarray,
    P: np.ndarray | None = None,
    horizon: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Gains L (N, m, n) and cost-to-go Hessians S (N+1, n, n) of the recursion above.

    A, B, Q, R (and P) are either time-indexed (N, ., .) or constant (., .) with ``horizon`` = N.
    """
    if horizon is None:
        horizon = next((np.asarray(x).shape[0] for x in (A, B, Q, R) if np.asarray(x).ndim == 3), None)
        if horizon is None:
            raise ValueError("tv_lqr: give horizon when every matrix is constant")
    A = _stack(A, horizon, "A")
    B = _stack(B, horizon, "B")
    Q = _stack(Q, horizon, "Q")
    R = _stack(R, horizon, "R")
    n, m = A.shape[1], B.shape[2]
    P = _stack(np.zeros((n, m)) if P is None else P, horizon, "P")
    S = np.zeros((horizon + 1, n, n))
    L = np.zeros((horizon, m, n))
    S[horizon] = Q_N
    for k in range(horizon - 1, -1, -1):
        Sn = S[k + 1]
        H = R[k] + B[k].T @ Sn @ B[k]
        G = P[k].T + B[k].T @ Sn @ A[k]
        L[k] = -np.linalg.solve(H, G)
        Sk = Q[k] + A[k].T @ Sn @ A[k] + G.T @ L[k]
        S[k] = 0.5 * (Sk + Sk.T)
    return L, S
