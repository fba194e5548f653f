# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The learning controller's configuration parameters, checked without ROS.

Its YAML file is checked with the other nodes' in ``test_ros_config.py``.
"""

import pytest

from mtc_planner.ros import ilc
from mtc_planner.ros.params import check_range


def _defaults():
    return {spec.name: spec.default for spec in ilc.PARAMETERS}


def test_defaults_map_onto_the_learner_options():
    config = ilc.config_from_values(_defaults())
    assert config.learner == dict(gamma=1.0, eps=1e-6, difference='forward', max_iter=20,
                                  tol_position=1e-4, tol_state=1e-3, tol_step=1e-3,
                                  max_wall_time=None)
    assert config.initial_command == 'rest' and config.measurement == 'joint_states'
    assert config.defaults.sample_period == 1e-3
    with_budget = ilc.config_from_values({**_defaults(), 'max_wall_time': 30.0})
    assert with_budget.learner['max_wall_time'] == 30.0


@pytest.mark.parametrize('name, value, reason', [
    ('sample_period', 0.8, 'sample_period (0.8 s) must not exceed duration'),
    ('duration', 20.0, 'duration (20.0 s) must not exceed max_duration'),
    ('arm.length', [0.3], 'arm.length must have 2 entries'),
    ('arm.length', [0.0, 0.3], 'arm.length must be positive'),
])
def test_bad_combinations_name_the_parameter(name, value, reason):
    with pytest.raises(ValueError, match=reason.replace('(', r'\(').replace(')', r'\)')):
        ilc.config_from_values({**_defaults(), name: value})


@pytest.mark.parametrize('name, value', [
    ('gamma', 0.0), ('gamma', 1.5), ('eps', -1.0), ('max_iterations', 0),
    ('initial_command', 'random'), ('measurement', 'hand_position'),
    ('tolerance.position', float('nan')), ('rollout_timeout', 0.0)])
def test_out_of_range_values_are_refused(name, value):
    spec = next(s for s in ilc.PARAMETERS if s.name == name)
    with pytest.raises(ValueError, match=name.replace('.', r'\.')):
        check_range(spec, value)


def test_every_parameter_has_a_description_and_bounded_numbers():
    for spec in ilc.PARAMETERS:
        assert spec.description
        if isinstance(spec.default, (int, float)) and not isinstance(spec.default, bool):
            assert spec.low is not None and spec.high is not None, spec.name
