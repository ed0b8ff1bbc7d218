"""The feedback node over ROS with the real MuJoCo bridge in lockstep (real DDS on loopback).

Balance 10 s of sim time (base drift <= 1 cm), a lateral push (Solo12 0.5 N s, Talos 20 N s),
bad ~/execute requests answered success=false while balancing continues, and a plan
executed end to end over the graph.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("kd_msgs.msg")

from geometry_msgs.msg import Vector3, Wrench
from kdtools.launcher import Graph, NodeSpec
from kdtools.ros_helpers import Client
from nav_msgs.msg import Odometry
from std_srvs.srv import Trigger

from kd_core import ros_convert
from kd_core.plan import FeedbackGains
from kd_core.robots import load_robot
from kd_msgs.msg import BridgeStatus, ControllerStatus
from kd_msgs.srv import ApplyWrench, ComputeGains, ExecutePlan, ResetSimulation

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "unit" / "kd_feedback"))
from test_controller_plans import sway_plan

pytestmark = [pytest.mark.integration, pytest.mark.slow]


class Watch:
    """Latest statuses and base positions seen by the test client."""

    def __init__(self, client: Client) -> None:
        self.client = client
        self.bridge: BridgeStatus | None = None
        self.feedback: ControllerStatus | None = None
        self.feedback_all: list[ControllerStatus] = []
        self.base: list[tuple[float, np.ndarray]] = []
        client.subscribe("/mujoco_bridge/status", BridgeStatus, self._on_bridge)
        client.subscribe("/feedback/status", ControllerStatus, self._on_feedback)
        client.subscribe("/base_state", Odometry, self._on_base, depth=50)

    def _on_bridge(self, msg: BridgeStatus) -> None:
        self.bridge = msg

    def _on_feedback(self, msg: ControllerStatus) -> None:
        self.feedback = msg
        self.feedback_all.append(msg)

    def _on_base(self, msg: Odometry) -> None:
        p = msg.pose.pose.position
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        self.base.append((t, np.array([p.x, p.y, p.z])))

    def sim_time(self) -> float:
        return self.base[-1][0] if self.base else 0.0

    def wait_sim(self, seconds: float, wall_timeout: float) -> None:
        assert self.client.spin_until(lambda: bool(self.base), 30.0), "no /base_state"
        target = self.sim_time() + seconds
        assert self.client.spin_until(lambda: self.sim_time() >= target, wall_timeout), (
            f"sim time {self.sim_time():.3f} did not reach {target:.3f} within {wall_timeout} s of wall time"
        )

    def base_at_or_after(self, t: float) -> np.ndarray:
        for stamp, p in self.base:
            if stamp >= t:
                return p
        return self.base[-1][1]


def graph(robot: str) -> Graph:
    specs = [
        NodeSpec(
            "mujoco_bridge",
            "kd_mujoco_bridge.node",
            {"robot": robot, "mode": "lockstep"},
            wait_services=["/mujoco_bridge/reset", "/mujoco_bridge/apply_wrench"],
            wait_topics=["/joint_states"],
        ),
        NodeSpec(
            "feedback",
            "kd_feedback.node",
            {"robot": robot},
            wait_services=["/feedback/execute", "/feedback/compute_gains", "/feedback/stop"],
        ),
    ]
    return Graph(specs, timeout_sec=90.0)


@pytest.mark.parametrize(("robot", "impulse"), [("solo12", 0.5), ("talos", 20.0)])
def test_balance_and_push_over_ros(robot, impulse):
    with graph(robot) as g, Client(g.domain_id) as client:
        watch = Watch(client)
        reset = client.call("/mujoco_bridge/reset", ResetSimulation, ResetSimulation.Request(), 30.0)
        assert reset.success, reset.message
        watch.wait_sim(0.2, 120.0)  # settle after the reset
        t0 = watch.sim_time()
        p0 = watch.base_at_or_after(t0).copy()
        watch.wait_sim(10.0, 900.0)
        p1 = watch.base[-1][1]
        assert np.linalg.norm(p1 - p0) <= 0.01, f"base drifted {np.linalg.norm(p1 - p0):.4f} m in 10 s"
        assert g.alive()
        request = ApplyWrench.Request(
            body="",
            wrench=Wrench(force=Vector3(x=0.0, y=impulse / 0.1, z=0.0), torque=Vector3()),
            duration_sec=0.1,
        )
        response = client.call("/mujoco_bridge/apply_wrench", ApplyWrench, request, 30.0)
        assert response.success, response.message
        watch.wait_sim(2.5, 600.0)
        p2 = watch.base[-1][1]
        assert p2[2] > 0.9 * p0[2], f"fell: base height {p2[2]:.3f} vs {p0[2]:.3f}"
        moved = max(abs(p[1] - p0[1]) for t, p in watch.base if t > t0 + 10.0)
        assert moved > 1e-3, "the push did not move the base"
        assert abs(p2[1] - p0[1]) < 0.05
        assert client.spin_until(lambda: watch.feedback is not None and watch.bridge is not None, 10.0)
        assert watch.feedback.mode == "balance"
        assert watch.feedback.qp_failures == 0
        # lockstep: every step was answered in time
        assert watch.bridge.late_commands == 0, watch.bridge.message
        assert watch.bridge.wrong_length_commands == 0 and watch.bridge.non_finite_commands == 0


def test_execute_requests_over_ros():
    robot = load_robot("solo12")
    plan = sway_plan(robot, knots=41)
    with graph("solo12") as g, Client(g.domain_id) as client:
        watch = Watch(client)
        # the bridge steps with damping until the controller's first answer: start from standing
        reset = client.call("/mujoco_bridge/reset", ResetSimulation, ResetSimulation.Request(), 30.0)
        assert reset.success, reset.message
        watch.wait_sim(0.2, 120.0)

        def execute(p, gains=None, delay=0.0):
            request = ExecutePlan.Request(
                plan=ros_convert.motion_plan_to_msg(p),
                gains=ros_convert.gains_to_msg(gains or FeedbackGains("", np.zeros(0), {})),
                start_delay_sec=delay,
            )
            return client.call("/feedback/execute", ExecutePlan, request, 30.0)

        # a plan for another robot
        other = sway_plan(robot, knots=11)
        other.robot = "talos"
        response = execute(other)
        assert not response.success and "robot" in response.message
        # knots out of order
        shuffled = sway_plan(robot, knots=11)
        shuffled.times = shuffled.times[::-1].copy()
        response = execute(shuffled)
        assert not response.success and "increasing" in response.message
        # gains with the wrong dimensions / for another plan
        n = plan.num_knots
        bad = FeedbackGains(plan.plan_id, plan.times.copy(), {"K_lambda": np.zeros((n, 6, 9))})
        response = execute(plan, bad)
        assert not response.success and "K_lambda" in response.message
        response = execute(plan, FeedbackGains("nope", plan.times.copy(), {"K_h": np.zeros((n, 6, 9))}))
        assert not response.success and "plan_id" in response.message
        ticks_before = watch.feedback.ticks if watch.feedback else 0
        watch.wait_sim(0.3, 120.0)
        assert client.spin_until(
            lambda: watch.feedback is not None and watch.feedback.ticks > ticks_before, 10.0
        )
        assert watch.feedback.mode == "balance" and g.alive()

        # compute_gains answers (success or a clear failure), never crashes the node
        response = client.call(
            "/feedback/compute_gains",
            ComputeGains,
            ComputeGains.Request(plan=ros_convert.motion_plan_to_msg(other), settings_yaml=""),
            120.0,
        )
        assert not response.success and response.message
        assert g.alive()

        # gains for the valid plan over ~/compute_gains (kd_feedback.gains), then execute with them
        response = client.call(
            "/feedback/compute_gains",
            ComputeGains,
            ComputeGains.Request(plan=ros_convert.motion_plan_to_msg(plan), settings_yaml=""),
            300.0,
        )
        assert response.success, response.message
        gains = ros_convert.gains_from_msg(response.gains)
        assert gains.plan_id == plan.plan_id and set(gains.gains) >= {"K_lambda", "K_h"}
        # a valid plan: executes, rejects a second one meanwhile, ends in balance
        response = execute(plan, gains, 0.05)
        assert response.success, response.message
        assert "with gains" in response.message
        response = execute(plan)
        assert not response.success and "already executing" in response.message
        assert client.spin_until(
            lambda: watch.feedback is not None and watch.feedback.mode == "execute", 60.0
        )
        watch.wait_sim(plan.duration + 0.3, 600.0)
        assert client.spin_until(lambda: watch.feedback.mode == "balance", 60.0)
        executing = [s for s in watch.feedback_all if s.mode == "execute"]
        trace = [
            (round(s.plan_time_sec, 3), round(s.com_error_m, 4), round(s.lmom_error, 3), s.saturations)
            for s in executing
        ]
        assert executing and max(s.com_error_m for s in executing) < 0.01, trace
        assert watch.feedback.qp_failures == 0
        stop = client.call("/feedback/stop", Trigger, Trigger.Request(), 10.0)
        assert stop.success
        assert g.alive()
