"""The main job (plan → gains → execute → report) and the CLI commands built on it.

``run_demo`` starts the whole graph with the launcher, drives it only through
services and topics, and writes ``out/<robot>_<motion>_<timestamp>/`` with
``summary.json``, PNG plots, ``video.mp4`` and ``run.mcap``.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from kdtools.launcher import ROOT, Graph, load_graph_file

DEFAULT_GRAPH = ROOT / "scripts" / "graphs" / "kd.yaml"
SETTLE_SEC = 1.0  # sim time recorded after the plan ends (balance)


def record_topics() -> dict[str, Any]:
    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from visualization_msgs.msg import MarkerArray

    from kd_msgs.msg import BridgeStatus, ContactWrenches, ControllerStatus, JointTorqueCommand, MotionPlan

    return {
        "/clock": Clock, "/joint_states": JointState, "/base_state": Odometry,
        "/contact_wrenches": ContactWrenches, "/joint_torque_cmd": JointTorqueCommand,
        "/mujoco_bridge/status": BridgeStatus, "/feedback/status": ControllerStatus,
        "/feedback/momentum_desired": TwistStamped, "/feedback/momentum_measured": TwistStamped,
        "/planner/motion_plan": MotionPlan, "/planner/markers": MarkerArray,
    }  # fmt: skip


class Stages:
    """Console progress, one line per stage, with wall times."""

    def __init__(self) -> None:
        self.start = time.perf_counter()
        self.times: dict[str, float] = {}
        self._current: tuple[str, float] | None = None

    def __call__(self, name: str) -> None:
        self.end()
        print(f"[kd] {name} ...", flush=True)
        self._current = (name, time.perf_counter())

    def end(self) -> None:
        if self._current:
            name, t0 = self._current
            self.times[name] = time.perf_counter() - t0
            print(f"[kd]   done in {self.times[name]:.1f} s", flush=True)
            self._current = None


def execute_and_wait(client: Any, plan_msg: Any, gains_msg: Any, duration: float, start_delay: float,
                     timeout_sec: float, on_status: Callable[[Any], None] | None = None) -> tuple[Any, float | None]:  # fmt: skip
    """Call /feedback/execute and wait until the plan ran and SETTLE_SEC of balance followed.

    Returns (execute response, plan start in sim time or None when it never started).
    """
    from kd_core.stamps import stamp_to_sec
    from kd_msgs.msg import ControllerStatus
    from kd_msgs.srv import ExecutePlan

    statuses: list[Any] = []
    sub = client.subscribe("/feedback/status", ControllerStatus, statuses.append)
    try:
        request = ExecutePlan.Request(plan=plan_msg, gains=gains_msg, start_delay_sec=float(start_delay))
        response = client.call("/feedback/execute", ExecutePlan, request, timeout_sec=60.0)
        if not response.success:
            return response, None
        plan_start: float | None = None

        def done() -> bool:
            nonlocal plan_start
            for s in statuses:
                if s.mode == "execute" and s.plan_id == plan_msg.plan_id and plan_start is None:
                    plan_start = stamp_to_sec(s.header.stamp) - s.plan_time_sec
            if plan_start is None or not statuses:
                return False
            last = statuses[-1]
            now = stamp_to_sec(last.header.stamp)
            return now >= plan_start + duration + SETTLE_SEC

        client.spin_until(done, timeout_sec)
        if on_status:
            for s in statuses:
                on_status(s)
        return response, plan_start
    finally:
        client.node.destroy_subscription(sub)


def run_demo(
    robot_name: str, motion: str, out_root: Path, video: bool = True, start_delay: float = 0.5
) -> int:
    """The main job. Returns the process exit code (0 when the motion succeeded)."""
    from kd_core import ros_convert
    from kd_core.robots import load_robot
    from kd_msgs.srv import ComputeGains, PlanMotion, ResetSimulation
    from kdtools.recorder import Recorder
    from kdtools.report import measured_run, plot_report, render_video, tracking_summary
    from kdtools.ros_helpers import Client

    stamp = datetime.now(UTC).strftime("%Y%m%d_%H%M%S")
    out_dir = out_root / f"{robot_name}_{motion}_{stamp}"
    out_dir.mkdir(parents=True, exist_ok=True)
    stage = Stages()
    summary: dict[str, Any] = {
        "robot": robot_name,
        "motion": motion,
        "success": False,
        "output": str(out_dir),
    }
    robot = load_robot(robot_name)
    specs = load_graph_file(DEFAULT_GRAPH)
    for spec in specs:
        spec.parameters["robot"] = robot_name
    stage("starting the graph (mujoco_bridge, planner, feedback)")
    try:
        with (
            Graph(specs, timeout_sec=120.0, log_dir=out_dir / "logs") as graph,
            Client(graph.domain_id) as client,
        ):
            summary["ros_domain_id"] = graph.domain_id
            recorder = Recorder(client, record_topics())
            stage(f"planning {robot_name}/{motion} (kino-dynamic optimization)")
            response = client.call(
                "/planner/plan_motion", PlanMotion, PlanMotion.Request(robot=robot_name, motion=motion), 900.0
            )
            print(f"[kd]   {response.message}", flush=True)
            if not response.success:
                summary["error"] = f"plan_motion: {response.message}"
                raise RuntimeError(summary["error"])
            plan_msg = response.plan
            plan = ros_convert.motion_plan_from_msg(plan_msg)
            summary["planning"] = {
                "knots": plan.num_knots, "duration_sec": plan.duration, "status": plan.stats.status,
                "kd_iterations": plan.stats.kd_iterations, "dynamics_sec": plan.stats.dynamics_sec,
                "kinematics_sec": plan.stats.kinematics_sec, "total_sec": plan.stats.total_sec,
                "dynamics_residual": plan.stats.dynamics_residual, "com_error_max_m": plan.stats.com_error_max_m,
                "lmom_error_max": plan.stats.lmom_error_max, "amom_error_max": plan.stats.amom_error_max,
            }  # fmt: skip
            stage("resetting the simulation to the plan's initial state and terrain")
            reset = ResetSimulation.Request(robot=robot_name, q=plan.q[0].tolist(), v=plan.v[0].tolist())
            reset.set_terrain = True
            reset.terrain = plan_msg.terrain
            response = client.call("/mujoco_bridge/reset", ResetSimulation, reset, 60.0)
            if not response.success:
                summary["error"] = f"reset: {response.message}"
                raise RuntimeError(summary["error"])
            stage("computing feedback gains (TV-LQR / risk-sensitive)")
            t0 = time.perf_counter()
            response = client.call(
                "/feedback/compute_gains", ComputeGains, ComputeGains.Request(plan=plan_msg), 900.0
            )
            summary["gains"] = {"success": response.success, "message": response.message,
                                "compute_sec": time.perf_counter() - t0}  # fmt: skip
            print(f"[kd]   {response.message}", flush=True)
            gains_msg = response.gains if response.success else type(response.gains)(plan_id=plan.plan_id)
            if not response.success:
                print("[kd]   continuing without gains (feedforward + HID task feedback)", flush=True)
            stage(f"executing the plan in MuJoCo ({plan.duration:.2f} s of motion, lockstep 1 kHz)")
            t0 = time.perf_counter()
            response, plan_start = execute_and_wait(
                client,
                plan_msg,
                gains_msg,
                plan.duration,
                start_delay,
                timeout_sec=120.0 + 60.0 * plan.duration,
            )
            summary["execution"] = {"accepted": response.success, "message": response.message,
                                    "wall_sec": time.perf_counter() - t0}  # fmt: skip
            if not response.success or plan_start is None:
                summary["error"] = f"execute: {response.message or 'the plan never started'}"
                raise RuntimeError(summary["error"])
            client.spin_for(0.3)
            recorder.close()
            stage.end()
        stage("analysing the run and writing the report")
        joint_states = recorder.decoded("/joint_states")
        run = measured_run(robot, joint_states, recorder.decoded("/base_state"),
                           recorder.decoded("/contact_wrenches"), plan.effectors)  # fmt: skip
        fall_height = 0.5 * float(robot.standing_configuration()[2])
        tracking = tracking_summary(plan, run, plan_start, robot, fall_height)
        bridge_status = recorder.decoded("/mujoco_bridge/status")
        controller_status = recorder.decoded("/feedback/status")
        safety = {}
        if bridge_status:
            last = bridge_status[-1]
            safety = {"late_commands": int(last.late_commands), "wrong_length_commands": int(last.wrong_length_commands),
                      "non_finite_commands": int(last.non_finite_commands), "clamped_commands": int(last.clamped_commands),
                      "real_time_factor_last": float(last.real_time_factor)}  # fmt: skip
        if controller_status:
            last = controller_status[-1]
            safety.update({"qp_failures": int(last.qp_failures), "saturations": int(last.saturations)})
        sim_span = float(run.t[-1] - run.t[0]) if run.t.size else 0.0
        summary["execution"].update({"plan_start_sim_sec": plan_start, "sim_sec_recorded": sim_span,
                                     "real_time_factor": sim_span / summary["execution"]["wall_sec"]})  # fmt: skip
        summary["tracking"] = tracking
        summary["safety"] = safety
        summary["success"] = not tracking.get("fell", True) and tracking.get("tracked_samples", 0) > 0
        summary["plots"] = [p.name for p in plot_report(plan, run, plan_start, out_dir)]
        summary["mcap_messages"] = recorder.write_mcap(out_dir / "run.mcap")
        if video:
            stage("rendering the video (MuJoCo offscreen, OSMesa)")
            summary["video_frames"] = render_video(robot, plan, run, out_dir / "video.mp4")
    except Exception as exc:  # the report must be written whatever happened
        summary.setdefault("error", f"{type(exc).__name__}: {exc}")
        print(f"[kd] FAILED: {summary['error']}", flush=True)
    stage.end()
    summary["stage_wall_sec"] = stage.times
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=_json_default))
    verdict = "succeeded" if summary["success"] else "FAILED"
    print(f"[kd] {robot_name}/{motion} {verdict}; report in {out_dir}", flush=True)
    return 0 if summary["success"] else 1


def _json_default(value: Any) -> Any:
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


# ---------------------------------------------------------------------------------------------- CLI
def register(sub: Any, commands: dict[str, Callable[[argparse.Namespace], int]]) -> None:
    p = sub.add_parser("plan-motion", help="plan a shipped motion on the running graph")
    p.add_argument("--robot", default="solo12")
    p.add_argument("--motion", default="jump")
    p.add_argument("--save", type=Path, help="write the plan (serialized MotionPlan) to this file")
    commands["plan-motion"] = cmd_plan_motion
    p = sub.add_parser("execute", help="compute gains for a saved plan and execute it")
    p.add_argument("plan", type=Path, help="file written by plan-motion --save")
    p.add_argument("--no-gains", action="store_true")
    p.add_argument("--no-reset", action="store_true", help="do not reset the simulation to the plan's start")
    commands["execute"] = cmd_execute
    p = sub.add_parser("record", help="record topics of the running graph into an MCAP file")
    p.add_argument("--out", type=Path, default=Path("out/record.mcap"))
    p.add_argument("--duration", type=float, default=5.0, help="wall seconds")
    commands["record"] = cmd_record
    p = sub.add_parser("demo", help="the main job: start a graph, plan, execute, report")
    p.add_argument("--robot", default="solo12")
    p.add_argument("--motion", default="jump")
    p.add_argument("--no-video", action="store_true")
    commands["demo"] = lambda a: run_demo(a.robot, a.motion, ROOT / "out", video=not a.no_video)


def cmd_plan_motion(args: argparse.Namespace) -> int:
    from rclpy.serialization import serialize_message

    from kd_msgs.srv import PlanMotion
    from kdtools.cli import client

    with client(args) as c:
        response = c.call(
            "/planner/plan_motion", PlanMotion, PlanMotion.Request(robot=args.robot, motion=args.motion), 900
        )
    print(response.message)
    if response.success and args.save:
        args.save.parent.mkdir(parents=True, exist_ok=True)
        args.save.write_bytes(serialize_message(response.plan))
        print(f"plan saved to {args.save}")
    return 0 if response.success else 1


def cmd_execute(args: argparse.Namespace) -> int:
    from rclpy.serialization import deserialize_message

    from kd_msgs.msg import FeedbackGains, MotionPlan
    from kd_msgs.srv import ComputeGains, ResetSimulation
    from kdtools.cli import client

    plan_msg = deserialize_message(args.plan.read_bytes(), MotionPlan)
    n = len(plan_msg.times_sec)
    duration = plan_msg.times_sec[-1] - plan_msg.times_sec[0] if n else 0.0
    with client(args) as c:
        if not args.no_reset:
            nq = plan_msg.nq
            reset = ResetSimulation.Request(robot=plan_msg.robot, q=list(plan_msg.q[:nq]),
                                            v=list(plan_msg.v[: plan_msg.nv]), set_terrain=True,
                                            terrain=plan_msg.terrain)  # fmt: skip
            r = c.call("/mujoco_bridge/reset", ResetSimulation, reset, 60)
            print(f"reset: {r.message or r.success}")
            if not r.success:
                return 1
        gains = FeedbackGains(plan_id=plan_msg.plan_id)
        if not args.no_gains:
            r = c.call("/feedback/compute_gains", ComputeGains, ComputeGains.Request(plan=plan_msg), 900)
            print(f"compute_gains: {r.message}")
            if r.success:
                gains = r.gains
        response, start = execute_and_wait(c, plan_msg, gains, duration, 0.5, 120 + 60 * duration)
        print(f"execute: {response.message}; plan started at sim time {start}")
        return 0 if response.success and start is not None else 1


def cmd_record(args: argparse.Namespace) -> int:
    from kdtools.cli import client
    from kdtools.recorder import Recorder

    with client(args) as c:
        recorder = Recorder(c, record_topics())
        c.spin_for(args.duration)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        n = recorder.write_mcap(args.out)
    print(f"{n} messages written to {args.out}")
    return 0 if n else 1
