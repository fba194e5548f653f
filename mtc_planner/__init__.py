"""mtc_planner: minimum torque-change and minimum-jerk arm trajectory planning (ROS 2)."""

__version__ = '0.1.0'
