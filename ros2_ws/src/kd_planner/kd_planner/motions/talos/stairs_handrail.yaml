# TALOS climbing the three 0.1 m stairs of stairs_up (footholds 0.36 m apart) while holding two
# handrails that rise with the stairs (pitch atan(1/3), the line of the stair nosings; contact
# strips through the hands' initial contact points). The hands re-grasp the rails during the
# feet's double supports only, so at least three effectors are in contact at every instant:
# the left hand at 1.8-2.2, 4.2-4.6 and 6.6-7.0 s, the right hand once more while the robot is
# still on the ground (0.5-0.9 s) and then at 3.0-3.4, 5.4-5.8 and 7.8-8.2 s. Each grasp is
# placed so that the hand stays within about 0.18 m (along x) of its neutral place relative to
# the CoM (0.11 m ahead, 0.43 m aside, 0.09 m below at half sitting) over that grasp; between
# grasps the hand lifts 0.02 m (plus half the rise) off the rail.
# The hands carry part of the weight as far as the arms' joint torques allow (Fig. 13, 17 of
# the thesis): the loop adds the linearized joint-torque limits to the dynamics; without them
# the optimizer puts about half of the weight on the hands, up to 5.6 times the arm joints' limits.
robot: talos
name: stairs_handrail
description: climb three 0.1 m stairs holding two rising handrails, re-grasping them on the way
knots: {count: 92, dt: 0.1, dt_min: 0.05, dt_max: 0.2, fixed_duration: true}
initial_state:
  posture: half_sitting
terrain:
  - {name: ground, center: [-0.4, 0.0, 0.0], size: [1.2, 2.0], friction: 0.7}
  - {name: step1, center: [0.35, 0.0, 0.1], size: [0.3, 2.0], friction: 0.7}
  - {name: step2, center: [0.65, 0.0, 0.2], size: [0.3, 2.0], friction: 0.7}
  - {name: top, center: [1.2, 0.0, 0.3], size: [0.8, 2.0], friction: 0.7}
  # 2 m x 6 cm strips pitched by -atan(1/3) (rising along +x), from x = -0.35 to 1.55 m
  - {name: rail_left, center: [0.6, 0.4342, 0.9039], size: [2.0, 0.06], pitch: -0.3218, friction: 0.7}
  - {name: rail_right, center: [0.6, -0.4342, 0.9039], size: [2.0, 0.06], pitch: -0.3218, friction: 0.7}
contacts:
  right_sole:
    - {t_start: 0.0, t_end: 1.0, surface: ground}
    - {t_start: 1.8, t_end: 3.4, offset: [0.36, 0.0], surface: step1}
    - {t_start: 4.2, t_end: 5.8, offset: [0.66, 0.0], surface: step2}
    - {t_start: 6.6, t_end: 9.2, offset: [0.96, 0.0], surface: top}
  left_sole:
    - {t_start: 0.0, t_end: 2.2, surface: ground}
    - {t_start: 3.0, t_end: 4.6, offset: [0.36, 0.0], surface: step1}
    - {t_start: 5.4, t_end: 7.0, offset: [0.66, 0.0], surface: step2}
    - {t_start: 7.8, t_end: 9.2, offset: [0.96, 0.0], surface: top}
  # hands: offsets along x from the initial place, z on the rail
  left_hand:
    - {t_start: 0.0, t_end: 1.8, surface: rail_left}
    - {t_start: 2.2, t_end: 4.2, offset: [0.32, 0.0], surface: rail_left}
    - {t_start: 4.6, t_end: 6.6, offset: [0.68, 0.0], surface: rail_left}
    - {t_start: 7.0, t_end: 9.2, offset: [0.93, 0.0], surface: rail_left}
  right_hand:
    - {t_start: 0.0, t_end: 0.5, surface: rail_right}
    - {t_start: 0.9, t_end: 3.0, offset: [0.19, 0.0], surface: rail_right}
    - {t_start: 3.4, t_end: 5.4, offset: [0.53, 0.0], surface: rail_right}
    - {t_start: 5.8, t_end: 7.8, offset: [0.84, 0.0], surface: rail_right}
    - {t_start: 8.2, t_end: 9.2, offset: [0.96, 0.0], surface: rail_right}
targets:
  com_offset: [0.96, 0.0, 0.3]
  lmom: [0.0, 0.0, 0.0]
  amom: [0.0, 0.0, 0.0]
dynamics:
  heuristic: trust_region
  time_optimization: false
  friction_cone: soc
  cop_box_scale: 0.8
  # hands: 0.46 m from the CoM at half sitting; 0.6 m is about the arm's reach from there
  max_effector_com_distance: {left_sole: 0.95, right_sole: 0.95, left_hand: 0.6, right_hand: 0.6}
  max_normal_force: 2.0
  weights: {com_height: 100.0}
  max_iterations: 30
  tolerance: 1.0e-4
kinematics:
  hand_swing_height_m: 0.02
kinodynamic:
  torque_limits: true
