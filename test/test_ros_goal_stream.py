# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Goals while the arm moves: a real-time simulator and a planner, over DDS, never a reset.

One planner and one real-time simulator serve the module (the planner's model is switched by
parameter). The simulator's records of the rollouts (executed_trajectory, every step) and the
joint_states this process receives are the oracle of smoothness: between consecutive samples
the joint acceleration stays below 200 rad/s^2, every position change is what the velocities
explain (trapezoid rule) to 1e-3 rad, the torque changes by less than ``TORQUE_STEP`` a step,
and the hand ends within 0.1 mm of the last goal. A test of the simulator alone plays stamped
profiles against the core plant; the last test stops the simulator and sends a goal to a
planner without an arm.
"""

import re
import time

from geometry_msgs.msg import Point, PointStamped
from mtc_planner_msgs.msg import PlanResult, RolloutStatus
import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from mtc_planner.core.arm import Arm
from mtc_planner.core.plant import simulate
from mtc_planner.ros import convert
from rosutil import real_time_priority, RosHarness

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
# The planner's lead and movement time here: generous, for a loaded machine (the defaults,
# 0.06 s and 0.5 s, are measured for an unloaded one), so that the second goal of a double
# step at 200 ms still lands inside the first movement.
LEAD = 0.15            # s
DURATION = 0.8         # s


class Goals(RosHarness):
    """The module's planner and real-time simulator, and the test process's node."""

    def __init__(self, root):
        super().__init__(root, 'goal_stream_test')
        self.results = {}
        self.statuses = {}
        self.executed = {}
        self.samples = []
        self.published = [0]   # DDS source timestamp (system time) of the latest sample, ns
        self.sent = 0
        self.node.create_subscription(PlanResult, 'plan_result', self._on_result, RELIABLE,
                                      raw=True)
        self.node.create_subscription(RolloutStatus, 'rollout_status', self._on_status,
                                      RELIABLE)
        self.node.create_subscription(JointState, 'joint_states', self._on_state, RELIABLE,
                                      raw=True)
        self.node.create_subscription(
            JointTrajectory, 'executed_trajectory',
            lambda d: (lambda r: self.executed.setdefault(r.frame_id, r))(
                convert.decode_joint_trajectory(d)), RELIABLE, raw=True)
        self.goals = self.node.create_publisher(PointStamped, 'goal', 10)

    def _on_result(self, data):
        outcome = convert.decode_plan_result(data)
        self.results.setdefault(outcome.request_id, outcome)

    def _on_state(self, data, info):
        self.samples.append(data)
        self.published[0] = info['source_timestamp']

    def arm_time_ns(self):
        """Return the arm's time now: this process may lag the 1 kHz stream, not the clock."""
        latest = convert.decode_joint_state(self.samples[-1]).stamp_ns
        return latest + max(0, time.time_ns() - self.published[0])

    def _on_status(self, msg):
        self.statuses.setdefault(msg.rollout_id, msg)

    def start(self):
        # The simulator keeps its 1 kHz with real-time priority where allowed (the cores are
        # shared; it sleeps between samples). The planner has the lead.
        self.sim = self.group.start(self.group.module('mtc_planner.ros.arm_sim',
                                                      real_time=True), name='arm_sim',
                                    preexec_fn=real_time_priority)
        self.planner = self.group.start(self.group.module(
            'mtc_planner.ros.planner', duration=DURATION, **{'goal.lead': LEAD}),
            name='planner')
        self.graph.spin_until(lambda: self.goals.get_subscription_count() > 0,
                              'the planner on goal', START_TIMEOUT)
        for topic in ('joint_states', 'rollout_status', 'plan_result'):
            self.graph.spin_until(lambda t=topic: self.node.count_publishers(t) > 0,
                                  f'a publisher of {topic}', START_TIMEOUT)
        self.graph.spin_until(lambda: self.node.count_subscribers('torque_profile') > 0,
                              'the simulator on torque_profile', START_TIMEOUT)
        # The planner hears the arm once a goal is answered with a plan.
        self.graph.spin_until(lambda: len(self.samples) > 100, 'the arm\'s joint_states',
                              START_TIMEOUT)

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
        """Return the samples received: stamps in ns, the (m, 6) array of them, frame ids."""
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
            return self.samples and self.arm_time_ns() >= start_ns + int(delay * 1e9)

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

    def wait_log(self, pattern, timeout=TIMEOUT):
        """
        Wait until the planner's output has a line matching `pattern`; return the match.

        The planner logs a goal's line as it publishes the result, but the line reaches the
        output file through another pipe: a result can be here first (one fresh-clone run).
        """
        return self.graph.spin_until(lambda: re.search(pattern, self.log()),
                                     f'the planner\'s log line {pattern!r}', timeout)


@pytest.fixture(scope='module')
def goals(tmp_path_factory):
    goals = Goals(tmp_path_factory.mktemp('goals'))
    try:
        goals.start()
        yield goals
    finally:
        goals.close()


def check_smooth(stamps, states, complete=True):
    """
    Assert the arm moved smoothly through these samples.

    ``complete``: every 1 ms step must be there (an executed_trajectory record); otherwise
    (the joint_states this process received: a starved subscriber loses samples) only
    consecutive samples are compared.
    """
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
    step = np.abs(dt - 1e-3) < 1e-9
    if complete:
        assert np.all(step), 'samples missing or out of order'
    assert np.count_nonzero(step) > 100, 'too few consecutive samples to check'
    k = np.flatnonzero(step)
    q, qd, z = states[:, :2], states[:, 2:4], states[:, 4:]
    accel = np.abs(qd[k + 1] - qd[k]) / 1e-3
    assert accel.max() < ACCELERATION, f'joint acceleration {accel.max():.1f} rad/s^2'
    slip = np.abs(q[k + 1] - q[k] - 0.5 * (qd[k + 1] + qd[k]) * 1e-3)
    assert slip.max() < SLIP, f'position change beyond the velocities by {slip.max():.3g} rad'
    torque_step = np.abs(z[k + 1] - z[k])
    assert torque_step.max() < TORQUE_STEP, f'torque step {torque_step.max():.3g} N m'


def movement(goals, ids):
    """Return (stamps ns, states) of the rollouts of `ids` that played, from their records."""
    stamps, states = [], []
    for goal_id in ids:
        status = goals.status(goal_id)
        if status.samples == 0:
            continue
        record = goals.graph.spin_until(lambda i=goal_id: goals.executed.get(i),
                                        f'the executed_trajectory of {goal_id}')
        start = record.stamp[0] * 10**9 + record.stamp[1]
        stamps.append(start + np.round(record.t * 1e9).astype(np.int64))
        states.append(np.hstack([record.positions, record.velocities, record.effort]))
    return np.concatenate(stamps), np.vstack(states)


def final_hand(goals, goal_id):
    """Return where the hand ends the rollout of `goal_id` (which must end done), m."""
    status = goals.status(goal_id)
    assert status.status == RolloutStatus.STATUS_DONE, status.message
    _, states = movement(goals, [goal_id])
    return Arm().forward_kinematics(states[-1, :2])


def check_stream(goals, since_ns, until_ns):
    """Check the joint_states this process received between two arm times."""
    # This process may be seconds behind the stream on a loaded machine: let it catch up.
    goals.graph.spin_until(
        lambda: convert.decode_joint_state(goals.samples[-1]).stamp_ns >= until_ns,
        'the joint_states up to the end of the movement')
    stamps, states, _ = goals.states(since_ns)
    window = stamps <= until_ns
    check_smooth(stamps[window], states[window], complete=False)


@pytest.mark.parametrize('model', ['min-torque-change', 'min-jerk'])
@pytest.mark.parametrize('delay', [0.05, 0.1, 0.2])
def test_a_double_step_is_taken_over_smoothly(goals, model, delay):
    goals.set(model=model)
    first = goals.send(A)
    first_start = goals.wait_into(first, delay)
    second = goals.send(B)
    outcome = goals.result(second)
    assert outcome.ok and outcome.model == model, outcome.message
    hand = final_hand(goals, second)
    assert np.linalg.norm(hand - B) < REACH, f'the hand ends {hand} m, goal {B}'
    preempted = goals.status(first)
    assert preempted.status == RolloutStatus.STATUS_PREEMPTED and \
        'hand-over' in preempted.message, preempted.message
    second_start = outcome.start_stamp[0] * 10**9 + outcome.start_stamp[1]
    stamps, states = movement(goals, [first, second])
    # The second movement starts where the first is at the hand-over, during it.
    assert first_start + delay * 1e9 < second_start < first_start + DURATION * 1e9
    assert second_start in stamps.tolist()
    check_smooth(stamps, states)
    check_stream(goals, first_start - 50 * MS, stamps[-1])


def test_a_double_step_superposed_on_the_minimum_jerk_movement(goals):
    """Flash & Henis: the second movement is added to the first, which goes on."""
    goals.set(model='min-jerk', goal__min_jerk_strategy='superpose')
    try:
        first = goals.send(A)
        first_start = goals.wait_into(first, 0.1)
        second = goals.send(B)
        outcome = goals.result(second)
    finally:
        goals.set(goal__min_jerk_strategy='replan')
    assert outcome.ok, outcome.message
    assert 'superposition' in outcome.message
    goals.wait_log(f'{second}: hand-over .* min-jerk superpose')
    hand = final_hand(goals, second)
    assert np.linalg.norm(hand - B) < REACH, f'the hand ends {hand} m, goal {B}'
    stamps, states = movement(goals, [first, second])
    check_smooth(stamps, states)
    check_stream(goals, first_start - 50 * MS, stamps[-1])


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
        goals.wait_log(f'{goal_id} superseded by goal-')
    hand = final_hand(goals, ids[-1])
    assert np.linalg.norm(hand - targets[-1]) < REACH
    planned = [i for i, a in zip(ids, answers) if a.ok]
    assert {goals.status(i).status for i in planned[:-1]} <= {
        RolloutStatus.STATUS_PREEMPTED, RolloutStatus.STATUS_DONE}
    stamps, states = movement(goals, planned)
    check_smooth(stamps, states)
    check_stream(goals, stamps[0] - 50 * MS, stamps[-1])


def test_an_unreachable_second_goal_leaves_the_movement_running(goals):
    goals.set(model='min-torque-change')
    first = goals.send(A)
    goals.wait_into(first, 0.05)
    far = goals.send((0.9, 0.0))
    answer = goals.result(far)
    assert answer.status == PlanResult.STATUS_UNREACHABLE and 'unreachable' in answer.message
    hand = final_hand(goals, first)
    assert np.linalg.norm(hand - A) < REACH
    goals.wait_log(f'{far} not planned \\(unreachable: .*\\); the arm goes on')


def test_a_late_plan_is_logged_and_refused_or_played(goals):
    """With no lead the plan is late: logged; the simulator refuses it if its start passed."""
    goals.set(model='min-torque-change')
    first = goals.send(B)
    goals.wait_into(first, 0.0)
    goals.set(goal__lead=0.0)
    try:
        late = goals.send(A)
        answer = goals.result(late)
    finally:
        goals.set(goal__lead=LEAD)
    assert answer.ok, answer.message
    status = goals.status(late)
    goals.wait_log(f'{late}: plan late: ready .* ms before its hand-over')
    if status.status == RolloutStatus.STATUS_REJECTED:
        assert 'already past' in status.message
        goals.wait_log(f'{late}: the simulator refused its torque profile')
        hand = final_hand(goals, first)
        assert np.linalg.norm(hand - B) < REACH
    else:
        hand = final_hand(goals, late)
        assert np.linalg.norm(hand - A) < REACH


def test_stamped_profiles_hand_over_in_the_simulator_at_their_stamps(goals):
    """
    Play stamped profiles on the simulator alone, from their stamps.

    A profile stamped ahead plays from its stamp; a second one stamped during it takes over
    there; a start already past and a torque off the arm's are refused. The oracle is the core
    plant run from the first profile's start: the records match it.
    """
    profiles = goals.node.create_publisher(JointTrajectory, 'torque_profile', RELIABLE)
    goals.graph.spin_until(lambda: profiles.get_subscription_count() > 0, 'the simulator')

    # This process must have caught up with the stream to know the arm's state, and the arm
    # must rest between rollouts (an idle sample has no frame id; its torque is held, so the
    # profile's first torque is the arm's): a movement played open loop ends with a residual
    # velocity of about 1e-3 rad/s (seen after the late-plan test in a fresh clone), which
    # the joints' viscosity damps within seconds, and a sample in a rollout's last steps can
    # be that slow with the torque still changing (one fresh-clone run).
    def resting():
        if time.time_ns() - goals.published[0] >= 20 * MS:
            return False
        sample = convert.decode_joint_state(goals.samples[-1])
        return sample.frame_id == '' and np.all(np.abs(sample.velocity) < 1e-4)

    goals.graph.spin_until(resting, 'the arm to rest, and this process to catch up with '
                           'joint_states', timeout=30.0)
    last = convert.decode_joint_state(goals.samples[-1])
    x0 = np.concatenate([last.position, last.velocity, last.effort])
    now = goals.arm_time_ns()
    t = np.arange(0, 0.4001, 1e-3)
    z1 = x0[4:] + np.outer(np.sin(np.pi * t / 0.4) ** 2, [0.3, -0.2])
    k = 150
    z2 = z1[k] + np.outer(t, [-0.5, 0.4])
    # Far enough ahead for both messages to arrive first, on the arm's 1 ms grid.
    start1 = now + 300 * MS - (now - last.stamp_ns) % MS
    start2 = start1 + k * MS

    def send(rollout_id, z, start_ns):
        profiles.publish(convert.encode_joint_trajectory(
            t, z=z, frame_id=rollout_id, stamp=divmod(start_ns, 10**9)))

    send('sim-first', z1, start1)
    send('sim-second', z2, start2)
    first, second = goals.status('sim-first'), goals.status('sim-second')
    assert first.status == RolloutStatus.STATUS_PREEMPTED and 'hand-over' in first.message
    assert first.samples == k + 1
    assert second.status == RolloutStatus.STATUS_DONE, second.message
    got_stamps, got = movement(goals, ['sim-first', 'sim-second'])
    assert got_stamps[0] == start1 and got_stamps[k + 1] == start2
    # What the arm did between the last sample before start1 and start1: held its torque.
    hold = simulate(Arm(), x0, np.array([0.0, (start1 - last.stamp_ns) / 1e9]),
                    np.tile(x0[4:], (2, 1)))
    run1 = simulate(Arm(), hold.states[-1], t[:k + 1], z1[:k + 1])
    run2 = simulate(Arm(), run1.states[-1], t, z2)
    np.testing.assert_allclose(got, np.vstack([run1.states, run2.states]), rtol=0, atol=1e-9)
    check_smooth(got_stamps, got)
    # Refused: a start already past, and a first torque that is not the arm's.
    send('sim-past', np.tile(got[-1, 4:], (t.size, 1)), start2)
    refused = goals.status('sim-past')
    assert refused.status == RolloutStatus.STATUS_REJECTED and 'already past' in refused.message
    send('sim-jump', np.tile(got[-1, 4:] + 0.01, (t.size, 1)), goals.arm_time_ns() + 200 * MS)
    refused = goals.status('sim-jump')
    assert refused.status == RolloutStatus.STATUS_REJECTED and 'differs' in refused.message
    goals.node.destroy_publisher(profiles)


def test_a_goal_without_a_simulator_is_refused_with_a_reason(goals):
    assert goals.sim.stop(timeout=10.0) == 0, goals.sim.describe()
    goal_id = goals.send(A)
    answer = goals.result(goal_id)
    assert answer.status == PlanResult.STATUS_INTERNAL_ERROR
    assert 'no arm to move' in answer.message
    goals.wait_log(f'{goal_id}: .*is the simulator running\\? The goal is not planned')
