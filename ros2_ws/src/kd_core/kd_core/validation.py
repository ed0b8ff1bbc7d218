"""Checks of scalar settings that name the field and the valid range (STYLE.md §6).

Two forms of each check: ``*_problem`` returns the message (or ``None`` when the value is
valid), for callers that answer with a reason (ROS parameter callbacks); ``check_*`` raises it
as ``error`` (a ``KdError`` subclass by default). A NaN is never valid. Values and bounds are
printed with ``str``, so a caller chooses how a bound reads by its type (``0`` or ``0.0``).
"""

from __future__ import annotations

import math

from kd_core.errors import KdError


def range_problem(name: str, value: float, low: float, high: float, *, unit: str = "") -> str | None:
    """``"<name>=<value> must be in [<low>, <high>][ <unit>]"`` unless ``low <= value <= high``."""
    if low <= value <= high:
        return None
    return f"{name}={value} must be in [{low}, {high}]" + (f" {unit}" if unit else "")


def check_range(
    name: str, value: float, low: float, high: float, *, unit: str = "", error: type[Exception] = KdError
) -> None:
    """Raise ``error(range_problem(...))`` unless ``low <= value <= high``."""
    problem = range_problem(name, value, low, high, unit=unit)
    if problem is not None:
        raise error(problem)


def sign_problem(name: str, value: float, *, strict: bool = False) -> str | None:
    """``"<name>=<value> must be finite and >= 0"`` (``> 0`` when ``strict``) unless it is."""
    if math.isfinite(value) and (value > 0.0 if strict else value >= 0.0):
        return None
    return f"{name}={value} must be finite and {'>' if strict else '>='} 0"


def check_sign(name: str, value: float, *, strict: bool = False, error: type[Exception] = KdError) -> None:
    """Raise ``error(sign_problem(...))`` unless ``value`` is finite and >= 0 (> 0 when ``strict``)."""
    problem = sign_problem(name, value, strict=strict)
    if problem is not None:
        raise error(problem)
