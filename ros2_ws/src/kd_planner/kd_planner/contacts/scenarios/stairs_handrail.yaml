# Talos climbs three 0.1 m steps with a hand rail on its left. Each left-hand
# contact may grasp the rail (sharing the load, adding friction and torque
# authority) or stay free (no surface, zero force): sum_r H <= 1 for hands.
name: stairs_handrail
robot: talos
description: >
  Stairs up (3 x 0.1 m) with a sloped hand rail on the left; four footsteps and
  two optional left-hand contacts on the rail.
terrain:
  - {name: floor, friction: 0.7, vertices: [[-0.5, -0.4, 0.0], [0.15, -0.4, 0.0], [0.15, 0.4, 0.0], [-0.5, 0.4, 0.0]]}
  - {name: step_1, friction: 0.7, vertices: [[0.15, -0.4, 0.1], [0.45, -0.4, 0.1], [0.45, 0.4, 0.1], [0.15, 0.4, 0.1]]}
  - {name: step_2, friction: 0.7, vertices: [[0.45, -0.4, 0.2], [0.75, -0.4, 0.2], [0.75, 0.4, 0.2], [0.45, 0.4, 0.2]]}
  - {name: step_3, friction: 0.7, vertices: [[0.75, -0.4, 0.3], [1.3, -0.4, 0.3], [1.3, 0.4, 0.3], [0.75, 0.4, 0.3]]}
  - {name: rail, friction: 0.8, vertices: [[-0.3, 0.44, 0.8], [1.2, 0.44, 1.3], [1.2, 0.48, 1.3], [-0.3, 0.48, 0.8]]}
initial_state: {com: [0.0, 0.0, 0.87], com_velocity: [0.0, 0.0, 0.0]}
goal: {com: [0.6, 0.0, 1.07], com_velocity: [0.0, 0.0, 0.0], axes: [1, 1, 0]}
limits:
  default: {step_min: [-0.1, -0.35, -0.05], step_max: [0.4, 0.35, 0.15], com_distance: 0.3, max_force: 2.0}
  left_hand: {com_distance: 0.35, max_force: 0.5}
  right_hand: {com_distance: 0.35, max_force: 0.5}
contacts:
  - {effector: left_sole, t_start: 0.0, t_end: 0.8, position: [0.0, 0.085, 0.0]}
  - {effector: right_sole, t_start: 0.0, t_end: 0.3, position: [0.0, -0.085, 0.0]}
  - {effector: left_hand, t_start: 0.2, t_end: 1.1}
  - {effector: right_sole, t_start: 0.7, t_end: 1.5}
  - {effector: left_sole, t_start: 1.2, t_end: 2.0}
  - {effector: left_hand, t_start: 1.3, t_end: 2.2}
  - {effector: right_sole, t_start: 1.8, t_end: 2.4}
  - {effector: left_sole, t_start: 2.3, t_end: 2.4}
settings: {dynamics_model: single_iteration, time_step: 0.1}
