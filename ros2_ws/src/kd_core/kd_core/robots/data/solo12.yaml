# Solo12 quadruped (Open Dynamic Robot Initiative), example-robot-data files.
name: solo12
urdf: solo_description/robots/solo12.urdf
srdf: solo_description/srdf/solo.srdf
reference_posture: standing
base_frame: base_link
end_effectors:
  - {name: FL_FOOT, frame: FL_FOOT, contact: point, role: foot, radius: 0.0175}
  - {name: FR_FOOT, frame: FR_FOOT, contact: point, role: foot, radius: 0.0175}
  - {name: HL_FOOT, frame: HL_FOOT, contact: point, role: foot, radius: 0.0175}
  - {name: HR_FOOT, frame: HR_FOOT, contact: point, role: foot, radius: 0.0175}
# The URDF carries placeholder limits (effort 1000 N m, position +-10 rad).
# Solo12 actuators: 0.025 N m/A x gear 9 x 12 A = 2.7 N m; joint speed ~ 40 rad/s.
limits:
  torque: {default: 2.7}
  velocity: {default: 40.0}
  position: {default: [-3.14159, 3.14159]}
