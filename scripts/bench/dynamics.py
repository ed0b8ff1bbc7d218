#!/usr/bin/env python3
r"""Benchmark of the centroidal dynamics optimizer (thesis Ch. 3, problem (4)).

    scripts/bench/dynamics.py --json out/bench/dynamics.json [--skip-cases] [--skip-peer]
                              [--scaling-knots 20,50,100,200,400]

Writes ``{"machine": {...}, "cases": [...], "scaling": {...}, "peer": [...]}``:

* ``cases``: every shipped motion x heuristic (trust_region, soft_constraint) x
  time_optimization x contact_optimization: robot, motion, heuristic,
  time_optimization, contact_optimization, knots, status, iterations,
  solve_sec, sec_per_iteration, residual, objective.
* ``scaling``: flat TALOS walks of N knots at dt = 0.1 s (horizons 2-40 s, the
  gait of ``talos/walk`` repeated, as the horizons of thesis Fig. 10) with time
  optimization: knots, solve_sec, sec_per_iteration, iterations; plus the R^2 of
  the linear fit of sec_per_iteration (wall) against knots, and of the CPU time
  per iteration (``linear_fit_cpu``, robust to the load of a shared machine).
* ``peer``: the same nonconvex problem given to Ipopt through CasADi: the same
  variables (including the auxiliary a_bar, b_bar of (11), now with the exact
  equalities a_bar = ||a + b||^2, b_bar = ||a - b||^2 instead of the convex
  relaxation and heuristics; the trust-region slacks are fixed at 0), the same linear constraints, the friction and
  distance cones as smooth inequalities s_0^2 >= ||s_1..||^2, s_0 >= 0, and the
  same cost (4a). Started from a neutral guess (CoM at rest, weight shared by the
  active contacts, nominal timesteps). ``residual`` is (12a) of each solution,
  ``ratio`` = peer solve_sec / ours (wall), ``ratio_cpu`` the same with CPU times.
  Ipopt's time excludes building the CasADi graph (``build_sec``); ours includes assembly.

Wall-clock figures depend on the machine's load (2 cores shared here).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
for sub in ("ros2_ws/src/kd_core", "ros2_ws/src/kd_planner"):
    if str(ROOT / sub) not in sys.path:
        sys.path.insert(0, str(ROOT / sub))

from kd_core import KdError, load_robot  # noqa: E402
from kd_planner.dynamics import build_dynamics_problem, dynamics_residual, solve_dynamics  # noqa: E402
from kd_planner.dynamics.problem import IterationState  # noqa: E402
from kd_planner.motion_file import MotionSpec, list_motions, load_motion, parse_motion  # noqa: E402

HEURISTICS = ("trust_region", "soft_constraint")


def walk_text(knots: int, dt: float = 0.1) -> str:
    """A flat TALOS walk of ``knots`` timesteps (horizon knots * dt), 0.4 m strides."""
    horizon = knots * dt
    ds0, ss, ds = 0.6, 0.8, 0.4
    steps = max(1, int((horizon - ds0 - 0.2) // (ss + ds)))
    phases: dict[str, list[str]] = {"right_sole": [], "left_sole": []}
    start = {"right_sole": 0.0, "left_sole": 0.0}
    position = {"right_sole": 0.0, "left_sole": 0.0}
    t = ds0
    for k in range(steps):
        foot, other = ("right_sole", "left_sole") if k % 2 == 0 else ("left_sole", "right_sole")
        phases[foot].append(
            f"    - {{t_start: {start[foot]:.6g}, t_end: {t:.6g}, offset: [{position[foot]:.6g}, 0.0]}}"
        )
        last = k == steps - 1 and steps > 1
        position[foot] = position[other] if last else position[other] + 0.2
        start[foot] = t + ss
        t += ss + ds
    for foot in phases:
        phases[foot].append(
            f"    - {{t_start: {start[foot]:.6g}, t_end: {horizon:.6g}, offset: [{position[foot]:.6g}, 0.0]}}"
        )
    final = 0.5 * (position["right_sole"] + position["left_sole"])
    contacts = "\n".join(f"  {foot}:\n" + "\n".join(items) for foot, items in phases.items())
    return f"""robot: talos
name: walk_{knots}
knots: {{count: {knots}, dt: {dt}, dt_min: {dt / 2}, dt_max: {2 * dt}, fixed_duration: true}}
terrain:
  - {{name: ground, center: [{horizon / 4:.3f}, 0.0, 0.0], size: [{horizon + 4:.3f}, 4.0], friction: 0.7}}
contacts:
{contacts}
targets: {{com_offset: [{final}, 0.0, 0.0], lmom: [0, 0, 0], amom: [0, 0, 0]}}
dynamics:
  time_optimization: true
  cop_box_scale: 0.8
  max_effector_com_distance: 0.95
  max_normal_force: 2.0
  weights: {{com_height: 100.0}}
"""


def report_row(report: object) -> dict:
    r = report
    return {
        "status": r.status,  # type: ignore[attr-defined]
        "iterations": r.iterations,  # type: ignore[attr-defined]
        "iterations_per_phase": list(r.iterations_per_phase),  # type: ignore[attr-defined]
        "solve_sec": r.solve_sec,  # type: ignore[attr-defined]
        "solve_cpu_sec": r.solve_cpu_sec,  # type: ignore[attr-defined]
        "sec_per_iteration": r.sec_per_iteration,  # type: ignore[attr-defined]
        "residual": r.residual,  # type: ignore[attr-defined]
        "objective": r.objective,  # type: ignore[attr-defined]
        "variables": r.variables,  # type: ignore[attr-defined]
        "constraints": r.constraints,  # type: ignore[attr-defined]
    }


def run_cases(motions: list[str]) -> list[dict]:
    rows = []
    for motion in motions:
        robot_name, name = motion.split("/")
        spec = load_motion(robot_name, name)
        robot = load_robot(robot_name)
        for heuristic in HEURISTICS:
            for time_opt in (False, True):
                for contact_opt in (False, True):
                    settings = dataclasses.replace(
                        spec.dynamics,
                        heuristic=heuristic,
                        time_optimization=time_opt,
                        contact_optimization=contact_opt,
                    )
                    row = {
                        "robot": robot_name, "motion": name, "heuristic": heuristic,
                        "time_optimization": time_opt, "contact_optimization": contact_opt,
                        "knots": spec.knots,
                    }  # fmt: skip
                    try:
                        result = solve_dynamics(spec, robot, settings=settings)
                        row.update(report_row(result.report))
                    except KdError as exc:
                        row.update({"status": type(exc).__name__, "error": str(exc)[:300]})
                    rows.append(row)
                    print(json.dumps({k: row[k] for k in row if k != "error"}), flush=True)
    return rows


def run_scaling(knots_list: list[int]) -> dict:
    robot = load_robot("talos")
    rows = []
    for knots in knots_list:
        spec = parse_motion(walk_text(knots), source=f"walk_{knots}")
        result = solve_dynamics(spec, robot)
        row = {"knots": knots, "horizon_sec": spec.duration, **report_row(result.report)}
        rows.append(row)
        print(json.dumps(row), flush=True)
    x = np.array([r["knots"] for r in rows], dtype=float)

    def fit(y: np.ndarray) -> dict:
        slope, intercept = np.polyfit(x, y, 1)
        ss_res = float(np.sum((y - (slope * x + intercept)) ** 2))
        ss_tot = float(np.sum((y - y.mean()) ** 2))
        return {"slope_sec_per_knot": slope, "intercept_sec": intercept,
                "r2": 1.0 - ss_res / ss_tot if ss_tot > 0 else 1.0}  # fmt: skip

    wall = fit(np.array([r["sec_per_iteration"] for r in rows]))
    cpu = fit(np.array([r["solve_cpu_sec"] / max(r["iterations"], 1) for r in rows]))
    return {"rows": rows, "linear_fit": wall, "linear_fit_cpu": cpu}


def neutral_guess(problem: object) -> np.ndarray:
    """CoM at rest at com0, weight shared by the active contacts along the normals, nominal dt."""
    p = problem
    x = np.zeros(p.layout.n)  # type: ignore[attr-defined]
    x[p.r] = p.r0  # type: ignore[attr-defined]
    if p.delta is not None:  # type: ignore[attr-defined]
        x[p.delta] = 1.0  # type: ignore[attr-defined]
    x[p.p] = p.p_nominal  # type: ignore[attr-defined]
    count = np.bincount(p.pair_t, minlength=p.N + 1)  # type: ignore[attr-defined]
    normals = p.pair_normal()  # type: ignore[attr-defined]
    x[p.f] = normals / (count[p.pair_t][:, None] * normals[:, 2:3])  # type: ignore[attr-defined]
    return p.complete_auxiliary(x)  # type: ignore[attr-defined]


def run_peer(spec: MotionSpec, settings: object, ours: object, max_cpu_sec: float) -> dict:
    import casadi as ca
    import scipy.sparse as sp

    robot = load_robot(spec.robot)
    problem = build_dynamics_problem(spec, robot, settings)  # type: ignore[arg-type]
    n = problem.layout.n
    build_start = time.perf_counter()
    x = ca.MX.sym("x", n)

    def affine(expr: object) -> ca.MX:
        e = expr
        M = sp.csc_matrix((e.vals, (e.rows, e.cols)), shape=(e.size, n))  # type: ignore[attr-defined]
        dm = ca.DM(ca.Sparsity(e.size, n, M.indptr.tolist(), M.indices.tolist()), M.data.tolist())  # type: ignore[attr-defined]
        return ca.mtimes(dm, x) + ca.DM(e.const)  # type: ignore[attr-defined]

    state = IterationState(x_val=neutral_guess(problem), time_mode="dc")
    g, lbg, ubg = [], [], []
    for group in problem.groups:
        if group.tag in ("heuristic", "time_trust_region", "dc_cone"):
            continue
        expr = group.build(state)
        if expr.size == 0:
            continue
        value = affine(expr)
        if group.cone == "zero":
            g.append(value)
            lbg.append(np.zeros(expr.size))
            ubg.append(np.zeros(expr.size))
        elif group.cone == "nonneg":
            g.append(value)
            lbg.append(np.zeros(expr.size))
            ubg.append(np.full(expr.size, np.inf))
        else:
            offset = 0
            heads, quads = [], []
            for d in group.soc_dims:
                heads.append(offset)
                quads.append((offset, d))
                offset += d
            head = value[heads]
            g.append(head)
            lbg.append(np.zeros(len(heads)))
            ubg.append(np.full(len(heads), np.inf))
            sq = ca.vertcat(*[value[o] ** 2 - ca.sumsqr(value[o + 1 : o + d]) for o, d in quads])
            g.append(sq)
            lbg.append(np.zeros(len(quads)))
            ubg.append(np.full(len(quads), np.inf))
    for terms in problem.bilinear:  # exact (11a): a_bar = ||a + b||^2, b_bar = ||a - b||^2
        for aux, expr in ((terms.a_bar, terms.plus), (terms.b_bar, terms.minus)):
            p_values = affine(expr)
            squares = ca.vertcat(
                *[ca.sumsqr(p_values[j * terms.d : (j + 1) * terms.d]) for j in range(terms.m)]
            )
            g.append(x[aux.tolist()] - squares)
            lbg.append(np.zeros(terms.m))
            ubg.append(np.zeros(terms.m))
    cost_expr = affine(problem.cost_terms)
    cost = ca.sum1(ca.DM(problem.cost_weights) * cost_expr**2)
    lbx = np.full(n, -np.inf)
    ubx = np.full(n, np.inf)
    eps = np.concatenate([np.concatenate([t.eps_a, t.eps_b]) for t in problem.bilinear])
    if eps.size:  # soft-constraint slacks (absent for the trust region) are not part of (4)
        lbx[eps] = 0.0
        ubx[eps] = 0.0
    nlp = {"x": x, "f": cost, "g": ca.vertcat(*g)}
    options = {
        "ipopt.print_level": 0, "print_time": False, "ipopt.tol": 1e-8,
        "ipopt.constr_viol_tol": 1e-8, "ipopt.max_iter": 3000, "ipopt.max_cpu_time": max_cpu_sec,
    }  # fmt: skip
    solver = ca.nlpsol("peer", "ipopt", nlp, options)
    build_sec = time.perf_counter() - build_start
    x0 = neutral_guess(problem)
    start = time.perf_counter()
    cpu_start = time.process_time()
    sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=np.concatenate(lbg), ubg=np.concatenate(ubg))
    solve_sec = time.perf_counter() - start
    solve_cpu_sec = time.process_time() - cpu_start
    stats = solver.stats()
    xs = np.asarray(sol["x"]).ravel()
    traj = problem.trajectory(xs)
    residual = dynamics_residual(traj, problem.ext_force * robot.mass, problem.ext_torque * robot.mass).value
    r = ours
    return {
        "robot": spec.robot, "motion": spec.name, "knots": spec.knots,
        "time_optimization": settings.time_optimization,  # type: ignore[attr-defined]
        "solver": "ipopt (casadi)", "status": stats.get("return_status", ""),
        "iterations": int(stats.get("iter_count", -1)), "build_sec": build_sec,
        "solve_sec": solve_sec, "solve_cpu_sec": solve_cpu_sec, "residual": residual,
        "objective": problem.task_objective(xs),
        "ours_status": r.status, "ours_solve_sec": r.solve_sec,  # type: ignore[attr-defined]
        "ours_solve_cpu_sec": r.solve_cpu_sec,  # type: ignore[attr-defined]
        "ours_residual": r.residual, "ours_objective": r.objective,  # type: ignore[attr-defined]
        "ratio": solve_sec / r.solve_sec,  # type: ignore[attr-defined]
        "ratio_cpu": solve_cpu_sec / r.solve_cpu_sec,  # type: ignore[attr-defined]
    }  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--json", required=True, type=Path, help="output file")
    parser.add_argument("--skip-cases", action="store_true")
    parser.add_argument("--skip-peer", action="store_true")
    parser.add_argument("--motions", default="", help="comma-separated robot/name (default: all shipped)")
    parser.add_argument("--scaling-knots", default="20,50,100,200,400")
    parser.add_argument("--peer-max-cpu-sec", type=float, default=600.0)
    args = parser.parse_args(argv)
    out: dict = {
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version()},
        "cases": [], "scaling": {}, "peer": [],
    }  # fmt: skip
    motions = args.motions.split(",") if args.motions else list_motions()
    if not args.skip_cases:
        out["cases"] = run_cases(motions)
    if args.scaling_knots:
        out["scaling"] = run_scaling([int(k) for k in args.scaling_knots.split(",")])
    if not args.skip_peer:
        peers = [
            (load_motion("solo12", "jump"), True),
            (load_motion("solo12", "jump"), False),
            (parse_motion(walk_text(100), source="walk_100"), True),
            (load_motion("talos", "walk"), True),
        ]
        for spec, time_opt in peers:
            settings = dataclasses.replace(spec.dynamics, time_optimization=time_opt)
            ours = solve_dynamics(spec, load_robot(spec.robot), settings=settings).report
            row = run_peer(spec, settings, ours, args.peer_max_cpu_sec)
            out["peer"].append(row)
            print(json.dumps(row), flush=True)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
