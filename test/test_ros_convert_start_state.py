# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""PlanRequest.start_state to a problem from a moving arm (messages built directly, no graph)."""

import math

from mtc_planner_msgs.msg import PlanRequest
import numpy as np
import pytest

from mtc_planner.core.arm import Arm
from mtc_planner.core.problem import MovementProblem
from mtc_planner.ros import convert

DEFAULTS = convert.PlannerDefaults()
STATE = ([0.3, 1.6], [1.5, -0.9], [0.4, -0.2])


def _request(position=STATE[0], velocity=STATE[1], effort=STATE[2], **fields):
    msg = PlanRequest(request_id='r', model='min-torque-change', duration=0.45, **fields)
    msg.goal.x, msg.goal.y = -0.05, 0.3
    # start is ignored when start_state gives positions.
    msg.start.x, msg.start.y = (math.nan, 0.3) if len(position) else (0.075, 0.45)
    msg.start_state.position = list(position)
    msg.start_state.velocity = list(velocity)
    msg.start_state.effort = list(effort)
    return msg


def test_start_state_becomes_the_moving_problem():
    p = convert.plan_spec_from_request(_request(), DEFAULTS).problem
    expected = MovementProblem.from_state(Arm(), np.concatenate(STATE), duration=0.45,
                                          goal=(-0.05, 0.3))
    np.testing.assert_array_equal(p.x0, expected.x0)
    np.testing.assert_array_equal(p.qf, expected.qf)
    assert p.elbow == 'positive' and not p.at_rest


def test_empty_velocity_and_effort_mean_at_rest_with_the_holding_torque():
    msg = _request(velocity=[], effort=[])
    msg.gravity.y = 9.81
    p = convert.plan_spec_from_request(msg, DEFAULTS).problem
    arm = Arm(gravity=(0.0, 9.81))
    np.testing.assert_array_equal(p.x0, np.concatenate([STATE[0], [0.0, 0.0],
                                                        arm.holding_torque(STATE[0])]))
    assert p.at_rest


def test_negative_posture_gets_the_negative_branch_unless_the_request_names_one():
    p = convert.plan_spec_from_request(_request(position=[1.2, -1.6]), DEFAULTS).problem
    assert p.elbow == 'negative'


@pytest.mark.parametrize('fields, message', [
    (dict(velocity=[1.0]), 'start_state.velocity must have 2 values'),
    (dict(velocity=[1.0, math.nan]), 'start_state.velocity must be finite'),
    (dict(effort=[0.1, 0.2, 0.3]), 'start_state.effort must have 2 values'),
    (dict(effort=[math.inf, 0.0]), 'start_state.effort must be finite'),
    (dict(position=[0.3]), 'start_state.position must have 2 values'),
    (dict(position=[math.nan, 1.0]), 'start_state.position must be finite'),
    (dict(position=[]), 'start_state.velocity is given without start_state.position'),
])
def test_a_bad_start_state_is_an_invalid_request_naming_the_field(fields, message):
    with pytest.raises(convert.RequestError, match=message) as info:
        convert.plan_spec_from_request(_request(**fields), DEFAULTS)
    assert info.value.status == convert.STATUS_INVALID_REQUEST


def test_mtc_request_sends_the_start_state():
    from mtc_planner.cli import request as cli

    args = cli.build_parser().parse_args(['--start-state', '0.3', '1.6', '1.5', '-0.9', '0.4',
                                          '-0.2', '--goal', '-0.05', '0.3',
                                          '--duration', '0.45'])
    msg = cli.request_from_args(args, 'r')
    assert list(msg.start_state.position) == STATE[0]
    assert list(msg.start_state.velocity) == STATE[1]
    assert list(msg.start_state.effort) == STATE[2]
    assert msg.elbow == ''
    p = convert.plan_spec_from_request(msg, DEFAULTS).problem
    np.testing.assert_array_equal(p.x0, np.concatenate(STATE))
    args = cli.build_parser().parse_args(['--start', '0', '0.4', '--start-state', '0.3', '1.6',
                                          '1.5', '-0.9', '0.4', '-0.2', '--goal', '-0.05',
                                          '0.3', '--duration', '0.45'])
    with pytest.raises(Exception, match='--start-state'):
        cli.request_from_args(args, 'r')


def test_mtc_request_takes_the_links_of_a_start_state_from_its_length():
    from mtc_planner.cli import request as cli

    # Without --arm the planner's arm is not known here: nine numbers are three joints, and
    # the planner node judges them against its own arm.
    state = ['0.3', '1.2', '0.4', '0.1', '-0.2', '0.0', '1.5', '0.6', '0.1']
    args = cli.build_parser().parse_args(['--start-state', *state, '--goal', '0.2', '0.45',
                                          '--duration', '1.0'])
    msg = cli.request_from_args(args, 'r')
    assert list(msg.start_state.position) == [0.3, 1.2, 0.4]
    assert list(msg.start_state.velocity) == [0.1, -0.2, 0.0]
    assert list(msg.start_state.effort) == [1.5, 0.6, 0.1]
    with pytest.raises(convert.RequestError, match='start_state.position must have 2'):
        convert.plan_spec_from_request(msg, DEFAULTS)
    # A count no arm has is refused here, naming the option.
    args = cli.build_parser().parse_args(['--start-state', *state[:7], '--goal', '0.2', '0.45',
                                          '--duration', '1.0'])
    with pytest.raises(Exception, match='--start-state: expected 6 numbers'):
        cli.request_from_args(args, 'r')


def test_a_node_predicted_start_state_takes_precedence():
    state = np.array([0.2, 1.4, -0.5, 0.7, 0.1, 0.3])
    p = convert.plan_spec_from_request(_request(), DEFAULTS, start_joints=[0.0, 1.0],
                                       start_state=state).problem
    np.testing.assert_array_equal(p.x0, state)
    with pytest.raises(convert.RequestError, match='6 finite values'):
        convert.plan_spec_from_request(_request(), DEFAULTS, start_state=state[:5])
