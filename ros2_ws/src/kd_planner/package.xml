<?xml version="1.0"?>
<package format="3">
  <name>kd_planner</name>
  <version>0.1.0</version>
  <description>Contact and kino-dynamic motion planner of the kd stack</description>
  <maintainer email="dev@kd-stack.org">kd stack developers</maintainer>
  <license>BSD-3-Clause</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>kd_msgs</exec_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
