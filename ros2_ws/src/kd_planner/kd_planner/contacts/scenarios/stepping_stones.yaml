# Talos walks across a field of stepping stones: eight footsteps, each of which
# can land on one of several stones within reach (medium-size plan).
name: stepping_stones
robot: talos
description: >
  Eight footsteps over a field of eleven 0.24 x 0.18 m stepping stones in two
  staggered rows plus decoys, towards a CoM target 1.2 m ahead.
terrain:
  - {name: start, friction: 0.7, vertices: [[-0.4, -0.3, 0.0], [0.15, -0.3, 0.0], [0.15, 0.3, 0.0], [-0.4, 0.3, 0.0]]}
  - {name: stone_l1, friction: 0.7, vertices: [[0.23, 0.02, 0.0], [0.47, 0.02, 0.0], [0.47, 0.2, 0.0], [0.23, 0.2, 0.0]]}
  - {name: stone_r1, friction: 0.7, vertices: [[0.18, -0.22, 0.0], [0.42, -0.22, 0.0], [0.42, -0.04, 0.0], [0.18, -0.04, 0.0]]}
  - {name: stone_l2, friction: 0.7, vertices: [[0.55, 0.04, 0.02], [0.79, 0.04, 0.02], [0.79, 0.22, 0.02], [0.55, 0.22, 0.02]]}
  - {name: stone_r2, friction: 0.7, vertices: [[0.5, -0.24, 0.0], [0.74, -0.24, 0.0], [0.74, -0.06, 0.0], [0.5, -0.06, 0.0]]}
  - {name: stone_l3, friction: 0.7, vertices: [[0.87, 0.02, 0.0], [1.11, 0.02, 0.0], [1.11, 0.2, 0.0], [0.87, 0.2, 0.0]]}
  - {name: stone_r3, friction: 0.7, vertices: [[0.82, -0.22, 0.03], [1.06, -0.22, 0.03], [1.06, -0.04, 0.03], [0.82, -0.04, 0.03]]}
  - {name: stone_l4, friction: 0.7, vertices: [[1.19, 0.03, 0.0], [1.43, 0.03, 0.0], [1.43, 0.21, 0.0], [1.19, 0.21, 0.0]]}
  - {name: stone_r4, friction: 0.7, vertices: [[1.14, -0.23, 0.0], [1.38, -0.23, 0.0], [1.38, -0.05, 0.0], [1.14, -0.05, 0.0]]}
  - {name: decoy_1, friction: 0.7, vertices: [[0.4, 0.3, 0.0], [0.64, 0.3, 0.0], [0.64, 0.48, 0.0], [0.4, 0.48, 0.0]]}
  - {name: decoy_2, friction: 0.7, vertices: [[0.66, -0.5, 0.0], [0.9, -0.5, 0.0], [0.9, -0.32, 0.0], [0.66, -0.32, 0.0]]}
initial_state: {com: [0.0, 0.0, 0.87], com_velocity: [0.0, 0.0, 0.0]}
goal: {com: [1.25, 0.0, 0.0], com_velocity: [0.0, 0.0, 0.0], axes: [1, 1, 0]}
limits:
  default: {step_min: [-0.1, -0.35, -0.1], step_max: [0.45, 0.35, 0.1], com_distance: 0.3, max_force: 2.0}
contacts:
  - {effector: left_sole, t_start: 0.0, t_end: 0.7, position: [0.0, 0.085, 0.0]}
  - {effector: right_sole, t_start: 0.0, t_end: 0.3, position: [0.0, -0.085, 0.0]}
  - {effector: right_sole, t_start: 0.6, t_end: 1.3}
  - {effector: left_sole, t_start: 1.0, t_end: 1.7}
  - {effector: right_sole, t_start: 1.6, t_end: 2.3}
  - {effector: left_sole, t_start: 2.0, t_end: 2.7}
  - {effector: right_sole, t_start: 2.6, t_end: 3.3}
  - {effector: left_sole, t_start: 3.0, t_end: 3.7}
  - {effector: right_sole, t_start: 3.6, t_end: 4.0}
  - {effector: left_sole, t_start: 4.0, t_end: 4.2}
settings: {dynamics_model: single_iteration, time_step: 0.2, relative_gap: 0.01, time_limit_sec: 30.0}
