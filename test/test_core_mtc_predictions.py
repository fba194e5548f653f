# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The qualitative predictions of Uno, Kawato & Suzuki (1989), section 3, on the target set.

The target set (coordinates, movement times, reasoning) is documented in
:mod:`mtc_planner.core.targets`. Thresholds are stated relative to the chord of each movement.
"""

import functools

import numpy as np
import pytest

from mtc_planner.core.metrics import chord_deviation, hand_speed, number_of_speed_peaks
from mtc_planner.core.planner import plan
from mtc_planner.core.problem import MovementProblem
from mtc_planner.core.targets import mirror_about_line, MOVEMENTS, TARGETS

FREE_FRONT = ['fig3b', 'fig3c', 'fig3d', 'fig3e', 'fig3f']


@functools.lru_cache(maxsize=None)
def _plan(name, model):
    mv = MOVEMENTS[name]
    prob = MovementProblem(arm=mv.arm(), duration=mv.duration, start=mv.start, goal=mv.goal,
                           via=mv.via_array, elbow=mv.elbow)
    res = plan(prob, model=model)
    assert res.success, res.message
    return res


def _chord(name):
    mv = MOVEMENTS[name]
    return float(np.linalg.norm(np.subtract(mv.goal, mv.start)))


def _deviation(name, model):
    mv = MOVEMENTS[name]
    return chord_deviation(_plan(name, model).hand, mv.start, mv.goal)


@pytest.mark.parametrize('name', FREE_FRONT)
def test_free_movements_in_front_are_nearly_straight_and_single_peaked(name):
    res = _plan(name, 'min-torque-change')
    # "roughly straight ... though they were always not completely straight".
    dev = abs(_deviation(name, 'min-torque-change'))
    assert 1e-4 < dev < 0.03 * _chord(name)
    assert number_of_speed_peaks(hand_speed(res.hand_velocity)) == 1


def test_large_movement_from_the_side_is_a_gently_convex_curve():
    mv = MOVEMENTS['fig4']
    res = _plan('fig4', 'min-torque-change')
    chord = _chord('fig4')
    dev = _deviation('fig4', 'min-torque-change')
    # Clearly curved, much more than the free movements in front of the body ...
    assert abs(dev) > 0.05 * chord
    assert abs(dev) > 5 * max(abs(_deviation(n, 'min-torque-change')) for n in FREE_FRONT)
    # ... and gently: the path stays on one side of the chord (one bulge, no S shape).
    start, goal = np.array(mv.start), np.array(mv.goal)
    u = (goal - start) / chord
    side = (res.hand - start) @ np.array([-u[1], u[0]])
    assert np.all(np.sign(side[np.abs(side) > 1e-3 * chord]) == np.sign(dev))
    assert number_of_speed_peaks(hand_speed(res.hand_velocity)) == 1


def test_mirror_image_via_points_give_different_non_mirrored_paths():
    t3, t5 = TARGETS['T3'], TARGETS['T5']
    for model, differs in (('min-torque-change', True), ('min-jerk', False)):
        p1, p2 = _plan('fig5b', model), _plan('fig5c', model)
        mirrored = np.array([mirror_about_line(p, t3, t5) for p in p2.hand])
        gap = np.max(np.linalg.norm(p1.hand - mirrored, axis=1))
        if differs:
            assert gap > 0.1 * _chord('fig5b')
            assert abs(p1.via_times[0] - p2.via_times[0]) > 0.05
        else:
            assert gap < 1e-9
            assert p1.via_times[0] == pytest.approx(p2.via_times[0], abs=1e-9)


def test_spring_bends_the_torque_change_path_but_not_the_min_jerk_path():
    free, spring = _plan('fig6b', 'min-torque-change'), _plan('fig6c', 'min-torque-change')
    assert np.max(np.linalg.norm(spring.hand - free.hand, axis=1)) > 0.02 * _chord('fig6c')
    assert abs(_deviation('fig6c', 'min-torque-change')) > \
        2 * abs(_deviation('fig6b', 'min-torque-change'))
    mj_free, mj_spring = _plan('fig6b', 'min-jerk'), _plan('fig6c', 'min-jerk')
    np.testing.assert_allclose(mj_spring.hand, mj_free.hand, atol=1e-12)


def test_vertical_plane_large_movement_is_curved_and_small_ones_nearly_straight():
    large = abs(_deviation('fig7a', 'min-torque-change'))
    assert large > 0.03 * _chord('fig7a')
    for name in ('fig7b_forward', 'fig7b_backward'):
        assert abs(_deviation(name, 'min-torque-change')) < 0.03 * _chord(name)
        speed = hand_speed(_plan(name, 'min-torque-change').hand_velocity)
        assert number_of_speed_peaks(speed) == 1


@pytest.mark.parametrize('name', ['fig3c', 'fig4', 'fig6c', 'fig7a', 'fig7a_payload'])
def test_min_jerk_paths_are_straight_whatever_the_arm_or_environment(name):
    assert abs(_deviation(name, 'min-jerk')) < 1e-9 * _chord(name)
    assert abs(_deviation(name, 'min-torque-change')) > 1e-4
