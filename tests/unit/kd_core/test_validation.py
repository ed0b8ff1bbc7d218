"""Range and sign checks: the exact messages (callers' tests match on them) and NaN/inf handling."""

from __future__ import annotations

import math

import pytest

from kd_core.errors import InvalidMotion, KdError
from kd_core.validation import check_range, check_sign, range_problem, sign_problem


@pytest.mark.parametrize("value", [0.0, 0.5, 1.0, 0, 1])
def test_range_accepts_the_closed_interval(value: float) -> None:
    assert range_problem("x", value, 0.0, 1.0) is None
    check_range("x", value, 0.0, 1.0)


@pytest.mark.parametrize(
    ("args", "unit", "message"),
    [
        (("lockstep_wait_sec", 61.0, 0.0, 60.0), "", "lockstep_wait_sec=61.0 must be in [0.0, 60.0]"),
        (("iterations", 0, 1, 50), "", "iterations=0 must be in [1, 50]"),
        (("time_step", 0.6, 0.01, 0.5), "s", "time_step=0.6 must be in [0.01, 0.5] s"),
        (("surface_margin", -0.1, 0, 0.2), "m", "surface_margin=-0.1 must be in [0, 0.2] m"),
        (("x", math.nan, 0.0, 1.0), "", "x=nan must be in [0.0, 1.0]"),
        (("x", math.inf, 0.0, 1.0), "", "x=inf must be in [0.0, 1.0]"),
    ],
)
def test_range_messages(args: tuple, unit: str, message: str) -> None:  # type: ignore[type-arg]
    assert range_problem(*args, unit=unit) == message
    with pytest.raises(KdError) as info:
        check_range(*args, unit=unit)
    assert str(info.value) == message
    with pytest.raises(InvalidMotion):
        check_range(*args, unit=unit, error=InvalidMotion)


@pytest.mark.parametrize(
    ("value", "strict", "message"),
    [
        (0.0, False, None),
        (2.5, False, None),
        (2.5, True, None),
        (0.0, True, "w=0.0 must be finite and > 0"),
        (-1.0, False, "w=-1.0 must be finite and >= 0"),
        (math.nan, False, "w=nan must be finite and >= 0"),
        (math.inf, True, "w=inf must be finite and > 0"),
    ],
)
def test_sign(value: float, strict: bool, message: str | None) -> None:
    assert sign_problem("w", value, strict=strict) == message
    if message is None:
        check_sign("w", value, strict=strict, error=ValueError)
    else:
        with pytest.raises(ValueError, match=message.replace("(", r"\(")):
            check_sign("w", value, strict=strict, error=ValueError)
