#!/usr/bin/env python3
"""Benchmark of the MuJoCo bridge: real-time factors without and with ROS.

    python scripts/bench/bridge.py --json out/bench/bridge.json [--robots solo12 talos] [--sim-sec 5]

Rows of ``{"cases": [...]}`` carry ``robot``, ``mode``, ``steps``, ``wall_sec``, ``rtf``:

* ``raw``: ``Simulator.step`` in this process (MuJoCo + state conversion +
  the posture-hold torque law in Python), no ROS; also reports per-step time
  percentiles of the whole loop and the median of ``Simulator.step`` alone.
* ``lockstep``: the real ``mujoco_bridge`` node answered by the
  ``posture_hold`` node in another process over DDS (loopback); sim time per
  wall time measured from the bridge's ``~/status`` messages.
* ``realtime``: the same graph with the bridge in ``realtime`` mode (target
  rtf = 1; lower means the bridge could not keep up).

Wall-clock figures depend on the machine's load; the JSON records the CPU count.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
for sub in ("scripts", "ros2_ws/src/kd_core", "ros2_ws/src/kd_mujoco_bridge"):
    if str(ROOT / sub) not in sys.path:
        sys.path.insert(0, str(ROOT / sub))

import mujoco  # noqa: E402

from kd_core.robots import load_robot  # noqa: E402
from kd_mujoco_bridge.posture_hold import PostureHold  # noqa: E402
from kd_mujoco_bridge.simulator import Simulator  # noqa: E402


def bench_raw(robot_name: str, sim_sec: float) -> dict:
    robot = load_robot(robot_name)
    simulator = Simulator(robot)
    controller = PostureHold.for_robot(robot)
    steps = int(round(sim_sec / simulator.timestep))
    per_step = np.empty(steps)
    per_sim_step = np.empty(steps)
    start = time.perf_counter()
    for k in range(steps):
        t0 = time.perf_counter()
        q, v = simulator.state()
        tau = controller.compute_torques(q, v)
        t1 = time.perf_counter()
        simulator.step(tau)
        t2 = time.perf_counter()
        per_step[k] = t2 - t0
        per_sim_step[k] = t2 - t1
    wall = time.perf_counter() - start
    q, _ = simulator.state()
    return {
        "robot": robot_name,
        "mode": "raw",
        "steps": steps,
        "wall_sec": wall,
        "rtf": steps * simulator.timestep / wall,
        "step_usec_p50": float(np.percentile(per_step, 50) * 1e6),
        "step_usec_p90": float(np.percentile(per_step, 90) * 1e6),
        "step_usec_p99": float(np.percentile(per_step, 99) * 1e6),
        "simulator_step_usec_p50": float(np.percentile(per_sim_step, 50) * 1e6),
        "base_height_drift_m": float(q[2] - robot.standing_configuration()[2]),
    }


def bench_graph(robot_name: str, mode: str, sim_sec: float) -> dict:
    from kdtools.launcher import Graph, NodeSpec
    from kdtools.ros_helpers import Client

    from kd_msgs.msg import BridgeStatus
    from kd_msgs.srv import ResetSimulation

    bridge = NodeSpec(
        name="mujoco_bridge",
        module="kd_mujoco_bridge.node",
        parameters={"robot": robot_name, "mode": mode},
        wait_services=["/mujoco_bridge/reset"],
        wait_topics=["/joint_states", "/mujoco_bridge/status"],
    )
    hold = NodeSpec(
        name="posture_hold",
        module="kd_mujoco_bridge.hold_node",
        parameters={"robot": robot_name},
        wait_topics=["/joint_torque_cmd"],
    )
    with (
        Graph([bridge, hold], timeout_sec=120.0, record=False) as graph,
        Client(graph.domain_id, "bench") as client,
    ):
        status: list[BridgeStatus] = []
        client.subscribe("/mujoco_bridge/status", BridgeStatus, status.append)
        response = client.call("/mujoco_bridge/reset", ResetSimulation, ResetSimulation.Request(), 30.0)
        if not response.success:
            raise RuntimeError(response.message)
        client.spin_for(1.0)  # let the hold node's subscription settle
        if not client.spin_until(lambda: bool(status), 10.0):
            raise RuntimeError("no status from the bridge")
        first = status[-1]
        wall0 = time.monotonic()
        client.spin_until(lambda: status[-1].sim_time_sec - first.sim_time_sec >= sim_sec, 20 * sim_sec + 60)
        wall = time.monotonic() - wall0
        last = status[-1]
        sim = last.sim_time_sec - first.sim_time_sec
        return {
            "robot": robot_name,
            "mode": mode,
            "steps": int(round(sim / 1e-3)),
            "wall_sec": wall,
            "rtf": sim / wall,
            "commands_applied": int(last.commands_applied - first.commands_applied),
            "late_commands": int(last.late_commands - first.late_commands),
            "alive": graph.alive(),
        }


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--json", required=True, help="output JSON path")
    parser.add_argument("--robots", nargs="+", default=["solo12", "talos"])
    parser.add_argument("--modes", nargs="+", default=["raw", "lockstep", "realtime"])
    parser.add_argument("--sim-sec", type=float, default=5.0, help="simulated seconds per case")
    args = parser.parse_args()
    cases = []
    for robot in args.robots:
        for mode in args.modes:
            row = bench_raw(robot, args.sim_sec) if mode == "raw" else bench_graph(robot, mode, args.sim_sec)
            print(json.dumps(row), flush=True)
            cases.append(row)
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    meta = {
        "cpu_count": os.cpu_count(),
        "load_average_1_5_15min": list(os.getloadavg()),
        "platform": platform.platform(),
        "mujoco": mujoco.__version__,
    }
    out.write_text(json.dumps({"cases": cases, "machine": meta}, indent=2))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
