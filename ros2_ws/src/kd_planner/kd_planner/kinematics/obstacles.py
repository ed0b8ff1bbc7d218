r"""Obstacles and the per-effector projection of Sec. 4.2.3 (the z-update (19a)).

An obstacle is a set O of the world; the non-penetration constraint of an
effector point p (a sphere of radius rho_e around the frame origin) is

    D(O, p) >= rho_e + margin,

with D the signed distance (negative inside). For a sphere (centre c, radius R)
D = ||p - c|| - R; for an axis-aligned box (centre c, half sizes s), with
d = |p - c| - s,  D = ||max(d, 0)|| + min(max_i d_i, 0).

The z-update (19a) of one effector is the small nonconvex problem

    min_{z_t}  sum_t ||z_t - y_t||^2 + lambda sum_t ||z_{t+1} - 2 z_t + z_{t-1}||^2
               + mu sum_{t,O} max(0, rho_e + margin - D(O, z_t))^2,

y_t = x_t - u_t the whole-body effector positions shifted by the scaled duals.
The smoothness term (the same second difference that the whole body pays in
(18a)) keeps the projected path smooth, and the exterior penalty with a large
mu replaces the indicator function g_i; it is solved by L-BFGS (scipy) with the
analytic gradient, then the points still closer than the clearance are pushed
out along the distance gradient so that z is exactly feasible.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import minimize

from kd_core.errors import InvalidMotion


@dataclass(frozen=True)
class Obstacle:
    """A box (axis-aligned, ``half_size``) or a sphere (``radius``) in the world frame [m]."""

    kind: str
    center: tuple[float, float, float]
    half_size: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = 0.0
    name: str = ""

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance D [m] of (n, 3) points (negative inside)."""
        p = np.atleast_2d(points) - np.asarray(self.center)
        if self.kind == "sphere":
            return np.linalg.norm(p, axis=1) - self.radius
        d = np.abs(p) - np.asarray(self.half_size)
        outside = np.linalg.norm(np.maximum(d, 0.0), axis=1)
        inside = np.minimum(d.max(axis=1), 0.0)
        return outside + inside

    def distance_gradient(self, points: np.ndarray) -> np.ndarray:
        """(n, 3) gradient of ``distance`` with respect to the points (unit vectors)."""
        p = np.atleast_2d(points) - np.asarray(self.center)
        if self.kind == "sphere":
            norm = np.linalg.norm(p, axis=1, keepdims=True)
            return np.where(norm > 1e-12, p / np.maximum(norm, 1e-12), np.array([0.0, 0.0, 1.0]))
        s = np.asarray(self.half_size)
        d = np.abs(p) - s
        sign = np.where(p >= 0.0, 1.0, -1.0)
        grad = np.zeros_like(p)
        for i in range(p.shape[0]):
            pos = np.maximum(d[i], 0.0)
            norm = np.linalg.norm(pos)
            if norm > 1e-12:
                grad[i] = sign[i] * pos / norm
            else:
                k = int(np.argmax(d[i]))
                grad[i, k] = sign[i, k]
        return grad


def obstacle_from_dict(item: Any, index: int = 0) -> Obstacle:
    """Parse ``{type: box, center: [x,y,z], half_size: [a,b,c]}`` or ``{type: sphere, center, radius}``."""
    where = f"kinematics.obstacles[{index}]"
    if not isinstance(item, dict):
        raise InvalidMotion(f"{where}: expected a mapping, got {item!r}")
    kind = item.get("type")
    valid = {"box": {"type", "center", "half_size", "name"}, "sphere": {"type", "center", "radius", "name"}}
    if kind not in valid:
        raise InvalidMotion(f"{where}: type={kind!r}; valid types: {sorted(valid)}")
    unknown = set(item) - valid[kind]
    if unknown:
        raise InvalidMotion(f"{where}: unknown keys {sorted(unknown)}; valid keys: {sorted(valid[kind])}")
    center = _vector(where, "center", item.get("center"))
    name = str(item.get("name", f"obstacle_{index}"))
    if kind == "box":
        half = _vector(where, "half_size", item.get("half_size"))
        if min(half) <= 0.0:
            raise InvalidMotion(f"{where}: half_size={list(half)} must be > 0")
        return Obstacle("box", center, half_size=half, name=name)
    radius = item.get("radius")
    if isinstance(radius, bool) or not isinstance(radius, int | float) or not (0.0 < radius < 100.0):
        raise InvalidMotion(f"{where}: radius={radius!r} must be a number in (0, 100) m")
    return Obstacle("sphere", center, radius=float(radius), name=name)


def _vector(where: str, key: str, value: Any) -> tuple[float, float, float]:
    try:
        out = tuple(float(x) for x in value)
    except (TypeError, ValueError) as exc:
        raise InvalidMotion(f"{where}.{key}: expected 3 numbers, got {value!r}") from exc
    if len(out) != 3 or not all(np.isfinite(out)):
        raise InvalidMotion(f"{where}.{key}: expected 3 finite numbers, got {value!r}")
    return out  # type: ignore[return-value]


def clearance(obstacles: tuple[Obstacle, ...], points: np.ndarray) -> np.ndarray:
    """(n,) smallest signed distance of each point to any obstacle [m] (+inf if none)."""
    points = np.atleast_2d(points)
    if not obstacles:
        return np.full(points.shape[0], np.inf)
    return np.min([o.distance(points) for o in obstacles], axis=0)


def projection_objective(
    z_flat: np.ndarray,
    y: np.ndarray,
    obstacles: tuple[Obstacle, ...],
    clearance_m: float,
    smoothness: float,
    penalty: float,
    fixed: np.ndarray,
) -> tuple[float, np.ndarray]:
    """Objective of the z-update (19a) and its analytic gradient (see module docstring).

    Args:
        z_flat: (3 n,) candidate points; y: (n, 3) targets x - u.
        fixed: (n,) bool, points that must stay at y (stance or free knots);
            their gradient is zeroed so L-BFGS never moves them.
    """
    z = z_flat.reshape(-1, 3)
    diff = z - y
    value = float(np.sum(diff**2))
    grad = 2.0 * diff
    if z.shape[0] >= 3 and smoothness > 0.0:
        dd = z[2:] - 2.0 * z[1:-1] + z[:-2]
        value += smoothness * float(np.sum(dd**2))
        g = 2.0 * smoothness * dd
        grad[2:] += g
        grad[1:-1] -= 2.0 * g
        grad[:-2] += g
    for o in obstacles:
        violation = np.maximum(clearance_m - o.distance(z), 0.0)
        if np.any(violation > 0.0):
            value += penalty * float(np.sum(violation**2))
            grad -= 2.0 * penalty * violation[:, None] * o.distance_gradient(z)
    grad[fixed] = 0.0
    return value, grad.ravel()


def project_effector_path(
    y: np.ndarray,
    obstacles: tuple[Obstacle, ...],
    clearance_m: float,
    fixed: np.ndarray,
    smoothness: float = 1.0,
    penalty: float = 1e6,
) -> np.ndarray:
    """Solve the z-update (19a) of one effector by L-BFGS; returns (n, 3) feasible points.

    Points with ``fixed`` (stance knots) are returned unchanged.
    """
    y = np.asarray(y, dtype=float)
    if not obstacles or np.all(clearance(obstacles, y) >= clearance_m):
        return y.copy()
    result = minimize(
        projection_objective,
        y.ravel(),
        args=(y, obstacles, clearance_m, smoothness, penalty, fixed),
        jac=True,
        method="L-BFGS-B",
        options={"maxiter": 500, "gtol": 1e-10, "ftol": 1e-14},
    )
    z = result.x.reshape(-1, 3)
    z[fixed] = y[fixed]
    # The exterior penalty leaves violations of order 1/mu: push the last bit out exactly.
    for _ in range(20):
        worst = None
        for o in obstacles:
            gap = clearance_m - o.distance(z)
            mask = (gap > 0.0) & ~fixed
            if np.any(mask):
                z[mask] += (gap[mask] + 1e-6)[:, None] * o.distance_gradient(z[mask])
                worst = True
        if worst is None:
            break
    return z
