# Talos is pushed forward (CoM velocity 1.0 m/s) while standing on a tiled floor.
# The capture point (x + v / omega, omega = sqrt(g / z) ~ 3.4 1/s) lies ~0.3 m
# ahead: the next steps must land on the next tile, although a kinematic planner
# would simply put the swing foot back where it was.
name: push_recovery
robot: talos
description: >
  Push recovery: an initial forward CoM velocity of 1.0 m/s forces two recovery
  steps onto the next tile of the floor.
terrain:
  - {name: tile_a, friction: 0.7, vertices: [[-0.6, -0.5, 0.0], [0.25, -0.5, 0.0], [0.25, 0.5, 0.0], [-0.6, 0.5, 0.0]]}
  - {name: tile_b, friction: 0.7, vertices: [[0.28, -0.5, 0.0], [1.5, -0.5, 0.0], [1.5, 0.5, 0.0], [0.28, 0.5, 0.0]]}
initial_state: {com: [0.0, 0.0, 0.87], com_velocity: [1.0, 0.0, 0.0]}
goal: {com_velocity: [0.0, 0.0, 0.0]}
limits:
  default: {step_min: [-0.6, -0.4, -0.2], step_max: [0.6, 0.4, 0.2], com_distance: 0.3, max_force: 2.5}
contacts:
  - {effector: left_sole, t_start: 0.0, t_end: 0.5, position: [0.0, 0.085, 0.0]}
  - {effector: right_sole, t_start: 0.0, t_end: 0.1, position: [0.0, -0.085, 0.0]}
  - {effector: right_sole, t_start: 0.4, t_end: 1.5}
  - {effector: left_sole, t_start: 0.8, t_end: 1.5}
settings: {dynamics_model: iterative, iterations: 5, time_step: 0.1}
