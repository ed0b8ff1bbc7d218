"""kd_mujoco_bridge: MuJoCo simulation of kd_core robots (no rclpy in the library)."""
