# Solo12 transverse gallop: per 0.4 s stride the feet land HL, HR, FL, FR, then all feet are off (flight 0.08 s).
robot: solo12
name: gallop
description: transverse gallop, footfalls HL HR FL FR and a 0.08 s flight per stride, 0.12 m
knots: {count: 100, dt: 0.02, dt_min: 0.012, dt_max: 0.03, fixed_duration: true}
initial_state:
  posture: standing
terrain:
  - {name: ground, center: [0.0, 0.0, 0.0], size: [4.0, 4.0], friction: 0.7}
contacts:
  HL_FOOT:
    - {t_start: 0.0, t_end: 0.46, surface: ground}
    - {t_start: 0.7, t_end: 0.86, offset: [0.04, 0.0], surface: ground}
    - {t_start: 1.1, t_end: 1.26, offset: [0.08, 0.0], surface: ground}
    - {t_start: 1.5, t_end: 2.0, offset: [0.12, 0.0], surface: ground}
  HR_FOOT:
    - {t_start: 0.0, t_end: 0.5, surface: ground}
    - {t_start: 0.74, t_end: 0.9, offset: [0.04, 0.0], surface: ground}
    - {t_start: 1.14, t_end: 1.3, offset: [0.08, 0.0], surface: ground}
    - {t_start: 1.54, t_end: 2.0, offset: [0.12, 0.0], surface: ground}
  FL_FOOT:
    - {t_start: 0.0, t_end: 0.58, surface: ground}
    - {t_start: 0.82, t_end: 0.98, offset: [0.04, 0.0], surface: ground}
    - {t_start: 1.22, t_end: 1.38, offset: [0.08, 0.0], surface: ground}
    - {t_start: 1.62, t_end: 2.0, offset: [0.12, 0.0], surface: ground}
  FR_FOOT:
    - {t_start: 0.0, t_end: 0.62, surface: ground}
    - {t_start: 0.86, t_end: 1.02, offset: [0.04, 0.0], surface: ground}
    - {t_start: 1.26, t_end: 1.42, offset: [0.08, 0.0], surface: ground}
    - {t_start: 1.66, t_end: 2.0, offset: [0.12, 0.0], surface: ground}
targets:
  com_offset: [0.12, 0.0, 0.0]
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
