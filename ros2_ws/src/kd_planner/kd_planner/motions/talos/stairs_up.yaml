# TALOS climbing three 0.1 m stairs (0.3 m treads), both feet on each tread
# ("mark time"), single support 0.8 s, double support 0.4 s. Footholds 0.33 m apart
# (toe 0.08 m before the next riser, heel 0.02 m past the previous edge).
robot: talos
name: stairs_up
description: climb three 0.1 m stairs with 0.3 m treads, both feet on every tread
knots: {count: 92, dt: 0.1, dt_min: 0.05, dt_max: 0.2, fixed_duration: true}
initial_state:
  posture: half_sitting
terrain:
  - {name: ground, center: [-0.4, 0.0, 0.0], size: [1.2, 2.0], friction: 0.7}
  - {name: step1, center: [0.35, 0.0, 0.1], size: [0.3, 2.0], friction: 0.7}
  - {name: step2, center: [0.65, 0.0, 0.2], size: [0.3, 2.0], friction: 0.7}
  - {name: top, center: [1.2, 0.0, 0.3], size: [0.8, 2.0], friction: 0.7}
contacts:
  right_sole:
    - {t_start: 0.0, t_end: 1.0, surface: ground}
    - {t_start: 1.8, t_end: 3.4, offset: [0.33, 0.0], surface: step1}
    - {t_start: 4.2, t_end: 5.8, offset: [0.63, 0.0], surface: step2}
    - {t_start: 6.6, t_end: 9.2, offset: [0.93, 0.0], surface: top}
  left_sole:
    - {t_start: 0.0, t_end: 2.2, surface: ground}
    - {t_start: 3.0, t_end: 4.6, offset: [0.33, 0.0], surface: step1}
    - {t_start: 5.4, t_end: 7.0, offset: [0.63, 0.0], surface: step2}
    - {t_start: 7.8, t_end: 9.2, offset: [0.93, 0.0], surface: top}
targets:
  com_offset: [0.93, 0.0, 0.3]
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
kinematics:
  # The sole is 0.2 m long. With the default 0.05 m swing apex (above the higher tread)
  # the symmetric bump lets the toe reach the next riser while still 2.6 cm below its
  # tread: in MuJoCo the toe stubs the riser of step2 (base pushed back 0.1 m, then the
  # robot falls). With 0.09 m the sole is 0.03 m above the next tread when the toe
  # passes the riser, and the heel clears the previous edge by 0.03 m at touch-down.
  swing_height_m: 0.09
kinodynamic: {}
