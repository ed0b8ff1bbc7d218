r"""Validation and square roots of covariance matrices (noise models of (36)-(37))."""

from __future__ import annotations

import numpy as np

from kd_feedback.gains.errors import InvalidCovariance

SYMMETRY_TOLERANCE = 1e-9
PSD_TOLERANCE = 1e-10


def validate_covariance(name: str, matrix: np.ndarray, dim: int) -> np.ndarray:
    r"""Return ``matrix`` as a float (dim, dim) array after checking it is a covariance.

    Checks: shape (dim, dim), finite entries, symmetry
    :math:`\|\Sigma - \Sigma^T\|_\infty \le 10^{-9} (1 + \|\Sigma\|_\infty)` and positive
    semi-definiteness :math:`\lambda_{min}(\Sigma) \ge -10^{-10} (1 + \|\Sigma\|_2)`.

    Raises:
        InvalidCovariance: naming ``name``, the bad property and the valid range.
    """
    value = np.asarray(matrix, dtype=float)
    if value.shape != (dim, dim):
        raise InvalidCovariance(f"{name} has shape {value.shape}, expected ({dim}, {dim})")
    if not np.all(np.isfinite(value)):
        raise InvalidCovariance(f"{name} holds NaN or inf; a covariance must be finite")
    scale = 1.0 + float(np.max(np.abs(value))) if dim else 1.0
    asym = float(np.max(np.abs(value - value.T))) if dim else 0.0
    if asym > SYMMETRY_TOLERANCE * scale:
        raise InvalidCovariance(
            f"{name} is not symmetric: max |S - S^T| = {asym:.3g} > {SYMMETRY_TOLERANCE * scale:.3g}"
        )
    if dim:
        lowest = float(np.linalg.eigvalsh(0.5 * (value + value.T))[0])
        if lowest < -PSD_TOLERANCE * scale:
            raise InvalidCovariance(
                f"{name} is not positive semi-definite: smallest eigenvalue {lowest:.3g} < 0"
            )
    return 0.5 * (value + value.T)


def covariance_factor(matrix: np.ndarray) -> np.ndarray:
    r"""A factor W with :math:`W W^T = \Sigma` for a symmetric PSD :math:`\Sigma` (eigen-decomposition)."""
    eigenvalues, eigenvectors = np.linalg.eigh(matrix)
    return eigenvectors * np.sqrt(np.clip(eigenvalues, 0.0, None))
