"""kd_feedback: feedback gain design and hierarchical inverse dynamics (no rclpy in the library)."""
