#!/usr/bin/env python3
r"""Benchmark of the contact planner (thesis Sec. 3.3.2) against SCIP on the same matrices.

For every shipped scenario and dynamics model, ``plan_contacts`` is run; the
last mixed-integer conic program it solved (for the iterative models: the
last sequential-convex iteration) is then handed to SCIP through pyscipopt,
built row by row from the same matrices (P, q, A, b, cones, binaries):

    min t + c0   s.t.  1/2 x^T P x + q^T x <= t,
                       A_i x = b_i (zero cone), A_i x <= b_i (nonnegative cone),
                       s = b - A x, s_0 >= 0, sum_{j>0} s_j^2 <= s_0^2 (each SOC block),
                       x_B binary,

with the same relative / absolute gap and time limit. ``ratio`` = SCIP time /
our branch-and-bound time on that same program (``bb_solve_sec``);
``solve_sec`` is the whole ``plan_contacts`` call (all iterations, building).

CPU times (``*_cpu_sec``, time.process_time of this process; SCIP runs in-process, one thread)
are reported next to the wall times: on a shared machine they are the comparable figures.

Usage: scripts/bench/contacts.py --json out/bench_contacts.json [--time-limit 60] [--scenarios a,b]
       [--peer-time-limit 10 | --no-peer] (a quick loop: cap or skip the SCIP peer)
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
for sub in ("ros2_ws/src/kd_core", "ros2_ws/src/kd_planner"):
    if str(ROOT / sub) not in sys.path:
        sys.path.insert(0, str(ROOT / sub))

import numpy as np  # noqa: E402

from kd_core import load_robot  # noqa: E402
from kd_planner.contacts import (  # noqa: E402
    BranchAndBoundSettings,
    MixedIntegerConicProgram,
    list_scenarios,
    load_scenario,
    plan_contacts,
    solve_branch_and_bound,
)

MODELS = {
    "gap_crossing": ("none", "single_iteration", "iterative"),
    "push_recovery": ("none", "single_iteration", "iterative", "time_varying"),
    "slope_down": ("none", "single_iteration"),
    "stairs_handrail": ("none", "single_iteration"),
    "stepping_stones": ("none", "single_iteration"),
}


def solve_with_scip(
    program: MixedIntegerConicProgram, time_limit: float, rel_gap: float, abs_gap: float
) -> dict[str, Any]:
    """Build ``program`` in SCIP and solve it; status, objective, bound, time, nodes."""
    from pyscipopt import Model, quicksum, sqrt

    t_build = time.perf_counter()
    m = Model("contacts")
    m.hideOutput()
    n = program.num_variables
    binaries = set(int(i) for i in program.binaries)
    x = [
        m.addVar(name=f"x{i}", vtype="B" if i in binaries else "C", lb=None if i not in binaries else 0.0)
        for i in range(n)
    ]
    A = program.A.tocsr()
    b = program.b

    def row_expr(i: int):
        start, end = A.indptr[i], A.indptr[i + 1]
        return quicksum(float(v) * x[int(j)] for j, v in zip(A.indices[start:end], A.data[start:end]))

    row = 0
    for kind, dim in program.cones:
        if kind == "zero":
            for i in range(row, row + dim):
                m.addCons(row_expr(i) == float(b[i]))
        elif kind == "nonneg":
            for i in range(row, row + dim):
                m.addCons(row_expr(i) <= float(b[i]))
        else:
            s = [m.addVar(name=f"s{row}_{j}", lb=0.0 if j == 0 else None) for j in range(dim)]
            for j in range(dim):
                m.addCons(s[j] == float(b[row + j]) - row_expr(row + j))
            m.addCons(sqrt(quicksum(s[j] * s[j] for j in range(1, dim))) <= s[0])
        row += dim
    # objective ||F x + g||^2 + q_lin^T x + c_lin (the same as 1/2 x^T P x + q^T x + c0), convexity explicit
    assert program.F is not None and program.g is not None and program.q_linear is not None
    F = program.F.tocsr()
    y = []
    for i in range(F.shape[0]):
        start, end = F.indptr[i], F.indptr[i + 1]
        yi = m.addVar(name=f"y{i}", lb=None)
        m.addCons(
            yi
            == float(program.g[i])
            + quicksum(float(v) * x[int(j)] for j, v in zip(F.indices[start:end], F.data[start:end]))
        )
        y.append(yi)
    t = m.addVar(name="objective", lb=0.0)
    m.addCons(quicksum(yi * yi for yi in y) <= t)
    lin = quicksum(float(program.q_linear[i]) * x[i] for i in range(n) if program.q_linear[i] != 0.0)
    m.setObjective(t + lin, "minimize")
    m.setParam("limits/time", float(time_limit))
    m.setParam("limits/gap", float(rel_gap))
    m.setParam("limits/absgap", float(abs_gap))
    m.setParam("parallel/maxnthreads", 1)
    build_sec = time.perf_counter() - t_build
    t0 = time.perf_counter()
    c0 = time.process_time()
    m.optimize()
    solve_sec = time.perf_counter() - t0
    solve_cpu = time.process_time() - c0
    status = m.getStatus()
    objective = float(m.getObjVal()) + program.c_linear if m.getNSols() > 0 else float("inf")
    return {
        "peer_status": status,
        "peer_objective": objective,
        "peer_bound": float(m.getDualbound()) + program.c_linear,
        "peer_solve_sec": solve_sec,
        "peer_cpu_sec": solve_cpu,
        "peer_build_sec": build_sec,
        "peer_nodes": int(m.getNNodes()),
    }


def run_case(
    name: str, model: str, time_limit: float, formulation: str = "hull", peer_time_limit: float | None = None
) -> dict[str, Any]:
    """One scenario and model: plan_contacts, our B&B alone on its last program, then SCIP on it
    (``peer_time_limit`` None = the same limit as ours, 0 = no peer)."""
    scenario = load_scenario(name)
    robot = load_robot(scenario.robot)
    settings = replace(
        scenario.settings, dynamics_model=model, time_limit_sec=time_limit, formulation=formulation
    )
    c0 = time.process_time()
    result = plan_contacts(scenario.terrain, robot, scenario.sequence, settings)
    plan_cpu = time.process_time() - c0
    program = result.program
    assert program is not None
    # our branch and bound alone on the program SCIP gets (fair comparison of the MI solvers)
    c0 = time.process_time()
    bb = solve_branch_and_bound(
        program,
        BranchAndBoundSettings(
            absolute_gap=settings.absolute_gap,
            relative_gap=settings.relative_gap,
            node_limit=settings.node_limit,
            time_limit_sec=time_limit,
        ),
    )
    bb_cpu = time.process_time() - c0
    case: dict[str, Any] = {
        "scenario": name,
        "robot": scenario.robot,
        "dynamics_model": model,
        "formulation": formulation,
        "contacts": len(scenario.sequence.contacts),
        "free_contacts": len(scenario.sequence.contacts) - scenario.sequence.num_fixed,
        "surfaces": len(scenario.terrain),
        "chosen_surfaces": list(result.surfaces),
        "status": result.status,
        "objective": result.objective,
        "bound": result.bound,
        "gap": result.gap,
        "nodes": result.nodes,
        "iterations": result.iterations,
        "solve_sec": result.solve_sec,
        "cpu_sec": plan_cpu,
        "dynamics_residual": result.dynamics_residual,
        "problem_size": result.problem_size,
        "bb_status": bb.status,
        "bb_objective": bb.objective,
        "bb_nodes": bb.nodes,
        "bb_solve_sec": bb.solve_sec,
        "bb_cpu_sec": bb_cpu,
        "bb_root_bound": bb.root_bound,
    }
    peer_limit = time_limit if peer_time_limit is None else peer_time_limit
    if peer_limit <= 0.0:
        return case
    case.update(solve_with_scip(program, peer_limit, settings.relative_gap, settings.absolute_gap))
    case["ratio"] = case["peer_solve_sec"] / max(bb.solve_sec, 1e-9)
    case["cpu_ratio"] = case["peer_cpu_sec"] / max(bb_cpu, 1e-9)
    tol = max(settings.absolute_gap, settings.relative_gap * abs(bb.objective)) + 1e-6 * max(
        1.0, abs(bb.objective)
    )
    case["same_optimum"] = bool(abs(case["peer_objective"] - bb.objective) <= 2 * tol)
    return case


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", required=True, help="output path")
    parser.add_argument("--time-limit", type=float, default=60.0, help="per solver and case [s]")
    parser.add_argument(
        "--scenarios", default="", help="comma-separated subset of " + ",".join(list_scenarios())
    )
    parser.add_argument("--big-m", action="store_true", help="also run the big-M formulation")
    parser.add_argument(
        "--peer-time-limit",
        type=float,
        default=None,
        help="SCIP's limit per case [s] (default: --time-limit)",
    )
    parser.add_argument("--no-peer", action="store_true", help="skip SCIP (quick loop)")
    args = parser.parse_args(argv)
    names = [s for s in args.scenarios.split(",") if s] or list_scenarios()
    cases = []
    for name in names:
        for model in MODELS.get(name, ("none", "single_iteration")):
            formulations = ("hull", "big_m") if args.big_m and model != "iterative" else ("hull",)
            for formulation in formulations:
                try:
                    peer = 0.0 if args.no_peer else args.peer_time_limit
                    case = run_case(name, model, args.time_limit, formulation, peer)
                except Exception as exc:  # a failing case is a result too
                    case = {"scenario": name, "dynamics_model": model, "formulation": formulation,
                            "status": f"error: {type(exc).__name__}: {exc}"}  # fmt: skip
                cases.append(case)
                print(
                    f"{name:16s} {model:17s} {formulation:6s} {case.get('status')!s:10s} "
                    f"obj {case.get('objective', np.nan):9.4f} nodes {case.get('nodes', 0):5d} "
                    f"ours {case.get('bb_solve_sec', np.nan):7.2f}s cpu {case.get('bb_cpu_sec', np.nan):6.2f}s  "
                    f"scip {case.get('peer_status', '-')!s:9s} "
                    f"{case.get('peer_objective', np.nan):9.4f} {case.get('peer_solve_sec', np.nan):7.2f}s "
                    f"cpu {case.get('peer_cpu_sec', np.nan):6.2f}s ratio {case.get('ratio', np.nan):6.2f}",
                    flush=True,
                )
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"cases": cases}, indent=2, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
