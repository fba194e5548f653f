# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""Numerics core: arm model, planners, metrics and targets (numpy/scipy only, no ROS)."""
