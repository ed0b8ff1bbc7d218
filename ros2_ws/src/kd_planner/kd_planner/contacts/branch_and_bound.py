r"""Branch and bound over Clarabel relaxations (thesis Sec. 3.3.2.3, method of [117]).

Solves a ``MixedIntegerConicProgram`` (convex except for x_i in {0,1}):

* **Bounds.** A node is a box lo <= x_B <= hi on the binaries. Its lower bound
  is the optimum of the convex relaxation in that box (solved by Clarabel; the
  smaller of the primal and dual objectives is kept, so a loosely converged
  relaxation never over-estimates the bound); any relaxation whose binaries
  are integral (within ``integrality_tolerance``) is an upper bound.
* **Search.** Best-bound selection from a heap of open nodes, with a
  depth-first dive after each selection: the child that agrees with the
  rounded relaxation is solved at once, the other child is pushed on the
  heap. Dives find incumbents early; best-bound keeps the proof short.
* **Branching.** The most undecided contact (largest 1 - max_r H_r, ties to
  the earliest contact, whose choice constrains every later one) is split
  SOS1-style: its surfaces, in the group's key order (along the walking
  direction), are cut where the relaxation's weight is halved, one child
  forbidding each side (the heavier side is dived into first). Unlike
  "H_r = 1 / H_r = 0" both children exclude the relaxed point, so both bounds
  rise (stepping stones: 156 nodes instead of > 1400 at the same gap).
  Strong branching on the first levels was measured too: fewer nodes, more
  relaxations in total, so it is not used.
* **Rounding heuristic.** At the root and at the start of every tenth dive, each
  group (one contact's surfaces) is rounded to its largest value and the
  convex problem with all binaries fixed is solved; a feasible result is an
  incumbent. Caller-supplied assignments (e.g. the previous sequential-convex
  iteration) are tried first the same way.
* **Warm start.** Clarabel 0.11 has no interior-point warm start of its
  iterates, so what carries over between nodes is the solver itself: one
  ``DefaultSolver`` whose right-hand side ``b`` is updated (``solver.update``)
  per node, keeping the symbolic KKT factorization and all allocations of the
  root. It runs without equilibration and iterative refinement; a relaxation
  it does not settle (anything but Solved / PrimalInfeasible) is solved again
  by a second, careful solver (see ``_Relaxations``).
* **Termination.** Stop when UB - LB <= max(abs_gap, rel_gap |UB|), or when
  the node or time limit is hit; the result then carries the best incumbent,
  the global bound (minimum over open nodes) and the gap, never hangs.
"""

from __future__ import annotations

import heapq
import itertools
import time
from collections.abc import Sequence
from dataclasses import dataclass

import clarabel
import numpy as np

from kd_planner.contacts.conic_program import MixedIntegerConicProgram

_SOLVED = {"Solved", "AlmostSolved"}
_INFEASIBLE = {"PrimalInfeasible", "AlmostPrimalInfeasible"}


@dataclass(frozen=True)
class BranchAndBoundSettings:
    """Limits and tolerances (gaps in objective units; times in seconds)."""

    absolute_gap: float = 1e-6
    relative_gap: float = 1e-4
    node_limit: int = 5000
    time_limit_sec: float = 60.0
    integrality_tolerance: float = 1e-5
    dive: bool = True
    rounding_heuristic: bool = True
    solver_tolerance: float = 1e-7
    solver_max_iter: int = 200


@dataclass(frozen=True)
class BranchAndBoundResult:
    """Outcome of ``solve_branch_and_bound``.

    Attributes:
        status: "optimal", "infeasible", "node_limit", "time_limit" or "failed"
            (no relaxation could be solved).
        x: (n,) best incumbent, None if no integral solution was found.
        objective: incumbent objective (inf if none).
        bound: global lower bound on the optimum.
        gap: relative gap (objective - bound) / max(1, |objective|) (inf if no incumbent).
        nodes: nodes whose relaxation was solved (heuristic solves not counted).
        relaxations: every convex solve, heuristic ones included.
        solve_sec: wall time.
        failed_nodes: relaxations Clarabel could not solve (numerical trouble).
    """

    status: str
    x: np.ndarray | None
    objective: float
    bound: float
    gap: float
    nodes: int
    relaxations: int
    solve_sec: float
    failed_nodes: int = 0
    root_bound: float = float("nan")


class _Relaxations:
    """Clarabel solvers reused for every box on the binaries: a fast one, and a careful one for
    the relaxations the fast one does not settle.

    The fast solver skips the equilibration and the iterative refinement of the KKT solves (the
    problem's variables are already scaled to O(1) by the formulation); it halves the time of a
    relaxation on the 8-contact scenarios with the same bounds. Its "Solved" and "PrimalInfeasible"
    answers are checked by Clarabel against the unscaled data with the full tolerances, so they are
    kept; anything else (AlmostSolved, AlmostPrimalInfeasible, numerical trouble, iteration limit)
    is solved again by the careful solver (equilibration and refinement on).
    """

    def __init__(self, program: MixedIntegerConicProgram, settings: BranchAndBoundSettings) -> None:
        self.program = program
        self.cones = []
        for kind, dim in program.cones:
            if kind == "zero":
                self.cones.append(clarabel.ZeroConeT(dim))
            elif kind == "nonneg":
                self.cones.append(clarabel.NonnegativeConeT(dim))
            else:
                self.cones.append(clarabel.SecondOrderConeT(dim))
        self.careful_settings = self._settings(settings)
        self.settings = self._settings(settings)
        self.settings.equilibrate_enable = False
        self.settings.iterative_refinement_enable = False
        self.solver = clarabel.DefaultSolver(
            program.P, program.q, program.A, program.b, self.cones, self.settings
        )
        self.careful: clarabel.DefaultSolver | None = None
        self.count = 0
        self.retries = 0

    @staticmethod
    def _settings(settings: BranchAndBoundSettings) -> clarabel.DefaultSettings:
        s = clarabel.DefaultSettings()
        s.verbose = False
        s.presolve_enable = False  # keeps every row, so b can be updated in place
        s.tol_gap_abs = settings.solver_tolerance
        s.tol_gap_rel = settings.solver_tolerance
        s.tol_feas = settings.solver_tolerance
        s.max_iter = settings.solver_max_iter
        # One thread: the relaxations are small, and Clarabel's thread pool costs more than it gains
        # (3x slower per solve on a loaded 2-core machine).
        s.max_threads = 1
        return s

    def _run(self, careful: bool, b: np.ndarray, time_left: float):
        if careful and self.careful is None:
            p = self.program
            self.careful = clarabel.DefaultSolver(p.P, p.q, p.A, p.b, self.cones, self.careful_settings)
        solver = self.careful if careful else self.solver
        assert solver is not None
        settings = self.careful_settings if careful else self.settings
        settings.time_limit = max(time_left, 1e-3)
        solver.update(b=b, settings=settings)
        return solver.solve()

    def solve(
        self, lower: np.ndarray, upper: np.ndarray, time_left: float
    ) -> tuple[str, np.ndarray | None, float]:
        """Status ("solved" | "infeasible" | "failed"), x and the lower bound of the box."""
        self.count += 1
        b = self.program.bounds_vector(lower, upper)
        t0 = time.perf_counter()
        sol = self._run(False, b, time_left)
        status = str(sol.status)
        if status not in ("Solved", "PrimalInfeasible"):
            self.retries += 1
            sol = self._run(True, b, time_left - (time.perf_counter() - t0))
            status = str(sol.status)
        if status in _SOLVED:
            x = np.array(sol.x)
            bound = min(float(sol.obj_val), float(sol.obj_val_dual)) + self.program.c0
            return "solved", x, bound
        if status in _INFEASIBLE:
            return "infeasible", None, np.inf
        return "failed", None, -np.inf


def solve_assignment(
    program: MixedIntegerConicProgram,
    values: np.ndarray,
    settings: BranchAndBoundSettings | None = None,
) -> tuple[np.ndarray | None, float]:
    """The convex problem with every binary fixed to ``values``: (x, objective), (None, inf) if infeasible."""
    settings = settings or BranchAndBoundSettings()
    values = np.round(np.asarray(values, dtype=float))
    status, x, _ = _Relaxations(program, settings).solve(values, values, settings.time_limit_sec)
    if status != "solved" or x is None:
        return None, float("inf")
    x = x.copy()
    x[program.binaries] = values
    return x, program.objective(x)


def _round_groups(program: MixedIntegerConicProgram, xb: np.ndarray) -> np.ndarray:
    """Per group, 1 on the largest binary (0 everywhere for an at-most-one group below 1/2)."""
    out = np.zeros_like(xb)
    for positions, exact in program.groups:
        values = xb[positions]
        best = int(np.argmax(values))
        if exact or values[best] >= max(0.5, 1.0 - float(np.sum(values))):
            out[positions[best]] = 1.0
    return out


def _open_groups(
    program: MixedIntegerConicProgram,
    xb: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    fractionality: np.ndarray,
    tol: float,
) -> list[tuple[float, int]]:
    """(undecidedness 1 - max_r H_r, group) of every group that is not integral, most undecided first
    (ties to the earliest group: the earliest contact's choice constrains every later one)."""
    out = []
    for gi, (positions, _) in enumerate(program.groups):
        idx = np.asarray(positions, dtype=int)
        free = idx[lower[idx] < upper[idx]]
        if free.size == 0 or float(np.max(fractionality[idx])) <= tol:
            continue
        out.append((1.0 - float(np.max(xb[free])), gi))
    out.sort(key=lambda item: (-round(item[0], 9), item[1]))
    return out


def _split_group(
    program: MixedIntegerConicProgram,
    group: int,
    xb: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    tol: float,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """The two child boxes that split one group, the one to dive into first.

    The group's free binaries, ordered by its keys (the surfaces along the walking direction), are
    split where the relaxation's weight is halved (SOS1 branching): one child forbids the binaries
    below the split, the other those above, so both children exclude the relaxed solution and every
    integral assignment stays in one of them. The dive keeps the heavier side. A group with a single
    fractional binary (an at-most-one group) branches on it, H = 1 or 0.
    """

    def fix(indices: np.ndarray, value: float) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = lower.copy(), upper.copy()
        lo[indices] = value
        hi[indices] = value
        return lo, hi

    idx = np.asarray(program.groups[group][0], dtype=int)
    keys = (
        np.asarray(program.group_keys[group], dtype=float)
        if program.group_keys
        else np.arange(idx.size, dtype=float)
    )
    idx = idx[np.argsort(keys, kind="stable")]
    free = idx[lower[idx] < upper[idx]]
    weight = np.clip(xb[free], 0.0, 1.0)
    if int(np.count_nonzero(weight > tol)) >= 2:
        cum = np.cumsum(weight)
        total = float(cum[-1])
        best_split, best_err = -1, np.inf
        for split in range(1, free.size):
            left = float(cum[split - 1])
            if left <= tol or total - left <= tol:
                continue
            err = abs(left - 0.5 * total)
            if err < best_err:
                best_split, best_err = split, err
        left_set, right_set = free[:best_split], free[best_split:]
        keep_left, keep_right = fix(right_set, 0.0), fix(left_set, 0.0)
        if float(cum[best_split - 1]) >= 0.5 * total:
            return [keep_left, keep_right]
        return [keep_right, keep_left]
    j = np.array([int(free[np.argmax(xb[free])])])
    toward = 1.0 if float(xb[j[0]]) >= 0.5 else 0.0
    return [fix(j, toward), fix(j, 1.0 - toward)]


def _split_binary(
    xb: np.ndarray, lower: np.ndarray, upper: np.ndarray, fractionality: np.ndarray
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Binaries outside groups: the most fractional one, diving towards its rounding."""
    j = int(np.argmax(fractionality))
    toward = 1.0 if float(xb[j]) >= 0.5 else 0.0
    children = []
    for v in (toward, 1.0 - toward):
        lo, hi = lower.copy(), upper.copy()
        lo[j] = hi[j] = v
        children.append((lo, hi))
    return children


def solve_branch_and_bound(
    program: MixedIntegerConicProgram,
    settings: BranchAndBoundSettings | None = None,
    initial_assignments: Sequence[np.ndarray] = (),
) -> BranchAndBoundResult:
    """Minimize ``program`` over x_B in {0,1} (see the module docstring for the method)."""
    settings = settings or BranchAndBoundSettings()
    t0 = time.perf_counter()
    nb = program.binaries.size
    relax = _Relaxations(program, settings)
    best_x: np.ndarray | None = None
    best_obj = np.inf
    failed = 0
    tol = settings.integrality_tolerance

    def time_left() -> float:
        return settings.time_limit_sec - (time.perf_counter() - t0)

    def try_assignment(values: np.ndarray) -> None:
        nonlocal best_x, best_obj
        values = np.round(values)
        status, x, _ = relax.solve(values, values, time_left())
        if status == "solved" and x is not None:
            x = x.copy()
            x[program.binaries] = values
            obj = program.objective(x)
            if obj < best_obj:
                best_obj, best_x = obj, x

    def close_enough(bound: float) -> bool:
        if not np.isfinite(best_obj):
            return False
        return best_obj - bound <= max(settings.absolute_gap, settings.relative_gap * abs(best_obj))

    for a in initial_assignments:
        if a.shape == (nb,) and time_left() > 0:
            try_assignment(a)

    counter = itertools.count()
    # heap items: (parent bound, -depth, tie, lower, upper)
    heap: list[tuple[float, int, int, np.ndarray, np.ndarray]] = []
    heapq.heappush(heap, (-np.inf, 0, next(counter), np.zeros(nb), np.ones(nb)))
    nodes = 0
    pruned_bound = np.inf
    root_bound = np.nan
    status = "optimal"
    dive: tuple[float, int, np.ndarray, np.ndarray] | None = None
    while heap or dive is not None:
        if time_left() <= 0.0:
            status = "time_limit"
            break
        if nodes >= settings.node_limit:
            status = "node_limit"
            break
        starting_dive = dive is None
        if dive is None:
            parent_bound, neg_depth, _, lower, upper = heapq.heappop(heap)
            depth = -neg_depth
        else:
            parent_bound, depth, lower, upper = dive
            dive = None
        if close_enough(parent_bound):
            pruned_bound = min(pruned_bound, parent_bound)
            continue
        nodes += 1
        node_status, x, bound = relax.solve(lower, upper, time_left())
        if node_status == "infeasible":
            continue
        if node_status == "failed":
            failed += 1
            if time_left() <= 0.0:
                heapq.heappush(heap, (parent_bound, -depth, next(counter), lower, upper))
                continue
            free = np.flatnonzero(lower < upper)
            if free.size == 0:
                continue
            j = int(free[0])  # branch blind on the first free binary, keeping the parent's bound
            for v in (1.0, 0.0):
                lo, hi = lower.copy(), upper.copy()
                lo[j] = hi[j] = v
                heapq.heappush(heap, (parent_bound, -(depth + 1), next(counter), lo, hi))
            continue
        assert x is not None
        bound = max(bound, parent_bound)
        if nodes == 1:
            root_bound = bound
        if close_enough(bound):
            pruned_bound = min(pruned_bound, bound)
            continue
        xb = x[program.binaries]
        fractionality = np.minimum(np.abs(xb), np.abs(1.0 - xb))
        fractionality[lower == upper] = 0.0
        if nb == 0 or float(np.max(fractionality, initial=0.0)) <= tol:
            rounded = x.copy()
            rounded[program.binaries] = np.clip(np.round(xb), lower, upper)
            obj = program.objective(rounded)
            # The relaxation optimum with integral binaries is optimal for this box.
            if obj < best_obj:
                best_obj, best_x = obj, rounded
            continue
        if settings.rounding_heuristic and (nodes == 1 or (starting_dive and nodes % 10 == 0)):
            candidate = np.clip(_round_groups(program, xb), lower, upper)
            try_assignment(candidate)
            if close_enough(bound):
                pruned_bound = min(pruned_bound, bound)
                continue
        groups_open = _open_groups(program, xb, lower, upper, fractionality, tol)
        if groups_open:
            children = _split_group(program, groups_open[0][1], xb, lower, upper, tol)
        else:
            children = _split_binary(xb, lower, upper, fractionality)
        if settings.dive:
            dive = (bound, depth + 1, children[0][0], children[0][1])
            heapq.heappush(heap, (bound, -(depth + 1), next(counter), children[1][0], children[1][1]))
        else:
            for lo, hi in children:
                heapq.heappush(heap, (bound, -(depth + 1), next(counter), lo, hi))

    open_bounds = [item[0] for item in heap]
    if dive is not None:
        open_bounds.append(dive[0])
    global_bound = min([best_obj, pruned_bound, *open_bounds])
    if best_x is None:
        if status == "optimal":
            status = "failed" if failed and nodes == failed else "infeasible"
        gap = np.inf
    else:
        gap = (best_obj - global_bound) / max(1.0, abs(best_obj)) if np.isfinite(global_bound) else np.inf
        gap = max(gap, 0.0)
    return BranchAndBoundResult(
        status=status,
        x=best_x,
        objective=float(best_obj),
        bound=float(global_bound),
        gap=float(gap),
        nodes=nodes,
        relaxations=relax.count,
        solve_sec=time.perf_counter() - t0,
        failed_nodes=failed,
        root_bound=float(root_bound),
    )
