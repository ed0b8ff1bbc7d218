r"""The ``feedback`` ROS 2 node: the 1 kHz controller (``kd_feedback.controller``) on the graph.

Run: ``python -m kd_feedback.node --ros-args -p robot:=talos``.

Lockstep protocol (graph protocol, ARCHITECTURE.md §2): the bridge publishes, per
sim step, ``/clock``, ``/base_state``, ``/contact_wrenches`` and last
``/joint_states``, all stamped with the sim time t. The node keeps the latest of
each; when it holds a ``/joint_states`` and a ``/base_state`` with the same stamp
(checked on every arrival; never twice for one stamp) it ticks the controller once
and publishes exactly one ``/joint_torque_cmd`` stamped t. ``/contact_wrenches`` of
that stamp give the contact flags (else the previous ones). ``/clock`` comes at the
bridge's ``clock_rate_hz`` (100 Hz by default); nothing in the tick depends on it.

Wire: the four state subscriptions are raw (serialized CDR) and read by
``kd_core.lockstep`` (stamps and float64 arrays straight from the buffer, the joint
names compared as serialized bytes with the robot's, decoded only when they differ;
any other layout falls back to rclpy's deserialization), and the command is a
serialized template rewritten in place; no message object is built per tick.

The tick never raises: the controller falls back to a safe command on any failure
and counts it. Balance starts with the first state. Services: ``~/execute``
(kd_msgs/ExecutePlan), ``~/compute_gains`` (kd_msgs/ComputeGains, calls
``kd_feedback.gains.compute_gains`` lazily), ``~/stop`` (std_srvs/Trigger). Topics:
``~/status`` (kd_msgs/ControllerStatus, ``status_rate_hz``), ``~/momentum_desired``
and ``~/momentum_measured`` (geometry_msgs/TwistStamped, linear = l [kg m/s],
angular = k [kg m²/s], world frame, at ``momentum_rate_hz`` of sim time; 0 = every tick).

Threads: the state subscriptions and the command publisher (the tick) live on a hidden
helper node ``_feedback_tick`` spun by its own single-threaded executor in the main
thread; services, parameters and the status timer live on ``feedback``, spun by a
second single-threaded executor in a background thread, so a long ``compute_gains``
never blocks the tick (it only shares the GIL). A lock guards the controller between
the two. Parameter ``executor``: "poll" (default: the tick subscriptions are waited
on directly by ``StatePoller``, no executor in the 1 kHz path), "split" (the tick node in
its own single-threaded executor), "single" (both
nodes in one single-threaded executor: services block ticks) or "multi" (rclpy
MultiThreadedExecutor: about half the lockstep rate of "split" in our measurement).

Parameters: ``robot`` (solo12|talos, read-only), ``friction`` (0.7),
``lowpass_cutoff_hz`` (50), ``status_rate_hz`` (10), ``momentum_rate_hz`` (100),
``executor`` (poll|split|single|multi, read-only), ``timing_log_sec`` (0 = off; else
the tick thread logs its CPU per phase, wait / take / controller / publish, every that
many wall seconds: ``scripts/bench/closed_loop.py``).
"""

from __future__ import annotations

import struct
import threading
import time
from typing import Any

import numpy as np
import rclpy
import yaml
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from kd_core import ros_convert
from kd_core.errors import KdError
from kd_core.lockstep import (
    ContactFlagsReader,
    NamedDoublesReader,
    PhaseTimer,
    StatePair,
    TorqueCommandWire,
    WireFormatError,
    read_base_state,
    read_odometry,
    read_stamp,
)
from kd_core.node_main import run_node
from kd_core.qos import STATE_QOS, STATUS_QOS
from kd_core.robots import load_robot, robot_names
from kd_core.stamps import set_stamp, stamp_to_ns
from kd_feedback.controller import Controller, ControllerSettings, MeasuredState, TickReport
from kd_msgs.msg import ContactWrenches, ControllerStatus, JointTorqueCommand
from kd_msgs.srv import ComputeGains, ExecutePlan

_QP_WINDOW = 4096
EXECUTORS = ("poll", "split", "single", "multi")


class StatePoller:
    """Wait on the tick subscriptions only and run their callbacks (no rclpy executor).

    An rclpy executor rebuilds a wait set over every entity of its nodes and runs each
    callback through a task generator; for a 1 kHz loop of four messages per step that
    overhead dominates. This waits on a wait set holding just the given subscriptions
    (rclpy's implementation ``WaitSet``, the object the executors use) and takes their
    messages in the given order, calling each subscription's own callback.
    """

    def __init__(self, context: Any, subscriptions: list, timer: PhaseTimer | None = None) -> None:
        from rclpy.impl.implementation_singleton import rclpy_implementation

        self.timer = timer
        self.context = context
        self.subscriptions = subscriptions
        with context.handle:
            self.wait_set = rclpy_implementation.WaitSet(len(subscriptions), 0, 0, 0, 0, 0, context.handle)

    def spin_once(self, timeout_sec: float) -> int:
        """Wait up to ``timeout_sec`` for data, then take one message of each ready subscription.

        Returns the number of callbacks run. A take that finds nothing costs as much as one
        that finds a message, so only ready subscriptions are taken (in the given order); a
        second queued message makes the next wait return at once.
        """
        if self.timer is not None:
            self.timer.mark("take")
        subscriptions = self.subscriptions
        handles = [sub.handle for sub in subscriptions]
        with self.context.handle:
            for handle in handles:
                handle.__enter__()
            try:
                self.wait_set.clear_entities()
                for handle in handles:
                    self.wait_set.add_subscription(handle)
                self.wait_set.wait(int(timeout_sec * 1e9))
                ready = self.wait_set.get_ready_entities("subscription")
            finally:
                for handle in handles:
                    handle.__exit__(None, None, None)
        if self.timer is not None:
            self.timer.mark("wait")
        count = 0
        for sub, handle in zip(subscriptions, handles):
            if handle.pointer not in ready:
                continue
            with handle:
                taken = handle.take_message(sub.msg_type, sub.raw)
            if taken is not None:
                sub.callback(taken[0])
                count += 1
        return count


class FeedbackNode(Node):
    """See the module docstring."""

    def __init__(self) -> None:
        super().__init__("feedback")
        self.declare_parameter(
            "robot", "solo12", ParameterDescriptor(description=f"robot name: {robot_names()}", read_only=True)
        )
        self.declare_parameter("friction", 0.7, ParameterDescriptor(description="Coulomb friction (> 0)"))
        self.declare_parameter(
            "lowpass_cutoff_hz",
            50.0,
            ParameterDescriptor(description="feedforward filter cutoff [Hz], 0 = off"),
        )
        self.declare_parameter(
            "status_rate_hz", 10.0, ParameterDescriptor(description="~/status rate [Hz] > 0")
        )
        self.declare_parameter(
            "momentum_rate_hz",
            100.0,
            ParameterDescriptor(description="momentum topics rate [Hz of sim time], 0 = every tick"),
        )
        self.declare_parameter(
            "timing_log_sec",
            0.0,
            ParameterDescriptor(
                description="log the tick thread's CPU per phase every this many wall seconds; 0 = off",
                read_only=True,
            ),
        )
        self.declare_parameter(
            "executor",
            "poll",
            ParameterDescriptor(description="poll | split | single | multi", read_only=True),
        )
        robot_name = str(self.get_parameter("robot").value)
        self.robot = load_robot(robot_name)  # raises UnknownRobot with the valid names
        self.executor_kind = str(self.get_parameter("executor").value)
        if self.executor_kind not in EXECUTORS:
            raise KdError(f"parameter executor={self.executor_kind!r}; valid: {list(EXECUTORS)}")
        friction = float(self.get_parameter("friction").value)
        cutoff = float(self.get_parameter("lowpass_cutoff_hz").value)
        if not friction > 0.0 or cutoff < 0.0:
            raise KdError(f"friction={friction} must be > 0 and lowpass_cutoff_hz={cutoff} >= 0")
        self.controller = Controller(
            self.robot, ControllerSettings(friction=friction, lowpass_cutoff_hz=cutoff)
        )
        self.lock = threading.Lock()
        self.add_on_set_parameters_callback(self._on_set_parameters)

        # Preallocated per-tick buffers.
        self.n = self.robot.num_joints
        self.q = np.zeros(self.robot.nq)
        self.v = np.zeros(self.robot.nv)
        self.joint_index: np.ndarray | None = None  # message order -> pinocchio order
        # the 1 kHz messages travel serialized (kd_core.lockstep wire codecs): the state
        # subscriptions are raw, the command is a template rewritten in place
        command = JointTorqueCommand()
        command.joint_names = list(self.robot.joint_names)
        command.torques = [0.0] * self.n
        self.command = TorqueCommandWire(serialize_message(command))
        joints = JointState()
        joints.name = list(self.robot.joint_names)
        self.joint_reader = NamedDoublesReader(serialize_message(joints), 3)
        self.joint_names: list[str] | None = None  # names of the last /joint_states if not pinocchio's
        self.joint_q = np.zeros(self.n)  # latest /joint_states, pinocchio order
        self.joint_v = np.zeros(self.n)
        self.joint_stamp = -1
        self.contact_reader = ContactFlagsReader()
        self.base_q = np.zeros(7)  # latest /base_state
        self.base_v = np.zeros(6)
        self.base_stamp = -1
        self.contacts: dict[str, bool] | None = None
        self.contacts_stamp = -1
        self.state = StatePair()  # the latest /joint_states and /base_state, the tick rule
        self.qp_times = np.zeros(_QP_WINDOW)
        self.qp_count = 0
        self.last_report: TickReport | None = None
        self.momentum_period_ns = 0
        self.last_momentum_ns = -(10**18)
        self._update_momentum_period(float(self.get_parameter("momentum_rate_hz").value))
        self.sim_time_ns = 0
        self.timing_log_sec = float(self.get_parameter("timing_log_sec").value)
        self.timer: PhaseTimer | None = (
            PhaseTimer(("wait", "take", "controller", "publish")) if self.timing_log_sec > 0.0 else None
        )
        self._next_timing_log = time.monotonic() + self.timing_log_sec

        # The tick lives on a hidden helper node so it can run in its own executor ("split").
        self.tick_node = Node("_feedback_tick", context=self.context, start_parameter_services=False)
        tick_group = MutuallyExclusiveCallbackGroup()
        service_group = MutuallyExclusiveCallbackGroup()
        self.command_pub = self.tick_node.create_publisher(JointTorqueCommand, "/joint_torque_cmd", STATE_QOS)
        self.status_pub = self.create_publisher(ControllerStatus, "~/status", STATUS_QOS)
        self.desired_pub = self.create_publisher(TwistStamped, "~/momentum_desired", STATUS_QOS)
        self.measured_pub = self.create_publisher(TwistStamped, "~/momentum_measured", STATUS_QOS)
        self.desired_msg = TwistStamped()
        self.desired_msg.header.frame_id = "world"
        self.measured_msg = TwistStamped()
        self.measured_msg.header.frame_id = "world"
        tick = self.tick_node
        # order matters for the poller: contacts and base before the joint states that close a step
        state_topics = (
            (ContactWrenches, "/contact_wrenches", self._on_contacts),
            (Odometry, "/base_state", self._on_base_state),
            (JointState, "/joint_states", self._on_joint_states),
            (Clock, "/clock", self._on_clock),
        )
        self.tick_subscriptions = [
            tick.create_subscription(
                msg_type, topic, callback, STATE_QOS, callback_group=tick_group, raw=True
            )
            for msg_type, topic, callback in state_topics
        ]
        self.create_service(ExecutePlan, "~/execute", self._on_execute, callback_group=service_group)
        self.create_service(Trigger, "~/stop", self._on_stop, callback_group=service_group)
        gains_group = MutuallyExclusiveCallbackGroup()
        self.create_service(
            ComputeGains, "~/compute_gains", self._on_compute_gains, callback_group=gains_group
        )
        rate = float(self.get_parameter("status_rate_hz").value)
        if not rate > 0.0:
            raise KdError(f"status_rate_hz={rate} must be > 0")
        self.status_timer = self.create_timer(1.0 / rate, self._publish_status, callback_group=service_group)
        self.get_logger().info(
            f"feedback ready: robot={robot_name}, {self.n} joints, executor={self.executor_kind}; balancing on the "
            "first state"
        )

    def destroy_node(self) -> None:
        """Destroy the hidden tick node too."""
        self.tick_node.destroy_node()
        super().destroy_node()

    # -- parameters ----------------------------------------------------------------------------

    def _update_momentum_period(self, rate: float) -> None:
        self.momentum_period_ns = 0 if rate <= 0.0 else int(1e9 / rate)

    def _on_set_parameters(self, parameters: list) -> SetParametersResult:
        for p in parameters:
            if p.name == "status_rate_hz" and not float(p.value) > 0.0:
                return SetParametersResult(successful=False, reason=f"status_rate_hz={p.value} must be > 0")
            if p.name == "momentum_rate_hz":
                if float(p.value) < 0.0:
                    return SetParametersResult(
                        successful=False, reason=f"momentum_rate_hz={p.value} must be >= 0"
                    )
                self._update_momentum_period(float(p.value))
            if p.name in ("friction", "lowpass_cutoff_hz"):
                return SetParametersResult(
                    successful=False,
                    reason=f"{p.name} is applied at start only; restart the node to change it",
                )
        return SetParametersResult(successful=True)

    # -- state subscriptions and the tick --------------------------------------------------------

    def _on_clock(self, msg: bytes | Clock) -> None:
        self.sim_time_ns = stamp_to_ns(msg.clock) if isinstance(msg, Clock) else read_stamp(msg)

    def _on_contacts(self, msg: bytes | ContactWrenches) -> None:
        try:
            if isinstance(msg, bytes):
                try:
                    self.contacts_stamp, self.contacts = self.contact_reader.read(msg)
                    return
                except (WireFormatError, struct.error):
                    msg = deserialize_message(msg, ContactWrenches)
            self.contacts = {name: bool(flag) for name, flag in zip(msg.effectors, msg.in_contact)}
            self.contacts_stamp = stamp_to_ns(msg.header.stamp)
        except Exception as exc:  # a malformed message must not stop the node
            self.get_logger().warning(f"bad /contact_wrenches ignored: {exc}")

    def _on_joint_states(self, msg: bytes | JointState) -> None:
        """Store the latest /joint_states in pinocchio order; tick if its base state is there."""
        try:
            names: list[str] | None
            if isinstance(msg, bytes):
                try:
                    stamp, names, (position, velocity, _) = self.joint_reader.read(msg)
                except (WireFormatError, struct.error):
                    msg = deserialize_message(msg, JointState)
            if not isinstance(msg, bytes):
                stamp, names = stamp_to_ns(msg.header.stamp), list(msg.name)
                position = np.asarray(msg.position, dtype=float)
                velocity = np.asarray(msg.velocity, dtype=float)
            if names is None:  # the robot's joints in pinocchio order (serialized names compared)
                order = None
            else:
                if names != self.joint_names or self.joint_index is None:
                    self.joint_index = self._joint_order(names)
                    self.joint_names = names
                order = self.joint_index
            if position.size != len(names or self.robot.joint_names) or velocity.size != position.size:
                raise KdError(f"/joint_states has {position.size} positions and {velocity.size} velocities")
            if order is None:
                self.joint_q[:] = position
                self.joint_v[:] = velocity
            else:
                self.joint_q[:] = position[order]
                self.joint_v[:] = velocity[order]
            self.joint_stamp = stamp
        except Exception as exc:  # a malformed message must not stop the node
            self.get_logger().warning(f"bad /joint_states ignored: {exc}", throttle_duration_sec=1.0)
            return
        self._try_tick()

    def _on_base_state(self, msg: bytes | Odometry) -> None:
        """Store the latest /base_state (q[0:7], v[0:6] layout); tick if its joint state is there."""
        try:
            if isinstance(msg, bytes):
                try:
                    self.base_stamp = read_odometry(msg, self.base_q, self.base_v)
                except (WireFormatError, struct.error):
                    msg = deserialize_message(msg, Odometry)
            if not isinstance(msg, bytes):
                read_base_state(msg, self.base_q, self.base_v)
                self.base_stamp = stamp_to_ns(msg.header.stamp)
        except Exception as exc:
            self.get_logger().warning(f"bad /base_state ignored: {exc}", throttle_duration_sec=1.0)
            return
        self._try_tick()

    def _joint_order(self, names: list[str]) -> np.ndarray:
        expected = list(self.robot.joint_names)
        if list(names) == expected:
            return np.arange(self.n)
        lookup = {name: i for i, name in enumerate(names)}
        missing = [n for n in expected if n not in lookup]
        if missing:
            raise KdError(f"/joint_states lacks joints {missing}")
        return np.array([lookup[n] for n in expected])

    def _try_tick(self) -> None:
        stamp = self.state.due_at(self.joint_stamp, self.base_stamp)
        if stamp is None:
            return
        try:
            self._tick(stamp)
        except Exception as exc:  # never leave a state unanswered: damping-free zero command
            self.get_logger().error(f"tick failed: {type(exc).__name__}: {exc}")
            self.command.set_stamp(stamp)
            self.command.torques[:] = 0.0
            self.command_pub.publish(self.command.payload())

    def _tick(self, stamp: int) -> None:
        q, v = self.q, self.v
        q[0:7] = self.base_q
        v[0:6] = self.base_v
        q[7:] = self.joint_q
        v[6:] = self.joint_v
        t = stamp * 1e-9
        timer = self.timer
        if timer is not None:
            timer.mark("take")
        with self.lock:
            report = self.controller.tick(MeasuredState(t, q, v, self.contacts))
        if timer is not None:
            timer.mark("controller")
        command = self.command
        command.set_stamp(stamp)
        command.torques[:] = report.tau
        self.command_pub.publish(command.payload())
        self.last_report = report
        self.qp_times[self.qp_count % _QP_WINDOW] = report.qp_time_us
        self.qp_count += 1
        if stamp - self.last_momentum_ns >= self.momentum_period_ns:
            self.last_momentum_ns = stamp
            for msg, value in (
                (self.desired_msg, report.momentum_desired),
                (self.measured_msg, report.momentum_measured),
            ):
                set_stamp(msg.header.stamp, stamp)
                tw = msg.twist
                tw.linear.x, tw.linear.y, tw.linear.z = float(value[0]), float(value[1]), float(value[2])
                tw.angular.x, tw.angular.y, tw.angular.z = float(value[3]), float(value[4]), float(value[5])
            self.desired_pub.publish(self.desired_msg)
            self.measured_pub.publish(self.measured_msg)
        if timer is not None:
            timer.mark("publish")
            timer.tick()
            now = time.monotonic()
            if now >= self._next_timing_log:
                self.get_logger().info(timer.line())
                timer.reset()
                self._next_timing_log = now + self.timing_log_sec

    # -- status --------------------------------------------------------------------------------

    def _publish_status(self) -> None:
        try:
            msg = ControllerStatus()
            report = self.last_report
            count = self.qp_count
            window = self.qp_times[: min(count, _QP_WINDOW)]
            with self.lock:
                controller = self.controller
                msg.mode = controller.mode if count else "idle"
                plan = controller.plan
                msg.plan_id = plan.plan_id if plan is not None and controller.mode == "execute" else ""
                msg.plan_duration_sec = float(plan.duration) if plan is not None else 0.0
                msg.ticks = int(controller.ticks)
                msg.qp_failures = int(controller.failures)
                msg.saturations = int(controller.saturations)
                msg.message = controller.last_message
            if report is not None:
                msg.header.stamp.sec = int(report.t)
                msg.header.stamp.nanosec = int(round((report.t - int(report.t)) * 1e9)) % 1_000_000_000
                msg.plan_time_sec = float(report.plan_time_sec)
                msg.com_error_m = float(report.com_error_m)
                msg.lmom_error = float(report.lmom_error)
                msg.amom_error = float(report.amom_error)
                msg.qp_time_us = float(report.qp_time_us)
                if window.size:
                    msg.qp_time_p99_us = float(np.percentile(window, 99))
            self.qp_count = 0
            self.status_pub.publish(msg)
        except Exception as exc:
            self.get_logger().warning(f"status not published: {exc}")

    # -- services ------------------------------------------------------------------------------

    def _on_execute(
        self, request: ExecutePlan.Request, response: ExecutePlan.Response
    ) -> ExecutePlan.Response:
        try:
            plan = ros_convert.motion_plan_from_msg(request.plan)
            received = ros_convert.gains_from_msg(request.gains)
            gains = received if received.gains else None
            delay = float(request.start_delay_sec)
            with self.lock:
                self.controller.execute(plan, gains, delay)
            response.success = True
            response.message = (
                f"executing plan {plan.plan_id} ({plan.duration:.3f} s, {plan.num_knots} knots) "
                f"{'with gains ' + ', '.join(sorted(gains.gains)) if gains else 'without gains (feedforward + PD)'}"
                f" after {delay:.3f} s"
            )
            self.get_logger().info(response.message)
        except KdError as exc:
            response.success = False
            response.message = f"plan rejected: {exc}"
            self.get_logger().warning(response.message)
        except Exception as exc:
            response.success = False
            response.message = f"plan rejected: {type(exc).__name__}: {exc}"
            self.get_logger().error(response.message)
        return response

    def _on_stop(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        try:
            with self.lock:
                was = self.controller.mode
                self.controller.stop()
            response.success = True
            response.message = f"stopped ({was}); balancing around the measured state"
        except Exception as exc:
            response.success = False
            response.message = f"stop failed: {exc}"
        return response

    def _on_compute_gains(
        self, request: ComputeGains.Request, response: ComputeGains.Response
    ) -> ComputeGains.Response:
        start = time.perf_counter()
        try:
            try:
                from kd_feedback import gains as gains_module

                compute = gains_module.compute_gains  # type: ignore[attr-defined]
            except (ImportError, AttributeError) as exc:
                response.success = False
                response.message = f"kd_feedback.gains.compute_gains is not available: {exc}"
                return response
            plan = ros_convert.motion_plan_from_msg(request.plan)
            if plan.robot != self.robot.name:
                raise KdError(f"plan.robot={plan.robot!r} but this node runs robot {self.robot.name!r}")
            settings = None
            if request.settings_yaml.strip():
                overrides = yaml.safe_load(request.settings_yaml)
                if not isinstance(overrides, dict):
                    raise KdError("settings_yaml must be a YAML mapping of GainSettings fields")
                settings_type = gains_module.GainSettings  # type: ignore[attr-defined]
                try:
                    settings = settings_type(**overrides)
                except TypeError as exc:
                    raise KdError(f"settings_yaml: {exc}") from exc
            result = compute(plan, self.robot, settings=settings)
            response.gains = ros_convert.gains_to_msg(result)
            response.success = True
            response.message = f"gains {sorted(result.gains)} for plan {plan.plan_id}"
        except KdError as exc:
            response.success = False
            response.message = f"compute_gains failed: {exc}"
        except Exception as exc:
            response.success = False
            response.message = f"compute_gains failed: {type(exc).__name__}: {exc}"
        finally:
            response.compute_sec = time.perf_counter() - start
        if not response.success:
            self.get_logger().warning(response.message)
        return response


def _spin_quietly(executor: SingleThreadedExecutor) -> None:
    """Spin until shutdown; a shutdown (SIGINT/SIGTERM) ends the thread without a traceback."""
    try:
        executor.spin()
    except (ExternalShutdownException, KeyboardInterrupt):
        pass
    except Exception:
        if rclpy.ok():
            raise


def _spin(node: FeedbackNode) -> None:
    """Spin per ``node.executor_kind`` (see the module docstring)."""
    kind = node.executor_kind
    if kind in ("poll", "split"):
        services = SingleThreadedExecutor(context=node.context)
        services.add_node(node)
        thread = threading.Thread(
            target=_spin_quietly, args=(services,), name="feedback_services", daemon=True
        )
        thread.start()
        try:
            if kind == "poll":
                poller = StatePoller(node.context, node.tick_subscriptions, node.timer)
                while rclpy.ok(context=node.context):
                    poller.spin_once(0.05)
            else:
                tick = SingleThreadedExecutor(context=node.context)
                tick.add_node(node.tick_node)
                tick.spin()
        finally:
            services.shutdown(timeout_sec=1.0)
        return
    executor = MultiThreadedExecutor(num_threads=2) if kind == "multi" else SingleThreadedExecutor()
    executor.add_node(node)
    executor.add_node(node.tick_node)
    executor.spin()


def main(args: list[str] | None = None) -> None:
    run_node("feedback", FeedbackNode, _spin, args)


if __name__ == "__main__":
    main()
