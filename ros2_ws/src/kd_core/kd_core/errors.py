"""Exceptions shared by every kd package.

One base class, ``KdError``; each subclass names a kind of failure so callers
(and services) can answer ``success=false`` with a precise message.
"""

from __future__ import annotations


class KdError(Exception):
    """Base class of every error raised by the kd stack on purpose."""


class UnknownRobot(KdError):
    """A robot name that is not in the registry."""


class InvalidSurface(KdError):
    """Surface vertices that do not form a convex planar polygon."""


class InvalidPlan(KdError):
    """A contact plan, motion plan or gains object that is inconsistent."""


class InvalidMotion(KdError):
    """A motion file or motion request that violates the schema."""


class InfeasibleProblem(KdError):
    """An optimization problem with no solution; carries the solver status."""

    def __init__(self, message: str, status: str = "") -> None:
        super().__init__(message)
        self.status = status


class SolverFailed(KdError):
    """A solver stopped without a usable answer; carries the solver status."""

    def __init__(self, message: str, status: str = "") -> None:
        super().__init__(message)
        self.status = status
