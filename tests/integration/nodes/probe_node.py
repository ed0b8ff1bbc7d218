"""A small real ROS node for launcher tests: a topic, a service, optional death.

Parameters: ``topic`` (string), ``die_after_sec`` (float, < 0 = never),
``spawn_child`` (bool: start a sleeping child process, to check no orphans).
"""

from __future__ import annotations

import subprocess
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from std_msgs.msg import String
from std_srvs.srv import Trigger


class ProbeNode(Node):
    def __init__(self) -> None:
        super().__init__("probe")
        self.declare_parameter("topic", "probe_topic")
        self.declare_parameter("die_after_sec", -1.0)
        self.declare_parameter("spawn_child", False)
        self.publisher = self.create_publisher(String, self.get_parameter("topic").value, 10)
        self.create_service(Trigger, "~/ping", self.on_ping)
        self.start = time.monotonic()
        self.create_timer(0.05, self.on_timer)
        self.child = None
        if self.get_parameter("spawn_child").value:
            self.child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
            self.get_logger().info(f"child pid {self.child.pid}")

    def on_ping(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success = True
        response.message = self.get_name()
        return response

    def on_timer(self) -> None:
        self.publisher.publish(String(data=self.get_name()))
        die_after = self.get_parameter("die_after_sec").value
        if die_after >= 0 and time.monotonic() - self.start > die_after:
            self.get_logger().error("dying on purpose")
            sys.exit(3)


def main() -> None:
    rclpy.init()
    node = ProbeNode()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
