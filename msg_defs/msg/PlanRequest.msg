# A request for a hand movement planned by one of the two models.
# Positions are in the arm's plane with the shoulder at the origin: X to the side (right),
# Y forward (horizontal plane) or down (vertical plane). The z components are ignored.

string MODEL_MIN_JERK = "min-jerk"                    # Flash & Hogan 1985, closed form
string MODEL_MIN_TORQUE_CHANGE = "min-torque-change"  # Uno, Kawato & Suzuki 1989

string request_id                   # caller's identifier, echoed in the PlanResult
string model                        # MODEL_MIN_JERK or MODEL_MIN_TORQUE_CHANGE; empty: node default
geometry_msgs/Point start           # initial hand position, m (the arm is at rest there); ignored
                                    # when start_state gives positions
sensor_msgs/JointState start_state  # the start as an arm state instead of `start` (planning from a
                                    # moving arm): position = joint angles rad, one per joint from the
                                    # shoulder out (empty: use `start`); velocity rad/s (empty: at
                                    # rest); effort = actuator torque z, N*m (empty: the holding
                                    # torque of the posture); header and name are not used
geometry_msgs/Point goal            # final hand position, m (the arm comes to rest there); ignored
                                    # when goal_joints is given
float64[] goal_joints               # final joint angles instead of `goal`, rad, one per joint;
                                    # empty: the goal is the hand point `goal` (for a redundant arm
                                    # the final posture is then chosen by the model)
geometry_msgs/Point[] via_points    # hand positions to pass through, in order, m
float64 duration                    # movement time t_f, s; 0: node default
float64 spring_stiffness            # stiffness k of a hand spring F = -k (p - anchor), N/m; 0: none
geometry_msgs/Point spring_anchor   # anchor of the hand spring, m
geometry_msgs/Vector3 gravity       # gravitational acceleration in plane coordinates, m/s^2
float64 payload_mass                # point mass held in the hand, kg
float64 sample_period               # output sample period, s; 0: the default 1 ms
string elbow                        # "positive" (0 < theta2 < pi) or "negative"; empty: positive
string method                       # solver method for min-torque-change; empty: node default
mtc_planner_msgs/ArmParameters arm  # arm parameters; empty arrays: the node's arm
float64[] measurement_noise         # ilc_goal only: noise std of the measured state, rad and rad/s:
                                    # one value for every component, or 2n (joint angles rad, then
                                    # velocities rad/s); empty: the learning controller's parameter;
                                    # the planner ignores it
