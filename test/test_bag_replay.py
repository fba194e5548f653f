# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
``mtc-replay`` as a process: every message, in order, with the recorded timing; /clock.

The subscriber is this test process; timing is measured with the receive timestamps DDS puts
on each message, so the test's own executor latency does not count.
"""

import signal
import sys

from geometry_msgs.msg import PointStamped
import numpy as np
import pytest
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from mtc_planner.bag.writer import BagWriter
from mtc_planner.cli.replay import replay_schedule
from mtc_planner.ros.bag_io import (
    message_class,
    offer_qos,
    profile_from_qos,
    qos_from_profile,
    request_qos,
)

TOLERANCE_NS = 5_000_000  # the bound on the inter-message timing error at rate 1
T0 = 1_800_000_000_000_000_000
INFINITE = {'sec': 9223372036, 'nsec': 854775807}
RELIABLE_PROFILE = {'history': 'unknown', 'depth': 0, 'reliability': 'reliable',
                    'durability': 'volatile', 'deadline': INFINITE, 'lifespan': INFINITE,
                    'liveliness': 'automatic', 'liveliness_lease_duration': INFINITE,
                    'avoid_ros_namespace_conventions': False}
RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def make_bag(directory, count=40, seed=3):
    """Write /replay_a (every message) and /replay_b (every 4th) at irregular intervals."""
    rng = np.random.default_rng(seed)
    stamps = T0 + np.concatenate([[0], np.cumsum(rng.uniform(5e6, 60e6, count - 1))]).astype(
        np.int64)
    expected = []
    with BagWriter(directory, 'timed') as bag:
        bag.add_topic('/replay_a', 'std_msgs/msg/String', offered_qos_profiles=[RELIABLE_PROFILE])
        bag.add_topic('/replay_b', 'geometry_msgs/msg/PointStamped',
                      offered_qos_profiles=[RELIABLE_PROFILE])
        for i, stamp in enumerate(stamps.tolist()):
            if i % 4 == 3:
                message = PointStamped()
                message.point.x = float(i)
                bag.write('/replay_b', serialize_message(message), stamp)
                expected.append(('/replay_b', i, stamp))
            else:
                bag.write('/replay_a', serialize_message(String(data=str(i))), stamp)
                expected.append(('/replay_a', i, stamp))
    return bag.path, expected


class _Listener:
    """Subscriptions of the test process that note (topic, index, receive time)."""

    def __init__(self, node):
        self.received = []
        self.clock = []
        node.create_subscription(String, 'replay_a', self._on_a, RELIABLE)
        node.create_subscription(PointStamped, 'replay_b', self._on_b, RELIABLE)
        node.create_subscription(Clock, '/clock', self._on_clock, 100)

    def _on_a(self, message, info):
        self.received.append(('/replay_a', int(message.data), info['received_timestamp']))

    def _on_b(self, message, info):
        self.received.append(('/replay_b', int(message.point.x), info['received_timestamp']))

    def _on_clock(self, message):
        self.clock.append(message.clock.sec * 1_000_000_000 + message.clock.nanosec)


def _timing_error(received, expected, rate=1.0):
    """Return the largest |received interval - recorded interval / rate|, ns."""
    got = np.diff([stamp for _, _, stamp in received]).astype(float)
    wanted = np.diff([stamp for _, _, stamp in expected]).astype(float) / rate
    return float(np.max(np.abs(got - wanted)))


def _replay(ros_processes, bag, *options):
    return ros_processes.start([sys.executable, '-m', 'mtc_planner.cli.replay', str(bag),
                                '--wait-for-subscribers', '--delay', '0.3', *options],
                               name='replay')


@pytest.mark.ros
def test_replay_delivers_every_message_in_order_with_original_timing(
        ros_processes, ros_graph, tmp_path):
    bag, expected = make_bag(tmp_path)
    listener = _Listener(ros_graph.node)
    replay = _replay(ros_processes, bag)
    ros_graph.spin_until(lambda: len(listener.received) >= len(expected), 'every message')
    assert replay.wait() == 0, replay.describe()
    received = sorted(listener.received, key=lambda item: item[2])
    assert [(t, i) for t, i, _ in received] == [(t, i) for t, i, _ in expected]
    error = _timing_error(received, expected)
    assert error <= TOLERANCE_NS, f'largest interval error {error / 1e6:.2f} ms'
    # /clock carries bag time over the replayed span, increasing.
    clock = listener.clock
    assert len(clock) > 20 and np.all(np.diff(clock) > 0)
    assert T0 <= clock[0] and clock[-1] <= expected[-1][2]


@pytest.mark.ros
def test_rate_topics_offset_and_loop(ros_processes, ros_graph, tmp_path):
    bag, expected = make_bag(tmp_path)
    offset = 0.4
    kept = [e for e in expected if e[0] == '/replay_a' and e[2] >= T0 + offset * 1e9]
    listener = _Listener(ros_graph.node)
    replay = _replay(ros_processes, bag, '--rate', '2', '--topics', 'replay_a',
                     '--start-offset', str(offset), '--loop')
    ros_graph.spin_until(lambda: len(listener.received) >= 2 * len(kept), 'two loops')
    assert replay.stop(signal.SIGINT) == 0, replay.describe()
    first, second = listener.received[:len(kept)], listener.received[len(kept):2 * len(kept)]
    assert [i for _, i, _ in first] == [i for _, i, _ in second] == [i for _, i, _ in kept]
    assert all(topic == '/replay_a' for topic, _, _ in listener.received)
    error = _timing_error(first, kept, rate=2.0)
    assert error <= TOLERANCE_NS, f'largest interval error {error / 1e6:.2f} ms'
    # /clock runs at bag time: twice as fast as the wall clock at rate 2.
    assert len(listener.clock) > 10 and listener.clock[0] >= T0 + offset * 1e9


def test_replay_rejects_bad_options_and_missing_bags(tmp_path, capsys):
    from mtc_planner.cli import replay
    assert replay.main([str(tmp_path / 'missing')]) == 1
    assert 'cannot read' in capsys.readouterr().err
    for bad in (['--rate', '0'], ['--start-offset', '-1'], ['--delay', '-2']):
        with pytest.raises(SystemExit):
            replay.main([str(tmp_path), *bad])


def test_replay_schedule():
    begin, schedule = replay_schedule([10, 20, 40, 80], rate=2.0, start_offset=15e-9)
    assert begin == 25
    assert schedule == [(2, 7), (3, 27)]
    assert replay_schedule([]) == (0, [])
    with pytest.raises(ValueError, match='rate'):
        replay_schedule([1], rate=0)


def test_qos_round_trip_and_adaptation():
    offered = QoSProfile(depth=7, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    profile = profile_from_qos(offered)
    assert profile['history'] == 'keep_last' and profile['depth'] == 7
    assert profile['deadline'] == {'sec': 0, 'nsec': 0}  # unset: the rmw default
    assert qos_from_profile(profile) == offered
    reliable = dict(RELIABLE_PROFILE)
    latched = dict(RELIABLE_PROFILE, durability='transient_local')
    mixed = request_qos([reliable, dict(reliable, reliability='best_effort')], depth=5)
    assert mixed.reliability == ReliabilityPolicy.BEST_EFFORT and mixed.depth == 5
    assert request_qos([latched, latched], 5).durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert request_qos([latched, reliable], 5).durability == DurabilityPolicy.VOLATILE
    assert offer_qos([latched], 9).durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert offer_qos([latched], 9).depth == 9
    fallback = offer_qos([latched, dict(latched, reliability='best_effort')], 9)
    assert (fallback.reliability, fallback.durability) == (ReliabilityPolicy.RELIABLE,
                                                           DurabilityPolicy.VOLATILE)
    with pytest.raises(ValueError, match='reliability'):
        qos_from_profile(dict(reliable, reliability='sometimes'))


def test_message_class_resolves_derived_types():
    from mtc_planner_msgs.action import PlanMovement
    from std_srvs.srv import SetBool
    assert message_class('std_msgs/String') is String
    assert message_class('std_srvs/srv/SetBool_Event') is SetBool.Event
    assert message_class('std_srvs/srv/SetBool_Request') is SetBool.Request
    assert message_class('mtc_planner_msgs/action/PlanMovement_FeedbackMessage') is \
        PlanMovement.Impl.FeedbackMessage
    assert message_class('mtc_planner_msgs/action/PlanMovement_SendGoal_Response') is \
        PlanMovement.Impl.SendGoalService.Response
    assert message_class('mtc_planner_msgs/action/PlanMovement_Goal') is PlanMovement.Goal
    with pytest.raises(LookupError, match='not installed'):
        message_class('no_such_msgs/msg/Thing')
