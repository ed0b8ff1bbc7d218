r"""Terrain made of convex planar surfaces.

A ``Surface`` is a convex polygon given by its vertices, counter-clockwise when
seen from the side its normal points to. Membership of a point p follows the
half-space form of thesis eq. (13):

    n^T p = d            (on the plane)
    A p <= b             (inside every edge, A = rows (n x e_i)^T ... )

where each edge e_i = v_{i+1} - v_i contributes the inequality
(n x e_i)^T (p - v_i) >= 0, i.e. the point is to the left of the edge.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from kd_core.errors import InvalidSurface

_PLANAR_TOL = 1e-6


@dataclass(frozen=True)
class Surface:
    """A convex planar contact surface.

    Attributes:
        name: unique name inside its terrain.
        vertices: (n, 3) counter-clockwise around ``normal`` [m], world frame.
        friction: Coulomb friction coefficient mu >= 0.
    """

    name: str
    vertices: np.ndarray  # (n, 3)
    friction: float = 0.7
    normal: np.ndarray = field(init=False, repr=False)  # (3,)
    offset: float = field(init=False, repr=False)  # d in n^T p = d
    rotation: np.ndarray = field(init=False, repr=False)  # (3, 3) cols t1, t2, n
    A: np.ndarray = field(init=False, repr=False)  # (n, 3)
    b: np.ndarray = field(init=False, repr=False)  # (n,)

    def __post_init__(self) -> None:
        vertices = np.array(self.vertices, dtype=float)
        if vertices.ndim != 2 or vertices.shape[1] != 3:
            raise InvalidSurface(
                f"surface {self.name!r}: vertices must have shape (n, 3), got {vertices.shape}"
            )
        if vertices.shape[0] < 3:
            raise InvalidSurface(f"surface {self.name!r}: needs at least 3 vertices, got {vertices.shape[0]}")
        if not np.all(np.isfinite(vertices)):
            raise InvalidSurface(f"surface {self.name!r}: vertices must be finite")
        if not np.isfinite(self.friction) or self.friction < 0.0:
            raise InvalidSurface(f"surface {self.name!r}: friction={self.friction} must be finite and >= 0")
        centroid = vertices.mean(axis=0)
        # Newell's method: robust polygon normal, orientation from the vertex order.
        normal = np.zeros(3)
        n = vertices.shape[0]
        for i in range(n):
            normal += np.cross(vertices[i] - centroid, vertices[(i + 1) % n] - centroid)
        area2 = np.linalg.norm(normal)
        if area2 < 1e-12:
            raise InvalidSurface(f"surface {self.name!r}: vertices are collinear (zero area)")
        normal /= area2
        distances = (vertices - centroid) @ normal
        if np.max(np.abs(distances)) > _PLANAR_TOL * max(1.0, np.ptp(vertices)):
            raise InvalidSurface(
                f"surface {self.name!r}: vertices are not coplanar "
                f"(max distance to plane {np.max(np.abs(distances)):.3g} m)"
            )
        if normal[2] < 0.0:
            raise InvalidSurface(
                f"surface {self.name!r}: vertices must be counter-clockwise seen from above "
                f"(normal {np.round(normal, 3).tolist()} points down)"
            )
        edges = np.roll(vertices, -1, axis=0) - vertices
        lengths = np.linalg.norm(edges, axis=1)
        if np.min(lengths) < 1e-9:
            i = int(np.argmin(lengths))
            raise InvalidSurface(
                f"surface {self.name!r}: vertices {i} and {(i + 1) % n} coincide; give each corner once"
            )
        inward = np.cross(normal, edges)  # points to the interior for a CCW convex polygon
        inward /= np.linalg.norm(inward, axis=1, keepdims=True)
        for i in range(n):
            others = vertices - vertices[i]
            if np.min(others @ inward[i]) < -_PLANAR_TOL:
                raise InvalidSurface(
                    f"surface {self.name!r}: vertices are not a convex polygon in "
                    f"counter-clockwise order (vertex {i})"
                )
        tangent1 = edges[0] - (edges[0] @ normal) * normal
        tangent1 /= np.linalg.norm(tangent1)
        tangent2 = np.cross(normal, tangent1)
        object.__setattr__(self, "vertices", vertices)
        object.__setattr__(self, "normal", normal)
        object.__setattr__(self, "offset", float(normal @ centroid))
        object.__setattr__(self, "rotation", np.column_stack([tangent1, tangent2, normal]))
        object.__setattr__(self, "A", -inward)
        object.__setattr__(self, "b", -np.einsum("ij,ij->i", inward, vertices))

    @property
    def centroid(self) -> np.ndarray:
        """Mean of the vertices [m]."""
        return self.vertices.mean(axis=0)

    def contains(self, point: Sequence[float], tolerance: float = 1e-6) -> bool:
        """True if ``point`` lies on the plane and inside the polygon (13)."""
        p = np.asarray(point, dtype=float)
        on_plane = abs(float(self.normal @ p) - self.offset) <= tolerance
        return bool(on_plane and np.all(self.A @ p <= self.b + tolerance))

    def project(self, point: Sequence[float]) -> np.ndarray:
        """Orthogonal projection of ``point`` onto the plane of the surface [m]."""
        p = np.asarray(point, dtype=float)
        return p - (float(self.normal @ p) - self.offset) * self.normal

    def height_at(self, x: float, y: float) -> float:
        """z of the plane at (x, y) [m] (the normal is never horizontal)."""
        n = self.normal
        return float((self.offset - n[0] * x - n[1] * y) / n[2])


@dataclass(frozen=True)
class Terrain:
    """An ordered collection of surfaces with unique names."""

    surfaces: tuple[Surface, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "surfaces", tuple(self.surfaces))
        names = [s.name for s in self.surfaces]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise InvalidSurface(f"terrain: surface names must be unique, repeated: {duplicates}")

    def __len__(self) -> int:
        return len(self.surfaces)

    def __iter__(self):  # type: ignore[no-untyped-def]
        return iter(self.surfaces)

    def names(self) -> list[str]:
        return [s.name for s in self.surfaces]

    def surface(self, name: str) -> Surface:
        """The surface called ``name``; ``KeyError`` lists the valid names."""
        for s in self.surfaces:
            if s.name == name:
                return s
        raise KeyError(f"unknown surface {name!r}; valid: {self.names()}")

    def surfaces_containing(self, point: Sequence[float], tolerance: float = 1e-4) -> list[Surface]:
        return [s for s in self.surfaces if s.contains(point, tolerance)]

    @staticmethod
    def from_dicts(items: Iterable[dict]) -> Terrain:
        """Build from ``[{name, vertices, friction}]`` (motion files)."""
        surfaces = []
        for i, item in enumerate(items):
            if "vertices" not in item:
                raise InvalidSurface(f"terrain surface #{i}: missing key 'vertices'")
            surfaces.append(
                Surface(
                    name=str(item.get("name", f"surface_{i}")),
                    vertices=np.asarray(item["vertices"], dtype=float),
                    friction=float(item.get("friction", 0.7)),
                )
            )
        return Terrain(tuple(surfaces))

    def to_dicts(self) -> list[dict]:
        return [
            {"name": s.name, "vertices": s.vertices.tolist(), "friction": s.friction} for s in self.surfaces
        ]

    @staticmethod
    def flat_ground(size: float = 20.0, friction: float = 0.7, height: float = 0.0) -> Terrain:
        """A single square surface centred at the origin."""
        h = size / 2.0
        vertices = np.array([[-h, -h, height], [h, -h, height], [h, h, height], [-h, h, height]])
        return Terrain((Surface("ground", vertices, friction),))
