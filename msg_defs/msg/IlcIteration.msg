# Progress of the iterative learning controller, published after every iteration.

uint8 STATE_RUNNING = 0      # iterating
uint8 STATE_CONVERGED = 1    # terminal error within tolerance; learned_trajectory follows
uint8 STATE_FAILED = 2       # stopped: plant timeout, divergence, or iteration limit
uint8 STATE_CANCELLED = 3    # stopped on request

builtin_interfaces/Time stamp     # wall-clock time of the report
string goal_id                    # request_id of the ilc_goal being learned
uint8 state                       # one of the STATE_* constants
string message                    # human-readable state; the failure reason on STATE_FAILED
uint32 iteration                  # iteration number, 0 for the initial command
float64 terminal_position_error   # |hand(t_f) - goal|, m
float64 terminal_state_error      # |X(t_f) - X_f| over (theta rad, theta_dot rad/s, z N*m)
float64 cost_torque_change        # C_T of the executed movement, N^2*m^2/s
uint32 rollouts                   # arm movements executed so far for this goal
float64 wall_time                 # wall time since the goal was received, s
float64[] measurement_noise       # noise std the learner assumed, rad (n joint angles) then rad/s
                                  # (n velocities); all zero: a perfect sensor
float64 tolerance                 # terminal hand error the learner aims for under that noise, m
float64[] via_times               # passage times of the via points of the executed command, s
