# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""The layers of docs/architecture.md hold: numerics and bag code never load ROS."""

from pathlib import Path
import subprocess
import sys

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / 'mtc_planner'


def _modules(layer):
    return sorted(f'mtc_planner.{layer}.{p.stem}' for p in (PACKAGE / layer).glob('*.py')
                  if p.stem != '__init__')


@pytest.mark.parametrize('layer', ['core', 'bag'])
def test_layer_never_imports_rclpy(layer):
    modules = _modules(layer)
    assert modules
    code = (f'import sys\nfor m in {modules!r}:\n    __import__(m)\n'
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
            "('rclpy', 'rosidl_runtime_py', 'mtc_planner_msgs', 'matplotlib') or "
            "m.startswith('mtc_planner.ros') or m.startswith('mtc_planner.cli'))\n"
            'print(bad)\n')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == '[]', f'{layer} loads: {proc.stdout.strip()}'


def test_the_learning_scheme_never_loads_the_arm_model():
    # The learner and its via-point update only.
    code = ('import sys, mtc_planner.core.ilc\n'
            "print(sorted(m for m in sys.modules if m.startswith('mtc_planner.core.') "
            "and m not in ('mtc_planner.core.ilc', 'mtc_planner.core.ilc_via')))\n")
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == '[]'
