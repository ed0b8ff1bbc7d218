#!/usr/bin/env python3
"""Benchmark of motion EXECUTION: every shipped motion planned, given gains and run in MuJoCo.

    python scripts/bench/execution.py --json PATH [--robot R] [--motion M]
        [--balance-sec 0.5] [--tail-sec 1.0] [--stop-after-fall-sec 0.5]
    python scripts/bench/execution.py --json PATH --merge A.json B.json ...   (later files win;
        each case keeps its source file and the settings overrides it ran with)

The library pipeline without ROS, per motion of ``kd_planner.motion_file.list_motions()``:
``plan_motion`` -> ``compute_gains`` -> ``Controller`` against ``Simulator(robot,
terrain=plan.terrain)`` through ``SimulatorInterface`` / ``run_closed_loop``: the simulator is
reset to (plan.q[0], plan.v[0]), the controller balances ``--balance-sec``, then executes the
plan with its gains and runs plan.duration + ``--tail-sec``. A run whose robot has been fallen
for ``--stop-after-fall-sec`` is cut short (``stopped_early``): nothing useful follows.

Per case (``cases``): robot, motion, plan_status (the planner's status, or ``error: ...``),
gains_status, plan_sec, gains_sec (wall, with ``*_cpu_sec`` process CPU), sim_sec (simulated),
wall_sec / cpu_sec of the closed loop, fell (base height below 0.5 of the planned one at that
time -- the first knot's before the plan, the last knot's after it -- or base tilt > 45 deg,
at any tick after the reset; a plan may crouch below half its initial height, e.g. Solo12
step_over_box to 0.49, so the initial height alone would call its tracked execution a fall;
below_half_initial_height reports that literal test too), first_fall_time_sec (plan time, i.e. from the plan
start), max_tilt_deg, min_base_height_ratio, com_rms_m / com_max_m (and lmom/amom, from
``kdtools.report.tracking_summary``: the measured CoM c(q) against the plan's during the plan),
saturation_fraction_max (the largest, over joints, fraction of executing ticks whose commanded
|tau| reached tau_max), saturated_joint (that joint), saturation_any_fraction (ticks with any
joint saturated), hid_saturated_fraction (ticks whose HID reported saturation), qp_failures
(ticks whose HID did not solve), fallback_ticks, plan_completed (the controller went back to
balance), and for a plan with a flight phase planned_flight_sec, measured_all_off_sec and
flight_fraction_all_feet_off (measured contact flags of the simulator). ``success`` = planned,
not fallen, plan completed. ``summary`` holds the success rate per robot.

The JSON is rewritten after each case (runs are long on a shared machine).
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import dataclasses
import json
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
for sub in (
    "scripts",
    "ros2_ws/src/kd_core",
    "ros2_ws/src/kd_planner",
    "ros2_ws/src/kd_feedback",
    "ros2_ws/src/kd_mujoco_bridge",
):
    if str(ROOT / sub) not in sys.path:
        sys.path.insert(0, str(ROOT / sub))

import pinocchio as pin  # noqa: E402
from kdtools.report import MeasuredRun, tilt, tracking_summary  # noqa: E402

from kd_core.plan import FeedbackGains, MotionPlan  # noqa: E402
from kd_core.robots import RobotModel, load_robot  # noqa: E402
from kd_feedback.controller import (  # noqa: E402
    Controller,
    ControllerSettings,
    MeasuredState,
    SimulatorInterface,
    TickReport,
    run_closed_loop,
)
from kd_feedback.gains.compute import compute_gains  # noqa: E402
from kd_feedback.hid import HidSettings  # noqa: E402
from kd_mujoco_bridge.simulator import Simulator  # noqa: E402
from kd_planner.kinodynamic import plan_motion  # noqa: E402
from kd_planner.motion_file import list_motions, load_motion  # noqa: E402

FALL_HEIGHT_RATIO = 0.5
FALL_TILT_DEG = 45.0
SATURATION_RATIO = 0.999  # |tau| / tau_max at or above this is a saturated command


class _Recorder:
    """Per-tick measured state, contact flags and controller report of one closed-loop run."""

    def __init__(self, robot: RobotModel, plan: MotionPlan) -> None:
        self.robot = robot
        self.data = robot.create_data()
        self.effectors = plan.effectors
        self.plan_times = plan.times
        self.plan_height = plan.q[:, 2]
        self.started = False
        self.t: list[float] = []
        self.q: list[np.ndarray] = []
        self.v: list[np.ndarray] = []
        self.com: list[np.ndarray] = []
        self.h: list[np.ndarray] = []
        self.flags: list[np.ndarray] = []
        self.reports: list[TickReport] = []
        self.fallen: list[bool] = []

    def __call__(self, state: MeasuredState, report: TickReport) -> None:
        q, v = np.asarray(state.q, dtype=float), np.asarray(state.v, dtype=float)
        pin.computeCentroidalMomentum(self.robot.model, self.data, q, v)
        self.t.append(float(state.t))
        self.q.append(q.copy())
        self.v.append(v.copy())
        self.com.append(np.array(self.data.com[0]))
        self.h.append(np.array(self.data.hg.vector))
        contacts = state.contacts or {}
        self.flags.append(np.array([bool(contacts.get(e, False)) for e in self.effectors]))
        self.reports.append(report)
        self.fallen.append(bool(q[2] < self.fall_height(report) or np.rad2deg(tilt(q)) > FALL_TILT_DEG))

    def fall_height(self, report: TickReport) -> float:
        """FALL_HEIGHT_RATIO x the planned base height now (first knot before the plan, last after)."""
        if report.mode == "execute":
            self.started = True
            reference = float(np.interp(report.plan_time_sec, self.plan_times, self.plan_height))
        else:
            reference = float(self.plan_height[-1] if self.started else self.plan_height[0])
        return FALL_HEIGHT_RATIO * reference

    def fallen_for(self, seconds: float, dt: float) -> bool:
        n = int(round(seconds / dt))
        return len(self.fallen) >= n > 0 and all(self.fallen[-n:])

    def run(self) -> MeasuredRun:
        h = np.array(self.h)
        flags = np.array(self.flags, dtype=bool)
        return MeasuredRun(
            t=np.array(self.t),
            q=np.array(self.q),
            v=np.array(self.v),
            com=np.array(self.com),
            lmom=h[:, :3],
            amom=h[:, 3:],
            contact_t=np.array(self.t),
            contact_force=np.zeros((flags.shape[0], len(self.effectors), 3)),
            in_contact=flags,
        )


def _plan(robot: RobotModel, motion: str) -> tuple[MotionPlan | None, dict[str, Any]]:
    wall, cpu = time.perf_counter(), time.process_time()
    try:
        plan = plan_motion(load_motion(robot.name, motion), robot)
        status = plan.stats.status or "ok"
    except Exception as exc:  # a benchmark row per motion, whatever the planner says
        plan, status = None, f"error: {type(exc).__name__}: {exc}"
    return plan, {
        "plan_status": status,
        "plan_sec": time.perf_counter() - wall,
        "plan_cpu_sec": time.process_time() - cpu,
        "duration_sec": plan.duration if plan is not None else None,
        "knots": plan.num_knots if plan is not None else None,
    }


def _gains(plan: MotionPlan, robot: RobotModel) -> tuple[FeedbackGains | None, dict[str, Any]]:
    wall, cpu = time.perf_counter(), time.process_time()
    try:
        gains: FeedbackGains | None = compute_gains(plan, robot)
        status = "ok"
    except Exception as exc:  # run without gains then (the controller's own PD), and say so
        gains, status = None, f"error: {type(exc).__name__}: {exc}"
    return gains, {
        "gains_status": status,
        "gains_sec": time.perf_counter() - wall,
        "gains_cpu_sec": time.process_time() - cpu,
    }


def _execute(
    robot: RobotModel, plan: MotionPlan, gains: FeedbackGains | None, args: argparse.Namespace
) -> dict[str, Any]:
    sim = Simulator(robot, terrain=plan.terrain)
    sim.reset(plan.q[0], plan.v[0])
    interface = SimulatorInterface(sim, robot)
    controller = Controller(robot, args.settings)
    dt = controller.settings.dt
    recorder = _Recorder(robot, plan)
    wall, cpu = time.perf_counter(), time.process_time()
    run_closed_loop(controller, interface, args.balance_sec, recorder)
    balance_ticks = len(recorder.reports)
    plan_start = interface.t + dt  # the plan starts at the tick after execute()
    controller.execute(plan, gains)
    total = plan.duration + args.tail_sec
    stopped_early = False
    chunk = 0.1
    elapsed = 0.0
    while elapsed < total - 1e-9:
        step = min(chunk, total - elapsed)
        run_closed_loop(controller, interface, step, recorder)
        elapsed += step
        if recorder.fallen_for(args.stop_after_fall_sec, dt):
            stopped_early = True
            break
    wall_sec, cpu_sec = time.perf_counter() - wall, time.process_time() - cpu

    run = recorder.run()
    executing = [r for r in recorder.reports[balance_ticks:] if r.mode == "execute"]
    if executing:
        plan_start = executing[0].t - executing[0].plan_time_sec
    summary = tracking_summary(plan, run, plan_start, robot, FALL_HEIGHT_RATIO * float(plan.q[0][2]))
    tau_max = np.asarray(robot.tau_max, dtype=float)
    if executing:
        ratio = np.abs(np.array([r.tau for r in executing])) / tau_max
        saturated = ratio >= SATURATION_RATIO
        per_joint = saturated.mean(axis=0)
        worst = int(np.argmax(per_joint))
        saturation = {
            "saturation_fraction_max": float(per_joint[worst]),
            "saturated_joint": robot.joint_names[worst] if per_joint[worst] > 0 else None,
            "saturation_any_fraction": float(np.mean(np.any(saturated, axis=1))),
            "saturated_joints": {
                robot.joint_names[j]: round(float(per_joint[j]), 4)
                for j in np.argsort(-per_joint)[:5]
                if per_joint[j] > 0
            },
            "hid_saturated_fraction": float(np.mean([r.saturated for r in executing])),
        }
    else:
        saturation = {"saturation_fraction_max": None}
    fallen = np.array(recorder.fallen)
    heights = run.q[:, 2]
    tilts = np.rad2deg([tilt(q) for q in run.q])
    first = float(run.t[int(np.argmax(fallen))] - plan_start) if np.any(fallen) else None
    flight = {
        key: summary[key]
        for key in ("planned_flight_sec", "measured_all_off_sec", "flight_fraction_all_feet_off")
        if key in summary and summary.get("planned_flight_sec", 0.0) > 0.0
    }
    completed = bool(controller.mode == "balance" and not controller.executing and executing)
    return {
        "sim_sec": float(len(recorder.reports) * dt),
        "wall_sec": wall_sec,
        "cpu_sec": cpu_sec,
        "stopped_early": stopped_early,
        "fell": bool(np.any(fallen)),
        "first_fall_time_sec": first,
        "max_tilt_deg": float(np.max(tilts)),
        "min_base_height_ratio": float(np.min(heights) / plan.q[0][2]),
        "below_half_initial_height": bool(np.any(heights < FALL_HEIGHT_RATIO * plan.q[0][2])),
        "com_rms_m": summary.get("com_rms_m"),
        "com_max_m": summary.get("com_max_m"),
        "lmom_rms": summary.get("lmom_rms_kg_m_per_s"),
        "amom_rms": summary.get("amom_rms_kg_m2_per_s"),
        **saturation,
        "qp_failures": int(sum(not r.success for r in recorder.reports)),
        "fallback_ticks": int(sum(r.fallback for r in recorder.reports)),
        "tick_failures": int(controller.failures),
        "executing_ticks": len(executing),
        "plan_completed": completed,
        **flight,
    }


def run_case(robot: RobotModel, motion: str, args: argparse.Namespace) -> dict[str, Any]:
    row: dict[str, Any] = {"robot": robot.name, "motion": motion}
    plan, info = _plan(robot, motion)
    row.update(info)
    if plan is None:
        row.update({"success": False, "fell": None})
        return row
    gains, info = _gains(plan, robot)
    row.update(info)
    row.update(_execute(robot, plan, gains, args))
    row["success"] = bool(not row["fell"] and row["plan_completed"])
    return row


def summarize(cases: list[dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for robot in sorted({c["robot"] for c in cases}):
        rows = [c for c in cases if c["robot"] == robot]
        ok = [c["motion"] for c in rows if c.get("success")]
        out[robot] = {
            "motions": len(rows),
            "succeeded": len(ok),
            "success_rate": len(ok) / len(rows),
            "planned": sum(not str(c["plan_status"]).startswith("error") for c in rows),
            "ok": ok,
            "failed": [c["motion"] for c in rows if not c.get("success")],
        }
    return out


def write(path: Path, cases: list[dict[str, Any]], meta: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps({"cases": cases, "summary": summarize(cases), "meta": meta}, indent=1))
    tmp.replace(path)


def _overrides(items: list[str], option: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise SystemExit(f"{option} {item!r}: expected NAME=VALUE")
        out[name] = json.loads(value)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", type=Path, required=True)
    parser.add_argument("--robot", action="append", help="only this robot (repeatable)")
    parser.add_argument("--motion", action="append", help="only this motion name (repeatable)")
    parser.add_argument("--balance-sec", type=float, default=0.5)
    parser.add_argument("--tail-sec", type=float, default=1.0)
    parser.add_argument("--stop-after-fall-sec", type=float, default=0.5)
    parser.add_argument(
        "--hid",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a HidSettings field for the runs (repeatable; experiments)",
    )
    parser.add_argument(
        "--controller",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a ControllerSettings field for the runs (repeatable; experiments)",
    )
    parser.add_argument("--merge", type=Path, nargs="+", help="merge these result files into --json")
    args = parser.parse_args(argv)
    hid_overrides = _overrides(args.hid, "--hid")
    controller_overrides = _overrides(args.controller, "--controller")
    args.settings = ControllerSettings(
        hid=dataclasses.replace(HidSettings(), **hid_overrides), **controller_overrides
    )
    meta = {
        "host": platform.node(),
        "load_average": list(os.getloadavg()),
        "balance_sec": args.balance_sec,
        "tail_sec": args.tail_sec,
        "fall": f"base height < {FALL_HEIGHT_RATIO} x planned or tilt > {FALL_TILT_DEG} deg",
        "saturation_ratio": SATURATION_RATIO,
        "hid_overrides": hid_overrides,
        "controller_overrides": controller_overrides,
    }
    if args.merge:
        merged: dict[tuple[str, str], dict[str, Any]] = {}
        for path in args.merge:
            source = json.loads(path.read_text())
            for case in source["cases"]:
                case.setdefault("source", str(path))
                for key in ("hid_overrides", "controller_overrides"):
                    case.setdefault(key, source.get("meta", {}).get(key, {}))
                merged[(case["robot"], case["motion"])] = case
        write(
            args.json,
            [merged[k] for k in sorted(merged)],
            {**meta, "merged_from": [str(p) for p in args.merge]},
        )
        return 0
    cases: list[dict[str, Any]] = []
    for entry in list_motions():
        robot_name, motion = entry.split("/")
        if args.robot and robot_name not in args.robot:
            continue
        if args.motion and motion not in args.motion:
            continue
        print(f"{robot_name}/{motion} ...", flush=True)
        row = run_case(load_robot(robot_name), motion, args)
        keys = ("plan_status", "fell", "first_fall_time_sec", "com_rms_m", "saturation_fraction_max",
                "saturated_joint", "qp_failures", "wall_sec")  # fmt: skip
        print("  " + ", ".join(f"{k}={row.get(k)}" for k in keys), flush=True)
        cases.append(row)
        write(args.json, cases, meta)
    write(args.json, cases, meta)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
