# The answer to a PlanRequest: a sampled trajectory, or an error status with a message.
# The samples are flat float64 arrays, cheap to decode in any client: N samples of n joints,
# sample-major, so positions[k * n + j] is joint joint_names[j] at time[k]. The same plan as a
# standard trajectory_msgs/JointTrajectory is published on planned_trajectory.

uint8 STATUS_SUCCESS = 0           # trajectory planned and meets the boundary conditions
uint8 STATUS_INVALID_REQUEST = 1   # a field is malformed (NaN, negative duration, unknown model...)
uint8 STATUS_UNREACHABLE = 2       # a start, goal or via point lies outside the arm's workspace
uint8 STATUS_NOT_CONVERGED = 3     # the solver stopped before meeting its tolerance; best iterate
uint8 STATUS_INTERNAL_ERROR = 4    # an unexpected failure inside the planner
uint8 STATUS_CANCELLED = 5         # the caller cancelled the request (PlanMovement action)
uint8 STATUS_SUPERSEDED = 6        # a goal replaced by a newer one before it was planned

string request_id                    # identifier copied from the request
uint8 status                         # one of the STATUS_* constants
string message                       # human-readable status; names the bad field on error
string model                         # model that produced the trajectory
builtin_interfaces/Time stamp        # planner clock when the answer was made
builtin_interfaces/Time start_stamp  # goals: arm (simulation) time at which the movement starts,
                                     # the hand-over (the torque_profile's stamp); zero otherwise
string[] joint_names                 # the n joints of the arrays, shoulder outwards
float64[] time                       # N sample times from the start of the movement, s
float64[] positions                  # N x n joint angles, sample-major, rad
float64[] velocities                 # N x n joint velocities, rad/s
float64[] accelerations              # N x n joint accelerations, rad/s^2
float64[] torques                    # N x n planned actuator torque z, N*m
float64[] hand_path                  # N x 2 hand position (x, y) at each sample, sample-major, m
float64[] via_times                  # passage time of each via point from the start, s
float64 cost_torque_change           # C_T = 1/2 int sum (dz_i/dt)^2 dt, N^2*m^2/s
float64 cost_jerk                    # C_J = 1/2 int (x'''^2 + y'''^2) dt, m^2/s^5
float64 solve_time                   # wall time spent planning, s
float64 queue_time                   # wall time from the request's arrival to the start of planning, s
uint32 iterations                    # solver iterations (0 for the closed form)
