#!/usr/bin/env python3
"""Benchmark of the kino-dynamic planner (thesis Fig. 3): every shipped motion, one case each.

    scripts/bench/kinodynamic.py --json PATH [--robot solo12] [--motion trot] [--iterations K]
                                 [--scaling-knots 200] [--only-scaling]

Writes ``{"cases": [...]}``, one case per motion with: robot, motion, knots,
kd_iterations, dynamics_sec, kinematics_sec, total_sec, com_error_max_m,
lmom_error_max, amom_error_max (kinematic vs dynamic, normalized by mass),
contact_slip_max_m, joint_limit_violation_max, velocity_limit_violation_max,
swing_error_max_m, obstacle_clearance_min_m (null without obstacles),
joint_smoothness (S = sum_t ||a_t,joints||^2 Delta_t [rad^2/s^3], lower is
smoother, the measure of Fig. 24), kinematics_ik/horizon/consensus_iterations,
kinematics_to_dynamics_time_ratio, status (converged | max_iterations |
error: <message>). ``"scaling"`` re-runs Solo12 trot and Talos
walk with 200 timesteps over the same duration (the thesis compares the
kinematics and dynamics times at 200 knots). ``"environment"`` records the
BLAS thread count: the banded factorizations of problem (18) are small, and
multi-threaded BLAS on a shared 2-core machine makes them several times
slower, so the script pins one thread unless OMP_NUM_THREADS is set.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
for pkg in ("kd_core", "kd_planner"):
    sys.path.insert(0, str(ROOT / "ros2_ws" / "src" / pkg))

from kd_core import KdError, load_robot  # noqa: E402
from kd_planner.kinodynamic import plan_motion  # noqa: E402
from kd_planner.motion_file import list_motions, load_motion, motion_path, parse_motion  # noqa: E402

# Re-discretized cases for the thesis' comparison at 200 knots (Sec. 4.3.2).
SCALING_CASES = (("solo12", "trot"), ("talos", "walk"))


def _kinematics_figures(plan) -> dict:
    """Quality and effort figures of the whole-body motion of a plan."""
    import numpy as np

    extra = plan.stats.extra
    clearance = float(extra.get("obstacle_clearance_min_m", float("inf")))
    return {
        "obstacle_clearance_min_m": clearance if np.isfinite(clearance) else None,
        "joint_smoothness": float(np.sum(np.sum(plan.a[1:, 6:] ** 2, axis=1) * np.diff(plan.times))),
        "kinematics_ik_iterations": int(extra.get("kinematics_ik_iterations", 0)),
        "kinematics_horizon_iterations": int(extra.get("kinematics_horizon_iterations", 0)),
        "kinematics_consensus_iterations": int(extra.get("kinematics_consensus_iterations", 0)),
    }


def run_case(robot_name: str, motion: str, iterations: int | None) -> dict:
    robot = load_robot(robot_name)
    case: dict = {"robot": robot_name, "motion": motion}
    try:
        spec = load_motion(robot_name, motion)
        if iterations is not None:
            import dataclasses

            spec = dataclasses.replace(spec, kinodynamic={**spec.kinodynamic, "iterations": iterations})
        case["knots"] = int(spec.knots) + 1
        start = time.perf_counter()
        plan = plan_motion(spec, robot)
        wall = time.perf_counter() - start
    except KdError as exc:
        case["status"] = f"error: {type(exc).__name__}: {exc}"
        return case
    s = plan.stats
    case.update(
        kd_iterations=s.kd_iterations,
        dynamics_sec=s.dynamics_sec,
        kinematics_sec=s.kinematics_sec,
        total_sec=s.total_sec,
        wall_sec=wall,
        kinematics_to_dynamics_time_ratio=s.kinematics_sec / max(s.dynamics_sec, 1e-9),
        dynamics_residual=s.dynamics_residual,
        com_error_max_m=s.com_error_max_m,
        lmom_error_max=s.lmom_error_max,
        amom_error_max=s.amom_error_max,
        contact_slip_max_m=s.extra["contact_slip_max_m"],
        contact_orientation_error_max_rad=s.extra["contact_orientation_error_max_rad"],
        swing_error_max_m=s.extra["swing_error_max_m"],
        joint_limit_violation_max=s.extra["joint_limit_violation_max"],
        velocity_limit_violation_max=s.extra["velocity_limit_violation_max"],
        **_kinematics_figures(plan),
        status=s.status,
    )
    return case


def run_scaling_case(robot_name: str, motion: str, count: int) -> dict:
    """The shipped motion with ``count`` timesteps over the same duration (dt scaled)."""
    import yaml

    data = yaml.safe_load(motion_path(robot_name, motion).read_text())
    knots = data["knots"]
    duration = knots["count"] * knots["dt"]
    ratio = duration / count / knots["dt"]
    knots.update(count=count, dt=duration / count)
    for key in ("dt_min", "dt_max"):
        if key in knots:
            knots[key] = knots[key] * ratio
    spec = parse_motion(yaml.safe_dump(data), source=f"{robot_name}/{motion}@{count}")
    robot = load_robot(robot_name)
    case: dict = {"robot": robot_name, "motion": motion, "knots": count + 1}
    try:
        plan = plan_motion(spec, robot)
    except KdError as exc:
        case["status"] = f"error: {type(exc).__name__}: {exc}"
        return case
    s = plan.stats
    case.update(
        kd_iterations=s.kd_iterations,
        dynamics_sec=s.dynamics_sec,
        kinematics_sec=s.kinematics_sec,
        total_sec=s.total_sec,
        kinematics_to_dynamics_time_ratio=s.kinematics_sec / max(s.dynamics_sec, 1e-9),
        com_error_max_m=s.com_error_max_m,
        lmom_error_max=s.lmom_error_max,
        amom_error_max=s.amom_error_max,
        contact_slip_max_m=s.extra["contact_slip_max_m"],
        joint_limit_violation_max=s.extra["joint_limit_violation_max"],
        **_kinematics_figures(plan),
        status=s.status,
    )
    return case


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--json", required=True, type=Path, help="output file")
    parser.add_argument("--robot", default=None, help="only this robot")
    parser.add_argument("--motion", default=None, help="only this motion (with --robot)")
    parser.add_argument("--iterations", type=int, default=None, help="override kinodynamic.iterations")
    parser.add_argument(
        "--scaling-knots", type=int, default=200, help="timesteps of the re-discretized cases (0: skip them)"
    )
    parser.add_argument("--only-scaling", action="store_true", help="run only the re-discretized cases")
    parser.add_argument(
        "--cpu-time",
        action="store_true",
        help="time the dynamics/kinematics stages in process CPU seconds (steadier on a shared machine)",
    )
    args = parser.parse_args(argv)
    if args.cpu_time:
        import types

        import kd_planner.kinodynamic as kinodynamic

        # The planner times its stages with time.perf_counter; give it the process CPU clock.
        kinodynamic.time = types.SimpleNamespace(perf_counter=time.process_time)  # type: ignore[assignment]
    names = list_motions()
    cases = []
    for full in [] if args.only_scaling else names:
        robot_name, motion = full.split("/")
        if args.robot and robot_name != args.robot:
            continue
        if args.motion and motion != args.motion:
            continue
        case = run_case(robot_name, motion, args.iterations)
        print(json.dumps(case), flush=True)
        cases.append(case)
    scaling = []
    if args.scaling_knots > 0 and not args.motion:
        for robot_name, motion in SCALING_CASES:
            if args.robot and robot_name != args.robot:
                continue
            case = run_scaling_case(robot_name, motion, args.scaling_knots)
            print(json.dumps(case), flush=True)
            scaling.append(case)
    out = {
        "cases": cases,
        "scaling": scaling,
        "environment": {
            "clock": "process_time" if args.cpu_time else "perf_counter",
            "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
            "cpu_count": os.cpu_count(),
        },
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
