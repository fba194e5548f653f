"""Numerics core: arm model, planners, metrics and targets (numpy/scipy only, no ROS)."""
