# The answer to a PlanRequest: a sampled trajectory, or an error status with a message.

uint8 STATUS_SUCCESS = 0           # trajectory planned and meets the boundary conditions
uint8 STATUS_INVALID_REQUEST = 1   # a field is malformed (NaN, negative duration, unknown model...)
uint8 STATUS_UNREACHABLE = 2       # a start, goal or via point lies outside the arm's workspace
uint8 STATUS_NOT_CONVERGED = 3     # the solver stopped before meeting its tolerance; best iterate
uint8 STATUS_INTERNAL_ERROR = 4    # an unexpected failure inside the planner
uint8 STATUS_CANCELLED = 5         # the caller cancelled the request (PlanMovement action)

string request_id                          # identifier copied from the request
uint8 status                               # one of the STATUS_* constants
string message                             # human-readable status; names the bad field on error
string model                               # model that produced the trajectory
trajectory_msgs/JointTrajectory trajectory # joints shoulder, elbow: positions rad, velocities rad/s,
                                           # accelerations rad/s^2, effort = planned torque z, N*m
geometry_msgs/Point[] hand_path            # hand position at each trajectory point, m
float64[] via_times                        # passage time of each via point from the start, s
float64 cost_torque_change                 # C_T = 1/2 int sum (dz_i/dt)^2 dt, N^2*m^2/s
float64 cost_jerk                          # C_J = 1/2 int (x'''^2 + y'''^2) dt, m^2/s^5
float64 solve_time                         # wall time spent planning, s
uint32 iterations                          # solver iterations (0 for the closed form)
