"""End to end over the real graph: planner, feedback and MuJoCo bridge on real DDS (loopback).

Everything is driven through services and topics only, as a user would.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

pytest.importorskip("kd_msgs.msg")

from kdtools.jobs import DEFAULT_GRAPH, execute_and_wait, record_topics
from kdtools.launcher import ROOT, Graph, load_graph_file
from kdtools.recorder import Recorder
from kdtools.report import measured_run, tracking_summary
from kdtools.ros_helpers import Client
from std_srvs.srv import Trigger

from kd_core import ros_convert
from kd_core.robots import load_robot
from kd_msgs.msg import ControllerStatus, FeedbackGains
from kd_msgs.srv import (
    ApplyWrench,
    ComputeGains,
    ExecutePlan,
    PlanContacts,
    PlanMotion,
    ResetSimulation,
)

pytestmark = [pytest.mark.integration, pytest.mark.slow]


def graph_for(robot: str) -> Graph:
    specs = load_graph_file(DEFAULT_GRAPH)
    for spec in specs:
        spec.parameters["robot"] = robot
    # logs of this test's graph in a folder of its own (other runs may write out/logs meanwhile)
    return Graph(specs, timeout_sec=120.0, log_dir=ROOT / "out" / "logs" / f"e2e_{robot}_{os.getpid()}")


@pytest.fixture(scope="module")
def solo() -> tuple[Graph, Client]:
    with graph_for("solo12") as graph, Client(graph.domain_id) as client:
        yield graph, client


def plan(client: Client, robot: str, motion: str) -> object:
    response = client.call(
        "/planner/plan_motion", PlanMotion, PlanMotion.Request(robot=robot, motion=motion), 900
    )
    assert response.success, response.message
    return response.plan


def reset_to(client: Client, plan_msg: object) -> None:
    p = ros_convert.motion_plan_from_msg(plan_msg)
    request = ResetSimulation.Request(robot=p.robot, q=p.q[0].tolist(), v=p.v[0].tolist())
    request.set_terrain = True
    request.terrain = plan_msg.terrain
    response = client.call("/mujoco_bridge/reset", ResetSimulation, request, 60)
    assert response.success, response.message


def gains(client: Client, plan_msg: object) -> object:
    response = client.call("/feedback/compute_gains", ComputeGains, ComputeGains.Request(plan=plan_msg), 900)
    assert response.success, response.message
    return response.gains


def run_and_measure(client: Client, robot_name: str, plan_msg: object, with_gains: bool = True) -> dict:
    robot = load_robot(robot_name)
    reset_to(client, plan_msg)
    gains_msg = gains(client, plan_msg) if with_gains else FeedbackGains(plan_id=plan_msg.plan_id)
    recorder = Recorder(client, {k: v for k, v in record_topics().items() if k in ("/joint_states", "/base_state",
                                                                                   "/contact_wrenches",
                                                                                   "/mujoco_bridge/status")})  # fmt: skip
    p = ros_convert.motion_plan_from_msg(plan_msg)
    response, start = execute_and_wait(client, plan_msg, gains_msg, p.duration, 0.3, 120 + 60 * p.duration)
    assert response.success, response.message
    assert start is not None, "the plan never started"
    client.spin_for(0.2)
    recorder.close()
    run = measured_run(robot, recorder.decoded("/joint_states"), recorder.decoded("/base_state"),
                       recorder.decoded("/contact_wrenches"), p.effectors)  # fmt: skip
    summary = tracking_summary(p, run, start, robot, 0.5 * float(robot.standing_configuration()[2]))
    statuses = recorder.decoded("/mujoco_bridge/status")
    summary["late_commands_during_run"] = (
        int(statuses[-1].late_commands - statuses[0].late_commands) if len(statuses) > 1 else 0
    )
    summary["bad_commands"] = (
        int(statuses[-1].wrong_length_commands + statuses[-1].non_finite_commands) if statuses else 0
    )
    return summary


def test_solo12_jump_flies_lands_and_tracks(solo: tuple[Graph, Client]) -> None:
    _, client = solo
    plan_msg = plan(client, "solo12", "jump")
    summary = run_and_measure(client, "solo12", plan_msg)
    assert summary["planned_flight_sec"] > 0.05
    assert summary["flight_fraction_all_feet_off"] >= 0.8, summary
    assert not summary["fell"], summary
    assert summary["com_rms_m"] <= 0.02, summary
    assert summary["late_commands_during_run"] == 0 and summary["bad_commands"] == 0, summary


def test_solo12_trot_completes_without_fall(solo: tuple[Graph, Client]) -> None:
    _, client = solo
    plan_msg = plan(client, "solo12", "trot")
    p = ros_convert.motion_plan_from_msg(plan_msg)
    assert p.duration >= 2.0 - 1e-6
    summary = run_and_measure(client, "solo12", plan_msg)
    assert not summary["fell"], summary
    assert summary["max_tilt_deg"] < 30.0
    assert math.isfinite(summary["com_rms_m"]) and summary["com_rms_m"] < 0.05, summary


def test_bad_requests_are_refused_and_the_graph_keeps_working(solo: tuple[Graph, Client]) -> None:
    graph, client = solo
    refused = []

    def refuse(name: str, srv: type, request: object, needle: str) -> None:
        response = client.call(name, srv, request, 120)
        assert not response.success, f"{name} accepted a bad request"
        assert needle.lower() in response.message.lower(), response.message
        refused.append(name)

    refuse("/planner/plan_motion", PlanMotion, PlanMotion.Request(robot="atlas", motion="jump"), "robot")
    refuse(
        "/planner/plan_motion", PlanMotion, PlanMotion.Request(robot="solo12", motion="moonwalk"), "motion"
    )
    refuse(
        "/planner/plan_motion",
        PlanMotion,
        PlanMotion.Request(robot="solo12", motion_yaml="knots: [1, 2"),
        "not valid YAML",
    )
    refuse("/planner/plan_motion", PlanMotion, PlanMotion.Request(robot="solo12"), "motion")
    refuse(
        "/planner/plan_contacts",
        PlanContacts,
        PlanContacts.Request(robot="solo12", scenario="nowhere"),
        "scenario",
    )
    good = plan(client, "solo12", "jump")
    nan_plan = ros_convert.motion_plan_from_msg(good)
    nan_plan.com[3, 1] = np.nan
    refuse(
        "/feedback/compute_gains",
        ComputeGains,
        ComputeGains.Request(plan=ros_convert.motion_plan_to_msg(nan_plan)),
        "nan",
    )
    other_gains = gains(client, plan(client, "solo12", "jump"))  # computed for another plan (other plan_id)
    assert other_gains.plan_id != good.plan_id
    refuse("/feedback/execute", ExecutePlan, ExecutePlan.Request(plan=good, gains=other_gains), "plan_id")
    talos_plan = ros_convert.motion_plan_from_msg(good)
    talos_plan.robot = "talos"
    refuse("/feedback/execute", ExecutePlan,
           ExecutePlan.Request(plan=ros_convert.motion_plan_to_msg(talos_plan), gains=FeedbackGains(plan_id=good.plan_id)),
           "robot")  # fmt: skip
    unordered = ros_convert.motion_plan_from_msg(good)
    unordered.times[[2, 3]] = unordered.times[[3, 2]]
    refuse("/feedback/execute", ExecutePlan,
           ExecutePlan.Request(plan=ros_convert.motion_plan_to_msg(unordered), gains=FeedbackGains(plan_id=unordered.plan_id)),
           "times")  # fmt: skip
    refuse("/mujoco_bridge/reset", ResetSimulation, ResetSimulation.Request(q=[0.0, 1.0]), "q")
    q = load_robot("solo12").standing_configuration()
    q[3:7] = [0.0, 0.0, 0.0, 2.0]
    refuse("/mujoco_bridge/reset", ResetSimulation, ResetSimulation.Request(q=q.tolist()), "quaternion")
    refuse(
        "/mujoco_bridge/apply_wrench",
        ApplyWrench,
        ApplyWrench.Request(body="base_link", duration_sec=-1.0),
        "duration",
    )
    refuse(
        "/mujoco_bridge/apply_wrench",
        ApplyWrench,
        ApplyWrench.Request(body="no_such_body", duration_sec=0.1),
        "body",
    )
    # execute while executing
    reset_to(client, good)
    empty = FeedbackGains(plan_id=good.plan_id)
    first = client.call(
        "/feedback/execute", ExecutePlan, ExecutePlan.Request(plan=good, gains=empty, start_delay_sec=0.5), 60
    )
    assert first.success, first.message
    refuse("/feedback/execute", ExecutePlan, ExecutePlan.Request(plan=good, gains=empty), "execut")
    client.call("/feedback/stop", Trigger, Trigger.Request(), 30)
    assert len(refused) >= 10
    assert graph.alive()
    # and the graph still plans and executes
    summary = run_and_measure(client, "solo12", plan(client, "solo12", "jump"), with_gains=False)
    assert not summary["fell"], summary


def test_stop_in_the_middle_returns_to_balance(solo: tuple[Graph, Client]) -> None:
    _, client = solo
    plan_msg = plan(client, "solo12", "trot")
    reset_to(client, plan_msg)
    statuses: list[ControllerStatus] = []
    client.subscribe("/feedback/status", ControllerStatus, statuses.append)
    response = client.call("/feedback/execute", ExecutePlan,
                           ExecutePlan.Request(plan=plan_msg, gains=FeedbackGains(plan_id=plan_msg.plan_id)), 60)  # fmt: skip
    assert response.success, response.message
    assert client.spin_until(
        lambda: any(s.mode == "execute" and s.plan_time_sec > 0.5 for s in statuses), 120
    )
    stop = client.call("/feedback/stop", Trigger, Trigger.Request(), 30)
    assert stop.success, stop.message
    n = len(statuses)
    client.spin_until(lambda: len(statuses) > n + 20, 120)  # ~2 s of sim time in balance
    assert statuses[-1].mode == "balance"
    from nav_msgs.msg import Odometry

    base = client.collect("/base_state", Odometry, 1, 10.0)
    assert base and base[0].pose.pose.position.z > 0.5 * load_robot("solo12").standing_configuration()[2]


def test_talos_walks_up_stairs() -> None:
    with graph_for("talos") as graph, Client(graph.domain_id) as client:
        plan_msg = plan(client, "talos", "stairs_up")
        summary = run_and_measure(client, "talos", plan_msg)
        assert not summary["fell"], summary
        assert summary["max_tilt_deg"] < 30.0
        assert summary["com_rms_m"] < 0.05, summary
