# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""Benchmarks of mtc_planner (issue 9): run ``python bench/run_all.py``."""
