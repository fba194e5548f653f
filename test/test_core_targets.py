# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""Tests for mtc_planner.core.targets (the documented target set of Uno et al. 1989)."""

import dataclasses

import numpy as np
import pytest

from mtc_planner.core.arm import Arm
from mtc_planner.core.metrics import chord_deviation, hand_speed, number_of_speed_peaks
from mtc_planner.core.minjerk import joint_trajectory
from mtc_planner.core.targets import (mirror_about_line, movement, Movement, MOVEMENTS,
                                      SPRING_ANCHOR, SPRING_STIFFNESS, TARGETS,
                                      VERTICAL_GRAVITY)


def test_every_target_is_reachable_away_from_singularities():
    arm = Arm()
    rmin, rmax = arm.reach
    for name, point in TARGETS.items():
        r = np.hypot(*point)
        assert rmin < r < rmax, name
        elbow = 'negative' if name.startswith('V') else 'positive'
        q = arm.inverse_kinematics(point, elbow)
        assert 0.3 < abs(q[1]) < 2.3, name     # elbow between 17 and 132 degrees


def test_front_targets_and_large_movement_geometry():
    front = np.array([TARGETS[f'T{k}'] for k in range(1, 7)])
    assert np.all(front[:, 1] >= 0.3) and np.all(np.abs(front[:, 0]) < 0.2)
    t7, t8 = np.array(TARGETS['T7']), np.array(TARGETS['T8'])
    # T7: arm stretched to the side, on the boundary of the workspace (> 95 % of the reach).
    assert np.hypot(*t7) > 0.95 * 0.6 and abs(np.degrees(np.arctan2(t7[1], t7[0]))) < 15
    # T8: in front of the body (left of the shoulder, well forward).
    assert t8[0] < 0 and t8[1] > 0.3


def test_via_points_mirror_about_t3_t5():
    t3, t5 = TARGETS['T3'], TARGETS['T5']
    p1, p2 = np.array(TARGETS['P1']), np.array(TARGETS['P2'])
    np.testing.assert_allclose(mirror_about_line(p1, t3, t5), p2, atol=1e-15)
    np.testing.assert_allclose(mirror_about_line(p2, t3, t5), p1, atol=1e-15)
    # P1 further from the body (shoulder) than the line T3T5, P2 nearer.
    mid = 0.5 * (np.array(t3) + np.array(t5))
    assert np.hypot(*p1) > np.hypot(*mid) > np.hypot(*p2)
    # The minimum-jerk model predicts mirror-image paths with identical speed profiles.
    a, b = MOVEMENTS['fig5b'].minimum_jerk(), MOVEMENTS['fig5c'].minimum_jerk()
    np.testing.assert_allclose(hand_speed(a.velocity), hand_speed(b.velocity), atol=1e-12)
    np.testing.assert_allclose(chord_deviation(a.position), -chord_deviation(b.position),
                               rtol=1e-10)
    assert number_of_speed_peaks(hand_speed(a.velocity)) == 1


def test_spring_reproduces_the_papers_force_range():
    m = MOVEMENTS['fig6c']
    assert m.spring_stiffness == SPRING_STIFFNESS == 70.0
    assert m.spring_anchor == SPRING_ANCHOR
    res = m.minimum_jerk()
    force = np.linalg.norm(m.hand_force.force(res.position, res.velocity), axis=1)
    np.testing.assert_allclose([force.min(), force.max()], [3.3, 10.4], atol=0.01)
    assert MOVEMENTS['fig6b'].hand_force is None


def test_vertical_movements():
    for name in ('fig7a', 'fig7a_down', 'fig7a_payload', 'fig7b_forward', 'fig7b_backward'):
        m = MOVEMENTS[name]
        assert m.gravity == VERTICAL_GRAVITY and m.elbow == 'negative'
    big = MOVEMENTS['fig7a']
    small = MOVEMENTS['fig7b_forward']
    assert big.goal[1] < 0 < big.start[1]          # upward: Y points down
    assert np.hypot(*np.subtract(big.goal, big.start)) > 3 * np.hypot(
        *np.subtract(small.goal, small.start))
    assert small.start[1] == small.goal[1]         # front and rear at one height
    assert MOVEMENTS['fig7a_down'].start == big.goal
    assert MOVEMENTS['fig7a_payload'].arm().payload_mass == 0.3
    assert np.all(big.arm().holding_torque([1.0, -1.0]) != 0)


@pytest.mark.parametrize('name', sorted(MOVEMENTS))
def test_every_movement_plans_in_joint_space(name):
    m = MOVEMENTS[name]
    res = m.minimum_jerk()
    jt = joint_trajectory(res, m.arm(), m.elbow)
    assert np.all(np.isfinite(jt.torque))
    # Away from the elbow singularity along the whole path.
    assert np.min(np.abs(np.sin(jt.q[:, 1]))) > 0.3
    assert 0.3 < hand_speed(res.velocity).max() < 1.5
    assert res.duration == m.duration > 0


def test_movement_is_frozen_and_validated():
    m = movement('fig3b')
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.duration = 2.0
    assert hash(m) == hash(dataclasses.replace(m))
    assert Movement(name='x', figure='-', start=[0.1, 0.3], goal=np.array([0.2, 0.3]),
                    duration=1).start == (0.1, 0.3)
    with pytest.raises(ValueError, match='unknown movement'):
        movement('fig99')
    with pytest.raises(ValueError, match='duration'):
        dataclasses.replace(m, duration=0.0)
    with pytest.raises(ValueError, match='start'):
        dataclasses.replace(m, start=(np.nan, 0.3))
    with pytest.raises(ValueError, match='via'):
        dataclasses.replace(m, via=((0.1, 0.2, 0.3),))
    with pytest.raises(ValueError, match='elbow'):
        dataclasses.replace(m, elbow='up')
    with pytest.raises(ValueError, match='via_times'):
        dataclasses.replace(m, via=((0.0, 0.4),), via_times=(0.2, 0.3))
    with pytest.raises(TypeError):
        MOVEMENTS['new'] = m
