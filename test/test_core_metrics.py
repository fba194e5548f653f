# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""Tests for mtc_planner.core.metrics."""

import numpy as np
import pytest

from mtc_planner.core.arm import Arm
from mtc_planner.core.metrics import (chord_deviation, chord_geometry, curvature, hand_speed,
                                      jerk_cost, number_of_speed_peaks, speed_peaks,
                                      torque_change_cost, trajectory_summary, via_time_ratio)
from mtc_planner.core.minjerk import joint_trajectory, minimum_jerk

START = np.array([-0.1, 0.3])
GOAL = np.array([0.15, 0.45])


def _circle(radius, omega, n=201):
    t = np.linspace(0.0, np.pi / abs(omega), n)
    c, s = np.cos(omega * t), np.sin(omega * t)
    pos = radius * np.stack([c, s], axis=1)
    vel = radius * omega * np.stack([-s, c], axis=1)
    acc = -radius * omega ** 2 * np.stack([c, s], axis=1)
    return t, pos, vel, acc


def test_hand_speed_and_curvature_on_circles():
    for omega, sign in ((2.0, 1.0), (-3.0, -1.0)):
        t, pos, vel, acc = _circle(0.2, omega)
        np.testing.assert_allclose(hand_speed(vel), 0.2 * abs(omega), rtol=1e-14)
        np.testing.assert_allclose(curvature(vel, acc), sign / 0.2, rtol=1e-12)


def test_curvature_of_minimum_jerk_paths():
    straight = minimum_jerk(START, GOAL, 1.0)
    curv = curvature(straight.velocity, straight.acceleration)
    assert np.isnan(curv[0]) and np.isnan(curv[-1])
    assert np.nanmax(np.abs(curv)) < 1e-5
    curved = minimum_jerk([0.0, 0.3], [0.3, 0.3], 1.0, via=[0.2, 0.12])
    c = curvature(curved.velocity, curved.acceleration)
    # The curvature peak comes with the speed valley (Flash & Hogan; Uno et al. Fig. 5).
    speed = hand_speed(curved.velocity)
    first, second = speed_peaks(speed)
    k_valley = first + int(np.argmin(speed[first:second]))
    k_curv = first + int(np.nanargmax(np.abs(c[first:second])))
    assert first < k_valley < second
    assert abs(k_curv - k_valley) <= 20


def test_speed_peak_count_and_prominence_rule():
    p2p = minimum_jerk(START, GOAL, 1.0)
    speed = hand_speed(p2p.velocity)
    assert number_of_speed_peaks(speed) == 1
    assert speed_peaks(speed).tolist() == [500]
    rng = np.random.default_rng(0)
    ripple = speed + 1e-4 * speed.max() * rng.standard_normal(speed.size)
    assert number_of_speed_peaks(np.abs(ripple)) == 1
    # Two bumps whose valley is 1 % (below the 2 % rule) or 10 % deep.
    t = np.linspace(0.0, 1.0, 1001)
    bump = np.exp(-((t - 0.35) / 0.12) ** 2) + np.exp(-((t - 0.65) / 0.12) ** 2)
    assert number_of_speed_peaks(bump) == 2
    shallow = np.exp(-((t - 0.41) / 0.12) ** 2) + np.exp(-((t - 0.59) / 0.12) ** 2)
    depth = (shallow.max() - shallow[500]) / shallow.max()
    assert 0.0 < depth < 0.02
    assert number_of_speed_peaks(shallow) == 1
    assert number_of_speed_peaks(shallow, rel_prominence=depth / 2) == 2
    far_via = minimum_jerk([0.0, 0.3], [0.3, 0.3], 1.0, via=[0.15, 0.1])
    assert number_of_speed_peaks(hand_speed(far_via.velocity)) == 2
    assert number_of_speed_peaks(np.zeros(10)) == 0
    # Equal twin peaks over a shallow valley are one peak; over a deep valley two.
    twin = np.concatenate([shallow[:501], shallow[:500][::-1]])
    assert twin[400] == twin[600] and number_of_speed_peaks(twin) == 1
    # Many ripples around two real peaks: only the two survive.
    noisy = bump + 5e-3 * np.sin(2 * np.pi * 60 * t)
    assert number_of_speed_peaks(noisy) == 2
    # A profile still high at its end (a truncated movement) counts its end maximum.
    assert number_of_speed_peaks(speed[:400]) == 1


def test_chord_deviation_sign_and_size():
    t = np.linspace(0.0, np.pi, 401)
    upper = 0.1 * np.stack([-np.cos(t), np.sin(t)], axis=1)     # (-0.1, 0) -> (0.1, 0) over +Y
    np.testing.assert_allclose(chord_deviation(upper), 0.1, rtol=1e-12)
    np.testing.assert_allclose(chord_deviation(upper * [1, -1]), -0.1, rtol=1e-12)
    np.testing.assert_allclose(chord_deviation(upper[::-1]), -0.1, rtol=1e-12)
    straight = minimum_jerk(START, GOAL, 1.0)
    assert abs(chord_deviation(straight.position)) < 1e-15
    np.testing.assert_allclose(chord_deviation(upper[:200], start=[-0.1, 0.0], goal=[0.1, 0.0]),
                               upper[:200, 1].max(), rtol=1e-12)


def test_chord_geometry_and_via_time_ratio():
    d1, d2, d3 = chord_geometry([0.0, 0.0], [0.4, 0.0], [0.1, -0.05])
    assert (d1, d2, d3) == pytest.approx((0.1, 0.3, -0.05))
    d1, d2, d3 = chord_geometry([0.0, 0.0], [0.0, 2.0], [-1.0, 3.0])
    assert (d1, d2, d3) == pytest.approx((3.0, -1.0, 1.0))
    via = np.array([0.1, 0.25])
    res = minimum_jerk(START, GOAL, 1.3, via=via, dt=0.01)
    ratio = via_time_ratio(res.t, res.position, via)
    np.testing.assert_allclose(ratio, res.via_times[0] / 1.3, atol=1e-5)


def test_jerk_cost_discretisations_converge_to_analytic_value():
    amp = np.linalg.norm(GOAL - START)
    exact = 360.0 * amp ** 2 / 0.8 ** 5
    errors = []
    for dt in (2e-3, 1e-3):
        res = minimum_jerk(START, GOAL, 0.8, dt=dt)
        trap = jerk_cost(res.t, jerk=res.jerk)
        diff = jerk_cost(res.t, acceleration=res.acceleration)
        assert diff <= exact
        errors.append((abs(trap - exact) / exact, abs(diff - exact) / exact))
    assert errors[1][0] < 3e-5 and errors[1][1] < 3e-5
    for k in range(2):
        np.testing.assert_allclose(errors[0][k] / errors[1][k], 4.0, rtol=0.05)   # O(dt^2)
    via = minimum_jerk(START, GOAL, 1.0, via=[0.1, 0.25])
    np.testing.assert_allclose(jerk_cost(via.t, jerk=via.jerk), via.cost, rtol=3e-5)


def test_torque_change_cost_discretisations():
    # z = (sin(w t), 2 t): C_T = 1/2 int (w^2 cos^2(w t) + 4) dt over a whole period.
    w = 2 * np.pi / 0.5
    t = np.linspace(0.0, 0.5, 501)
    z = np.stack([np.sin(w * t), 2 * t], axis=1)
    u = np.stack([w * np.cos(w * t), np.full_like(t, 2.0)], axis=1)
    exact = 0.5 * (w ** 2 * 0.25 + 4 * 0.5)
    np.testing.assert_allclose(torque_change_cost(t, rate=u), exact, rtol=1e-5)
    from_z = torque_change_cost(t, torque=z)
    assert from_z <= exact
    np.testing.assert_allclose(from_z, exact, rtol=1e-4)
    # Exact for piecewise-linear torque (piecewise-constant control), on an uneven grid.
    tk = np.array([0.0, 0.1, 0.25, 0.3, 0.6])
    uk = np.array([[1.0, -2.0], [3.0, 0.5], [-1.0, 1.0], [0.0, 4.0]])
    zk = np.vstack([[0.0, 0.0], np.cumsum(uk * np.diff(tk)[:, None], axis=0)])
    np.testing.assert_allclose(torque_change_cost(tk, torque=zk),
                               0.5 * np.sum(np.sum(uk ** 2, axis=1) * np.diff(tk)), rtol=1e-14)


def test_torque_change_cost_of_minimum_jerk_torques_converges():
    arm = Arm()
    values = []
    for dt in (1e-3, 5e-4):
        res = minimum_jerk([-0.1, 0.35], [0.2, 0.45], 0.5, dt=dt)
        jt = joint_trajectory(res, arm)
        values.append(torque_change_cost(jt.t, torque=jt.torque))
    # O(dt^2): the 1 ms value is within 4/3 of the 1 ms - 0.5 ms difference of the limit.
    np.testing.assert_allclose(values[0], values[1], rtol=3e-5)
    assert values[0] < values[1]     # the difference scheme is a lower bound
    assert values[0] > 0


def test_trajectory_summary():
    via = np.array([0.1, 0.25])
    res = minimum_jerk(START, GOAL, 1.0, via=via)
    summary = trajectory_summary(res.t, res.position, res.velocity, res.acceleration, via=via)
    assert summary['duration'] == pytest.approx(1.0)
    assert summary['peak_speed'] == pytest.approx(hand_speed(res.velocity).max())
    assert summary['speed_peaks'] in (1, 2)
    assert summary['chord_deviation'] < 0     # the via point lies right of START -> GOAL
    assert summary['via_time_ratio'] == pytest.approx(res.via_times[0], abs=1e-5)
    assert summary['jerk_cost'] == pytest.approx(res.cost, rel=1e-4)
    assert summary['path_length'] > np.linalg.norm(GOAL - START)


@pytest.mark.parametrize('call, pattern', [
    (lambda: hand_speed(np.zeros((5, 3))), 'velocity'),
    (lambda: curvature(np.zeros((5, 2)), np.zeros((4, 2))), 'acceleration'),
    (lambda: curvature([[np.nan, 0.0]], [[0.0, 0.0]]), 'velocity'),
    (lambda: speed_peaks(np.zeros((3, 2))), 'speed'),
    (lambda: speed_peaks(np.ones(3), rel_prominence=0.0), 'rel_prominence'),
    (lambda: chord_deviation(np.zeros((4, 2))), 'coincide'),
    (lambda: chord_geometry([0, 0], [1, 0], [np.nan, 0]), 'via'),
    (lambda: via_time_ratio([0.0, 0.0, 1.0], np.zeros((3, 2)), [0, 0]), 'increasing'),
    (lambda: via_time_ratio([0.0, 1.0], np.zeros((3, 2)), [0, 0]), 'position'),
    (lambda: jerk_cost([0.0, 1.0]), 'exactly one'),
    (lambda: jerk_cost([0.0, 1.0], jerk=np.zeros((2, 3))), 'jerk'),
    (lambda: torque_change_cost([0.0], torque=np.zeros((1, 2))), 't must'),
    (lambda: torque_change_cost([0.0, 1.0], torque=np.zeros((2, 2)), rate=np.zeros((2, 2))),
     'exactly one'),
])
def test_validation_names_field(call, pattern):
    with pytest.raises(ValueError, match=pattern):
        call()
