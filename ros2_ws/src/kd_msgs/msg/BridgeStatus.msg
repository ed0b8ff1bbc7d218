# Status of the MuJoCo bridge (published at 10 Hz).
std_msgs/Header header                 # stamp: sim time
string robot
string mode                            # lockstep | realtime
uint64 steps                           # simulation steps since the last reset
float64 sim_time_sec                   # simulated time [s]
float64 real_time_factor               # sim time / wall time over the last status period [-]
uint64 commands_applied
uint64 late_commands                   # steps where the command was older than the timeout: damping applied
uint64 wrong_length_commands           # commands rejected for their length or joint names
uint64 non_finite_commands             # commands rejected for NaN or inf
uint64 clamped_commands                # commands with at least one torque clamped to its limit
string message
