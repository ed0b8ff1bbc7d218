"""kd_planner: contact planning and kino-dynamic motion planning (no rclpy in the library)."""
