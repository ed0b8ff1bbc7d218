# Statistics of a motion plan.
string status                          # e.g. converged, max_iterations
uint32 kd_iterations                   # kino-dynamic alternations (Fig. 3)
uint32 dynamics_iterations             # sequential convex iterations of the dynamics optimizer (total)
float64 dynamics_sec                   # wall time in the dynamics optimizer [s]
float64 kinematics_sec                 # wall time in the kinematics optimizer [s]
float64 total_sec                      # total planning wall time [s]
float64 dynamics_residual              # final residual e of (12a) [normalized]
float64 objective                      # final objective of problem (4) [-]
float64 com_error_max_m                # max |CoM kinematic - dynamic| [m]
float64 lmom_error_max                 # max |l kinematic - dynamic| / mass [m/s]
float64 amom_error_max                 # max |k kinematic - dynamic| / mass [m^2/s]
string[] extra_names                   # further named figures
float64[] extra_values                 # their values, same length as extra_names
