"""Tools around the kd graph: the launcher, ROS helpers and the user CLI (these use rclpy)."""
