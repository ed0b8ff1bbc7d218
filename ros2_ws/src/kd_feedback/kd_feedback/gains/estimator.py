r"""Forward pass of the estimator: the EKF gains of (40)-(41) along the nominal trajectory.

From :math:`\Sigma_0`, for k = 0 .. N-1 (predictor form, :math:`V_k = D_k \Gamma_k D_k^T`,
:math:`\alpha_k = C_k \Omega_k C_k^T`):

.. math::
    K_k = A_k \Sigma_k F_k^T (F_k \Sigma_k F_k^T + V_k)^{+}, \qquad
    \Sigma_{k+1} = (A_k - K_k F_k) \Sigma_k (A_k - K_k F_k)^T + K_k V_k K_k^T + \alpha_k .

The pseudo-inverse handles a singular innovation covariance (e.g. :math:`\Sigma_0 = 0` and
:math:`\Gamma = 0`: then K = 0, nothing is learned because nothing is uncertain). The Joseph
form of (40) keeps :math:`\Sigma` symmetric PSD for any K.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kd_feedback.gains.problem import LinearQuadraticModel


@dataclass(frozen=True)
class EstimatorPass:
    """Result of the forward estimation pass.

    Attributes:
        K: (N, n, p) estimation gains (41).
        Sigma: (N+1, n, n) estimation-error covariances (40).
    """

    K: np.ndarray
    Sigma: np.ndarray


def compute_estimator_gains(model: LinearQuadraticModel) -> EstimatorPass:
    """Run the forward pass (40)-(41) on ``model`` (see the module docstring)."""
    N, n = model.horizon, model.state_dim
    p = model.F.shape[1]
    K = np.zeros((N, n, p))
    Sigma = np.zeros((N + 1, n, n))
    Sigma[0] = model.Sigma0
    # Absolute floor of the pseudo-inverse: the noise scale of the problem (a covariance that
    # collapsed to round-off, e.g. after a perfect measurement, must not be inverted).
    reference = max(
        float(np.max(np.abs(model.Sigma0))) if n else 0.0,
        float(np.max(np.abs(model.measurement_factor))) ** 2 if model.measurement_factor.size else 0.0,
        float(np.max(np.abs(model.process_factor))) ** 2 if model.process_factor.size else 0.0,
    )
    floor = 1e-12 * reference if reference > 0.0 else np.inf
    for k in range(N):
        A, F = model.A[k], model.F[k]
        V = model.measurement_factor[k] @ model.measurement_factor[k].T
        alpha = model.process_factor[k] @ model.process_factor[k].T
        S = Sigma[k]
        innovation = F @ S @ F.T + V
        K[k] = A @ S @ F.T @ _pseudo_inverse(0.5 * (innovation + innovation.T), floor)
        closed = A - K[k] @ F
        nxt = closed @ S @ closed.T + K[k] @ V @ K[k].T + alpha
        Sigma[k + 1] = 0.5 * (nxt + nxt.T)
    return EstimatorPass(K=K, Sigma=Sigma)


def _pseudo_inverse(matrix: np.ndarray, floor: float) -> np.ndarray:
    """Pseudo-inverse of a symmetric PSD matrix ignoring eigenvalues below max(floor, 1e-12 max)."""
    if matrix.size == 0:
        return matrix.copy()
    eigenvalues, eigenvectors = np.linalg.eigh(matrix)
    cutoff = max(floor, 1e-12 * float(eigenvalues[-1]))
    keep = eigenvalues > cutoff
    inverse = np.zeros_like(eigenvalues)
    inverse[keep] = 1.0 / eigenvalues[keep]
    return (eigenvectors * inverse) @ eigenvectors.T
