r"""Which noise terms move the gains: the decomposition used in the measurement-noise study.

With :math:`M = [I\ I]\,S\,[I; I]` (sum of the blocks of the extended value Hessian), the gains
of (42) are :math:`L = -(R + B^T \hat M B)^{-1}(P^T + B^T \hat M A)` with
:math:`\hat M = [I\ I]\,\hat S\,[I; I]`. To first order in sigma,

.. math::
    \hat M - M = \sigma\, r_x^T \alpha\, r_x + \sigma\, r_{\hat x}^T \beta\, r_{\hat x},\qquad
    [r_x; r_{\hat x}] = S_{k+1} [I; I]

(:math:`r_x = S^{xx} + S^{x\hat x}`, :math:`r_{\hat x} = S^{\hat x x} + S^{\hat x\hat x}`): a process-noise term
weighted by the x rows of S and a measurement-noise term :math:`\beta = K D\Gamma D^T K^T` weighted
by the x̂ rows. Measurement noise acts on the gains only through these two terms: directly
through β, and indirectly through the x–x̂ coupling blocks that set :math:`r_x, r_{\hat x}`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kd_feedback.gains.problem import LinearQuadraticModel


@dataclass(frozen=True)
class NoiseTerms:
    """First-order increments of M-hat at one step (n x n) and their spectral norms."""

    alpha_term: np.ndarray
    beta_term: np.ndarray
    alpha_norm: float
    beta_norm: float
    value_norm: float  # ||M_{k+1}||, for scale


def noise_terms(
    model: LinearQuadraticModel, K: np.ndarray, S: np.ndarray, k: int, sigma: float
) -> NoiseTerms:
    """The decomposition of the module docstring at step k (S: (N+1, 2n, 2n) extended value Hessians)."""
    n = model.state_dim
    Snext = S[k + 1]
    if Snext.shape != (2 * n, 2 * n):
        raise ValueError(f"S[{k + 1}] has shape {Snext.shape}; the extended (2n, 2n) value Hessian is needed")
    r = Snext[:, :n] + Snext[:, n:]
    r_x, r_xh = r[:n], r[n:]
    alpha = model.process_factor[k] @ model.process_factor[k].T
    Wm = K[k] @ model.measurement_factor[k]
    beta = Wm @ Wm.T
    a_term = sigma * r_x.T @ alpha @ r_x
    b_term = sigma * r_xh.T @ beta @ r_xh
    M = r_x + r_xh
    return NoiseTerms(
        alpha_term=a_term, beta_term=b_term, alpha_norm=float(np.linalg.norm(a_term, 2)),
        beta_norm=float(np.linalg.norm(b_term, 2)), value_norm=float(np.linalg.norm(M, 2)),
    )  # fmt: skip
