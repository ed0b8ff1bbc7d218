#!/usr/bin/env python3
"""Benchmark of the closed loop over ROS 2 in lockstep: real-time factor and CPU per tick.

    python scripts/bench/closed_loop.py --json out/bench/closed_loop.json [--robots solo12 talos]
        [--sim-sec 5] [--warmup-sec 2]

The real graph (ARCHITECTURE.md §2): the ``mujoco_bridge`` node in ``lockstep`` and the
``feedback`` node (balance: the full 1 kHz HID on every state), each in its own process,
over real DDS on loopback. Per robot, over a window of ``--sim-sec`` of sim time after
``--warmup-sec`` of wall time, the JSON row holds:

- ``sim_sec``, ``wall_sec``, ``rtf``: sim time advanced (from the bridge's ``~/status``)
  over wall time; ``ticks`` = sim_sec / 1 ms.
- ``cpu_us_per_tick``: per process (``bridge``, ``feedback``), CPU time (user + system,
  all threads, from ``/proc/<pid>/stat``) over the window divided by the ticks, and the
  same for the main thread alone (``main_thread``: the loop; the rest are DDS and
  executor threads).
- ``phases_us_per_tick``: the nodes' own per-phase thread CPU (parameter
  ``timing_log_sec``: the tick thread's ``time.thread_time`` around wait / take /
  controller / publish in the feedback node, publish / wait / take / step / other in the
  bridge), averaged over the log lines written inside the window; ``controller`` is
  ``Controller.tick`` (plan sampling, gains, HID cascade, torque recovery).
- ``late_commands``, ``commands_applied`` over the window (lockstep: no late command).

CPU times exclude preemption by other processes, so they are comparable under the load
of a shared machine; ``rtf`` is wall-clock and is not. The JSON records the load average.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
for sub in ("scripts", "ros2_ws/src/kd_core", "ros2_ws/src/kd_mujoco_bridge", "ros2_ws/src/kd_feedback"):
    if str(ROOT / sub) not in sys.path:
        sys.path.insert(0, str(ROOT / sub))

_TICKS_PER_SEC = os.sysconf("SC_CLK_TCK")
_TIMING = re.compile(r"timing ticks=(\d+) (.*) \(thread CPU")


def _cpu_sec(stat_path: Path) -> float:
    """utime + stime [s] of a /proc stat file (process or thread)."""
    text = stat_path.read_text()
    fields = text[text.rindex(")") + 2 :].split()
    return (int(fields[11]) + int(fields[12])) / _TICKS_PER_SEC


def cpu_sample(pid: int) -> dict[str, float]:
    """CPU seconds of process ``pid`` (all threads) and of its main thread."""
    return {
        "process": _cpu_sec(Path(f"/proc/{pid}/stat")),
        "main_thread": _cpu_sec(Path(f"/proc/{pid}/task/{pid}/stat")),
    }


def timing_lines(log: Path) -> list[tuple[int, dict[str, float]]]:
    """The ``timing`` lines of a node log: (ticks, {phase: us per tick})."""
    out: list[tuple[int, dict[str, float]]] = []
    if not log.exists():
        return out
    for line in log.read_text(errors="replace").splitlines():
        m = _TIMING.search(line)
        if m:
            phases = {k: float(v) for k, v in (kv.split("=") for kv in m.group(2).split())}
            out.append((int(m.group(1)), phases))
    return out


def weighted_phases(lines: list[tuple[int, dict[str, float]]]) -> dict[str, float]:
    """Tick-weighted mean of the phase figures of ``lines``."""
    total = sum(n for n, _ in lines)
    if total == 0:
        return {}
    keys = lines[0][1].keys()
    return {k: sum(n * p[k] for n, p in lines) / total for k in keys}


def bench_robot(
    robot: str, sim_sec: float, warmup_sec: float, log_dir: Path, timing_sec: float, bridge_extra: dict
) -> dict:
    from kdtools.launcher import Graph, NodeSpec
    from kdtools.ros_helpers import Client

    from kd_msgs.msg import BridgeStatus

    specs = [
        NodeSpec("mujoco_bridge", "kd_mujoco_bridge.node",
                 {"robot": robot, "mode": "lockstep", "timing_log_sec": timing_sec, **bridge_extra},
                 wait_services=["/mujoco_bridge/reset"], wait_topics=["/joint_states"]),
        NodeSpec("feedback", "kd_feedback.node", {"robot": robot, "timing_log_sec": timing_sec},
                 wait_services=["/feedback/execute"]),
    ]  # fmt: skip
    logs = {"bridge": log_dir / "mujoco_bridge.log", "feedback": log_dir / "feedback.log"}
    with (
        Graph(specs, timeout_sec=120.0, log_dir=log_dir, record=False) as graph,
        Client(graph.domain_id, "closed_loop_bench") as client,
    ):
        pids = {"bridge": graph.pids()["mujoco_bridge"], "feedback": graph.pids()["feedback"]}
        status: list[BridgeStatus] = []
        client.subscribe("/mujoco_bridge/status", BridgeStatus, status.append)
        if not client.spin_until(lambda: bool(status) and status[-1].commands_applied > 100, 120.0):
            raise RuntimeError(f"{robot}: the feedback node never answered the bridge")
        client.spin_for(warmup_sec)
        first = status[-1]
        wall0 = time.monotonic()
        cpu0 = {k: cpu_sample(p) for k, p in pids.items()}
        lines0 = {k: len(timing_lines(p)) for k, p in logs.items()}
        done = client.spin_until(
            lambda: status[-1].sim_time_sec - first.sim_time_sec >= sim_sec, 60.0 * sim_sec + 60.0
        )
        last = status[-1]
        wall1 = time.monotonic()
        cpu1 = {k: cpu_sample(p) for k, p in pids.items()}
        # the status is published at 10 Hz: correct the wall window to the status instants
        sim = float(last.sim_time_sec - first.sim_time_sec)
        wall = wall1 - wall0
        client.spin_for(1.5 * timing_sec)  # let the last timing lines of the window reach the logs
        alive = graph.alive()
    ticks = max(int(round(sim / 1e-3)), 1)
    cpu = {
        k: {part: (cpu1[k][part] - cpu0[k][part]) / ticks * 1e6 for part in ("process", "main_thread")}
        for k in pids
    }
    phases = {k: weighted_phases(timing_lines(p)[lines0[k] :]) for k, p in logs.items()}
    return {
        "robot": robot,
        "completed": bool(done),
        "sim_sec": sim,
        "wall_sec": wall,
        "rtf": sim / wall if wall > 0 else 0.0,
        "ticks": ticks,
        "cpu_us_per_tick": cpu,
        "phases_us_per_tick": phases,
        "late_commands": int(last.late_commands - first.late_commands),
        "commands_applied": int(last.commands_applied - first.commands_applied),
        "nodes_alive_at_end": alive,
    }


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--json", required=True, help="output JSON path")
    parser.add_argument("--robots", nargs="+", default=["solo12", "talos"])
    parser.add_argument("--sim-sec", type=float, default=5.0, help="sim seconds measured per robot")
    parser.add_argument("--warmup-sec", type=float, default=2.0, help="wall seconds before measuring")
    parser.add_argument("--timing-log-sec", type=float, default=1.0, help="nodes' timing log period")
    parser.add_argument("--label", default="", help="free text stored in the JSON (e.g. the commit)")
    parser.add_argument(
        "--bridge-param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="extra bridge parameter (YAML value), e.g. contacts_rate_hz=250; repeatable",
    )
    args = parser.parse_args()
    bridge_extra = {}
    for item in args.bridge_param:
        name, sep, value = item.partition("=")
        if not sep or not name:
            parser.error(f"--bridge-param {item!r}: expected NAME=VALUE")
        bridge_extra[name] = yaml.safe_load(value)
    rows = []
    load_start = list(os.getloadavg())
    for robot in args.robots:
        with tempfile.TemporaryDirectory(prefix=f"kd_closed_loop_{robot}_") as tmp:
            row = bench_robot(
                robot, args.sim_sec, args.warmup_sec, Path(tmp), args.timing_log_sec, bridge_extra
            )
        row["bridge_parameters"] = bridge_extra
        print(json.dumps(row), flush=True)
        rows.append(row)
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    meta = {
        "cpu_count": os.cpu_count(),
        "load_average_1_5_15min_start": load_start,
        "load_average_1_5_15min_end": list(os.getloadavg()),
        "platform": platform.platform(),
        "label": args.label,
    }
    out.write_text(json.dumps({"robots": rows, "machine": meta}, indent=2))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
