# Solo12 in the middle of a running leap over a 0.35 m gap (about its body
# length). Its momentum carries the CoM across: the landing footholds have to
# be on the far platform, under the CoM at touch-down. A kinematic planner
# (no momentum) lands it back on the take-off platform.
name: gap_crossing
robot: solo12
description: >
  Landing after a leap over a wide gap: the CoM velocity (2.0, 0, 1.4) m/s at
  take-off decides which side of the gap the four feet can land on.
terrain:
  - {name: takeoff, friction: 0.7, vertices: [[-1.0, -0.5, 0.0], [0.0, -0.5, 0.0], [0.0, 0.5, 0.0], [-1.0, 0.5, 0.0]]}
  - {name: landing, friction: 0.7, vertices: [[0.35, -0.5, 0.0], [1.5, -0.5, 0.0], [1.5, 0.5, 0.0], [0.35, 0.5, 0.0]]}
initial_state: {com: [-0.05, 0.0, 0.30], com_velocity: [2.0, 0.0, 1.4]}
goal: {com_velocity: [0.0, 0.0, 0.0]}
limits:
  default: {step_min: [-1.0, -0.3, -0.3], step_max: [1.0, 0.3, 0.3], com_distance: 0.12, max_force: 2.0}
contacts:
  - {effector: FL_FOOT, t_start: 0.3, t_end: 0.8}
  - {effector: FR_FOOT, t_start: 0.3, t_end: 0.8}
  - {effector: HL_FOOT, t_start: 0.3, t_end: 0.8}
  - {effector: HR_FOOT, t_start: 0.3, t_end: 0.8}
settings: {dynamics_model: single_iteration, time_step: 0.05}
