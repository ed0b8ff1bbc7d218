"""Branch and bound over Clarabel relaxations (kd_planner.contacts.branch_and_bound)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from kd_planner.contacts.branch_and_bound import (
    BranchAndBoundSettings,
    solve_assignment,
    solve_branch_and_bound,
)
from kd_planner.contacts.conic_program import Affine, ConicProgramBuilder

GAP = 1e-6


def _assignment_problem(seed: int, groups: int = 3, options: int = 4):
    """Points chosen among random boxes (hull form), a quadratic chain cost and a SOC link."""
    rng = np.random.default_rng(seed)
    B = ConicProgramBuilder()
    centers = rng.uniform(-2, 2, size=(groups, options, 2))
    points = []
    for g in range(groups):
        z = B.add_variables(f"z{g}", options, binary=True)
        p = Affine.zeros(2)
        for o in range(options):
            P = B.add_variables(f"P{g}{o}", 2)
            lo, hi = centers[g, o] - 0.3, centers[g, o] + 0.3
            B.add_inequality(P - z[o].transform(hi.reshape(2, 1)))
            B.add_inequality(z[o].transform(lo.reshape(2, 1)) - P)
            p = p + P
        B.add_group(z, exact=True)
        points.append(p)
    B.add_quadratic_cost(points[0] - rng.uniform(-1, 1, 2), 1.0)
    for a, b in zip(points, points[1:]):
        B.add_quadratic_cost(b - a - 0.5, 1.0)
        B.add_second_order_cone(Affine.constant([3.5]), b - a)
    B.add_linear_cost(points[-1][0], 0.7)
    return B.build(), options


def _enumerate(program, options: int) -> float:
    best = np.inf
    groups = len(program.groups)
    for choice in itertools.product(range(options), repeat=groups):
        values = np.zeros(program.binaries.size)
        for g, c in enumerate(choice):
            values[program.groups[g][0][c]] = 1.0
        _, objective = solve_assignment(program, values)
        best = min(best, objective)
    return best


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_optimum_equals_enumeration(seed: int) -> None:
    program, options = _assignment_problem(seed)
    res = solve_branch_and_bound(program, BranchAndBoundSettings(absolute_gap=GAP, relative_gap=GAP))
    assert res.status == "optimal"
    best = _enumerate(program, options)
    assert res.objective == pytest.approx(best, abs=1e-5, rel=1e-5)
    assert res.bound <= res.objective + 1e-9
    assert res.gap <= GAP + 1e-9
    assert res.x is not None
    xb = res.x[program.binaries]
    np.testing.assert_allclose(xb, np.round(xb), atol=0)
    assert program.max_violation(res.x, program.bounds_vector(xb, xb)) < 1e-6


@pytest.mark.parametrize("seed", [4, 5])
def test_sos_branching_with_any_key_order_is_exact(seed: int) -> None:
    """The split of a group along its keys partitions the assignments whatever the order."""
    program, options = _assignment_problem(seed, groups=3, options=5)
    rng = np.random.default_rng(seed)
    program.group_keys = [list(rng.permutation(options).astype(float)) for _ in program.groups]
    res = solve_branch_and_bound(program, BranchAndBoundSettings(absolute_gap=GAP, relative_gap=GAP))
    assert res.status == "optimal"
    assert res.objective == pytest.approx(_enumerate(program, options), abs=1e-5, rel=1e-5)
    assert res.bound <= res.objective + 1e-9


def test_node_limit_returns_incumbent_with_gap() -> None:
    program, _ = _assignment_problem(5, groups=4, options=4)
    full = solve_branch_and_bound(program, BranchAndBoundSettings(absolute_gap=GAP, relative_gap=GAP))
    limited = solve_branch_and_bound(
        program, BranchAndBoundSettings(node_limit=2, absolute_gap=GAP, relative_gap=GAP)
    )
    assert full.nodes > 2
    assert limited.status == "node_limit"
    assert limited.nodes == 2
    assert limited.x is not None  # the rounding heuristic / dive found an incumbent
    assert limited.bound <= full.objective + 1e-7 <= limited.objective + 2e-7
    assert limited.gap == pytest.approx(
        (limited.objective - limited.bound) / max(1.0, abs(limited.objective)), rel=1e-9
    )


def test_time_limit_is_respected_and_flagged() -> None:
    program, _ = _assignment_problem(6, groups=4, options=4)
    res = solve_branch_and_bound(program, BranchAndBoundSettings(time_limit_sec=1e-9))
    assert res.status == "time_limit"
    assert res.nodes == 0


def test_infeasible_program() -> None:
    B = ConicProgramBuilder()
    z = B.add_variables("z", 2, binary=True)
    x = B.add_variables("x", 1)
    B.add_group(z, exact=True)
    # z0 => x >= 2, z1 => x >= 3, but x <= 1
    B.add_inequality(z[0] * 2.0 - x)
    B.add_inequality(z[1] * 3.0 - x)
    B.add_inequality(x - 1.0)
    B.add_quadratic_cost(x, 1.0)
    res = solve_branch_and_bound(B.build())
    assert res.status == "infeasible"
    assert res.x is None
    assert res.gap == np.inf


def test_relaxation_the_fast_solver_does_not_settle_is_solved_again_carefully() -> None:
    from kd_planner.contacts.branch_and_bound import _Relaxations

    program, _ = _assignment_problem(0)
    nb = program.binaries.size
    reference = _Relaxations(program, BranchAndBoundSettings()).solve(np.zeros(nb), np.ones(nb), 10.0)
    relax = _Relaxations(program, BranchAndBoundSettings())
    relax.settings.max_iter = 1  # the fast solver now stops at its iteration limit
    status, x, bound = relax.solve(np.zeros(nb), np.ones(nb), 10.0)
    assert relax.retries == 1
    assert status == reference[0] == "solved" and x is not None
    assert bound == pytest.approx(reference[2], abs=1e-6)
    assert program.max_violation(x) < 1e-6
