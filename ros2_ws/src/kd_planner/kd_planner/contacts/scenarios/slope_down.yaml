# Solo12 trots down a steep slope (tan = 0.5, 26.6 deg) whose surface is
# slippery (mu = 0.35 < 0.5: it cannot hold the robot statically). Two dry
# ledges are cut into the slope. The friction cones of the dynamics model
# decide where the feet may land on the way down.
name: slope_down
robot: solo12
description: >
  Walking down a steep, slippery slope with two dry ledges: eight trot
  footsteps from the top platform towards the bottom.
terrain:
  - {name: top, friction: 0.7, vertices: [[-0.6, -0.4, 0.3], [0.2, -0.4, 0.3], [0.2, 0.4, 0.3], [-0.6, 0.4, 0.3]]}
  - {name: slope, friction: 0.35, vertices: [[0.2, -0.4, 0.3], [0.8, -0.4, 0.0], [0.8, 0.4, 0.0], [0.2, 0.4, 0.3]]}
  - {name: ledge_1, friction: 0.7, vertices: [[0.3, -0.4, 0.22], [0.42, -0.4, 0.22], [0.42, 0.4, 0.22], [0.3, 0.4, 0.22]]}
  - {name: ledge_2, friction: 0.7, vertices: [[0.5, -0.4, 0.12], [0.62, -0.4, 0.12], [0.62, 0.4, 0.12], [0.5, 0.4, 0.12]]}
  - {name: bottom, friction: 0.7, vertices: [[0.8, -0.4, 0.0], [1.6, -0.4, 0.0], [1.6, 0.4, 0.0], [0.8, 0.4, 0.0]]}
initial_state: {com: [-0.05, 0.0, 0.51], com_velocity: [0.0, 0.0, 0.0]}
goal: {com: [0.45, 0.0, 0.0], com_velocity: [0.0, 0.0, 0.0], axes: [1, 1, 0]}
limits:
  default: {step_min: [-0.05, -0.1, -0.25], step_max: [0.3, 0.1, 0.1], com_distance: 0.12, max_force: 2.0}
contacts:
  - {effector: FL_FOOT, t_start: 0.0, t_end: 0.1, position: [0.145, 0.169, 0.3]}
  - {effector: HR_FOOT, t_start: 0.0, t_end: 0.1, position: [-0.245, -0.169, 0.3]}
  - {effector: FR_FOOT, t_start: 0.0, t_end: 0.4, position: [0.145, -0.169, 0.3]}
  - {effector: HL_FOOT, t_start: 0.0, t_end: 0.4, position: [-0.245, 0.169, 0.3]}
  - {effector: FL_FOOT, t_start: 0.3, t_end: 0.7}
  - {effector: HR_FOOT, t_start: 0.3, t_end: 0.7}
  - {effector: FR_FOOT, t_start: 0.6, t_end: 1.0}
  - {effector: HL_FOOT, t_start: 0.6, t_end: 1.0}
  - {effector: FL_FOOT, t_start: 0.9, t_end: 1.3}
  - {effector: HR_FOOT, t_start: 0.9, t_end: 1.3}
  - {effector: FR_FOOT, t_start: 1.2, t_end: 1.4}
  - {effector: HL_FOOT, t_start: 1.2, t_end: 1.4}
settings: {dynamics_model: single_iteration, time_step: 0.1}
