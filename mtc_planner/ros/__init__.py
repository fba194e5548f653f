# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""ROS 2 shells around the numerics: nodes, message conversion and process environment."""
