# Parameters of ilc_node (mtc_planner/ros/ilc.py), SI units.
# Load with:  ilc_node --ros-args --params-file config/ilc.yaml
# Every value here is the node's default. A change applies from the next goal, except
# measurement (next lifecycle configure) and the read-only qos.depth and autostart.
/**/ilc:                      # the node in any namespace
  ros__parameters:
    gamma: 1.0                 # 1, slowdown of the Newton correction, (0, 1] (Uno Fig. 9: 0.4)
    eps: 1.0e-06               # rad, rad/s, N*m: initial-state perturbation of eq. A.7
    difference: forward        # forward (3n + 1 rollouts per iteration) or central (6n + 1)
    max_iterations: 20         # command updates per goal, at most
    measurement_noise: [0.0]   # rad, rad/s: std of the measured angles and velocities (1 or 2n
                               # values); above 0 the learner picks eps, differences and
                               # iterations itself (docs/ilc.md section 6); goals may override
    tolerance:
      position: 0.0001         # m, terminal hand position error
      state: 0.001             # norm of X_f - X(t_f) over rad, rad/s, N*m
      step: 0.001              # 1, relative L2 change of u = dz/dt between commands
    initial_command: rest      # rest (alpha = 0), min-jerk or min-torque-change (the planner's)
    rollout_timeout: 5.0       # s, one rollout (reset, play, samples); above the movement time in real time
    simulator_timeout: 10.0    # s, wait for a simulator when a goal starts
    max_wall_time: 0.0         # s, budget of one learning run; 0 for none
    planner:
      timeout: 30.0            # s, one compute_plan call
      attempts: 2              # compute_plan calls before giving up on timeouts
    duration: 0.5              # s, movement time of goals that give 0
    sample_period: 0.001       # s, command and measurement period of goals that give 0
    max_duration: 10.0         # s, longest movement accepted
    max_queue: 100             # goals waiting, at most; more are reported failed
    measurement: joint_states  # joint_states (streamed samples) or executed_trajectory (one record)
    markers:
      enabled: true            # publish ilc_markers: each iteration's hand path, coloured by iteration
    qos:
      depth: 20000             # messages, history of the joint_states subscription (read-only)
    autostart: true            # configure and activate at start (read-only)
    arm:                       # model of the goals (kinematics, holding torque): Uno Table 1
      mass: [0.9, 1.1]         # kg
      length: [0.25, 0.35]     # m
      com: [0.11, 0.15]        # m, joint to centre of mass
      inertia: [0.065, 0.1]    # kg*m^2, about the proximal joint
      viscosity: [0.08, 0.08]  # N*m*s/rad
