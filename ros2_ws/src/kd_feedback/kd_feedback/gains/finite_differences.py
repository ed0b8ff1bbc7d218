r"""Central finite differences: the checked fallback of the analytic linearizations (36)-(37)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

DEFAULT_STEP = 1e-6


def jacobian(
    function: Callable[[np.ndarray], np.ndarray], x: np.ndarray, step: float = DEFAULT_STEP
) -> np.ndarray:
    r"""Central-difference Jacobian :math:`\partial f / \partial x` (rows: outputs, columns: inputs).

    :math:`J_{:, i} = (f(x + h e_i) - f(x - h e_i)) / (2 h)`, error :math:`O(h^2)`.
    """
    x = np.asarray(x, dtype=float)
    f0 = np.asarray(function(x), dtype=float)
    out = np.zeros((f0.size, x.size))
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = step
        out[:, i] = (np.asarray(function(x + e)).ravel() - np.asarray(function(x - e)).ravel()) / (2.0 * step)
    return out


def gradient(
    function: Callable[[np.ndarray], float], x: np.ndarray, step: float = DEFAULT_STEP
) -> np.ndarray:
    """Central-difference gradient of a scalar function."""
    return jacobian(lambda y: np.array([function(y)]), x, step).ravel()
