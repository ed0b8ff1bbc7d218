# TALOS walking up a tilted stair (thesis Sec. 3.4.1.2, Fig. 12), mu = 0.35.
# The middle tread is rolled by 0.3 rad (17 deg), between the friction angles atan(0.25) = 14 deg and
# atan(0.35) = 19 deg: with mu = 0.35 the robot can stand still on it, and the thesis' time-optimal plan
# lengthens the double supports to accelerate the CoM slowly, "resembling statically stable motions".
# stairs_tilted_low_friction walks the same tread with mu = 0.25, where it cannot.
robot: talos
name: stairs_tilted
description: walk up a tilted tread (roll 0.3 rad) to a flat landing with friction 0.35
knots: {count: 64, dt: 0.1, dt_min: 0.04, dt_max: 0.25, fixed_duration: true}
initial_state:
  posture: half_sitting
terrain:
  - {name: ground, center: [-0.4, 0.0, 0.0], size: [1.2, 2.0], friction: 0.35}
  - {name: tilted_tread, center: [0.35, 0.0, 0.15], size: [0.3, 2.0], roll: 0.3, friction: 0.35}
  - {name: top, center: [1.0, 0.0, 0.3], size: [1.0, 2.0], friction: 0.35}
contacts:
  right_sole:
    - {t_start: 0.0, t_end: 1.0, surface: ground}
    - {t_start: 1.8, t_end: 3.4, offset: [0.36, 0.0], surface: tilted_tread}
    - {t_start: 4.2, t_end: 6.4, offset: [0.72, 0.0], surface: top}
  left_sole:
    - {t_start: 0.0, t_end: 2.2, surface: ground}
    - {t_start: 3.0, t_end: 4.6, offset: [0.36, 0.0], surface: tilted_tread}
    - {t_start: 5.4, t_end: 6.4, offset: [0.72, 0.0], surface: top}
targets:
  com_offset: [0.72, 0.0, 0.3]
  lmom: [0.0, 0.0, 0.0]
  amom: [0.0, 0.0, 0.0]
dynamics:
  heuristic: trust_region
  time_optimization: true
  friction_cone: soc
  cop_box_scale: 0.8
  max_effector_com_distance: {left_sole: 0.9, right_sole: 0.9}
  max_normal_force: 2.0
  weights: {com_height: 10.0}
  max_iterations: 50
  tolerance: 1.0e-4
kinematics: {}
kinodynamic: {}
