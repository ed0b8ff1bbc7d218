# TALOS humanoid (PAL Robotics), reduced model of example-robot-data.
name: talos
urdf: talos_data/robots/talos_reduced.urdf
srdf: talos_data/srdf/talos.srdf
reference_posture: half_sitting
base_frame: base_link
end_effectors:
  # Sole rectangles: half-lengths along the sole x (forward) and y (left) axes.
  - {name: left_sole, frame: left_sole_link, contact: flat, role: foot, half_size: [0.1, 0.065]}
  - {name: right_sole, frame: right_sole_link, contact: flat, role: foot, half_size: [0.1, 0.065]}
  - {name: left_hand, frame: gripper_left_base_link, contact: point, role: hand, radius: 0.04}
  - {name: right_hand, frame: gripper_right_base_link, contact: point, role: hand, radius: 0.04}
limits: {}
