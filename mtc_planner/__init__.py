# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""mtc_planner: minimum torque-change and minimum-jerk arm trajectory planning (ROS 2)."""

__version__ = '0.1.0'
