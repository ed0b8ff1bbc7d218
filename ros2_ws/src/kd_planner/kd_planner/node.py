"""The ``planner`` node: contact-plan and motion-plan services (thin ROS layer).

Services: ``~/plan_motion`` (kd_msgs/PlanMotion), ``~/plan_contacts``
(kd_msgs/PlanContacts). Topics: ``~/motion_plan`` (kd_msgs/MotionPlan,
transient local: late subscribers get the latest plan) and ``~/markers``
(visualization_msgs/MarkerArray, transient local). Both services share one
mutually exclusive callback group: a request that arrives while another is
being solved waits its turn (queued), and solves never interleave.
"""

from __future__ import annotations

import threading
import time
import traceback
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from visualization_msgs.msg import MarkerArray

from kd_core import ros_convert
from kd_core.errors import KdError
from kd_core.node_main import run_node
from kd_core.qos import LATCHED_QOS
from kd_core.robots import load_robot, robot_names
from kd_msgs.msg import MotionPlan as MotionPlanMsg
from kd_msgs.srv import PlanContacts, PlanMotion
from kd_planner import requests
from kd_planner.markers import plan_markers


class PlannerNode(Node):
    def __init__(self) -> None:
        super().__init__("planner")
        self.declare_parameter(
            "robot",
            "solo12",
            ParameterDescriptor(description=f"default robot of requests; one of {robot_names()}"),
        )
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.plan_publisher = self.create_publisher(MotionPlanMsg, "~/motion_plan", LATCHED_QOS)
        self.marker_publisher = self.create_publisher(MarkerArray, "~/markers", LATCHED_QOS)
        group = MutuallyExclusiveCallbackGroup()
        self.create_service(PlanMotion, "~/plan_motion", self.on_plan_motion, callback_group=group)
        self.create_service(PlanContacts, "~/plan_contacts", self.on_plan_contacts, callback_group=group)
        self._busy = threading.Lock()
        load_robot(self.robot)  # fail early on a bad parameter and warm the model cache
        self.get_logger().info(f"planner ready (default robot {self.robot})")

    @property
    def robot(self) -> str:
        return str(self.get_parameter("robot").value)

    def _on_set_parameters(self, params: list[Any]) -> SetParametersResult:
        for p in params:
            if p.name == "robot" and p.value not in robot_names():
                return SetParametersResult(successful=False, reason=f"robot must be one of {robot_names()}")
        return SetParametersResult(successful=True)

    def _progress(self, line: str) -> None:
        self.get_logger().info(line)

    def _refuse(self, service: str, response: Any, exc: Exception) -> None:
        """Answer ``success=false``: a ``KdError`` is a refused request (logged as a warning),
        anything else an internal error (logged with its traceback)."""
        response.success = False
        if isinstance(exc, KdError):
            response.message = f"{type(exc).__name__}: {exc}"
            self.get_logger().warning(f"{service} refused: {response.message}")
        else:
            response.message = f"internal error {type(exc).__name__}: {exc}"
            self.get_logger().error(f"{service} failed: {traceback.format_exc()}")

    def on_plan_motion(
        self, request: PlanMotion.Request, response: PlanMotion.Response
    ) -> PlanMotion.Response:
        start = time.perf_counter()
        try:
            robot = requests.resolve_robot(request.robot, self.robot)
            contact_plan = None
            if request.use_contact_plan:
                try:
                    contact_plan = ros_convert.contact_plan_from_msg(request.contact_plan)
                except (KdError, ValueError) as exc:
                    raise KdError(f"field 'contact_plan': {exc}") from exc
            what = request.motion or "<motion_yaml>"
            self.get_logger().info(f"plan_motion: robot {robot.name}, motion {what}")
            plan = requests.plan_motion(
                robot, request.motion, request.motion_yaml, contact_plan, self._progress
            )
            msg = ros_convert.motion_plan_to_msg(plan)
            msg.header.stamp = self.get_clock().now().to_msg()
            response.plan = msg
            response.success = True
            response.message = (
                f"planned {plan.motion_name or what}: {plan.num_knots} knots, {plan.duration:.2f} s, "
                f"status {plan.stats.status}, {plan.stats.kd_iterations} kino-dynamic iterations, "
                f"{time.perf_counter() - start:.2f} s"
            )
            self.plan_publisher.publish(msg)
            self.marker_publisher.publish(plan_markers(plan, msg.header.stamp))
            self.get_logger().info(response.message)
        except Exception as exc:
            self._refuse("plan_motion", response, exc)
        return response

    def on_plan_contacts(
        self, request: PlanContacts.Request, response: PlanContacts.Response
    ) -> PlanContacts.Response:
        try:
            robot = requests.resolve_robot(request.robot, self.robot)
            result = requests.plan_contacts(robot, request.scenario, request.scenario_yaml)
            response.contact_plan = ros_convert.contact_plan_to_msg(result.contact_plan)
            response.status = str(result.status)
            response.objective = float(result.objective)
            response.bound = float(result.bound)
            response.gap = float(result.gap)
            response.nodes = int(result.nodes)
            response.solve_sec = float(result.solve_sec)
            response.success = True
            response.message = (
                f"{len(result.contact_plan.phases)} contacts, status {result.status}, objective "
                f"{result.objective:.4g}, gap {result.gap:.2%}, {result.nodes} nodes, {result.solve_sec:.2f} s"
            )
            self.get_logger().info(f"plan_contacts: {response.message}")
        except Exception as exc:
            self._refuse("plan_contacts", response, exc)
        return response


def _spin(node: PlannerNode) -> None:
    executor = MultiThreadedExecutor(num_threads=2)
    executor.add_node(node)
    try:
        executor.spin()
    finally:
        executor.shutdown()


def main(args: list[str] | None = None) -> None:
    run_node("planner", PlannerNode, _spin, args)


if __name__ == "__main__":
    main()
