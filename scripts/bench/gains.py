#!/usr/bin/env python3
r"""Benchmark of the gain designer (issue 9): compute times and the noise studies of Figs. 34 and 36.

Writes ``{"timing": [...], "noise_study": [...], "meta": {...}}`` to ``--json PATH`` and, beside
it, ``gains_fig34_arm.png`` (2-DOF arm: path through the via points, gain norms over time under
process noise and under measurement noise) and ``gains_fig36_car.png`` (car parking: path,
constrained gain norms under process and measurement noise).

timing: compute_gains (centroidal K_lambda/K_h and whole-body K_q) on a Solo12 jump and a Talos
stairs plan from the kino-dynamic planner when it is importable and succeeds (``plan_source``
says which), else on the synthetic plans of ``kd_feedback.gains.reference_plans``; sigma = 0 and
a risk-sensitive sigma.

noise_study: one entry per (problem, noise_type, level): ``noise_type`` = process | measurement,
``level`` (omega or gamma), ``sigma``, ``gain_norm_at_viapoints`` (Frobenius norms of L_k at the
three via points of the arm; for the car, at the quartiles of the horizon), plus the regime
(the other covariances), iterations, cost, breakdown (with sigma_max) and, for the arm, the
first-order noise terms at the via points (``diagnostics.noise_terms``: alpha = process term,
beta = measurement term) that explain the measured trend.

Usage: scripts/bench/gains.py --json out/bench/gains.json [--quick] [--no-planner]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
for package in ("kd_core", "kd_planner", "kd_feedback", "kd_mujoco_bridge"):
    sys.path.insert(0, str(ROOT / "ros2_ws" / "src" / package))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from kd_core import load_robot  # noqa: E402
from kd_feedback.gains import (  # noqa: E402
    CarParkingProblem,
    CentroidalProblem,
    GainSettings,
    RiskSensitiveBreakdown,
    RiskSensitiveSettings,
    TwoLinkArmProblem,
    WholeBodyProblem,
    compute_gains,
    jump_plan,
    risk_sensitive_gains,
    solve_risk_sensitive,
    walking_plan,
)
from kd_feedback.gains.arm import task_state  # noqa: E402
from kd_feedback.gains.blas_threads import single_threaded_blas  # noqa: E402
from kd_feedback.gains.diagnostics import noise_terms  # noqa: E402
from kd_feedback.gains.resample import resample_plan  # noqa: E402


def real_or_synthetic_plan(robot_name: str, motion: str, use_planner: bool):
    robot = load_robot(robot_name)
    if use_planner:
        try:
            from kd_planner.kinodynamic import plan_motion
            from kd_planner.motion_file import load_motion

            t0 = time.perf_counter()
            plan = plan_motion(load_motion(robot_name, motion), robot)
            return robot, plan, f"kd_planner {motion} ({time.perf_counter() - t0:.1f} s to plan)"
        except Exception as exc:  # the benchmark records why and falls back
            print(
                f"planner failed for {robot_name}/{motion}: {exc!r}; using a synthetic plan", file=sys.stderr
            )
    plan = jump_plan(robot) if robot_name == "solo12" else walking_plan(robot, steps=5)
    return robot, plan, f"synthetic {plan.motion_name} (reference_plans)"


def timing_section(use_planner: bool, cases: tuple[tuple[float, float | None], ...]) -> list[dict]:
    """compute_gains per plan and (sigma, wb_sigma); wall and CPU seconds, also per sub-problem."""
    out = []
    for robot_name, motion in (("solo12", "jump"), ("talos", "stairs_up")):
        robot, plan, source = real_or_synthetic_plan(robot_name, motion, use_planner)
        for sigma, wb_sigma in cases:
            settings = GainSettings(sigma=sigma, wb_sigma=wb_sigma)
            entry: dict[str, Any] = {"robot": robot_name, "motion": motion, "plan_source": source,
                                     "knots": plan.num_knots, "sigma": sigma, "wb_sigma": wb_sigma}  # fmt: skip
            try:
                with single_threaded_blas():
                    rs = RiskSensitiveSettings(sigma=sigma, max_iterations=0, warm_start=False)
                    t0, c0 = time.perf_counter(), time.process_time()
                    cp = CentroidalProblem(plan, robot, settings)
                    risk_sensitive_gains(cp, cp.states, cp.controls, rs)
                    entry["centroidal_sec"] = time.perf_counter() - t0
                    entry["centroidal_cpu_sec"] = time.process_time() - c0
                    fine, _ = resample_plan(plan, settings.wb_max_step_sec)
                    entry["whole_body_steps"] = fine.num_knots - 1
                    rs_wb = RiskSensitiveSettings(
                        sigma=sigma if wb_sigma is None else wb_sigma, max_iterations=0, warm_start=False
                    )
                    t0, c0 = time.perf_counter(), time.process_time()
                    wb = WholeBodyProblem(fine, robot, settings)
                    risk_sensitive_gains(wb, np.zeros((wb.horizon + 1, wb.state_dim)), wb.controls, rs_wb)
                    entry["whole_body_sec"] = time.perf_counter() - t0
                    entry["whole_body_cpu_sec"] = time.process_time() - c0
                t0, c0 = time.perf_counter(), time.process_time()
                gains = compute_gains(plan, robot, settings)
                entry["compute_gains_sec"] = time.perf_counter() - t0
                entry["compute_gains_cpu_sec"] = time.process_time() - c0
                entry["gain_max_abs"] = {k: float(np.max(np.abs(v))) for k, v in gains.gains.items()}
                entry["breakdown"] = False
            except RiskSensitiveBreakdown as exc:
                entry["breakdown"] = True
                entry["sigma_max"] = exc.sigma_max
            print("timing", json.dumps(entry), flush=True)
            out.append(entry)
    return out


def arm_entry(
    noise_type: str, level: float, sigma: float, regime: dict, form: str = "exact"
) -> tuple[dict, tuple | None]:
    kwargs: dict[str, Any] = dict(regime)
    kwargs["process_noise" if noise_type == "process" else "measurement_noise"] = level
    problem = TwoLinkArmProblem(**kwargs)
    entry: dict = {"problem": "arm", "noise_type": noise_type, "level": level, "sigma": sigma, "form": form,
                   "regime": kwargs}  # fmt: skip
    try:
        t0 = time.perf_counter()
        result = solve_risk_sensitive(problem, RiskSensitiveSettings(sigma=sigma, form=form))
        entry["solve_sec"] = time.perf_counter() - t0
    except RiskSensitiveBreakdown as exc:
        entry.update(breakdown=True, sigma_max=exc.sigma_max, gain_norm_at_viapoints=None)
        return entry, None
    model = problem.linearize(result.states, result.controls)
    terms = [noise_terms(model, result.K, result.S, k, sigma) for k in problem.via_knots]
    entry.update(
        breakdown=False, iterations=result.iterations, converged=result.converged, cost=result.cost,
        gain_norm_at_viapoints=problem.gain_norms_at_viapoints(result.L)[:3],
        gain_norm_at_goal=problem.gain_norms_at_viapoints(result.L)[3],
        alpha_term_at_viapoints=[t.alpha_norm for t in terms], beta_term_at_viapoints=[t.beta_norm for t in terms],
        estimate_variance_at_viapoints=[float(np.trace(result.Sigma[k])) for k in problem.via_knots],
    )  # fmt: skip
    return entry, (problem, result)


def arm_section(quick: bool) -> tuple[list[dict], dict]:
    entries: list[dict] = []
    curves: dict[str, list] = {"process": [], "measurement": []}
    process_levels = [0.0, 5e-4, 1e-3, 1.5e-3, 2e-3]
    for w in process_levels:
        for form in ("exact",) if quick else ("exact", "first_order"):
            e, sol = arm_entry("process", w, 1.0, {"measurement_noise": 0.0}, form)
            entries.append(e)
            if sol is not None and form == "exact":
                curves["process"].append((w, sol[1]))
    regimes = [(1.0, {"process_noise": 1e-3}), (0.0, {"process_noise": 1e-3})]
    if not quick:
        regimes += [(-1.0, {"process_noise": 1e-3}), (1.0, {"process_noise": 0.0, "initial_covariance": 1e-3}),
                    (0.1, {"process_noise": 1e-3, "initial_covariance": 1e-3})]  # fmt: skip
    gammas = [0.0, 1e-5, 1e-4, 3e-4, 1e-3, 1e-2]
    for sigma, regime in regimes:
        for g in gammas:
            e, sol = arm_entry("measurement", g, sigma, regime)
            entries.append(e)
            if sol is not None and sigma == 1.0 and regime.get("process_noise") == 1e-3:
                curves["measurement"].append((g, sol[1]))
            print("arm", json.dumps({k: e[k] for k in ("noise_type", "level", "sigma", "gain_norm_at_viapoints")}),
                  flush=True)  # fmt: skip
    return entries, curves


def within_bounds(problem: CarParkingProblem, controls: np.ndarray) -> bool:
    lower, upper = problem.control_lower, problem.control_upper
    assert lower is not None and upper is not None
    return bool(np.all(controls >= lower - 1e-12) and np.all(controls <= upper + 1e-12))


def car_section(quick: bool) -> tuple[list[dict], dict]:
    base = CarParkingProblem()
    t0 = time.perf_counter()
    neutral = solve_risk_sensitive(base, RiskSensitiveSettings(max_iterations=300, time_limit_sec=300.0))
    neutral_sec = time.perf_counter() - t0
    quartiles = [base.horizon // 4, base.horizon // 2, 3 * base.horizon // 4, base.horizon - 1]
    entries: list[dict] = []
    curves: dict[str, list] = {"none": [(0.0, neutral)], "process": [], "measurement": []}
    entries.append({"problem": "car", "noise_type": "none", "level": 0.0, "sigma": 0.0,
                    "gain_norm_at_viapoints": [float(np.linalg.norm(neutral.L[k])) for k in quartiles],
                    "iterations": neutral.iterations, "converged": neutral.converged, "cost": neutral.cost,
                    "solve_sec": neutral_sec, "final_state": neutral.states[-1].tolist(),
                    "controls_within_bounds": within_bounds(base, neutral.controls),
                    "clamped_fraction": float(np.mean(~neutral.free))})  # fmt: skip
    sigma = 1.0
    plan = [("process", w, {"measurement_noise": 0.0}) for w in (0.0, 1e-5, 3e-5, 1e-4, 3e-4)]
    plan += [("measurement", g, {"process_noise": 1e-4}) for g in (0.0, 1e-4, 1e-3, 1e-2, 1e-1)]
    if quick:
        plan = plan[:3] + plan[5:8]
    for noise_type, level, regime in plan:
        kwargs: dict[str, Any] = dict(regime)
        kwargs["process_noise" if noise_type == "process" else "measurement_noise"] = level
        problem = CarParkingProblem(**kwargs)
        # (a) gains of the risk-sensitive recursion along the fixed risk-neutral nominal: isolates the
        # effect of the noise on the constrained gains; (b) nominal re-optimized under the noise
        # (40 iterations from the risk-neutral solution; the bang-bang switching of the clamped set
        # makes (b) path dependent, so (a) is the one plotted).
        for nominal in ("fixed risk-neutral nominal", "re-optimized nominal"):
            entry = {"problem": "car", "noise_type": noise_type, "level": level, "sigma": sigma, "regime": kwargs,
                     "nominal": nominal}  # fmt: skip
            try:
                t0 = time.perf_counter()
                settings = RiskSensitiveSettings(
                    sigma=sigma, form="exact", max_iterations=40, warm_start=False, time_limit_sec=120.0
                )
                if nominal.startswith("fixed"):
                    result = risk_sensitive_gains(problem, neutral.states, neutral.controls, settings)
                else:
                    result = solve_risk_sensitive(problem, settings, initial_controls=neutral.controls)
                norms = np.linalg.norm(result.L, axis=(1, 2))
                entry.update(
                    breakdown=False, solve_sec=time.perf_counter() - t0, iterations=result.iterations,
                    converged=result.converged, cost=result.cost,
                    gain_norm_at_viapoints=[float(norms[k]) for k in quartiles],
                    gain_norm_mean=float(np.mean(norms)), gain_norm_max=float(np.max(norms)),
                    clamped_fraction=float(np.mean(~result.free)),
                    controls_within_bounds=within_bounds(problem, result.controls),
                )  # fmt: skip
                if nominal.startswith("fixed"):
                    curves[noise_type].append((level, result))
            except RiskSensitiveBreakdown as exc:
                entry.update(breakdown=True, sigma_max=exc.sigma_max, gain_norm_at_viapoints=None)
            print("car", json.dumps({k: entry.get(k) for k in ("noise_type", "level", "nominal", "gain_norm_mean")}),
                  flush=True)  # fmt: skip
            entries.append(entry)
    return entries, curves


def plot_arm(curves: dict, path: Path) -> None:
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    problem = TwoLinkArmProblem()
    if curves["process"]:
        _, sol = curves["process"][0]
        p = np.array([task_state(x)[:2] for x in sol.states])
        axes[0].plot(p[:, 0], p[:, 1], label="end effector (no noise)")
        for t in problem.via_targets:
            axes[0].plot(t[0], t[1], "ko")
        axes[0].plot(problem.goal[0], problem.goal[1], "r*", ms=12, label="goal")
        axes[0].plot(p[0, 0], p[0, 1], "gs", label="start")
        axes[0].set_aspect("equal")
        axes[0].legend(fontsize=8)
        axes[0].set_title("2-DOF arm: path through 3 via points")
    times = np.arange(problem.horizon) * problem.dt
    for ax, key, label in (
        (axes[1], "process", "process noise ω"),
        (axes[2], "measurement", "measurement noise Γ"),
    ):
        for level, sol in curves[key]:
            ax.plot(times, np.linalg.norm(sol.L, axis=(1, 2)), label=f"{label} = {level:g}")
        for k in problem.via_knots:
            ax.axvline(k * problem.dt, color="gray", lw=0.5)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("||L_k||_F")
        ax.set_title(f"gains vs {label} (σ = 1)")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_car(curves: dict, path: Path) -> None:
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    _, neutral = curves["none"][0]
    axes[0].plot(neutral.states[:, 0], neutral.states[:, 1])
    axes[0].plot(*neutral.states[0, :2], "gs", label="start")
    axes[0].plot(0, 0, "r*", ms=12, label="target")
    axes[0].set_aspect("equal")
    axes[0].legend(fontsize=8)
    axes[0].set_title("car parking (no noise)")
    times = np.arange(neutral.L.shape[0]) * 0.03
    for ax, key in ((axes[1], "process"), (axes[2], "measurement")):
        ax.plot(times, np.linalg.norm(neutral.L, axis=(1, 2)), "k", lw=0.8, label="no noise, σ = 0")
        for level, sol in curves[key][1:]:
            ax.plot(times, np.linalg.norm(sol.L, axis=(1, 2)), lw=0.8, label=f"{key} = {level:g}")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("||L_k||_F (constrained)")
        ax.set_title(f"{key} noise, σ = 1 (risk-neutral nominal)", fontsize=10)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--json", required=True, type=Path, help="output JSON path (plots are written beside it)"
    )
    parser.add_argument("--quick", action="store_true", help="fewer levels (smoke run)")
    parser.add_argument("--no-planner", action="store_true", help="use synthetic plans for the timing")
    args = parser.parse_args(argv)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    timing = timing_section(not args.no_planner, ((0.0, None), (1e-3, None), (1e-3, 1e-4)))
    with single_threaded_blas():
        arm_entries, arm_curves = arm_section(args.quick)
        car_entries, car_curves = car_section(args.quick)
    fig34 = args.json.parent / "gains_fig34_arm.png"
    fig36 = args.json.parent / "gains_fig36_car.png"
    report = {
        "timing": timing,
        "noise_study": arm_entries + car_entries,
        "meta": {"figures": [str(fig34), str(fig36)], "total_sec": time.perf_counter() - start,
                 "quick": args.quick},
    }  # fmt: skip
    args.json.write_text(json.dumps(report, indent=1))
    plot_arm(arm_curves, fig34)
    plot_car(car_curves, fig36)
    print(f"wrote {args.json}, {fig34}, {fig36}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
