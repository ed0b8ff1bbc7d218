# Solo12 bound: front pair and hind pair swing in turn for 0.24 s, 0.06 s four-foot support.
robot: solo12
name: bound
description: bound forward 0.2 m, front and hind pairs alternating, 2.4 s
knots: {count: 80, dt: 0.03, dt_min: 0.02, dt_max: 0.045, fixed_duration: true}
initial_state:
  posture: standing
terrain:
  - {name: ground, center: [0.0, 0.0, 0.0], size: [4.0, 4.0], friction: 0.7}
contacts:
  FL_FOOT:
    - {t_start: 0.0, t_end: 0.3, surface: ground}
    - {t_start: 0.54, t_end: 0.9, offset: [0.04, 0.0], surface: ground}
    - {t_start: 1.14, t_end: 1.5, offset: [0.12, 0.0], surface: ground}
    - {t_start: 1.74, t_end: 2.4, offset: [0.2, 0.0], surface: ground}
  FR_FOOT:
    - {t_start: 0.0, t_end: 0.3, surface: ground}
    - {t_start: 0.54, t_end: 0.9, offset: [0.04, 0.0], surface: ground}
    - {t_start: 1.14, t_end: 1.5, offset: [0.12, 0.0], surface: ground}
    - {t_start: 1.74, t_end: 2.4, offset: [0.2, 0.0], surface: ground}
  HL_FOOT:
    - {t_start: 0.0, t_end: 0.6, surface: ground}
    - {t_start: 0.84, t_end: 1.2, offset: [0.08, 0.0], surface: ground}
    - {t_start: 1.44, t_end: 1.8, offset: [0.16, 0.0], surface: ground}
    - {t_start: 2.04, t_end: 2.4, offset: [0.2, 0.0], surface: ground}
  HR_FOOT:
    - {t_start: 0.0, t_end: 0.6, surface: ground}
    - {t_start: 0.84, t_end: 1.2, offset: [0.08, 0.0], surface: ground}
    - {t_start: 1.44, t_end: 1.8, offset: [0.16, 0.0], surface: ground}
    - {t_start: 2.04, t_end: 2.4, offset: [0.2, 0.0], surface: ground}
targets:
  com_offset: [0.2, 0.0, 0.0]
  lmom: [0.0, 0.0, 0.0]
  amom: [0.0, 0.0, 0.0]
dynamics:
  heuristic: trust_region
  time_optimization: false
  friction_cone: soc
  max_effector_com_distance: 0.34
  max_normal_force: 2.5
  weights: {com_height: 100.0}
  max_iterations: 30
  tolerance: 1.0e-4
kinematics: {}
kinodynamic: {}
