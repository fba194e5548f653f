# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Goals while the arm moves: a real-time simulator and a planner, over DDS, never a reset.

One planner and one real-time simulator serve the module (the planner's model is switched by
parameter). The simulator's joint_states are the oracle of smoothness: between consecutive
samples the joint acceleration stays below 200 rad/s^2, every position change is what the
velocities explain (trapezoid rule) to 1e-3 rad, the torque changes by less than
``TORQUE_STEP`` a step, and the hand ends within 0.1 mm of the last goal. The last test stops
the simulator and sends a goal to a planner without an arm.
"""

import re

from geometry_msgs.msg import Point, PointStamped
from mtc_planner_msgs.msg import PlanResult, RolloutStatus
import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from mtc_planner.core.arm import Arm
from mtc_planner.ros import convert
from rosutil import RosHarness

pytestmark = pytest.mark.ros

RELIABLE = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
TIMEOUT = 60.0
START_TIMEOUT = 300.0
MS = 1_000_000
# Two targets: each double step heads for A and jumps to B, so each test starts where the
# previous one ended (B) or at the simulator's initial posture.
A, B = (-0.1, 0.32), (0.1, 0.42)
# Largest torque change between 1 ms samples, N m: the plans' torque rates stay below about
# 20 N m/s (0.02 N m a step); a reset or a profile started off the arm's torque jumps by more.
TORQUE_STEP = 0.1
ACCELERATION = 200.0   # rad/s^2
SLIP = 1e-3            # rad
REACH = 1e-4           # m


class Goals(RosHarness):
    """The module's planner and real-time simulator, and the test process's node."""

    def __init__(self, root):
        super().__init__(root, 'goal_stream_test')
        self.results = {}
        self.statuses = {}
        self.samples = []
        self.sent = 0
        self.node.create_subscription(PlanResult, 'plan_result', self._on_result, RELIABLE,
                                      raw=True)
        self.node.create_subscription(RolloutStatus, 'rollout_status', self._on_status,
                                      RELIABLE)
        self.node.create_subscription(JointState, 'joint_states', self.samples.append,
                                      RELIABLE, raw=True)
        self.goals = self.node.create_publisher(PointStamped, 'goal', 10)

    def _on_result(self, data):
        outcome = convert.decode_plan_result(data)
        self.results.setdefault(outcome.request_id, outcome)

    def _on_status(self, msg):
        self.statuses.setdefault(msg.rollout_id, msg)

    def start(self):
        self.sim = self.group.start(self.group.module('mtc_planner.ros.arm_sim',
                                                      real_time=True), name='arm_sim')
        self.planner = self.group.start(self.group.module(
            'mtc_planner.ros.planner', **{'goal.lead': 0.1}), name='planner')
        self.graph.spin_until(lambda: self.goals.get_subscription_count() > 0,
                              'the planner on goal', START_TIMEOUT)
        for topic in ('joint_states', 'rollout_status', 'plan_result'):
            self.graph.spin_until(lambda t=topic: self.node.count_publishers(t) > 0,
                                  f'a publisher of {topic}', START_TIMEOUT)
        self.graph.spin_until(lambda: self.node.count_subscribers('torque_profile') > 0,
                              'the simulator on torque_profile', START_TIMEOUT)
        # The planner hears the arm once a goal is answered with a plan.
        self.graph.spin_until(lambda: len(self.samples) > 100, 'the arm\'s joint_states')

    def send(self, point):
        """Publish a goal; return the id the planner gives it."""
        self.goals.publish(PointStamped(point=Point(x=point[0], y=point[1])))
        self.sent += 1
        return f'goal-{self.sent}'

    def result(self, goal_id, timeout=TIMEOUT):
        return self.graph.spin_until(lambda: self.results.get(goal_id),
                                     f'the PlanResult of {goal_id}', timeout)

    def status(self, goal_id, timeout=TIMEOUT):
        return self.graph.spin_until(lambda: self.statuses.get(goal_id),
                                     f'the end of rollout {goal_id}', timeout)

    def states(self, since_ns=0):
        """Return (stamps ns, states (m, 6), frame ids) of the joint_states received."""
        decoded = [convert.decode_joint_state(d) for d in self.samples]
        decoded = [s for s in decoded if s.stamp_ns >= since_ns]
        stamps = np.array([s.stamp_ns for s in decoded], dtype=np.int64)
        states = np.array([np.concatenate([s.position, s.velocity, s.effort])
                           for s in decoded])
        return stamps, states, [s.frame_id for s in decoded]

    def wait_into(self, goal_id, delay):
        """Wait until the arm is `delay` s into the movement of `goal_id`."""
        start = self.result(goal_id)
        assert start.ok, start.message
        start_ns = start.start_stamp[0] * 10**9 + start.start_stamp[1]

        def reached():
            if not self.samples:
                return False
            return convert.decode_joint_state(self.samples[-1]).stamp_ns >= \
                start_ns + int(delay * 1e9)

        self.graph.spin_until(reached, f'{delay} s into {goal_id}')
        return start_ns

    def set(self, **params):
        results = self.graph.call(SetParameters, 'planner/set_parameters',
                                  SetParameters.Request(parameters=[
                                      Parameter(k.replace('__', '.'), value=v)
                                      .to_parameter_msg() for k, v in params.items()])).results
        assert all(r.successful for r in results), [r.reason for r in results]

    def log(self):
        return self.planner.output()


@pytest.fixture(scope='module')
def goals(tmp_path_factory):
    goals = Goals(tmp_path_factory.mktemp('goals'))
    try:
        goals.start()
        yield goals
    finally:
        goals.close()


def check_smooth(stamps, states):
    """Assert the arm moved smoothly through these samples (sorted by stamp)."""
    order = np.argsort(stamps, kind='stable')
    stamps, states = stamps[order], states[order]
    same = np.flatnonzero(np.diff(stamps) == 0)
    # A hand-over publishes the state twice: the old rollout's last sample, the new one's
    # first (its torque the new profile's first, equal to 1e-6 N m).
    assert np.array_equal(states[same, :4], states[same + 1, :4])
    assert np.all(np.abs(states[same, 4:] - states[same + 1, 4:]) <= 1e-6)
    keep = np.ones(stamps.size, bool)
    keep[same + 1] = False
    stamps, states = stamps[keep], states[keep]
    dt = np.diff(stamps) / 1e9
    assert np.all(dt == pytest.approx(1e-3, abs=1e-9)), 'joint_states lost or out of order'
    q, qd, z = states[:, :2], states[:, 2:4], states[:, 4:]
    accel = np.abs(np.diff(qd, axis=0)) / dt[:, None]
    assert accel.max() < ACCELERATION, f'joint acceleration {accel.max():.1f} rad/s^2'
    slip = np.abs(np.diff(q, axis=0) - 0.5 * (qd[1:] + qd[:-1]) * dt[:, None])
    assert slip.max() < SLIP, f'position change beyond the velocities by {slip.max():.3g} rad'
    step = np.abs(np.diff(z, axis=0))
    assert step.max() < TORQUE_STEP, f'torque step {step.max():.3g} N m'
    return states


def final_hand(goals, goal_id):
    status = goals.status(goal_id)
    assert status.status == RolloutStatus.STATUS_DONE, status.message
    end_ns = status.stamp.sec * 10**9 + status.stamp.nanosec
    goals.graph.spin_until(
        lambda: any(convert.decode_joint_state(d).stamp_ns >= end_ns for d in goals.samples),
        f'the last sample of {goal_id}')
    stamps, states, _ = goals.states(end_ns)
    return Arm().forward_kinematics(states[np.argmin(stamps), :2]), end_ns


@pytest.mark.parametrize('model', ['min-torque-change', 'min-jerk'])
@pytest.mark.parametrize('delay', [0.05, 0.1, 0.2])
def test_a_double_step_is_taken_over_smoothly(goals, model, delay):
    goals.set(model=model)
    first = goals.send(A)
    first_start = goals.wait_into(first, delay)
    second = goals.send(B)
    outcome = goals.result(second)
    assert outcome.ok and outcome.model == model, outcome.message
    hand, end_ns = final_hand(goals, second)
    assert np.linalg.norm(hand - B) < REACH, f'the hand ends {hand} m, goal {B}'
    preempted = goals.status(first)
    assert preempted.status == RolloutStatus.STATUS_PREEMPTED and \
        'hand-over' in preempted.message, preempted.message
    second_start = outcome.start_stamp[0] * 10**9 + outcome.start_stamp[1]
    assert first_start + delay * 1e9 < second_start < end_ns
    stamps, states, frames = goals.states(first_start - 50 * MS)
    window = stamps <= end_ns
    check_smooth(stamps[window], states[window])
    assert first in frames and second in frames


def test_ten_goals_in_a_burst_end_at_the_last(goals):
    goals.set(model='min-torque-change')
    targets = [(0.1 - 0.02 * k, 0.42 - 0.01 * k) for k in range(10)]
    ids = [goals.send(p) for p in targets]
    answers = [goals.result(i) for i in ids]
    statuses = [a.status for a in answers]
    assert answers[-1].ok, answers[-1].message
    assert set(statuses) <= {PlanResult.STATUS_SUCCESS, PlanResult.STATUS_SUPERSEDED}
    superseded = [i for i, a in zip(ids, answers) if a.status == PlanResult.STATUS_SUPERSEDED]
    for goal_id in superseded:
        assert re.search(f'{goal_id} superseded by goal-', goals.log())
    hand, end_ns = final_hand(goals, ids[-1])
    assert np.linalg.norm(hand - targets[-1]) < REACH
    first_ok = next(i for i, a in zip(ids, answers) if a.ok)
    start = goals.results[first_ok].start_stamp
    stamps, states, _ = goals.states(start[0] * 10**9 + start[1] - 50 * MS)
    check_smooth(stamps[stamps <= end_ns], states[stamps <= end_ns])


def test_an_unreachable_second_goal_leaves_the_movement_running(goals):
    goals.set(model='min-torque-change')
    first = goals.send(A)
    goals.wait_into(first, 0.05)
    far = goals.send((0.9, 0.0))
    answer = goals.result(far)
    assert answer.status == PlanResult.STATUS_UNREACHABLE and 'unreachable' in answer.message
    hand, _ = final_hand(goals, first)
    assert np.linalg.norm(hand - A) < REACH
    assert re.search(f'{far} not planned \\(unreachable: .*\\); the arm goes on', goals.log())


def test_a_late_plan_is_logged_and_refused_or_played(goals):
    """With no lead the plan is late: logged; the simulator refuses it if its start passed."""
    goals.set(model='min-torque-change', goal__lead=0.0)
    try:
        first = goals.send(B)
        goals.wait_into(first, 0.05)
        late = goals.send(A)
        assert goals.result(late).ok
        status = goals.status(late)
    finally:
        goals.set(goal__lead=0.1)
    assert re.search(f'{late}: plan late: ready .* ms before its hand-over', goals.log())
    if status.status == RolloutStatus.STATUS_REJECTED:
        assert 'already past' in status.message
        goals.graph.spin_until(
            lambda: re.search(f'{late}: the simulator refused its torque profile',
                              goals.log()), 'the planner\'s log of the refusal')
        hand, _ = final_hand(goals, first)
        assert np.linalg.norm(hand - B) < REACH
    else:
        hand, _ = final_hand(goals, late)
        assert np.linalg.norm(hand - A) < REACH


def test_a_goal_without_a_simulator_is_refused_with_a_reason(goals):
    assert goals.sim.stop(timeout=10.0) == 0, goals.sim.describe()
    goal_id = goals.send(A)
    answer = goals.result(goal_id)
    assert answer.status == PlanResult.STATUS_INTERNAL_ERROR
    assert 'no arm to move' in answer.message
    assert re.search(f'{goal_id}: .*is the simulator running\\? The goal is not planned',
                     goals.log())
