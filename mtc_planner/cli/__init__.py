# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""Console scripts; each module exposes ``main(argv=None) -> int``."""
