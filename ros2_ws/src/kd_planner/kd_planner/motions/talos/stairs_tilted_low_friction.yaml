# TALOS walking up a tilted stair with low friction (thesis Sec. 3.4.1.2, Fig. 12), mu = 0.25.
# The same tread as stairs_tilted, rolled by 0.3 rad (17 deg) > atan(0.25) = 14 deg: while the robot
# stands only on it (from the left foot leaving the ground to the right foot reaching the top, 2 s
# nominal), the net contact force must lean sideways, so the CoM accelerates laterally and the
# lateral forces are used to the friction limit. Time optimization shortens the time spent on the
# tread (objective 38 % lower than with fixed timings, measured). On the tread the centroidal plan
# wants more angular momentum than the whole body can generate: a stronger regularization of k
# (amom weight 100) and up to 12 kino-dynamic passes let the consensus settle (8-9 passes measured).
# A steeper tread (0.5 rad, tests/unit/kd_planner/test_dynamics.py) is infeasible with fixed timings.
robot: talos
name: stairs_tilted_low_friction
description: walk up a tilted tread (roll 0.3 rad) to a flat landing with friction 0.25
knots: {count: 64, dt: 0.1, dt_min: 0.04, dt_max: 0.25, fixed_duration: true}
initial_state:
  posture: half_sitting
terrain:
  - {name: ground, center: [-0.4, 0.0, 0.0], size: [1.2, 2.0], friction: 0.25}
  - {name: tilted_tread, center: [0.35, 0.0, 0.15], size: [0.3, 2.0], roll: 0.3, friction: 0.25}
  - {name: top, center: [1.0, 0.0, 0.3], size: [1.0, 2.0], friction: 0.25}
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
  weights: {com_height: 10.0, amom: 100.0}
  max_iterations: 50
  tolerance: 1.0e-4
kinematics: {}
kinodynamic: {iterations: 12}
