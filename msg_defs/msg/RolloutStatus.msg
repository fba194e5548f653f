# Reported by the arm simulator when a feed-forward torque profile has been played out.

uint8 STATUS_DONE = 0       # the whole profile was played
uint8 STATUS_ABORTED = 1    # a torque or state limit, NaN or divergence stopped the rollout
uint8 STATUS_PREEMPTED = 2  # a newer command or a reset replaced the profile
uint8 STATUS_REJECTED = 3   # not played: malformed, its start already past by more than a step,
                            # its first torque not the arm's torque at its start, or arm halted

builtin_interfaces/Time stamp   # simulation time at the end of the rollout
string rollout_id               # frame_id of the JointTrajectory header that was played
uint8 status                    # one of the STATUS_* constants
string message                  # the reason when not STATUS_DONE
uint32 samples                  # joint_states messages published during the rollout
