# Solo12 acrobatic motion of thesis Sec. 4.3.1.2: the front feet stay, the hind feet are lifted for 1 s;
# the CoM moves forward over the line of the front feet; time optimization adapts the timings.
robot: solo12
name: rearing
description: stand on the two front feet for 1 s (hind feet lifted), thesis Sec. 4.3.1.2
knots: {count: 52, dt: 0.05, dt_min: 0.03, dt_max: 0.075, fixed_duration: true}
initial_state:
  posture: standing
terrain:
  - {name: ground, center: [0.0, 0.0, 0.0], size: [4.0, 4.0], friction: 0.7}
contacts:
  FL_FOOT:
    - {t_start: 0.0, t_end: 2.6, surface: ground}
  FR_FOOT:
    - {t_start: 0.0, t_end: 2.6, surface: ground}
  HL_FOOT:
    - {t_start: 0.0, t_end: 0.8, surface: ground}
    - {t_start: 1.8, t_end: 2.6, surface: ground}
  HR_FOOT:
    - {t_start: 0.0, t_end: 0.8, surface: ground}
    - {t_start: 1.8, t_end: 2.6, surface: ground}
targets:
  com_offset: [0.0, 0.0, 0.0]
  lmom: [0.0, 0.0, 0.0]
  amom: [0.0, 0.0, 0.0]
  via_points:
    - {time: 1.1, com_offset: [0.17, 0.0, 0.02], weight: 1000.0}
    - {time: 1.5, com_offset: [0.17, 0.0, 0.02], weight: 1000.0}
dynamics:
  heuristic: trust_region
  time_optimization: true
  friction_cone: soc
  max_effector_com_distance: 0.34
  max_normal_force: 2.5
  weights: {com_height: 100.0}
  max_iterations: 30
  tolerance: 1.0e-4
kinematics: {}
# Standing on the front feet with the CoM over them puts ~2.3 N m on the front hips just to hold
# still; the unlimited plan peaks at 2.9-3.0 N m (> 2.7 N m, the motors' limit) and the robot tips in
# simulation. The linearized joint-torque rows of Sec. 3.4.1.4 keep the plan within the limits.
kinodynamic:
  torque_limits: true
