# Solo12 walk (crawl): FL, HR, FR, HL swing in turn (0.25 s) with 0.1 s of four-foot support.
robot: solo12
name: walk
description: statically stable crawl, one foot at a time, 0.12 m forward
knots: {count: 66, dt: 0.05, dt_min: 0.03, dt_max: 0.075, fixed_duration: true}
initial_state:
  posture: standing
terrain:
  - {name: ground, center: [0.0, 0.0, 0.0], size: [4.0, 4.0], friction: 0.7}
contacts:
  FL_FOOT:
    - {t_start: 0.0, t_end: 0.3, surface: ground}
    - {t_start: 0.55, t_end: 1.7, offset: [0.06, 0.0], surface: ground}
    - {t_start: 1.95, t_end: 3.3, offset: [0.12, 0.0], surface: ground}
  HR_FOOT:
    - {t_start: 0.0, t_end: 0.65, surface: ground}
    - {t_start: 0.9, t_end: 2.05, offset: [0.06, 0.0], surface: ground}
    - {t_start: 2.3, t_end: 3.3, offset: [0.12, 0.0], surface: ground}
  FR_FOOT:
    - {t_start: 0.0, t_end: 1.0, surface: ground}
    - {t_start: 1.25, t_end: 2.4, offset: [0.06, 0.0], surface: ground}
    - {t_start: 2.65, t_end: 3.3, offset: [0.12, 0.0], surface: ground}
  HL_FOOT:
    - {t_start: 0.0, t_end: 1.35, surface: ground}
    - {t_start: 1.6, t_end: 2.75, offset: [0.06, 0.0], surface: ground}
    - {t_start: 3.0, t_end: 3.3, offset: [0.12, 0.0], surface: ground}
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
