r"""The ``mujoco_bridge`` ROS 2 node: a ``Simulator`` on the graph.

Run: ``python -m kd_mujoco_bridge.node --ros-args -p robot:=talos -p mode:=lockstep``.

Topics (graph protocol, ARCHITECTURE.md §2), published in this order (a topic
nobody subscribes to is skipped, re-checked every 0.1 s), all stamped with the
sim time t of the state:
``/clock`` (every ``clock_rate_hz`` period of sim time, default 100 Hz: nothing
in the graph needs it per step), ``/base_state`` (nav_msgs/Odometry: pose in
world, twist in the base frame = pinocchio v[0:6]; every step),
``/contact_wrenches`` (world frame, on the robot, torque about the effector
frame origin; every ``contacts_rate_hz`` period, default 250 Hz = every 4th
step: the feedback node reads only the contact flags from it, for touch-down
detection while balancing, where 3 ms of age is within the touch-down blend,
and computing + sending it every step costs the bridge ~100 us of CPU per
step; 0 = every step), then
``/joint_states`` (pinocchio joint order; effort = torque applied during the
previous step; every step). The first state and the state after a reset go
out on every topic. The 1 kHz messages are published serialized from
templates rewritten in place (``kd_core.lockstep`` wire codecs: the standard
message types on the wire, no Python->C conversion per step), and
``/joint_torque_cmd`` is taken serialized and read without building a
message (falling back to rclpy's decoding for any other layout).
Subscribed: ``/joint_torque_cmd``. ``~/status`` (kd_msgs/BridgeStatus) at
``status_rate_hz`` of wall time. Services ``~/reset``, ``~/apply_wrench``.

Stepping (one loop in the main thread; commands are taken between steps by
``fast_io.SubscriptionPoller``, services and parameter requests by
``executor.spin_once`` at <= 20 Hz, so nothing races with ``mj_step``):

* ``lockstep``: publish the state of t, spin until a valid command stamped t
  arrives or ``lockstep_wait_sec`` of wall time passed, step once with the
  torque chosen by the safety policy (``kd_mujoco_bridge.safety``). While no
  node publishes ``/joint_torque_cmd`` at all, sim time holds: the state of t
  is published again every 10 ms of wall time and nothing is stepped until a
  command answers it (so the robot does not sag under damping alone while the
  controller starts, whatever the machine load; an idle bridge sleeps).
* ``realtime``: steps paced by the wall clock (1 / timestep Hz), each with the
  newest valid command under the same staleness rule.

Sim time is an integer count of nanoseconds that keeps increasing across
resets (/clock never goes back); a reset advances it by one timestep without
physics, so the reset state carries a stamp no controller has answered yet,
and commands stamped before the reset are dropped. ``steps`` in the status
counts the steps since the last reset.

Parameters: ``robot`` (solo12|talos, read-only), ``mode`` (lockstep|realtime,
read-only), ``lockstep_wait_sec`` (1.0: long enough that a loaded machine or a
GIL-heavy service in the controller process never makes lockstep skip an answer, so
runs stay deterministic), ``command_timeout_sec`` (0.02 of sim
time), ``damping`` (N m s/rad; < 0 = the robot's posture-hold K_d:
0.05 for solo12, 0.1 tau_max for talos), ``initial_posture`` (an SRDF posture
name; "" = the robot's reference posture) or ``initial_q`` (nq values; empty =
use the posture), both placed with the lowest foot on z = 0, ``terrain_file``
(YAML ``surfaces: [{name, vertices, friction}]``; "" = floor plane only),
``status_rate_hz`` (10), ``body_collisions`` (false, read-only),
``clock_rate_hz`` (100 Hz of sim time, in [0, 1000]; 0 = every step),
``contacts_rate_hz`` (250 Hz of sim time, in [0, 1000]; 0 = every step), ``timing_log_sec`` (0 =
off; else the loop logs its thread CPU per phase, publish / wait / take / step
/ other, every that many wall seconds: ``scripts/bench/closed_loop.py``).
"""

from __future__ import annotations

import math
import struct
import time
from typing import Any

import numpy as np
from geometry_msgs.msg import Wrench
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from kd_core import ros_convert
from kd_core.errors import KdError
from kd_core.lockstep import (
    ClockWire,
    ContactWrenchesWire,
    JointStateWire,
    NamedDoublesReader,
    OdometryWire,
    PhaseTimer,
    WireFormatError,
)
from kd_core.node_main import run_node
from kd_core.qos import STATE_QOS, STATUS_QOS
from kd_core.robots import load_robot, robot_names
from kd_core.stamps import set_stamp, stamp_to_ns
from kd_core.validation import range_problem
from kd_msgs.msg import BridgeStatus, ContactWrenches, JointTorqueCommand
from kd_msgs.srv import ApplyWrench, ResetSimulation
from kd_mujoco_bridge.config import load_terrain_file, posture_configuration, posture_names
from kd_mujoco_bridge.errors import InvalidConfiguration
from kd_mujoco_bridge.fast_io import SubscriptionPoller
from kd_mujoco_bridge.posture_hold import default_gains
from kd_mujoco_bridge.safety import CommandGate
from kd_mujoco_bridge.simulator import Simulator

MODES = ("lockstep", "realtime")


def _period_ns(rate_hz: float) -> int:
    """Publishing period [ns of sim time] of a rate [Hz]; 0 Hz = every step (period 0)."""
    rate = float(rate_hz)
    return 0 if rate <= 0.0 else int(round(1e9 / rate))


_PUBLISHER_CHECK_SEC = 0.1
_IDLE_REPUBLISH_SEC = 0.01  # lockstep without a controller: the held state is published again this often
_SERVICE_PERIOD_SEC = 0.05  # spinning the executor costs ~1 ms of CPU: at most 20 times per second


class MujocoBridge(Node):
    """The bridge node (see the module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("mujoco_bridge", **kwargs)
        read_only = ParameterDescriptor(read_only=True)
        self.declare_parameter(
            "robot", "solo12", ParameterDescriptor(read_only=True, description=f"one of {robot_names()}")
        )
        self.declare_parameter(
            "mode", "lockstep", ParameterDescriptor(read_only=True, description="lockstep | realtime")
        )
        # numbers: dynamic typing so that "damping: 1" in a YAML file works; checked by _parameter_problem
        for name, default, description in (
            ("lockstep_wait_sec", 1.0, "wall time to wait for the answer to a state [s], in [0, 60]"),
            ("command_timeout_sec", 0.02, "sim time after which a command is stale [s], in [0, 10]"),
            ("damping", -1.0, "joint damping [N m s/rad]; < 0: the robot's default"),
            ("clock_rate_hz", 100.0, "/clock rate [Hz of sim time], in [0, 1000]; 0 = every step"),
            (
                "contacts_rate_hz",
                250.0,
                "/contact_wrenches rate [Hz of sim time], in [0, 1000]; 0 = every step",
            ),
        ):
            self.declare_parameter(
                name, default, ParameterDescriptor(description=description, dynamic_typing=True)
            )
        self.declare_parameter(
            "initial_posture", "", ParameterDescriptor(description="SRDF posture; '' = reference")
        )
        self.declare_parameter(
            "initial_q", Parameter.Type.DOUBLE_ARRAY, ParameterDescriptor(description="nq values")
        )
        self.declare_parameter("terrain_file", "", read_only)
        self.declare_parameter(
            "status_rate_hz", 10.0, ParameterDescriptor(description="in [0.1, 100] Hz", dynamic_typing=True)
        )
        self.declare_parameter("body_collisions", False, read_only)
        self.declare_parameter(
            "timing_log_sec",
            0.0,
            ParameterDescriptor(
                read_only=True,
                description="log the loop's CPU per phase every this many wall seconds; 0 = off",
            ),
        )

        for name in (
            "lockstep_wait_sec",
            "command_timeout_sec",
            "damping",
            "status_rate_hz",
            "initial_posture",
            "clock_rate_hz",
            "contacts_rate_hz",
        ):
            problem = self._parameter_problem(name, self.get_parameter(name).value)
            if problem:
                raise InvalidConfiguration(problem)
        robot_name = self.get_parameter("robot").value
        mode = self.get_parameter("mode").value
        if mode not in MODES:
            raise KdError(f"mode {mode!r} must be one of {list(MODES)}")
        self.robot = load_robot(robot_name)  # UnknownRobot names the valid robots
        self.mode = mode
        terrain = load_terrain_file(self.get_parameter("terrain_file").value)
        self.simulator = Simulator(
            self.robot, terrain, 1e-3, body_collisions=bool(self.get_parameter("body_collisions").value)
        )
        self.q_initial = self._initial_configuration()
        self.simulator.reset(self.q_initial)
        self.dt_ns = int(round(self.simulator.timestep * 1e9))

        self.gate = CommandGate(
            self.robot.joint_names, self.robot.tau_max, self._damping(), self._timeout_ns()
        )
        self.lockstep_wait_sec = float(self.get_parameter("lockstep_wait_sec").value)
        self.status_period_sec = 1.0 / float(self.get_parameter("status_rate_hz").value)
        self.clock_period_ns = _period_ns(self.get_parameter("clock_rate_hz").value)
        self.contacts_period_ns = _period_ns(self.get_parameter("contacts_rate_hz").value)
        self._last_clock_ns = -(10**18)
        self._last_contacts_ns = -(10**18)
        self._publish_all = True  # the next state is published on every topic (start, reset)
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self.time_ns = 0
        self.steps = 0
        self.state_changed = False
        self.last_message = ""

        self.clock_pub = self.create_publisher(Clock, "/clock", STATE_QOS)
        self.base_pub = self.create_publisher(Odometry, "/base_state", STATE_QOS)
        self.contact_pub = self.create_publisher(ContactWrenches, "/contact_wrenches", STATE_QOS)
        self.joint_pub = self.create_publisher(JointState, "/joint_states", STATE_QOS)
        self.status_pub = self.create_publisher(BridgeStatus, "~/status", STATUS_QOS)
        self.command_sub = self.create_subscription(
            JointTorqueCommand, "/joint_torque_cmd", self._on_command, STATE_QOS, raw=True
        )
        self.create_service(ResetSimulation, "~/reset", self._on_reset)
        self.create_service(ApplyWrench, "~/apply_wrench", self._on_apply_wrench)

        # the state messages are published serialized: templates built once, rewritten in place
        # (kd_core.lockstep wire codecs; the same standard messages on the wire)
        n = self.robot.num_joints
        base = Odometry()
        base.header.frame_id = "world"
        base.child_frame_id = self.robot.base_frame
        joints = JointState()
        joints.name = list(self.robot.joint_names)
        joints.position = joints.velocity = joints.effort = [0.0] * n
        contacts = ContactWrenches()
        contacts.header.frame_id = "world"
        contacts.effectors = list(self.robot.effector_names)
        contacts.wrenches = [Wrench() for _ in contacts.effectors]
        contacts.in_contact = [False] * len(contacts.effectors)
        self._clock_wire = ClockWire(serialize_message(Clock()))
        self._base_wire = OdometryWire(serialize_message(base))
        self._joint_wire = JointStateWire(serialize_message(joints))
        self._contact_wire = ContactWrenchesWire(serialize_message(contacts))
        command = JointTorqueCommand()
        command.joint_names = list(self.robot.joint_names)
        command.torques = [0.0] * n
        self._command_reader = NamedDoublesReader(serialize_message(command), 1)
        self._contact_flags = np.zeros(len(self.robot.effector_names), dtype=bool)
        self._status_wall = time.monotonic()
        self._status_sim_ns = 0
        self._listened = {"clock": True, "base": True, "contacts": True, "joints": True}
        self._joint_velocity = np.zeros(self.robot.num_joints)
        self.get_logger().info(
            f"mujoco_bridge: robot={robot_name} mode={mode} terrain="
            f"{'floor plane' if terrain is None else terrain.names()} nq={self.robot.nq}"
        )

    # ---------------------------------------------------------------- parameters
    def _damping(self) -> np.ndarray:
        value = float(self.get_parameter("damping").value)
        if value < 0.0:
            return default_gains(self.robot)[1]
        return np.full(self.robot.num_joints, value)

    def _timeout_ns(self) -> int:
        return int(round(float(self.get_parameter("command_timeout_sec").value) * 1e9))

    def _initial_configuration(self) -> np.ndarray:
        try:
            q = np.array(self.get_parameter("initial_q").value, dtype=float)
        except Exception:  # not set: uninitialized DOUBLE_ARRAY
            q = np.zeros(0)
        if q.size == 0:
            return posture_configuration(self.robot, self.get_parameter("initial_posture").value)
        from kd_mujoco_bridge.state import validate_state

        return validate_state(q, None, self.robot.nq, self.robot.nv)[0]

    _RANGES = {
        "lockstep_wait_sec": (0.0, 60.0),
        "command_timeout_sec": (0.0, 10.0),
        "status_rate_hz": (0.1, 100.0),
        "clock_rate_hz": (0.0, 1000.0),
        "contacts_rate_hz": (0.0, 1000.0),
    }

    def _parameter_problem(self, name: str, value: Any) -> str | None:
        """Why ``value`` is not valid for parameter ``name`` (None if it is)."""
        if name in self._RANGES or name == "damping":
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
                return f"{name}={value!r} must be a finite number"
            if name in self._RANGES:
                return range_problem(name, value, *self._RANGES[name])
        elif name == "initial_posture":
            if value and value not in posture_names(self.robot):
                return f"initial_posture {value!r} unknown; valid: {posture_names(self.robot)}"
        return None

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        for p in parameters:
            problem = self._parameter_problem(p.name, p.value)
            if problem:
                return SetParametersResult(successful=False, reason=problem)
        for p in parameters:
            if p.name == "lockstep_wait_sec":
                self.lockstep_wait_sec = float(p.value)
            elif p.name == "command_timeout_sec":
                self.gate.timeout_ns = int(round(float(p.value) * 1e9))
            elif p.name == "status_rate_hz":
                self.status_period_sec = 1.0 / float(p.value)
            elif p.name == "clock_rate_hz":
                self.clock_period_ns = _period_ns(p.value)
            elif p.name == "contacts_rate_hz":
                self.contacts_period_ns = _period_ns(p.value)
            elif p.name == "damping":
                value = float(p.value)
                self.gate.damping = (
                    default_gains(self.robot)[1] if value < 0.0 else np.full(self.robot.num_joints, value)
                )
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ callbacks
    def _on_command(self, msg: bytes | JointTorqueCommand) -> None:
        """A /joint_torque_cmd (serialized, as the subscription is raw; or a message) -> the gate."""
        names: list[str] | None
        try:
            if not isinstance(msg, bytes):
                raise WireFormatError("not serialized")
            stamp_ns, names, (torques,) = self._command_reader.read(msg)
        except (WireFormatError, struct.error):  # not the plain layout: let rclpy decode it
            decoded = (
                msg if isinstance(msg, JointTorqueCommand) else deserialize_message(msg, JointTorqueCommand)
            )
            stamp_ns, names = stamp_to_ns(decoded.header.stamp), list(decoded.joint_names)
            torques = np.asarray(decoded.torques, dtype=float)
        # names None: the serialized names equal the robot's, in order (what submit checks)
        problem = self.gate.submit(stamp_ns, [] if names is None else names, torques)
        if problem is not None:
            self.last_message = f"rejected command at t={stamp_ns * 1e-9:.3f} s: {problem}"
            self.get_logger().warn(self.last_message, throttle_duration_sec=1.0)

    def _on_reset(
        self, request: ResetSimulation.Request, response: ResetSimulation.Response
    ) -> ResetSimulation.Response:
        try:
            if request.robot and request.robot != self.robot.name:
                raise KdError(
                    f"robot {request.robot!r} does not match the bridge's robot {self.robot.name!r} ('' keeps it)"
                )
            terrain = ros_convert.terrain_from_msg(request.terrain) if request.set_terrain else None
            q = np.asarray(request.q, dtype=float) if len(request.q) else None
            v = np.asarray(request.v, dtype=float) if len(request.v) else None
            if q is None:
                q = self.q_initial
            self.simulator.reset(q, v, terrain)
            # the reset state gets a fresh stamp (one tick later, no physics), so no answer to
            # the state before the reset can ever be applied to it
            self.time_ns += self.dt_ns
            self.gate.clear(not_before_ns=self.time_ns)
            self.steps = 0
            self.state_changed = True
            self._publish_all = True
            response.success = True
            response.message = f"reset; the new state is stamped t={self.time_ns * 1e-9:.3f} s" + (
                f" with terrain {terrain.names()}" if terrain is not None else ""
            )
        except KdError as exc:
            response.success = False
            response.message = f"reset rejected: {exc}"
        except Exception as exc:  # never let a request kill the node
            response.success = False
            response.message = f"reset failed: {type(exc).__name__}: {exc}"
        self.get_logger().info(response.message)
        return response

    def _on_apply_wrench(
        self, request: ApplyWrench.Request, response: ApplyWrench.Response
    ) -> ApplyWrench.Response:
        try:
            force = np.array([request.wrench.force.x, request.wrench.force.y, request.wrench.force.z])
            torque = np.array([request.wrench.torque.x, request.wrench.torque.y, request.wrench.torque.z])
            self.simulator.apply_external_wrench(request.body, force, torque, float(request.duration_sec))
            response.success = True
            response.message = (
                f"wrench on {request.body or self.robot.base_frame!r} for {request.duration_sec} s "
                f"from t={self.time_ns * 1e-9:.3f} s"
            )
        except KdError as exc:
            response.success = False
            response.message = f"apply_wrench rejected: {exc}"
        except Exception as exc:
            response.success = False
            response.message = f"apply_wrench failed: {type(exc).__name__}: {exc}"
        return response

    # ------------------------------------------------------------------ publishing
    def _refresh_subscriber_counts(self) -> None:
        """Which state topics have subscribers (a publish to nobody is skipped; checked every 0.1 s)."""
        self._listened = {
            "clock": self.clock_pub.get_subscription_count() > 0,
            "base": self.base_pub.get_subscription_count() > 0,
            "contacts": self.contact_pub.get_subscription_count() > 0,
            "joints": self.joint_pub.get_subscription_count() > 0,
        }

    def publish_state(self) -> None:
        """Publish /clock, /base_state, /contact_wrenches, /joint_states (this order) for sim time t.

        /clock and /contact_wrenches at most every ``clock_rate_hz`` / ``contacts_rate_hz``
        period of sim time (and for the first state and after a reset); the two others every
        step. Every message is filled first and then published in one burst, so that the
        controller usually finds the whole state ready when it wakes up (one wake per step).
        """
        q, v = self.simulator.state()
        self._joint_velocity = v[6:]
        t = self.time_ns
        listened = self._listened
        forced, self._publish_all = self._publish_all, False
        clock = listened["clock"] and (forced or t - self._last_clock_ns >= self.clock_period_ns)
        contacts = listened["contacts"] and (forced or t - self._last_contacts_ns >= self.contacts_period_ns)
        if contacts:
            self._last_contacts_ns = t
            self._fill_contacts(t)
        base = self._base_wire
        base.set_stamp(t)
        base.pose[:] = q[0:7]
        base.twist[:] = v[0:6]
        joints = self._joint_wire
        joints.set_stamp(t)
        joints.position[:] = q[7:]
        joints.velocity[:] = v[6:]
        joints.effort[:] = self.simulator.last_torque
        if clock:
            self._last_clock_ns = t
            self._clock_wire.set_stamp(t)
            self.clock_pub.publish(self._clock_wire.payload())
        if listened["base"]:
            self.base_pub.publish(base.payload())
        if contacts:
            self.contact_pub.publish(self._contact_wire.payload())
        if listened["joints"]:
            self.joint_pub.publish(joints.payload())

    def _fill_contacts(self, t: int) -> None:
        wire = self._contact_wire
        wire.set_stamp(t)
        measured = self.simulator.contact_wrenches()
        wrenches, flags = wire.wrenches, self._contact_flags
        for k, name in enumerate(self.robot.effector_names):
            w = measured[name]
            wrenches[k, 0:3] = w.force
            wrenches[k, 3:6] = w.torque
            flags[k] = w.in_contact
        wire.set_flags(flags)

    def publish_status(self, now: float) -> None:
        wall = now - self._status_wall
        sim = (self.time_ns - self._status_sim_ns) * 1e-9
        c = self.gate.counters
        msg = BridgeStatus()
        set_stamp(msg.header.stamp, self.time_ns)
        msg.robot = self.robot.name
        msg.mode = self.mode
        msg.steps = self.steps
        msg.sim_time_sec = self.time_ns * 1e-9
        msg.real_time_factor = sim / wall if wall > 0.0 else 0.0
        msg.commands_applied = c.commands_applied
        msg.late_commands = c.late_commands
        msg.wrong_length_commands = c.wrong_length_commands
        msg.non_finite_commands = c.non_finite_commands
        msg.clamped_commands = c.clamped_commands
        if not self.gate.received_any:
            msg.message = "no valid command received since the last reset: " + (
                "sim time holds until a controller answers"
                if self.mode == "lockstep"
                else "joint damping applied"
            )
        else:
            msg.message = self.last_message
        self.status_pub.publish(msg)
        self._status_wall = now
        self._status_sim_ns = self.time_ns

    # ------------------------------------------------------------------ stepping
    def step_once(self) -> None:
        """One step from the state last published (``publish_state`` always runs first)."""
        selection = self.gate.select(self.time_ns, self._joint_velocity)
        self.simulator.step(selection.torque)
        self.time_ns += self.dt_ns
        self.steps += 1

    def run(self, executor: SingleThreadedExecutor) -> None:
        """The stepping loop (see the module docstring); returns when rclpy shuts down.

        Commands are taken by a ``SubscriptionPoller`` (``fast_io``) that
        blocks on the command subscription only; the executor, which serves
        ``~/reset``, ``~/apply_wrench`` and parameter requests, is spun every
        ``_SERVICE_PERIOD_SEC`` of wall time and whenever the loop waits anyway.
        That housekeeping (executor, ``~/status``, subscriber counts) runs right
        after the state is published, while the controller computes its answer,
        not between the answer and the step.
        """
        context = self.context
        poller = SubscriptionPoller(context, [self.command_sub])
        next_publisher_check = 0.0
        next_service = 0.0
        has_controller = False
        pace_origin_wall = time.monotonic()
        pace_origin_ns = self.time_ns
        next_status = time.monotonic() + self.status_period_sec
        timing_log_sec = float(self.get_parameter("timing_log_sec").value)
        timer = PhaseTimer(("publish", "wait", "take", "step", "other")) if timing_log_sec > 0.0 else None
        next_timing_log = time.monotonic() + timing_log_sec
        while context.ok():
            self.state_changed = False
            if timer is not None:
                timer.mark("other")
            self.publish_state()
            if timer is not None:
                timer.mark("publish")
            # housekeeping while the controller computes its answer (off the lockstep critical path)
            now = time.monotonic()
            if now >= next_publisher_check:
                controller_now = self.command_sub.get_publisher_count() > 0
                if controller_now != has_controller:
                    pace_origin_wall, pace_origin_ns = now, self.time_ns
                has_controller = controller_now
                self._refresh_subscriber_counts()
                next_publisher_check = now + _PUBLISHER_CHECK_SEC
            if now >= next_service:
                executor.spin_once(timeout_sec=0.0)  # services (a reset sets state_changed), parameters
                next_service = time.monotonic() + _SERVICE_PERIOD_SEC
            if now >= next_status:
                self.publish_status(now)
                next_status = now + self.status_period_sec
            if timer is not None:
                timer.mark("other")
            if self.mode == "lockstep" and not has_controller:
                # no controller yet: sim time holds (no damping-only collapse before the controller
                # connects); the state goes out again every _IDLE_REPUBLISH_SEC, and the first
                # answer to it is stepped at once
                deadline = time.monotonic() + _IDLE_REPUBLISH_SEC
                while context.ok() and not self.state_changed and self.gate.latest_stamp_ns != self.time_ns:
                    remaining = deadline - time.monotonic()
                    if remaining <= 0.0:
                        break
                    ready = poller.wait(remaining)
                    if ready:
                        poller.dispatch(ready)
                if self.gate.latest_stamp_ns != self.time_ns:
                    continue  # unanswered (or reset): publish again, do not step
            elif self.mode == "realtime" or not has_controller:
                target = pace_origin_wall + (self.time_ns + self.dt_ns - pace_origin_ns) * 1e-9
                while context.ok():
                    remaining = target - time.monotonic()
                    ready = poller.wait(max(remaining, 0.0))  # polls at least once per step
                    if ready:
                        poller.dispatch(ready)
                    if remaining <= 0.0 or self.state_changed:
                        break
                if time.monotonic() - target > 0.1:  # fell far behind: do not try to catch up
                    pace_origin_wall, pace_origin_ns = time.monotonic(), self.time_ns
            else:
                deadline = time.monotonic() + self.lockstep_wait_sec
                while context.ok() and not self.state_changed and self.gate.latest_stamp_ns != self.time_ns:
                    remaining = deadline - time.monotonic()
                    if remaining <= 0.0:
                        break
                    ready = poller.wait(min(remaining, _SERVICE_PERIOD_SEC))
                    if timer is not None:
                        timer.mark("wait")
                    if ready:
                        poller.dispatch(ready)
                        if timer is not None:
                            timer.mark("take")
                    elif time.monotonic() >= next_service:
                        executor.spin_once(timeout_sec=0.0)
                        next_service = time.monotonic() + _SERVICE_PERIOD_SEC
            if self.state_changed or not context.ok():
                continue  # a reset happened: publish the new state before stepping
            if timer is not None:
                timer.mark("other")
            self.step_once()
            if timer is not None:
                timer.mark("step")
                timer.tick()
                if now >= next_timing_log:
                    self.get_logger().info(timer.line())
                    timer.reset()
                    next_timing_log = now + timing_log_sec


def _spin(node: MujocoBridge) -> None:
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    node.run(executor)


def main(args: list[str] | None = None) -> None:
    run_node("mujoco_bridge", MujocoBridge, _spin, args)


if __name__ == "__main__":
    main()
