# TALOS climbing the three 0.1 m stairs of stairs_up while pushing on two horizontal handrails
# (top strips at the hands' initial contact height); each hand slides forward once during a
# double support. The hands can carry part of the weight (Fig. 13, 17 of the thesis).
robot: talos
name: stairs_handrail
description: climb three 0.1 m stairs with both hands on handrails
knots: {count: 92, dt: 0.1, dt_min: 0.05, dt_max: 0.2, fixed_duration: true}
initial_state:
  posture: half_sitting
terrain:
  - {name: ground, center: [-0.4, 0.0, 0.0], size: [1.2, 2.0], friction: 0.7}
  - {name: step1, center: [0.35, 0.0, 0.1], size: [0.3, 2.0], friction: 0.7}
  - {name: step2, center: [0.65, 0.0, 0.2], size: [0.3, 2.0], friction: 0.7}
  - {name: top, center: [1.2, 0.0, 0.3], size: [0.8, 2.0], friction: 0.7}
  - {name: rail_left, center: [0.6, 0.434, 0.7424], size: [2.0, 0.06], friction: 0.7}
  - {name: rail_right, center: [0.6, -0.434, 0.7424], size: [2.0, 0.06], friction: 0.7}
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
  left_hand:
    - {t_start: 0.0, t_end: 3.0, surface: rail_left}
    - {t_start: 3.4, t_end: 9.2, offset: [0.5, 0.0], surface: rail_left}
  right_hand:
    - {t_start: 0.0, t_end: 4.2, surface: rail_right}
    - {t_start: 4.6, t_end: 9.2, offset: [0.5, 0.0], surface: rail_right}
targets:
  com_offset: [0.96, 0.0, 0.3]
  lmom: [0.0, 0.0, 0.0]
  amom: [0.0, 0.0, 0.0]
dynamics:
  heuristic: trust_region
  time_optimization: false
  friction_cone: soc
  cop_box_scale: 0.8
  max_effector_com_distance: {left_sole: 0.95, right_sole: 0.95, left_hand: 0.75, right_hand: 0.75}
  max_normal_force: 2.0
  weights: {com_height: 100.0}
  max_iterations: 30
  tolerance: 1.0e-4
kinematics: {}
kinodynamic: {}
