r"""End-effector reference trajectories: stance held, smooth swings in between.

Per effector and knot the reference is one of three modes:

- ``STANCE``: the knot is in contact (``contact_active`` of the centroidal
  plan, i.e. what the dynamics optimizer put wrenches on); the reference is the
  planned contact pose of that stance segment, held fixed.
- ``SWING``: between the last stance knot of one segment (lift-off, time t_a)
  and the first of the next (touch-down, t_b), and before the first contact
  (from the pose at q0). With s = (t - t_a) / (t_b - t_a) and the
  minimum-jerk blend sigma(s) = 10 s^3 - 15 s^4 + 6 s^5,

      p(s) = p_a + sigma(s) (p_b - p_a) + beta(s) (H + |z_b - z_a| / 2) e_z,
      beta(s) = 64 s^3 (1 - s)^3,

  so that p(1/2) is H above the higher contact; sigma and beta have zero first
  and second derivatives at s = 0 and s = 1 (zero velocity and acceleration at
  lift-off and touch-down). With via points (t_i, w_i) inside the swing the
  apex bump is replaced by a correction that passes exactly through them:
  p(s) = p_a + sigma(s)(p_b - p_a) + (s (1 - s))^3 sum_i c_i L_i(s), with L_i
  the Lagrange polynomials on the via parameters s_i, which keeps the zero
  end derivatives. Orientations follow slerp(R_a, R_b, sigma(s)) on SO(3).
- ``FREE``: after the last contact of an effector, or for an effector that
  never makes contact: not tracked (the posture regularization holds it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kd_core.plan import slerp

STANCE = 0
SWING = 1
FREE = 2


def minimum_jerk(s: np.ndarray | float) -> np.ndarray:
    """sigma(s) = 10 s^3 - 15 s^4 + 6 s^5 on s in [0, 1] (clamped)."""
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    return np.asarray(s**3 * (10.0 - 15.0 * s + 6.0 * s**2))


def minimum_jerk_derivatives(s: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """First and second derivatives of ``minimum_jerk`` with respect to s."""
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    return np.asarray(30.0 * s**2 * (1.0 - s) ** 2), np.asarray(60.0 * s * (1.0 - s) * (1.0 - 2.0 * s))


def swing_bump(s: np.ndarray | float) -> np.ndarray:
    """beta(s) = 64 s^3 (1 - s)^3: 1 at s = 1/2, zero value/slope/curvature at 0 and 1."""
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    return np.asarray(64.0 * s**3 * (1.0 - s) ** 3)


def swing_bump_derivatives(s: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """First and second derivatives of ``swing_bump`` with respect to s."""
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    d1 = 192.0 * s**2 * (1.0 - s) ** 2 * (1.0 - 2.0 * s)
    d2 = 384.0 * s * (1.0 - s) * (1.0 - 5.0 * s + 5.0 * s**2)
    return np.asarray(d1), np.asarray(d2)


def swing_position(
    s: np.ndarray,
    start: np.ndarray,
    end: np.ndarray,
    height: float,
    via: list[tuple[float, np.ndarray]] | None = None,
) -> np.ndarray:
    """(n, 3) swing positions at parameters s (n,), see the module docstring."""
    s = np.asarray(s, dtype=float).reshape(-1)
    sigma = minimum_jerk(s)[:, None]
    base = start + sigma * (end - start)
    if not via:
        lift = height + 0.5 * abs(float(end[2] - start[2]))
        base[:, 2] += swing_bump(s) * lift
        return base
    nodes = np.array([sv for sv, _ in via])
    targets = np.array([w for _, w in via])
    at_nodes = start + minimum_jerk(nodes)[:, None] * (end - start)
    coeffs = (targets - at_nodes) / ((nodes * (1.0 - nodes)) ** 3)[:, None]
    window = (s * (1.0 - s)) ** 3
    for i, si in enumerate(nodes):
        lagrange = np.ones_like(s)
        for j, sj in enumerate(nodes):
            if j != i:
                lagrange *= (s - sj) / (si - sj)
        base += (window * lagrange)[:, None] * coeffs[i]
    return base


@dataclass(frozen=True)
class EffectorReferences:
    """Per-knot references of every effector (E axis in ``effectors`` order).

    Attributes:
        effectors: names.
        positions: (N, E, 3) [m]; orientations: (N, E, 4) quaternions (x, y, z, w).
        modes: (N, E) int, STANCE / SWING / FREE.
        segments: per effector the (first_knot, last_knot) of each stance segment.
    """

    effectors: tuple[str, ...]
    positions: np.ndarray
    orientations: np.ndarray
    modes: np.ndarray
    segments: tuple[tuple[tuple[int, int], ...], ...]


def _segments(active: np.ndarray) -> list[tuple[int, int]]:
    out = []
    start = None
    for k, a in enumerate(active):
        if a and start is None:
            start = k
        if not a and start is not None:
            out.append((start, k - 1))
            start = None
    if start is not None:
        out.append((start, len(active) - 1))
    return out


def build_effector_references(
    effectors: tuple[str, ...],
    times: np.ndarray,
    active: np.ndarray,
    stance_positions: np.ndarray,
    stance_orientations: np.ndarray,
    initial_positions: np.ndarray,
    initial_orientations: np.ndarray,
    heights: np.ndarray,
    via_points: dict[str, tuple[tuple[float, float, float, float], ...]] | None = None,
) -> EffectorReferences:
    """Build stance and swing references (module docstring).

    Args:
        effectors: E names; times: (N,) knot times [s]; active: (N, E) bool.
        stance_positions, stance_orientations: (N, E, 3), (N, E, 4) planned contact
            poses (read at the stance knots; the first stance knot of a segment
            defines the held pose).
        initial_positions, initial_orientations: (E, 3), (E, 4) poses at q0.
        heights: (E,) swing apex heights [m].
        via_points: effector -> (t, x, y, z) points the swing passes through.
    """
    n, e_count = active.shape
    positions = np.zeros((n, e_count, 3))
    orientations = np.zeros((n, e_count, 4))
    modes = np.full((n, e_count), FREE, dtype=int)
    all_segments = []
    for e, name in enumerate(effectors):
        segs = _segments(active[:, e])
        all_segments.append(tuple(segs))
        via = [(float(p[0]), np.array(p[1:], dtype=float)) for p in (via_points or {}).get(name, ())]
        poses = []
        for a, b in segs:
            pos = stance_positions[a, e].copy()
            quat = stance_orientations[a, e] / np.linalg.norm(stance_orientations[a, e])
            positions[a : b + 1, e] = pos
            orientations[a : b + 1, e] = quat
            modes[a : b + 1, e] = STANCE
            poses.append((a, b, pos, quat))
        # Swings: from q0 to the first contact, then between consecutive contacts.
        legs: list[tuple[int, int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        if poses and poses[0][0] > 0:
            legs.append(
                (0, poses[0][0], initial_positions[e], initial_orientations[e], poses[0][2], poses[0][3])
            )
        for (_, b0, p0, r0), (a1, _, p1, r1) in zip(poses, poses[1:]):
            legs.append((b0, a1, p0, r0, p1, r1))
        for k0, k1, p0, r0, p1, r1 in legs:
            t0, t1 = float(times[k0]), float(times[k1])
            ks = np.arange(k0 + 1, k1)
            if ks.size == 0:
                continue
            s = (times[ks] - t0) / (t1 - t0)
            inside = [((t - t0) / (t1 - t0), w) for t, w in via if t0 < t < t1]
            positions[ks, e] = swing_position(s, p0, p1, float(heights[e]), inside)
            sig = minimum_jerk(s)
            orientations[ks, e] = np.array([slerp(r0, r1, float(x)) for x in sig])
            modes[ks, e] = SWING
        # FREE knots keep the last known pose (for reporting only).
        last_pos, last_quat = initial_positions[e], initial_orientations[e]
        for k in range(n):
            if modes[k, e] == FREE:
                positions[k, e] = last_pos
                orientations[k, e] = last_quat
            else:
                last_pos, last_quat = positions[k, e], orientations[k, e]
    return EffectorReferences(
        effectors=tuple(effectors),
        positions=positions,
        orientations=orientations,
        modes=modes,
        segments=tuple(all_segments),
    )
