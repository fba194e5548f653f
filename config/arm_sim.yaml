# Parameters of arm_sim_node (mtc_planner/ros/arm_sim.py), SI units.
# Load with:  arm_sim_node --ros-args --params-file config/arm_sim.yaml
# The plant's own parameters: they may differ from the planner's on purpose (an unknown
# payload, say). Every value here is the node's default; changes take effect at the next
# lifecycle configure.
/**/arm_sim:                  # the node in any namespace
  ros__parameters:
    rate: 1000.0               # Hz, RK4 step and publishing rate
    real_time: true            # true: real time; false: as fast as possible, when commanded
    block_steps: 20            # real time: steps integrated and published together (command lag)
    fast:
      block_steps: 200         # as fast as possible: steps integrated and published together
      joint_states_every: 1    # as fast as possible: joint_states every k-th sample of a rollout
      aux_every: 20            # steps; as fast as possible: hand_position and /clock every k-th step
    idle_publish_rate: 20.0    # Hz, as fast as possible: re-publishing an idle arm's state
    initial_position: [0.5, 1.7]   # rad, shoulder and elbow at start (at rest, holding torque)
    gravity: [0.0, 0.0]        # m/s^2 in the arm's plane (vertical plane of Uno Fig. 7: [0.0, 9.81])
    payload_mass: 0.0          # kg, point mass held in the hand
    spring:
      stiffness: 0.0           # N/m, hand spring (Uno Fig. 6: 70.0); 0 for none
      anchor: [0.0, 0.0]       # m, fixed end of the spring
    limits:
      torque: 100.0            # N*m, largest |z_i|
      velocity: 50.0           # rad/s, largest |theta_dot_i|
      position_lower: [-6.283185307179586, -3.141592653589793]   # rad
      position_upper: [6.283185307179586, 3.141592653589793]     # rad
    markers:
      rate: 30.0               # Hz of wall time, arm_markers stick figure; 0: no arm_markers, executed_hand_speed
      fast_figures: false      # as fast as possible: stick figures too (off: the executed path only)
    qos:
      depth: 1000              # messages, history of joint_states, hand_position, clock (read-only)
    autostart: true            # configure and activate at start (read-only)
    noise:                     # a real arm's imperfections, all off by default (core/noise.py)
      position: 0.0            # rad, std of the measured joint angles (encoders: about 1e-4)
      velocity: 0.0            # rad/s, std of the measured joint velocities
      torque_fraction: 0.0     # 1, motor noise std per unit |z| (Harris & Wolpert 1998; 0.05: 5 %)
      torque_floor: 0.0        # N*m, constant motor noise std
      delay_steps: 0           # steps between a torque command and its application
      seed: 0                  # seed of the noise generator (drawn anew at every configure)
    arm:                       # plant: Uno, Kawato & Suzuki (1989) Table 1, shoulder then elbow
      mass: [0.9, 1.1]         # kg
      length: [0.25, 0.35]     # m
      com: [0.11, 0.15]        # m, joint to centre of mass
      inertia: [0.065, 0.1]    # kg*m^2, about the proximal joint
      viscosity: [0.08, 0.08]  # N*m*s/rad
