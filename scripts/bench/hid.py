#!/usr/bin/env python3
"""Benchmark of the 1 kHz hierarchical inverse dynamics controller (issue 6).

    python scripts/bench/hid.py --json out/bench/hid.json [--ticks 5000] [--ros-sim-sec 5] [--no-ros]

Writes {"ticks": [...], "peer": [...], "closed_loop": [...], "machine": {...}}:

- ticks: per robot and contact configuration, percentiles (p50_us, p99_us, max_us: wall
  time; thread_cpu: CPU time of the ticking thread, which excludes preemption by other
  processes on a shared machine) of
  ``Controller.tick`` (state -> torques, everything included: pinocchio terms, plan
  sampling, references, the QP cascade, torque recovery) over >= ``--ticks`` ticks.
  "all_stance" is measured in closed loop against the MuJoCo ``Simulator`` (balance;
  only the tick is timed, not the simulation step). Configurations with a swing
  effector are measured by replaying the recorded closed-loop states into a second
  controller executing a static plan with that contact set (open loop: the QP has the
  swing configuration's size and sparsity, the states are realistic and vary smoothly,
  which is what warm starting sees).
- each tick entry also gives ``shortcut_fraction``: the share of ticks whose QP was solved by the
  active-set shortcut of the cascade (KKT system of the last working set, no proxsuite call).
- peer: TSID is not installable here (no wheel for libtsid; it needs a source build
  against Eigen), so no peer is run; the entry says so.
- closed_loop: the real graph over ROS (bridge in lockstep + feedback node, real DDS
  on loopback): sim seconds advanced over wall seconds, per robot and per feedback
  executor kind ("split", "single", "multi").
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from kd_core.plan import MotionPlan
from kd_core.robots import RobotModel, load_robot
from kd_feedback.controller import Controller, MeasuredState, SimulatorInterface


def percentiles(samples_us: list[float]) -> dict[str, float]:
    a = np.asarray(samples_us)
    return {
        "n": int(a.size),
        "p50_us": float(np.percentile(a, 50)),
        "p90_us": float(np.percentile(a, 90)),
        "p99_us": float(np.percentile(a, 99)),
        "max_us": float(a.max()),
        "mean_us": float(a.mean()),
    }


def static_plan(robot: RobotModel, q: np.ndarray, stance: list[str], duration: float) -> MotionPlan:
    """Two-knot plan holding q with the given stance set (swing effectors 2 cm above their spot)."""
    import pinocchio as pin

    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    feet = [e.name for e in robot.end_effectors if e.role == "foot"]
    com = pin.centerOfMass(model, data, q)
    n = 2
    e = len(feet)
    positions = np.array([[data.oMf[robot.frame_id(f)].translation for f in feet]] * n)
    orientations = np.zeros((n, e, 4))
    for k, f in enumerate(feet):
        rot = pin.Quaternion(data.oMf[robot.frame_id(f)].rotation).coeffs()  # x, y, z, w
        orientations[:, k] = rot
    active = np.array([[f in stance for f in feet]] * n)
    forces = np.zeros((n, e, 3))
    for k, f in enumerate(feet):
        if f in stance:
            forces[:, k, 2] = robot.mass * 9.81 / len(stance)
        else:
            positions[:, k, 2] += 0.02
    return MotionPlan(
        robot=robot.name,
        times=np.array([0.0, duration]),
        com=np.array([com, com]),
        lmom=np.zeros((n, 3)),
        amom=np.zeros((n, 3)),
        effectors=tuple(feet),
        forces=forces,
        torques=np.zeros((n, e, 3)),
        cops=positions.copy(),
        effector_positions=positions,
        effector_orientations=orientations,
        contact_active=active,
        joint_names=tuple(robot.joint_names),
        q=np.array([q, q]),
        v=np.zeros((n, robot.nv)),
        a=np.zeros((n, robot.nv)),
        motion_name="bench_static",
    )


def bench_ticks(name: str, ticks: int) -> list[dict]:
    from kd_mujoco_bridge.simulator import Simulator

    robot = load_robot(name)
    sim = Simulator(robot)
    interface = SimulatorInterface(sim, robot)
    controller = Controller(robot)
    for _ in range(200):  # warm up (first QP init per configuration)
        state = interface.read_state()
        interface.apply_torques(controller.tick(state).tau)
    states: list[MeasuredState] = []
    times_us, cpu_us, qp_us, shortcuts = [], [], [], 0
    for _ in range(ticks):
        state = interface.read_state()
        start, cpu = time.perf_counter(), time.thread_time()
        report = controller.tick(state)
        times_us.append((time.perf_counter() - start) * 1e6)
        cpu_us.append((time.thread_time() - cpu) * 1e6)
        qp_us.append(report.qp_time_us)
        shortcuts += bool(getattr(report, "shortcut", False))
        interface.apply_torques(report.tau)
        states.append(MeasuredState(state.t, state.q.copy(), state.v.copy(), None))
    feet = [e.name for e in robot.end_effectors if e.role == "foot"]
    results = [
        {
            "robot": name,
            "configuration": "all_stance",
            "stance": feet,
            "method": "closed loop with the MuJoCo Simulator (balance)",
            "failures": controller.failures,
            **percentiles(times_us),
            "thread_cpu": percentiles(cpu_us),
            "hid_only": percentiles(qp_us),
            "shortcut_fraction": shortcuts / ticks,
        }
    ]
    swing = feet[-1]
    stance = feet[:-1]
    replay = Controller(robot)
    plan = static_plan(robot, states[0].q, stance, duration=states[-1].t + 10.0)
    replay.execute(plan)
    times_us, cpu_us, qp_us, shortcuts = [], [], [], 0
    for state in states[:100]:
        replay.tick(state)
    for state in states:
        start, cpu = time.perf_counter(), time.thread_time()
        report = replay.tick(state)
        times_us.append((time.perf_counter() - start) * 1e6)
        cpu_us.append((time.thread_time() - cpu) * 1e6)
        qp_us.append(report.qp_time_us)
        shortcuts += bool(getattr(report, "shortcut", False))
    assert report.stance == tuple(stance), report.stance
    results.append(
        {
            "robot": name,
            "configuration": f"swing_{swing}",
            "stance": stance,
            "method": "open-loop replay of the closed-loop states, static plan with this contact set",
            "failures": replay.failures,
            **percentiles(times_us),
            "thread_cpu": percentiles(cpu_us),
            "hid_only": percentiles(qp_us),
            "shortcut_fraction": shortcuts / len(states),
        }
    )
    return results


def bench_ros(name: str, sim_sec: float, executor: str) -> dict:
    from kdtools.launcher import Graph, NodeSpec
    from kdtools.ros_helpers import Client

    from kd_msgs.msg import BridgeStatus, ControllerStatus

    specs = [
        NodeSpec("mujoco_bridge", "kd_mujoco_bridge.node", {"robot": name, "mode": "lockstep"},
                 wait_services=["/mujoco_bridge/reset"], wait_topics=["/joint_states"]),
        NodeSpec("feedback", "kd_feedback.node", {"robot": name, "executor": executor},
                 wait_services=["/feedback/execute"]),
    ]  # fmt: skip
    with Graph(specs, timeout_sec=90.0) as graph, Client(graph.domain_id) as client:
        bridge: list[BridgeStatus] = []
        feedback: list[ControllerStatus] = []
        client.subscribe("/mujoco_bridge/status", BridgeStatus, bridge.append)
        client.subscribe("/feedback/status", ControllerStatus, feedback.append)
        client.spin_until(lambda: len(bridge) > 2 and len(feedback) > 2, 60.0)
        sim0, wall0 = bridge[-1].sim_time_sec, time.monotonic()
        client.spin_until(lambda: bridge[-1].sim_time_sec >= sim0 + sim_sec, 60.0 * sim_sec + 60.0)
        sim1, wall1 = bridge[-1].sim_time_sec, time.monotonic()
        last = bridge[-1]
        status = feedback[-1]
        return {
            "robot": name,
            "executor": executor,
            "sim_sec": float(sim1 - sim0),
            "wall_sec": float(wall1 - wall0),
            "rtf": float((sim1 - sim0) / (wall1 - wall0)),
            "late_commands": int(last.late_commands),
            "commands_applied": int(last.commands_applied),
            "feedback_qp_time_p99_us": float(status.qp_time_p99_us),
            "feedback_failures": int(status.qp_failures),
        }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--json", required=True, help="output file")
    parser.add_argument("--ticks", type=int, default=5000)
    parser.add_argument("--robots", nargs="+", default=["solo12", "talos"])
    parser.add_argument("--ros-sim-sec", type=float, default=5.0)
    parser.add_argument("--executors", nargs="+", default=["poll", "split", "single", "multi"])
    parser.add_argument("--no-ros", action="store_true", help="skip the closed loop over ROS")
    args = parser.parse_args()
    load = os.getloadavg()
    out: dict = {
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "loadavg_at_start": load},
        "ticks": [],
        "peer": [],
        "peer_reason": (
            "TSID is not available: pip has no tsid/libtsid wheel for this platform and a source build "
            "against Eigen is outside the pinned requirements, so no TSID peer was run (ratio unavailable)"
        ),
        "closed_loop": [],
    }
    for name in args.robots:
        out["ticks"].extend(bench_ticks(name, args.ticks))
        print(json.dumps(out["ticks"][-2:], indent=1), flush=True)
    if not args.no_ros:
        for name in args.robots:
            executors = args.executors if name == args.robots[0] else [args.executors[0]]
            for executor in executors:
                out["closed_loop"].append(bench_ros(name, args.ros_sim_sec, executor))
                print(json.dumps(out["closed_loop"][-1]), flush=True)
    out["machine"]["loadavg_at_end"] = os.getloadavg()
    path = Path(args.json)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
