# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The hand-over prediction (core/handover.py) against the plant's own simulation of the arm.

The oracle is :func:`mtc_planner.core.plant.simulate` run over the whole movement from its
start: a prediction from a mid-movement "measured" state of that run must land on the run's
own state at the hand-over, whatever profiles play in between.
"""

import numpy as np
import pytest

from mtc_planner.core.arm import Arm
from mtc_planner.core.handover import (
    NS_PER_S,
    ScheduledProfile,
    handover_time,
    plays_after,
    predict_handover,
    torque_schedule,
)
from mtc_planner.core.planner import plan
from mtc_planner.core.plant import simulate
from mtc_planner.core.problem import MovementProblem

MS = 1_000_000
START_NS = 7 * NS_PER_S + 3 * MS   # arm time of the first profile's start (any grid point)


@pytest.fixture(scope='module')
def movement():
    """Plan a minimum-jerk movement and run its torques on the plant from rest."""
    arm = Arm(gravity=(0.0, 9.81))
    problem = MovementProblem(arm=arm, duration=0.5, start=(0.0, 0.45), goal=(0.2, 0.35))
    result = plan(problem, model='min-jerk')
    run = simulate(arm, problem.x0[:4].tolist() + result.torques[0].tolist(), result.t,
                   result.torques)
    assert run.success
    return arm, result, run.states


def test_prediction_equals_the_plants_simulation_mid_movement(movement):
    arm, result, states = movement
    profile = ScheduledProfile(START_NS, result.t, result.torques, 'a')
    for k_m, k_h in ((0, 50), (120, 121), (200, 380), (499, 500)):
        hand_over = predict_handover(arm, states[k_m], START_NS + k_m * MS,
                                     START_NS + k_h * MS, [profile])
        np.testing.assert_allclose(hand_over.state, states[k_h], rtol=0, atol=1e-12)
        assert hand_over.playing == 'a' and hand_over.horizon == pytest.approx((k_h - k_m) / 1e3)


def _two_profiles(movement, k_s=300):
    """
    Return the movement's profile, a second one from its sample k_s on, and the arm's run.

    The second has the first's torque at its start, then a ramp for 0.3 s; the run is the
    plant's simulation of it from the first's state there.
    """
    arm, result, states = movement
    first = ScheduledProfile(START_NS, result.t, result.torques, 'first')
    t2 = np.arange(0, 301) * 1e-3
    z2 = result.torques[k_s] + np.outer(t2, [0.4, -0.3])
    second = ScheduledProfile(START_NS + k_s * MS, t2, z2, 'second')
    return first, second, simulate(arm, states[k_s], t2, z2)


def test_prediction_through_a_scheduled_hand_over_and_after_the_end(movement):
    arm, _, states = movement
    k_s = 300
    first, second, run = _two_profiles(movement, k_s)
    # ... and 200 ms beyond its end, holding its last torque.
    hold_t = np.arange(0, 201) * 1e-3
    hold = simulate(arm, run.states[-1], hold_t, np.tile(second.z[-1], (hold_t.size, 1)))
    hand_over = predict_handover(arm, states[100], START_NS + 100 * MS,
                                 START_NS + (k_s + 150) * MS, [first, second])
    np.testing.assert_allclose(hand_over.state, run.states[150], rtol=0, atol=1e-11)
    assert hand_over.playing == 'second'
    late = predict_handover(arm, states[100], START_NS + 100 * MS,
                            START_NS + (k_s + 300 + 200) * MS, [first, second])
    np.testing.assert_allclose(late.state, hold.states[-1], rtol=0, atol=1e-10)
    assert late.playing == ''


def test_a_measurement_at_a_hand_over_is_predicted_under_the_new_profile(movement):
    # The simulator publishes its state at a hand-over as the old profile's last sample: the
    # profile starting at that very time must still be played from it (before, the goal
    # stream left it out, predicted the old torques on, and the simulator refused the next
    # goal's profile: 6 of 200 goals at a 40 ms lead in the goal benchmark).
    arm, _, states = movement
    k_s = 300
    first, second, run = _two_profiles(movement, k_s)
    at = START_NS + k_s * MS
    chosen = [p for p in (first, second) if plays_after(p, 'first', at)]
    assert chosen == [first, second]
    hand_over = predict_handover(arm, states[k_s], at, at + 48 * MS, chosen)
    np.testing.assert_allclose(hand_over.state, run.states[48], rtol=0, atol=1e-11)
    assert hand_over.playing == 'second'
    # One tick later the sample is the new profile's, and the old one is over.
    assert [p for p in (first, second) if plays_after(p, 'second', at + MS)] == [second]
    # A profile that started before a sample of another one is not played after it.
    assert not plays_after(first, 'second', at)


def test_an_arm_at_rest_stays_in_its_rest_state():
    for arm in (Arm(), Arm(gravity=(0.0, 9.81), payload_mass=0.5)):
        q = np.array([0.5, 1.7])
        rest = np.concatenate([q, np.zeros(2), arm.holding_torque(q)])
        hand_over = predict_handover(arm, rest, 10 * MS, 90 * MS)
        np.testing.assert_allclose(hand_over.state, rest, rtol=0, atol=1e-12)
        assert hand_over.playing == '' and hand_over.time == pytest.approx(0.09)
    # No horizon: the measured state itself.
    same = predict_handover(Arm(), rest, 5 * MS, 5 * MS)
    assert np.array_equal(same.state, rest)


def test_the_measured_torque_must_be_what_the_profiles_play(movement):
    arm, result, states = movement
    profile = ScheduledProfile(START_NS, result.t, result.torques, 'a')
    wrong = states[100].copy()
    wrong[4] += 1e-3
    with pytest.raises(ValueError, match='not what it plays'):
        predict_handover(arm, wrong, START_NS + 100 * MS, START_NS + 200 * MS, [profile])
    with pytest.raises(ValueError, match='must not be before'):
        predict_handover(arm, states[100], START_NS + 100 * MS, START_NS + 99 * MS, [profile])


def test_torque_schedule_later_profiles_replace_earlier_ones_from_their_start():
    t = np.array([0.0, 0.01])
    a = ScheduledProfile(100 * MS, t, [[1.0, 0.0], [2.0, 0.0]], 'a')
    b = ScheduledProfile(105 * MS, t, [[1.5, 1.0], [1.5, 2.0]], 'b')
    times = np.array([90, 100, 104, 105, 110, 115, 200]) * MS
    z = torque_schedule([b, a], [0.5, 0.5], times)
    np.testing.assert_allclose(z, [[0.5, 0.5], [1.0, 0.0], [1.4, 0.0], [1.5, 1.0],
                                   [1.5, 1.5], [1.5, 2.0], [1.5, 2.0]], atol=1e-12)


@pytest.mark.parametrize('measured, now, lead, expected', [
    (100 * MS, 100 * MS, 0.05, 150 * MS),
    (100 * MS, 130_400_000, 0.05, 181 * MS),       # rounded up to the measured grid
    (100 * MS, 100 * MS, 0.0, 101 * MS),           # at least one step ahead
    (100 * MS + 7, 100 * MS + 7, 0.002, 102 * MS + 7),
])
def test_handover_time_is_the_first_grid_step_a_lead_after_now(measured, now, lead, expected):
    assert handover_time(measured, now, lead, 1e-3) == expected


def test_handover_time_rejects_a_bad_lead():
    with pytest.raises(ValueError, match='lead'):
        handover_time(0, 0, -0.1, 1e-3)
