r"""Scalar noise levels of the reference problems of Sec. 5.6.1-5.6.2 (two-link arm, car parking).

Each level multiplies an identity: process noise :math:`\Omega = \omega I_n`, full-state
measurement :math:`y = x + \gamma` with :math:`\Gamma = \gamma I_n` (:math:`D = I_n`), initial
estimation covariance :math:`\Sigma_0 = \varsigma_0 I_n`. The process noise input matrix
:math:`C_k` depends on the problem (``process_noise`` stays with the subclass).
"""

from __future__ import annotations

import numpy as np

from kd_core.validation import check_sign
from kd_feedback.gains.problem import OptimalControlProblem


class IsotropicNoiseProblem(OptimalControlProblem):
    """An ``OptimalControlProblem`` with the noise levels omega, gamma, varsigma_0 (see the module docstring).

    Subclasses call ``set_noise_levels`` in ``__init__`` and implement ``process_noise`` with
    ``Omega = self.omega * I``.
    """

    omega: float = 0.0
    gamma: float = 0.0
    sigma0: float = 0.0

    def set_noise_levels(
        self, process_noise: float, measurement_noise: float, initial_covariance: float
    ) -> None:
        """Store omega, gamma, varsigma_0; ``ValueError`` naming the first one not finite and >= 0."""
        for name, value in (
            ("process_noise", process_noise),
            ("measurement_noise", measurement_noise),
            ("initial_covariance", initial_covariance),
        ):
            check_sign(name, value, error=ValueError)
        self.omega = float(process_noise)
        self.gamma = float(measurement_noise)
        self.sigma0 = float(initial_covariance)

    def measurement_noise(self, k: int, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(D, Gamma) = (I_n, gamma I_n)."""
        return np.eye(self.state_dim), self.gamma * np.eye(self.state_dim)

    def initial_covariance(self) -> np.ndarray:
        """Sigma_0 = varsigma_0 I_n."""
        return self.sigma0 * np.eye(self.state_dim)
