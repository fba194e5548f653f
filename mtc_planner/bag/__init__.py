# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""MCAP recordings in rosbag2's layout: writing, reading to numpy, schemas; never imports rclpy."""
