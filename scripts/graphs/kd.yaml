# The kd graph: simulator bridge, planner and feedback controller.
nodes:
  - name: mujoco_bridge
    module: kd_mujoco_bridge.node
    parameters: {robot: solo12, mode: lockstep}
    wait_services: [/mujoco_bridge/reset, /mujoco_bridge/apply_wrench]
    wait_topics: [/joint_states]
  - name: planner
    module: kd_planner.node
    parameters: {robot: solo12}
    wait_services: [/planner/plan_motion, /planner/plan_contacts]
  - name: feedback
    module: kd_feedback.node
    parameters: {robot: solo12}
    wait_services: [/feedback/execute, /feedback/compute_gains, /feedback/stop]
