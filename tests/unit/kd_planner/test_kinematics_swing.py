"""Swing references: smooth profiles with zero end velocity/acceleration, apex, via points, SO(3)."""

from __future__ import annotations

import numpy as np
import pytest

from kd_planner.kinematics.swing import (
    FREE,
    STANCE,
    SWING,
    build_effector_references,
    minimum_jerk,
    minimum_jerk_derivatives,
    swing_bump,
    swing_bump_derivatives,
    swing_position,
)

FD_STEP = 1e-6
FD_TOL = 1e-6


@pytest.mark.parametrize(
    ("f", "df"), [(minimum_jerk, minimum_jerk_derivatives), (swing_bump, swing_bump_derivatives)]
)
def test_profile_derivatives_match_finite_differences(f, df) -> None:
    s = np.linspace(0.01, 0.99, 37)
    d1, d2 = df(s)
    fd1 = (f(s + FD_STEP) - f(s - FD_STEP)) / (2 * FD_STEP)
    fd2 = (df(s + FD_STEP)[0] - df(s - FD_STEP)[0]) / (2 * FD_STEP)
    np.testing.assert_allclose(d1, fd1, atol=FD_TOL)
    np.testing.assert_allclose(d2, fd2, atol=1e-5)


def test_profiles_have_zero_velocity_and_acceleration_at_lift_off_and_touch_down() -> None:
    for df in (minimum_jerk_derivatives, swing_bump_derivatives):
        d1, d2 = df(np.array([0.0, 1.0]))
        np.testing.assert_allclose(d1, 0.0, atol=1e-12)
        np.testing.assert_allclose(d2, 0.0, atol=1e-12)
    np.testing.assert_allclose(minimum_jerk(np.array([0.0, 0.5, 1.0])), [0.0, 0.5, 1.0])
    np.testing.assert_allclose(swing_bump(np.array([0.0, 0.5, 1.0])), [0.0, 1.0, 0.0])


def test_swing_apex_is_height_above_the_higher_contact() -> None:
    start, end = np.array([0.0, 0.0, 0.0]), np.array([0.3, 0.0, 0.15])
    p = swing_position(np.array([0.0, 0.5, 1.0]), start, end, 0.07)
    np.testing.assert_allclose(p[0], start, atol=1e-12)
    np.testing.assert_allclose(p[2], end, atol=1e-12)
    assert p[1, 2] == pytest.approx(0.15 + 0.07)
    s = np.linspace(0.0, 1.0, 201)
    path = swing_position(s, start, end, 0.07)
    # Never below the straight line between the contacts.
    assert np.all(path[:, 2] >= start[2] + minimum_jerk(s) * (end[2] - start[2]) - 1e-12)


def test_via_points_are_passed_exactly_with_smooth_ends() -> None:
    start, end = np.array([0.0, 0.0, 0.0]), np.array([0.2, 0.1, 0.0])
    via = [(0.3, np.array([0.05, 0.0, 0.12])), (0.7, np.array([0.16, 0.1, 0.08]))]
    p = swing_position(np.array([0.3, 0.7]), start, end, 0.05, via)
    np.testing.assert_allclose(p, [via[0][1], via[1][1]], atol=1e-12)
    # zero velocity at the ends (finite differences of the path)
    h = 1e-4
    for s0 in (0.0, 1.0):
        a = swing_position(np.array([s0]), start, end, 0.05, via)
        b = swing_position(np.array([min(max(s0 + (h if s0 == 0 else -h), 0), 1)]), start, end, 0.05, via)
        assert np.linalg.norm(b - a) / h < 1e-6


def test_effector_references_modes_stance_swing_free() -> None:
    times = np.linspace(0.0, 1.0, 11)
    active = np.zeros((11, 2), dtype=bool)
    active[:3, 0] = True  # stance 0..2, swing 3..6, stance 7..10
    active[7:, 0] = True
    active[:5, 1] = True  # stance then free (never lands again)
    stance_pos = np.zeros((11, 2, 3))
    stance_pos[:, 0] = [0.0, 0.0, 0.0]
    stance_pos[7:, 0] = [0.2, 0.0, 0.0]
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (11, 2, 1))
    yaw = np.array([0.0, 0.0, np.sin(0.25), np.cos(0.25)])
    quat[7:, 0] = yaw
    refs = build_effector_references(
        ("A", "B"), times, active, stance_pos, quat, np.zeros((2, 3)), quat[0], np.array([0.05, 0.05])
    )
    assert refs.modes[:, 0].tolist() == [STANCE] * 3 + [SWING] * 4 + [STANCE] * 4
    assert refs.modes[:, 1].tolist() == [STANCE] * 5 + [FREE] * 6
    np.testing.assert_allclose(refs.positions[7:, 0], [[0.2, 0.0, 0.0]] * 4)
    assert np.all(refs.positions[3:7, 0, 2] > 0.0)
    np.testing.assert_allclose(np.linalg.norm(refs.orientations, axis=2), 1.0, atol=1e-12)
    # yaw angle grows monotonically along the swing (slerp on SO(3))
    angles = 2 * np.arctan2(refs.orientations[2:8, 0, 2], refs.orientations[2:8, 0, 3])
    assert np.all(np.diff(angles) >= -1e-12) and angles[-1] == pytest.approx(0.5)
    assert refs.segments[0] == ((0, 2), (7, 10))
