# Parameters of planner_node (mtc_planner/ros/planner.py), SI units.
# Load with:  planner_node --ros-args --params-file config/planner.yaml
# Every value here is the node's default; each is checked when set (ranges in the node's
# parameter descriptors: `ros2 param describe /planner <name>`).
/**/planner:                  # the node in any namespace
  ros__parameters:
    model: min-torque-change   # model for requests that leave it empty: min-jerk or min-torque-change
    duration: 0.5              # s, movement time for requests that give 0 (and for the goal topic)
    sample_period: 0.001       # s, output sample period for requests that give 0
    method: msn                # torque-change solver: msn (multiple shooting) or shooting (the paper's)
    solver:
      tol: 1.0e-9              # rad, largest scaled boundary residual of a converged solve
      maxiter: 0               # solver iterations; 0 keeps each method's own limit
    goal_tolerance: 1.0e-6     # m, a "success" whose hand path misses an end point by more is "not converged"
    max_duration: 10.0         # s, longest movement accepted
    max_samples: 100000        # most trajectory samples a request may ask for
    max_queue: 10000           # requests waiting beyond this are answered at once with an error
    service_timeout: 60.0      # s, longest wait of a compute_plan / plan_movement caller
    goal:                      # the goal topic: goals taken over from the moving arm
      lead: 0.06               # s, hand-over this long after the arm's time at the goal's arrival
      transport: 0.025         # s, a plan ready later than the hand-over minus this is logged late
      min_jerk_strategy: replan  # min-jerk goals: replan (from the state) or superpose (Flash & Henis)
      state_timeout: 0.5       # s, no joint_states for this long: the arm is down, goals are refused
      real_time_arm: true      # arm time = latest joint_states stamp + wall time since (false: stamp)
    qos:
      result_depth: 1000       # messages, history of plan_result (read-only)
    markers:
      enabled: true            # publish plan_markers and planned_hand_speed of the latest plan
      rate: 10.0               # Hz, most such publications a second (read-only)
    arm:                       # planning model: Uno, Kawato & Suzuki (1989) Table 1, shoulder then elbow
      mass: [0.9, 1.1]         # kg
      length: [0.25, 0.35]     # m
      com: [0.11, 0.15]        # m, joint to centre of mass
      inertia: [0.065, 0.1]    # kg*m^2, about the proximal joint
      viscosity: [0.08, 0.08]  # N*m*s/rad
