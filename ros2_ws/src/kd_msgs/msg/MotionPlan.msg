# A kino-dynamic motion plan. N knots (N = len(times_sec)), E effectors, nq/nv
# the pinocchio free-flyer configuration/velocity sizes. Arrays are row-major
# flattenings with the shapes given; knot 0 is the initial state.
std_msgs/Header header                 # stamp: creation time; frame_id: world
string plan_id                         # unique id; gains refer to it
string robot                           # robot registry name
string motion_name                     # motion file name ("" if given as text)
float64[] times_sec                    # (N) knot times [s], strictly increasing
float64[] com                          # (N, 3) CoM r [m], world frame
float64[] lmom                         # (N, 3) linear momentum l [kg m/s], world frame
float64[] amom                         # (N, 3) angular momentum k about the CoM [kg m^2/s], world frame
string[] effectors                     # (E) effector names: the order of every E axis below
float64[] forces                       # (N, E, 3) contact forces [N], world frame
float64[] torques                      # (N, E, 3) contact torques about the CoP [N m], world frame
float64[] cops                         # (N, E, 3) centers of pressure [m], world frame
float64[] effector_positions           # (N, E, 3) effector frame origins [m], world frame
float64[] effector_orientations        # (N, E, 4) effector orientations, quaternion (x, y, z, w), world frame
bool[] contact_active                  # (N, E) effector in contact
string[] joint_names                   # (nq - 7) actuated joints: the order of q[7:], v[6:]
uint32 nq                              # configuration size (7 + joints)
uint32 nv                              # velocity size (6 + joints)
float64[] q                            # (N, nq) base position [m] world, base quaternion (x,y,z,w) world, joints [rad]
float64[] v                            # (N, nv) base linear, angular velocity [m/s, rad/s] in the BASE frame, joints [rad/s]
float64[] a                            # (N, nv) accelerations, same frames [m/s^2, rad/s^2]
ContactPlan contact_plan               # the contact phases the plan was built for
Terrain terrain                        # the terrain it was built on
PlanStats stats                        # solver statistics
