# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""The nodes' YAML configuration and the launch file, checked without running ROS."""

import ast
from importlib.metadata import entry_points
from pathlib import Path

import pytest
import yaml

from mtc_planner.ros import arm_sim, ilc, planner

ROOT = Path(__file__).resolve().parents[1]


def _flatten(tree, prefix=''):
    out = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            out.update(_flatten(value, name + '.'))
        else:
            out[name] = value
    return out


@pytest.mark.parametrize('module, node, path', [
    (planner, '/**/planner', 'planner.yaml'), (arm_sim, '/**/arm_sim', 'arm_sim.yaml'),
    (ilc, '/**/ilc', 'ilc.yaml')])
def test_config_files_list_every_parameter_with_its_default(module, node, path):
    data = yaml.safe_load((ROOT / 'config' / path).read_text())
    values = _flatten(data[node]['ros__parameters'])
    defaults = {spec.name: spec.default for spec in module.PARAMETERS}
    assert values.keys() == defaults.keys()
    for name, value in values.items():
        assert value == pytest.approx(defaults[name]) if not isinstance(value, (str, bool)) \
            else value == defaults[name], name
    # The documented defaults are a valid configuration.
    module.config_from_values(values)


def test_config_files_give_a_unit_or_a_meaning_on_every_line():
    for path in ('planner.yaml', 'arm_sim.yaml', 'ilc.yaml'):
        for line in (ROOT / 'config' / path).read_text().splitlines():
            if ':' in line and not line.strip().startswith(('#', '/**')) and \
                    not line.rstrip().endswith(':'):
                assert '#' in line, f'{path}: {line.strip()!r} has no comment'


def test_launch_file_compiles_and_uses_the_package_config():
    """launch_ros has no wheel here: compile the launch file and check what it refers to."""
    root = ROOT
    source = (root / 'launch' / 'mtc_demo.launch.py').read_text()
    tree = ast.parse(source)
    compile(tree, 'mtc_demo.launch.py', 'exec')
    functions = {f.name for f in tree.body if isinstance(f, ast.FunctionDef)}
    assert 'generate_launch_description' in functions
    strings = {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)
               and isinstance(n.value, str)}
    scripts = {e.name for e in entry_points(group='console_scripts')}
    for executable in ('planner_node', 'arm_sim_node'):
        assert executable in strings and executable in scripts
    for config in ('planner.yaml', 'arm_sim.yaml'):
        assert config in strings and (root / 'config' / config).is_file()
    # arm:=FILE: declared, and loaded after each node's own file (the three-link arm's file,
    # named in the docstring, is in the package's config).
    assert 'arm' in strings and 'arm:=three_link.yaml' in ast.get_docstring(tree)
    assert (root / 'config' / 'three_link.yaml').is_file()
    nodes = next(f for f in tree.body if isinstance(f, ast.FunctionDef) and f.name == '_nodes')
    lists = [kw.value for call in ast.walk(nodes) if isinstance(call, ast.Call)
             for kw in call.keywords if kw.arg == 'parameters']
    with_arm = [lst for lst in lists if any(isinstance(e, ast.Starred) and e.value.id == 'extra'
                                            for e in lst.elts)]
    assert len(with_arm) == 3
    for lst in with_arm:
        assert isinstance(lst.elts[0], ast.Call) and isinstance(lst.elts[1], ast.Starred)
