"""Affine expressions and the conic program builder (kd_planner.contacts.conic_program)."""

from __future__ import annotations

import numpy as np
import pytest

from kd_planner.contacts.conic_program import Affine, ConicProgramBuilder


def test_affine_arithmetic_matches_numpy() -> None:
    rng = np.random.default_rng(0)
    x = rng.normal(size=6)
    a = Affine.variables(range(3))
    b = Affine.variables(range(3, 6))
    M = rng.normal(size=(2, 3))
    c = rng.normal(size=3)
    expr = (a * 2.0 - b + c).transform(M)
    expected = M @ (2.0 * x[:3] - x[3:] + c)
    np.testing.assert_allclose(expr.value(x), expected, atol=1e-12)
    np.testing.assert_allclose((c - a).value(x), c - x[:3], atol=1e-12)
    np.testing.assert_allclose(a.dot(c).value(x), [c @ x[:3]], atol=1e-12)
    np.testing.assert_allclose(Affine.stack([a[0], b[1:3]]).value(x), [x[0], x[4], x[5]])
    with pytest.raises(ValueError, match="size mismatch"):
        _ = a + Affine.variables([0])


def test_builder_objective_and_constraints_are_those_declared() -> None:
    rng = np.random.default_rng(1)
    B = ConicProgramBuilder()
    x = B.add_variables("x", 3)
    t = B.add_variables("t", 1)
    z = B.add_variables("z", 2, binary=True)
    target = rng.normal(size=3)
    B.add_quadratic_cost(x - target, 2.5)
    B.add_linear_cost(t, 0.3)
    B.add_equality(x[0] + x[1] - 1.0)
    B.add_inequality(x[2] - 4.0)
    B.add_second_order_cone(t, x)
    B.add_quadratic_epigraph(t, x[0:2])
    B.add_group(z, exact=True)
    prog = B.build()
    point = rng.normal(size=prog.num_variables)
    xv, tv = point[:3], point[3]
    expected = 2.5 * np.sum((xv - target) ** 2) + 0.3 * tv
    assert prog.objective(point) == pytest.approx(expected, rel=1e-12, abs=1e-12)
    # the sum-of-squares form handed to SCIP is the same objective
    assert prog.F is not None and prog.g is not None and prog.q_linear is not None
    squares = float(np.sum((prog.F @ point + prog.g) ** 2) + prog.q_linear @ point + prog.c_linear)
    assert squares == pytest.approx(expected, rel=1e-12, abs=1e-12)
    # A feasible point has zero violation, an infeasible one the amount of its worst row.
    feasible = np.array([0.4, 0.6, 1.0, 5.0, 1.0, 0.0])
    assert prog.max_violation(feasible) == pytest.approx(0.0, abs=1e-12)
    bad = feasible.copy()
    bad[2] = 4.5  # x2 <= 4 violated by 0.5
    assert prog.max_violation(bad) == pytest.approx(0.5, abs=1e-12)
    assert prog.binaries.tolist() == [4, 5]
    assert prog.groups == [([0, 1], True)]
    b = prog.bounds_vector(np.array([1.0, 0.0]), np.array([1.0, 0.0]))
    np.testing.assert_allclose(b[prog.binary_upper_rows], [1.0, 0.0])
    np.testing.assert_allclose(b[prog.binary_lower_rows], [-1.0, -0.0])


def test_quadratic_epigraph_cone_is_exact() -> None:
    """||(2u, e - 1)|| <= e + 1  <=>  ||u||^2 <= e."""
    B = ConicProgramBuilder()
    u = B.add_variables("u", 2)
    e = B.add_variables("e", 1)
    B.add_quadratic_epigraph(e, u)
    prog = B.build()
    for uv, ev, ok in (([0.3, 0.4], 0.25, True), ([0.3, 0.4], 0.2499, False), ([1.0, 1.0], 3.0, True)):
        violation = prog.max_violation(np.array([*uv, ev]))
        assert (violation <= 1e-12) == ok
