# Node parameters for the three-link arm of config/arm_three_link.yaml (SI units).
# Load after each node's own file (a later file overrides an earlier one), e.g.:
#   planner_node --ros-args --params-file config/planner.yaml --params-file config/three_link.yaml
#   arm_sim_node --ros-args --params-file config/arm_sim.yaml --params-file config/three_link.yaml
#   ilc_node --ros-args --params-file config/ilc.yaml --params-file config/three_link.yaml
# Every arm.* array has one entry per link (joints shoulder, elbow, wrist), the same in every
# node (the planner's model, the simulated plant, the learner's model); the simulator's
# per-joint parameters have as many.
/**/planner:                  # the planning model
  ros__parameters:
    arm:
      mass: [0.9, 1.1, 0.4]          # kg, link masses M_i
      length: [0.25, 0.35, 0.12]     # m, link lengths L_i
      com: [0.11, 0.15, 0.06]        # m, joint to centre of mass S_i
      inertia: [0.065, 0.1, 0.003]   # kg*m^2, link inertias I_i about the proximal joint
      viscosity: [0.08, 0.08, 0.05]  # N*m*s/rad, joint viscosities b_i
/**/ilc:                      # the model of the learning controller's goals
  ros__parameters:
    eps: 1.0e-05               # rad, rad/s, N*m: eq. A.7's perturbation (at 1e-6 the light hand's
                               # differences keep the command change above tolerance.step)
    arm:
      mass: [0.9, 1.1, 0.4]          # kg, link masses M_i
      length: [0.25, 0.35, 0.12]     # m, link lengths L_i
      com: [0.11, 0.15, 0.06]        # m, joint to centre of mass S_i
      inertia: [0.065, 0.1, 0.003]   # kg*m^2, link inertias I_i about the proximal joint
      viscosity: [0.08, 0.08, 0.05]  # N*m*s/rad, joint viscosities b_i
/**/arm_sim:                  # the simulated plant
  ros__parameters:
    initial_position: [0.3, 1.2, 0.4]   # rad, shoulder, elbow, wrist at start (at rest)
    limits:
      position_lower: [-6.283185307179586, -3.141592653589793, -3.141592653589793]  # rad
      position_upper: [6.283185307179586, 3.141592653589793, 3.141592653589793]     # rad
    arm:
      mass: [0.9, 1.1, 0.4]          # kg, link masses M_i
      length: [0.25, 0.35, 0.12]     # m, link lengths L_i
      com: [0.11, 0.15, 0.06]        # m, joint to centre of mass S_i
      inertia: [0.065, 0.1, 0.003]   # kg*m^2, link inertias I_i about the proximal joint
      viscosity: [0.08, 0.08, 0.05]  # N*m*s/rad, joint viscosities b_i
