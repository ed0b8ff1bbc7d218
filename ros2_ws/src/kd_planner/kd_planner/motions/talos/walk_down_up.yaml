# TALOS stepping down 0.1 m into a 0.8 m long pit and up again (thesis Fig. 9b), both feet on
# every level, single support 0.8 s, double support 0.4 s.
robot: talos
name: walk_down_up
description: step down 0.1 m, walk across a pit, step up again
knots: {count: 92, dt: 0.1, dt_min: 0.05, dt_max: 0.2, fixed_duration: true}
initial_state:
  posture: half_sitting
terrain:
  - {name: ground, center: [-0.4, 0.0, 0.0], size: [1.2, 2.0], friction: 0.7}
  - {name: pit, center: [0.6, 0.0, -0.1], size: [0.8, 2.0], friction: 0.7}
  - {name: far_ground, center: [1.6, 0.0, 0.0], size: [1.2, 2.0], friction: 0.7}
contacts:
  right_sole:
    - {t_start: 0.0, t_end: 1.0, surface: ground}
    - {t_start: 1.8, t_end: 3.4, offset: [0.4, 0.0], surface: pit}
    - {t_start: 4.2, t_end: 5.8, offset: [0.8, 0.0], surface: pit}
    - {t_start: 6.6, t_end: 9.2, offset: [1.2, 0.0], surface: far_ground}
  left_sole:
    - {t_start: 0.0, t_end: 2.2, surface: ground}
    - {t_start: 3.0, t_end: 4.6, offset: [0.4, 0.0], surface: pit}
    - {t_start: 5.4, t_end: 7.0, offset: [0.8, 0.0], surface: pit}
    - {t_start: 7.8, t_end: 9.2, offset: [1.2, 0.0], surface: far_ground}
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
  weights: {com_height: 10.0}
  max_iterations: 30
  tolerance: 1.0e-4
kinematics: {}
kinodynamic: {}
