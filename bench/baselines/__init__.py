# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""Baselines the project is measured against: CasADi/IPOPT collocation and solve_bvp."""
