r"""Errors of the gain designer (subclasses of ``kd_core.errors.KdError``)."""

from __future__ import annotations

from kd_core.errors import InvalidPlan, KdError

__all__ = ["InvalidCovariance", "InvalidPlan", "RiskSensitiveBreakdown"]


class InvalidCovariance(KdError):
    """A noise or estimate covariance that is not a finite symmetric PSD matrix of the right size."""


class RiskSensitiveBreakdown(KdError):
    r"""The risk-sensitive problem has no solution for this sigma (neurotic breakdown).

    Raised when :math:`I - \sigma \Sigma^w_k{}^{1/2} S_{k+1} \Sigma^w_k{}^{1/2}` stops being positive
    definite at some knot: the exponential cost (24) has infinite expectation there.

    Attributes:
        sigma: the requested risk sensitivity.
        sigma_max: the largest admissible value found (bisection on the same linearization).
        knot: the knot where the breakdown was first detected.
    """

    def __init__(self, message: str, sigma: float, sigma_max: float, knot: int) -> None:
        super().__init__(message)
        self.sigma = sigma
        self.sigma_max = sigma_max
        self.knot = knot
