# Measured contact wrenches per end effector (summed simulator contact forces).
std_msgs/Header header                 # stamp: sim time; frame_id: world
string[] effectors                     # effector names
geometry_msgs/Wrench[] wrenches        # force [N] and torque [N m] exerted BY the environment ON the robot,
                                       # world frame, torque about the effector frame origin
bool[] in_contact                      # effector touches something
