"""Surfaces: normals, rotations, membership (13), and bad vertex sets."""

from __future__ import annotations

import numpy as np
import pytest

from kd_core import InvalidSurface, Surface, Terrain

SQUARE = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]])


def tilted(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    rotation = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])  # about x
    return SQUARE @ rotation.T + np.array([0.0, 0.0, 0.3])


def test_flat_surface_normal_rotation_and_membership() -> None:
    surface = Surface("floor", SQUARE, 0.8)
    assert np.allclose(surface.normal, [0.0, 0.0, 1.0])
    assert np.allclose(surface.rotation.T @ surface.rotation, np.eye(3))
    assert np.allclose(surface.rotation[:, 2], surface.normal)
    assert surface.contains([0.5, 0.5, 0.0])
    assert not surface.contains([1.5, 0.5, 0.0])
    assert not surface.contains([0.5, 0.5, 0.01])
    assert surface.height_at(0.2, 0.7) == pytest.approx(0.0)


@pytest.mark.parametrize("angle", [0.1, 0.4, -0.3])
def test_tilted_surface_membership_random_points(angle: float) -> None:
    surface = Surface("slope", tilted(angle))
    assert surface.normal[2] == pytest.approx(np.cos(angle))
    rng = np.random.default_rng(1)
    for _ in range(200):
        u, v = rng.uniform(-0.5, 1.5, 2)
        point = (
            surface.vertices[0]
            + u * (surface.vertices[1] - surface.vertices[0])
            + v * (surface.vertices[3] - surface.vertices[0])
        )
        inside = 0.0 <= u <= 1.0 and 0.0 <= v <= 1.0
        assert surface.contains(point, tolerance=1e-9) == inside
        off = point + 0.01 * surface.normal
        assert not surface.contains(off, tolerance=1e-9)
        assert surface.contains(surface.project(off), tolerance=1e-9) == inside


def test_halfspace_form_matches_contains() -> None:
    surface = Surface("tri", np.array([[0.0, 0.0, 0.1], [2.0, 0.0, 0.1], [0.0, 1.0, 0.1]]))
    assert np.all(surface.A @ surface.centroid < surface.b)
    assert surface.A.shape == (3, 3)


def test_too_few_vertices() -> None:
    with pytest.raises(InvalidSurface, match="at least 3 vertices"):
        Surface("bad", SQUARE[:2])


def test_non_coplanar() -> None:
    vertices = SQUARE.copy()
    vertices[2, 2] = 0.1
    with pytest.raises(InvalidSurface, match="not coplanar"):
        Surface("bad", vertices)


def test_repeated_vertex() -> None:
    vertices = np.vstack([SQUARE[:2], SQUARE[1:]])
    with pytest.raises(InvalidSurface, match="coincide"):
        Surface("bad", vertices)


def test_non_convex() -> None:
    dart = np.array([[0.0, 0.0, 0.0], [1.0, 0.5, 0.0], [2.0, 0.0, 0.0], [1.0, 2.0, 0.0]])
    with pytest.raises(InvalidSurface, match="convex"):
        Surface("bad", dart)


def test_clockwise_is_rejected() -> None:
    with pytest.raises(InvalidSurface, match="counter-clockwise"):
        Surface("bad", SQUARE[::-1])


def test_negative_friction_and_duplicates() -> None:
    with pytest.raises(InvalidSurface, match="friction"):
        Surface("bad", SQUARE, -0.1)
    with pytest.raises(InvalidSurface, match="unique"):
        Terrain((Surface("a", SQUARE), Surface("a", SQUARE)))


def test_terrain_dict_round_trip_and_lookup() -> None:
    terrain = Terrain((Surface("a", SQUARE, 0.5), Surface("b", tilted(0.2), 0.3)))
    again = Terrain.from_dicts(terrain.to_dicts())
    assert again.names() == ["a", "b"]
    assert np.allclose(again.surface("b").vertices, terrain.surface("b").vertices)
    assert [s.name for s in terrain.surfaces_containing([0.5, 0.5, 0.0])] == ["a"]
    with pytest.raises(KeyError, match="valid"):
        terrain.surface("c")
