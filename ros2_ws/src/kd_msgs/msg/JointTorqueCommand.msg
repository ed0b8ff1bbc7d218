# Joint torques for one simulation step. In lockstep mode header.stamp equals
# the stamp of the /joint_states message this command answers (sim time).
std_msgs/Header header
string[] joint_names                   # actuated joint names (pinocchio order)
float64[] torques                      # [N m], same length as joint_names, finite
