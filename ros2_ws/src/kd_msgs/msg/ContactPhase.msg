# One end effector in contact over [t_start_sec, t_end_sec] at a fixed pose.
string effector                        # end-effector name from the robot model (e.g. FL_FOOT, left_sole)
float64 t_start_sec                    # contact start time [s], plan time (0 = plan start)
float64 t_end_sec                      # contact end time [s], > t_start_sec
geometry_msgs/Point position           # contact frame origin [m], world frame
geometry_msgs/Quaternion orientation   # contact frame orientation, world frame, (x, y, z, w), unit norm
string surface                         # name of the terrain surface it lies on ("" if unknown)
