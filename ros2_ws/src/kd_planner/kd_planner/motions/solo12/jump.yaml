# Solo12 vertical jump: stance, a 0.2 s flight with all feet off, landing on the same footholds.
# Ballistic rise over 0.2 s is g T^2 / 8 = 4.9 cm above the take-off height; a via point asks
# for the CoM apex 6 cm above standing in the middle of the flight (2.5 kg, 2.7 N m joints).
robot: solo12
name: jump
description: vertical jump with a 0.2 s flight phase, landing on the initial footholds
knots: {count: 50, dt: 0.025, dt_min: 0.015, dt_max: 0.04, fixed_duration: true}
initial_state:
  posture: standing
terrain:
  - {name: ground, center: [0.0, 0.0, 0.0], size: [4.0, 4.0], friction: 0.7}
contacts:
  FL_FOOT:
    - {t_start: 0.0, t_end: 0.55, surface: ground}
    - {t_start: 0.75, t_end: 1.25, surface: ground}
  FR_FOOT:
    - {t_start: 0.0, t_end: 0.55, surface: ground}
    - {t_start: 0.75, t_end: 1.25, surface: ground}
  HL_FOOT:
    - {t_start: 0.0, t_end: 0.55, surface: ground}
    - {t_start: 0.75, t_end: 1.25, surface: ground}
  HR_FOOT:
    - {t_start: 0.0, t_end: 0.55, surface: ground}
    - {t_start: 0.75, t_end: 1.25, surface: ground}
targets:
  com_offset: [0.0, 0.0, 0.0]
  lmom: [0.0, 0.0, 0.0]
  amom: [0.0, 0.0, 0.0]
  via_points:
    - {time: 0.65, com_offset: [0.0, 0.0, 0.06], weight: 1000.0}
dynamics:
  heuristic: trust_region
  time_optimization: false
  friction_cone: soc
  max_effector_com_distance: 0.34
  max_normal_force: 2.5
  weights: {com_height: 10.0, force_rate: 2.0}
  max_iterations: 30
  tolerance: 1.0e-4
kinematics: {}
kinodynamic: {}
