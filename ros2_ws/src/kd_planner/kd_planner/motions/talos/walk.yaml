# TALOS flat walk: 7 steps of 0.4 m stride (half steps first and last), 1.2 m in 10 s,
# single support 0.8 s, double support 0.4 s, dt = 0.1 s as in the thesis (Sec. 3.4.1.1).
robot: talos
name: walk
description: flat-ground walk, 7 steps, 1.2 m forward in 10 s
knots: {count: 100, dt: 0.1, dt_min: 0.05, dt_max: 0.2, fixed_duration: true}
initial_state:
  posture: half_sitting
terrain:
  - {name: ground, center: [1.0, 0.0, 0.0], size: [6.0, 4.0], friction: 0.7}
contacts:
  left_sole:
    - {t_start: 0.0, t_end: 2.2, surface: ground}
    - {t_start: 3.0, t_end: 4.6, offset: [0.4, 0.0], surface: ground}
    - {t_start: 5.4, t_end: 7.0, offset: [0.8, 0.0], surface: ground}
    - {t_start: 7.8, t_end: 10.0, offset: [1.2, 0.0], surface: ground}
  right_sole:
    - {t_start: 0.0, t_end: 1.0, surface: ground}
    - {t_start: 1.8, t_end: 3.4, offset: [0.2, 0.0], surface: ground}
    - {t_start: 4.2, t_end: 5.8, offset: [0.6, 0.0], surface: ground}
    - {t_start: 6.6, t_end: 8.2, offset: [1.0, 0.0], surface: ground}
    - {t_start: 9.0, t_end: 10.0, offset: [1.2, 0.0], surface: ground}
targets:
  com_offset: [1.2, 0.0, 0.0]
  lmom: [0.0, 0.0, 0.0]
  amom: [0.0, 0.0, 0.0]
dynamics:
  heuristic: trust_region
  time_optimization: false
  friction_cone: soc
  cop_box_scale: 0.8
  max_effector_com_distance: {left_sole: 0.95, right_sole: 0.95}
  max_normal_force: 2.0
  weights: {com_height: 100.0}
  max_iterations: 30
  tolerance: 1.0e-4
kinematics: {}
kinodynamic: {}
