"""The real mujoco_bridge node over real DDS (loopback), answered by a separate posture-hold process.

Lockstep mode throughout: the bridge publishes the state of t, the
``posture_hold`` node (kd_mujoco_bridge.hold_node, another process) answers
with a torque command stamped t, the bridge steps.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
import pytest

pytest.importorskip("kd_msgs.msg")

from geometry_msgs.msg import Point, Vector3
from kdtools.launcher import Graph, NodeSpec
from kdtools.ros_helpers import Client, RawMessages
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.qos import QoSProfile, QoSReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from kd_core.robots import load_robot
from kd_msgs.msg import BridgeStatus, ContactWrenches, JointTorqueCommand, Surface, Terrain
from kd_msgs.srv import ApplyWrench, ResetSimulation

pytestmark = [pytest.mark.integration, pytest.mark.slow]

GRAVITY = 9.81
SAMPLE_QOS = QoSProfile(depth=50, reliability=QoSReliabilityPolicy.BEST_EFFORT)  # never throttles the bridge


def bridge_graph(robot: str, **bridge_parameters: Any) -> Graph:
    bridge = NodeSpec(
        name="mujoco_bridge",
        module="kd_mujoco_bridge.node",
        parameters={"robot": robot, "mode": "lockstep", **bridge_parameters},
        wait_services=["/mujoco_bridge/reset", "/mujoco_bridge/apply_wrench"],
        wait_topics=["/joint_states", "/mujoco_bridge/status"],
    )
    hold = NodeSpec(
        name="posture_hold",
        module="kd_mujoco_bridge.hold_node",
        parameters={"robot": robot},
        wait_topics=["/joint_torque_cmd"],
    )
    return Graph([bridge, hold], timeout_sec=90.0)


def stamp_sec(msg: Any) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


class Samples:
    """Latest-first buffers of the bridge's topics, filled while the client spins."""

    def __init__(self, client: Client) -> None:
        self.base = RawMessages(Odometry)
        self.contacts = RawMessages(ContactWrenches)
        self.status: list[BridgeStatus] = []
        node = client.node
        node.create_subscription(Odometry, "/base_state", self.base.append, SAMPLE_QOS, raw=True)
        node.create_subscription(
            ContactWrenches, "/contact_wrenches", self.contacts.append, SAMPLE_QOS, raw=True
        )
        node.create_subscription(BridgeStatus, "/mujoco_bridge/status", self.status.append, 10)

    def sim_time(self) -> float:
        return self.status[-1].sim_time_sec if self.status else -1.0


def reset(client: Client, **fields: Any) -> Any:
    request = ResetSimulation.Request()
    for key, value in fields.items():
        setattr(request, key, value)
    return client.call("/mujoco_bridge/reset", ResetSimulation, request, timeout_sec=30.0)


def wait_sim_time(client: Client, samples: Samples, t: float, timeout_sec: float) -> None:
    assert client.spin_until(lambda: samples.sim_time() >= t, timeout_sec), (
        f"sim time {samples.sim_time():.3f} s did not reach {t:.3f} s within {timeout_sec} s of wall time"
    )


def wait_for_controller(client: Client, samples: Samples) -> None:
    """Until the posture hold answers states (discovery done both ways)."""

    def answering() -> bool:
        return (
            len(samples.status) >= 2
            and samples.status[-1].commands_applied > samples.status[-2].commands_applied
        )

    assert client.spin_until(answering, 30.0), "the posture hold does not answer the bridge"


@pytest.fixture(scope="module")
def solo() -> Any:
    with bridge_graph("solo12") as graph, Client(graph.domain_id, "bridge_test") as client:
        samples = Samples(client)
        wait_for_controller(client, samples)
        yield graph, client, samples


@pytest.mark.parametrize("robot_name", ["solo12", "talos"])
def test_standing_five_seconds_in_lockstep(robot_name: str) -> None:
    """PD posture hold: base height within 1 cm of nominal for 5 s; contact forces sum to m g within 2 %."""
    robot = load_robot(robot_name)
    q0 = robot.standing_configuration()
    with bridge_graph(robot_name) as graph, Client(graph.domain_id, "bridge_test") as client:
        samples = Samples(client)
        wait_for_controller(client, samples)
        response = reset(client, q=q0.tolist())
        assert response.success, response.message
        client.spin_for(0.2)
        samples.base.clear()
        samples.status.clear()
        assert client.spin_until(lambda: bool(samples.status), 10.0)
        t0 = samples.status[-1].sim_time_sec
        wait_sim_time(client, samples, t0 + 5.0, timeout_sec=240.0)
        assert graph.alive()
        window = [m for m in samples.base if t0 <= stamp_sec(m) <= t0 + 5.0]
        stamps = [stamp_sec(m) for m in samples.base]
        assert len(window) > 100, (
            f"{len(window)} /base_state samples in [{t0:.3f}, {t0 + 5.0:.3f}] s of sim time; "
            f"{len(stamps)} received in all, stamps {min(stamps, default=-1):.3f}..{max(stamps, default=-1):.3f}"
        )
        heights = np.array([m.pose.pose.position.z for m in window])
        assert np.max(np.abs(heights - q0[2])) < 0.01, (
            f"base height range {heights.min():.4f}..{heights.max():.4f}"
        )
        assert stamp_sec(window[-1]) - stamp_sec(window[0]) > 4.5
        last = [m for m in samples.contacts if stamp_sec(m) >= t0 + 4.5]
        assert last
        totals = np.array(
            [[sum(w.force.z for w in m.wrenches), sum(w.force.x for w in m.wrenches)] for m in last]
        )
        weight = robot.mass * GRAVITY
        assert abs(float(np.mean(totals[:, 0])) - weight) < 0.02 * weight
        assert abs(float(np.mean(totals[:, 1]))) < 0.02 * weight
        status = samples.status[-1]
        assert status.commands_applied > 4000 and status.late_commands < 0.01 * status.steps
        assert status.non_finite_commands == 0 and status.wrong_length_commands == 0


def test_bad_commands_are_rejected_counted_and_survived(solo: Any) -> None:
    graph, client, samples = solo
    robot = load_robot("solo12")
    assert reset(client).success
    publisher = client.node.create_publisher(JointTorqueCommand, "/joint_torque_cmd", 10)
    client.spin_for(0.5)
    before = samples.status[-1]
    sent = {"wrong_length": 0, "non_finite": 0}
    for k in range(20):
        msg = JointTorqueCommand()
        msg.joint_names = list(robot.joint_names)
        if k % 2:
            msg.torques = [2.0] * (robot.num_joints - 1)
            sent["wrong_length"] += 1
        else:
            torques = [2.0] * robot.num_joints
            torques[k % robot.num_joints] = math.nan if k % 4 else math.inf
            msg.torques = torques
            sent["non_finite"] += 1
        publisher.publish(msg)
        client.spin_for(0.02)
    renamed = JointTorqueCommand(
        joint_names=list(reversed(robot.joint_names)), torques=[0.0] * robot.num_joints
    )
    publisher.publish(renamed)
    t = samples.sim_time()
    wait_sim_time(client, samples, t + 0.5, timeout_sec=30.0)
    after = samples.status[-1]
    assert after.wrong_length_commands - before.wrong_length_commands == sent["wrong_length"] + 1
    assert after.non_finite_commands - before.non_finite_commands == sent["non_finite"]
    assert graph.alive()
    latest = samples.base[-1]
    assert abs(latest.pose.pose.position.z - robot.standing_configuration()[2]) < 0.01  # never applied
    client.node.destroy_publisher(publisher)


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        ({"q": [0.0] * 5}, "q has 5 entries, expected nq=19"),
        ({"v": [0.0] * 3}, "v has 3 entries, expected nv=18"),
        ({"q_nan": 10}, "q is not finite at indices [10]"),
        ({"quaternion": [0.0, 0.0, 0.6, 0.6]}, "quaternion"),
        ({"robot": "talos"}, "does not match"),
        ({"terrain": "collinear"}, "collinear"),
    ],
)
def test_bad_reset_requests_answer_success_false(solo: Any, change: dict, expected: str) -> None:
    graph, client, samples = solo
    robot = load_robot("solo12")
    q = robot.standing_configuration()
    request: dict[str, Any] = {"q": q.tolist()}
    if "q" in change:
        request["q"] = change["q"]
    if "v" in change:
        request["v"] = change["v"]
    if "q_nan" in change:
        q_bad = q.copy()
        q_bad[change["q_nan"]] = math.nan
        request["q"] = q_bad.tolist()
    if "quaternion" in change:
        q_bad = q.copy()
        q_bad[3:7] = change["quaternion"]
        request["q"] = q_bad.tolist()
    if "robot" in change:
        request["robot"] = change["robot"]
    if "terrain" in change:
        points = [Point(x=0.0, y=0.0, z=0.0), Point(x=1.0, y=0.0, z=0.0), Point(x=2.0, y=0.0, z=0.0)]
        request["set_terrain"] = True
        request["terrain"] = Terrain(surfaces=[Surface(name="line", vertices=points, friction=0.5)])
    response = reset(client, **request)
    assert not response.success
    assert expected in response.message
    assert graph.alive()


def test_reset_with_terrain_then_stand(solo: Any) -> None:
    graph, client, samples = solo
    robot = load_robot("solo12")
    height = 0.1
    corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
    surface = Surface(name="platform", vertices=[Point(x=x, y=y, z=height) for x, y in corners], friction=0.8)
    q0 = robot.standing_configuration(ground_height=height)
    response = reset(client, q=q0.tolist(), set_terrain=True, terrain=Terrain(surfaces=[surface]))
    assert response.success, response.message
    assert "platform" in response.message
    t = samples.sim_time()
    wait_sim_time(client, samples, t + 1.0, timeout_sec=60.0)
    assert abs(samples.base[-1].pose.pose.position.z - q0[2]) < 0.01
    assert reset(client, set_terrain=True, terrain=Terrain(surfaces=[])).success  # back to the floor plane


def test_apply_wrench_velocity_change_is_impulse_over_mass(solo: Any) -> None:
    """In the air (no contact, horizontal push): the base velocity change is F T / m within 10 %."""
    graph, client, samples = solo
    robot = load_robot("solo12")
    # the bad requests first: they also make the service client, whose discovery grace
    # would otherwise pass in free fall before the push
    bad = ApplyWrench.Request(body="no_such_link", duration_sec=0.1)
    response = client.call("/mujoco_bridge/apply_wrench", ApplyWrench, bad, timeout_sec=10.0)
    assert not response.success and "base_link" in response.message
    response = client.call(
        "/mujoco_bridge/apply_wrench", ApplyWrench, ApplyWrench.Request(duration_sec=0.0), 10.0
    )
    assert not response.success and "duration_sec" in response.message
    q = robot.standing_configuration()
    q[2] += 20.0  # 2 s of free fall before the feet reach the floor
    assert reset(client, q=q.tolist()).success
    client.spin_for(0.2)
    t_start = samples.sim_time()
    wait_sim_time(client, samples, t_start + 0.05, timeout_sec=30.0)
    force = np.array([3.0, -2.0, 0.0]) * robot.mass  # 3 and -2 m/s^2 for the whole robot
    duration = 0.2
    request = ApplyWrench.Request(body="", duration_sec=duration)
    request.wrench.force = Vector3(x=float(force[0]), y=float(force[1]), z=0.0)
    response = client.call("/mujoco_bridge/apply_wrench", ApplyWrench, request, timeout_sec=10.0)
    assert response.success, response.message
    t_push = float(response.message.split("from t=")[1].split(" s")[0])  # ms resolution
    wait_sim_time(client, samples, t_push + duration + 0.15, timeout_sec=60.0)
    window = sorted(samples.base, key=stamp_sec)
    before = [m for m in window if stamp_sec(m) <= t_push + 1e-6]
    after = [m for m in window if stamp_sec(m) >= t_push + duration + 0.1]
    assert before and after
    first, last = before[-1], after[0]
    assert stamp_sec(first) >= t_push - 0.02

    def world_velocity(msg: Odometry) -> np.ndarray:
        o = msg.pose.pose.orientation
        x, y, z, w = o.x, o.y, o.z, o.w
        rotation = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
            ]
        )
        t = msg.twist.twist.linear
        return rotation @ np.array([t.x, t.y, t.z])

    standing_height = robot.standing_configuration()[2]
    assert last.pose.pose.position.z > standing_height + 1.0, "the robot was no longer in the air"
    change = world_velocity(last) - world_velocity(first)
    expected = force * duration / robot.mass
    np.testing.assert_allclose(change[:2], expected[:2], rtol=0.10)
    assert reset(client).success


def test_status_reports_rate_and_counters(solo: Any) -> None:
    graph, client, samples = solo
    samples.status.clear()
    start = time.monotonic()
    client.spin_until(lambda: len(samples.status) >= 11, 5.0)
    rate = (len(samples.status) - 1) / (time.monotonic() - start)
    assert 5.0 < rate < 15.0  # 10 Hz of wall time, loose: a shared machine
    status = samples.status[-1]
    assert status.robot == "solo12" and status.mode == "lockstep"
    assert status.real_time_factor > 0.0 and status.steps > 0


def test_joint_states_are_in_pinocchio_order_and_finite(solo: Any) -> None:
    graph, client, samples = solo
    robot = load_robot("solo12")
    messages = client.collect("/joint_states", JointState, 3, timeout_sec=5.0)
    assert len(messages) == 3
    for msg in messages:
        assert list(msg.name) == list(robot.joint_names)
        assert len(msg.position) == len(msg.velocity) == len(msg.effort) == robot.num_joints
        assert np.all(np.isfinite(msg.position)) and np.all(np.isfinite(msg.effort))


def _set_double(client: Client, name: str, value: float) -> Any:
    """Set one double parameter of the bridge; the SetParameters result (successful, reason)."""
    parameter = ParameterMsg(
        name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    )
    request = SetParameters.Request(parameters=[parameter])
    return client.call("/mujoco_bridge/set_parameters", SetParameters, request, timeout_sec=10.0).results[0]


def test_parameters_are_validated(solo: Any) -> None:
    graph, client, samples = solo

    def set_double(name: str, value: float) -> Any:
        return _set_double(client, name, value)

    result = set_double("command_timeout_sec", -1.0)
    assert not result.successful and "command_timeout_sec" in result.reason
    result = set_double("status_rate_hz", 1000.0)
    assert not result.successful
    assert set_double("command_timeout_sec", 0.03).successful
    assert set_double("command_timeout_sec", 0.02).successful
    robot = ParameterMsg(
        name="robot", value=ParameterValue(type=ParameterType.PARAMETER_STRING, string_value="talos")
    )
    response = client.call(
        "/mujoco_bridge/set_parameters", SetParameters, SetParameters.Request(parameters=[robot]), 10.0
    )
    assert not response.results[0].successful  # read-only
    assert graph.alive()


def test_start_options_terrain_file_and_posture(tmp_path: Any) -> None:
    """terrain_file and initial_posture parameters: the robot starts standing on the file's platform."""
    height = 0.15
    terrain = tmp_path / "platform.yaml"
    terrain.write_text(
        "surfaces:\n"
        f"  - {{name: platform, vertices: [[-1, -1, {height}], [1, -1, {height}], [1, 1, {height}], [-1, 1, {height}]]}}\n"
    )
    robot = load_robot("solo12")
    q0 = robot.standing_configuration()
    with (
        bridge_graph(
            "solo12", terrain_file=str(terrain), initial_q=(q0 + np.r_[0, 0, height, np.zeros(16)]).tolist()
        ) as graph,
        Client(graph.domain_id, "bridge_test") as client,
    ):
        samples = Samples(client)
        wait_for_controller(client, samples)
        response = reset(client)  # empty q: the initial configuration
        assert response.success
        client.spin_for(0.5)
        assert abs(samples.base[-1].pose.pose.position.z - (q0[2] + height)) < 0.01


def test_unknown_robot_exits_with_a_message() -> None:
    from kdtools.launcher import LaunchError

    spec = NodeSpec(
        name="mujoco_bridge",
        module="kd_mujoco_bridge.node",
        parameters={"robot": "atlas"},
        wait_services=["/mujoco_bridge/reset"],
    )
    with pytest.raises(LaunchError, match="unknown robot 'atlas'"):
        with Graph([spec], timeout_sec=60.0):
            pass


def test_lockstep_is_deterministic() -> None:
    """Two runs from the same reset give bit-identical joint states at the same time after the reset."""
    robot = load_robot("solo12")
    q0 = robot.standing_configuration()
    q0[7:] += 0.05  # start off the posture so the hold actually moves the joints
    runs = []
    for _ in range(2):
        with bridge_graph("solo12") as graph, Client(graph.domain_id, "bridge_test") as client:
            states = RawMessages(JointState)
            client.subscribe("/joint_states", JointState, states.append, depth=2000, raw=True)
            samples = Samples(client)
            wait_for_controller(client, samples)
            response = reset(client, q=q0.tolist())
            assert response.success
            t_reset = float(response.message.split("stamped t=")[1].split(" s")[0])  # ms resolution
            wait_sim_time(client, samples, t_reset + 0.6, timeout_sec=60.0)
            start = round(t_reset * 1000)
            by_tick = {round(stamp_sec(m) * 1000) - start: np.array(m.position) for m in states}
            runs.append({k: p for k, p in by_tick.items() if 0 <= k <= 500})
    common = sorted(set(runs[0]) & set(runs[1]))
    assert len(common) > 100
    assert not np.allclose(runs[0][common[0]], runs[0][common[-1]])  # the joints did move
    for k in common:
        np.testing.assert_array_equal(runs[0][k], runs[1][k])


def test_realtime_mode_is_paced_by_the_wall_clock() -> None:
    """realtime: never faster than the wall clock; the posture hold's latest commands are applied."""
    robot = load_robot("solo12")
    with bridge_graph("solo12", mode="realtime") as graph, Client(graph.domain_id, "bridge_test") as client:
        samples = Samples(client)
        wait_for_controller(client, samples)
        assert reset(client).success
        client.spin_for(0.3)
        first = samples.status[-1]
        wall0 = time.monotonic()
        client.spin_for(3.0)
        last = samples.status[-1]
        wall = time.monotonic() - wall0
        rtf = (last.sim_time_sec - first.sim_time_sec) / wall
        assert 0.05 < rtf < 1.1  # the status is 10 Hz: +-0.1 s of measurement slack over 3 s
        assert last.mode == "realtime"
        assert last.commands_applied - first.commands_applied > 0.5 * (last.steps - first.steps)
        # realtime applies the newest answer, which on a loaded machine can be 10+ ms old: the PD hold is
        # then a delayed loop that may hop (measured offline: a 12 ms delay gives +2 cm); only check the
        # state stays physical here, the standing accuracy is the lockstep test's business
        heights = [m.pose.pose.position.z for m in samples.base if stamp_sec(m) >= first.sim_time_sec]
        assert heights and all(math.isfinite(z) for z in heights)
        assert max(heights) < 1.0
        # a hold answering within command_timeout_sec (20 ms) keeps the robot up: a delayed PD may sag
        # (seen: to 0.50 of the standing height under CI load), a collapse with damping only ends near
        # 0.12 of it. On an overloaded machine answers come later than that, the safety policy applies
        # damping (counted as late_commands) and the robot may fall: that is the specified behaviour.
        if last.late_commands == first.late_commands:
            assert 0.25 * robot.standing_configuration()[2] < min(heights)


def test_base_state_carries_pinocchio_conventions(solo: Any) -> None:
    """/base_state after a reset: pose = q[0:7] (x, y, z, w), twist = v[0:6] in the BASE frame, exactly."""
    graph, client, samples = solo
    robot = load_robot("solo12")
    q = robot.standing_configuration()
    q[2] += 1.0
    q[3:7] = [0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)]  # yaw 90 deg: base x = world y
    v = np.zeros(robot.nv)
    v[0:6] = [0.3, -0.2, 0.1, 0.05, -0.04, 0.6]
    received = RawMessages(Odometry)
    subscription = client.subscribe("/base_state", Odometry, received.append, depth=1000, raw=True)
    client.spin_for(0.5)
    msg = None
    for _attempt in range(3):  # a reader > 5 samples behind the writer has lost that state: reset again
        received.clear()
        response = reset(client, q=q.tolist(), v=v.tolist())
        assert response.success
        t_new = round(float(response.message.split("stamped t=")[1].split(" s")[0]) * 1000)
        client.spin_for(0.5)
        msg = next((m for m in received if round(stamp_sec(m) * 1000) == t_new), None)
        if msg is not None:
            break
    assert msg is not None, "the state stamped at the reset never arrived (3 resets)"
    p, o, tw = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist
    assert msg.header.frame_id == "world" and msg.child_frame_id == robot.base_frame
    np.testing.assert_allclose([p.x, p.y, p.z, o.x, o.y, o.z, o.w], q[0:7], rtol=0, atol=1e-15)
    np.testing.assert_allclose(
        [tw.linear.x, tw.linear.y, tw.linear.z, tw.angular.x, tw.angular.y, tw.angular.z],
        v[0:6],
        rtol=0,
        atol=1e-14,
    )
    client.node.destroy_subscription(subscription)
    assert reset(client).success


def test_clock_is_decimated_while_the_state_goes_out_every_step(solo: Any) -> None:
    """/clock every 10 ms of sim time (clock_rate_hz default 100), /base_state every 1 ms step.

    The state messages travel serialized from templates: decoded by rclpy here, they carry
    the stamps and values of one consistent state (tested field by field elsewhere).
    """
    graph, client, samples = solo
    clocks: list[Clock] = []
    client.subscribe("/clock", Clock, clocks.append, depth=200)
    client.spin_until(lambda: len(clocks) >= 3, 30.0)
    samples.base.clear()
    clocks.clear()
    client.spin_until(lambda: len(clocks) >= 12, 60.0)
    assert len(clocks) >= 12
    clock_ns = np.array([c.clock.sec * 10**9 + c.clock.nanosec for c in clocks])
    base_ns = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in samples.base])
    assert np.all(np.diff(clock_ns) % 10_000_000 == 0) and np.all(np.diff(clock_ns) > 0)
    steps = np.diff(base_ns)
    assert steps.size > 20 and np.all(steps % 1_000_000 == 0)
    assert np.median(steps) == 1_000_000  # a best-effort sample may skip some, most are consecutive
    for m in samples.base[-5:]:
        o = m.pose.pose.orientation
        assert abs(o.x**2 + o.y**2 + o.z**2 + o.w**2 - 1.0) < 1e-9  # a whole, consistent pose


def test_publication_rates_are_validated(solo: Any) -> None:
    graph, client, samples = solo

    def set_double(name: str, value: float) -> Any:
        return _set_double(client, name, value)

    for name in ("clock_rate_hz", "contacts_rate_hz"):
        result = set_double(name, -1.0)
        assert not result.successful and name in result.reason
        result = set_double(name, 5000.0)
        assert not result.successful and name in result.reason
    assert set_double("clock_rate_hz", 100.0).successful
    assert set_double("contacts_rate_hz", 0.0).successful
    assert graph.alive()
