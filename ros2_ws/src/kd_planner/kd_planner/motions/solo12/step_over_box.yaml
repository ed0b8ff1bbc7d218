# Obstacle case (thesis Fig. 27): the front-left foot steps 12 cm forward over a
# 4 cm high box placed across its straight swing path. The kinematics optimizer
# projects the foot's waypoints out of the box (L-BFGS per effector) in consensus
# with the whole-body problem (scaled ADMM, (19a)-(19c)).
robot: solo12
name: step_over_box
description: the front-left foot steps 0.12 m over a 4 cm box
knots: {count: 40, dt: 0.03, fixed_duration: true}
initial_state: {posture: standing}
terrain:
  - {name: ground, center: [0.0, 0.0, 0.0], size: [4.0, 4.0], friction: 0.7}
contacts:
  FL_FOOT:
    - {t_start: 0.0, t_end: 0.3, surface: ground}
    - {t_start: 0.75, t_end: 1.2, offset: [0.12, 0.0], surface: ground}
  FR_FOOT: [{t_start: 0.0, t_end: 1.2, surface: ground}]
  HL_FOOT: [{t_start: 0.0, t_end: 1.2, surface: ground}]
  HR_FOOT: [{t_start: 0.0, t_end: 1.2, surface: ground}]
targets: {com_offset: [0.02, 0.0, 0.0], lmom: [0, 0, 0], amom: [0, 0, 0]}
dynamics: {heuristic: trust_region, time_optimization: false, friction_cone: soc,
           max_effector_com_distance: 0.34, max_normal_force: 2.5, max_iterations: 30, tolerance: 1.0e-4}
kinematics:
  swing_height_m: 0.03
  # box centre 6 cm ahead of the foot's standing position (x 0.1946, y 0.1689)
  obstacles: [{type: box, name: box, center: [0.2546, 0.1689, 0.02], half_size: [0.015, 0.05, 0.02]}]
kinodynamic: {iterations: 3}
