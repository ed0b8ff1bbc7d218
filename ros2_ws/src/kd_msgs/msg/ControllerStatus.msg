# Status of the feedback controller (published at ~10 Hz).
std_msgs/Header header                 # stamp: sim time
string mode                            # idle | balance | execute
string plan_id                         # plan being executed ("" if none)
float64 plan_time_sec                  # time into the plan [s]
float64 plan_duration_sec              # duration of the plan [s]
float64 com_error_m                    # |CoM measured - desired| [m]
float64 lmom_error                     # |l measured - desired| [kg m/s]
float64 amom_error                     # |k measured - desired| [kg m^2/s]
float64 qp_time_us                     # last HID solve time [us]
float64 qp_time_p99_us                 # p99 of HID solve time since the last status [us]
uint64 ticks                           # control ticks since start
uint64 qp_failures                     # HID solves that failed (safe command sent instead)
uint64 saturations                     # ticks where torque limits or infeasible references were hit
string message                         # last event in words
