# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
``mtc-replay`` as a process: every message, in order, with the recorded timing; /clock.

A listener process subscribes to the replayed topics and notes the receive timestamp DDS puts
on each message, so its own executor latency does not count. The machine's two cores are shared
with other jobs, which can keep a process off the CPU for several milliseconds; the replay and
the listener therefore run with real-time priority where that is allowed (as root), so that
what is measured is the replay's timing rather than the machine's load.
"""

import json
import signal
import sys
import textwrap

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
from rosutil import real_time_priority

# Bounds on the replay's timing, ns, from measurement. Each message's lateness is its receive
# time minus its recorded time (over the rate), less the median of that over the replay, so a
# constant offset (start-up, transport) does not count. Eight runs under load in a warm
# checkout kept every message within 5 ms, but in fresh clones single messages were off by up
# to 11.6 ms, and once the first message of a replay arrived 14 ms late with the next three
# catching up (a first write of a new DDS writer), while the typical error stayed at 1 to 2 ms:
# jitter of the two shared cores, not the replay's timing. So the typical message (median)
# must be within 3 ms, none off by more than 25 ms, and the drift (the median lateness of the
# second half less that of the first, where a wrong rate adds up and single late messages do
# not count) within 10 ms. A replay at a rate 2 % off fails the first, a stall the last.
MEDIAN_TOLERANCE_NS = 3_000_000
WORST_TOLERANCE_NS = 25_000_000
DRIFT_TOLERANCE_NS = 10_000_000
T0 = 1_800_000_000_000_000_000
INFINITE = {'sec': 9223372036, 'nsec': 854775807}
RELIABLE_PROFILE = {'history': 'unknown', 'depth': 0, 'reliability': 'reliable',
                    'durability': 'volatile', 'deadline': INFINITE, 'lifespan': INFINITE,
                    'liveliness': 'automatic', 'liveliness_lease_duration': INFINITE,
                    'avoid_ros_namespace_conventions': False}
RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def make_bag_stamps(count=40, seed=3):
    """Return the bag's log times (ns) and (topic, index, stamp) of each message, in order."""
    rng = np.random.default_rng(seed)
    stamps = T0 + np.concatenate([[0], np.cumsum(rng.uniform(5e6, 60e6, count - 1))]).astype(
        np.int64)
    return stamps, [('/replay_b' if i % 4 == 3 else '/replay_a', i, stamp)
                    for i, stamp in enumerate(stamps.tolist())]


def make_bag(directory, count=40, seed=3):
    """Write /replay_a (every message) and /replay_b (every 4th) at irregular intervals."""
    stamps, _ = make_bag_stamps(count, seed)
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


LISTENER = textwrap.dedent('''
    import json, sys
    import rclpy
    from geometry_msgs.msg import PointStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    count, out = int(sys.argv[1]), sys.argv[2]
    rclpy.init()
    node = rclpy.create_node('replay_listener')
    received, clock = [], []
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(String, 'replay_a', lambda m, i: received.append(
        ['/replay_a', int(m.data), i['received_timestamp']]), qos)
    node.create_subscription(PointStamped, 'replay_b', lambda m, i: received.append(
        ['/replay_b', int(m.point.x), i['received_timestamp']]), qos)
    node.create_subscription(Clock, '/clock', lambda m: clock.append(
        m.clock.sec * 1000000000 + m.clock.nanosec), 100)
    while len(received) < count:
        rclpy.spin_once(node, timeout_sec=0.1)
    with open(out, 'w') as stream:
        json.dump({'received': received, 'clock': clock}, stream)
    node.destroy_node()
    rclpy.try_shutdown()
''')


def _listen(ros_processes, ros_graph, tmp_path, count):
    """Start the listener process and wait until it subscribes; return it and its output."""
    out = tmp_path / 'received.json'
    listener = ros_processes.start([sys.executable, '-c', LISTENER, str(count), str(out)],
                                   name='listener', preexec_fn=real_time_priority)
    ros_graph.wait_for_subscribers('replay_a')
    ros_graph.wait_for_subscribers('replay_b')
    return listener, out


def _results(ros_graph, listener, out):
    ros_graph.spin_until(lambda: not listener.running(), 'the listener to receive everything')
    assert listener.returncode == 0, listener.describe()
    results = json.loads(out.read_text())
    return [tuple(item) for item in results['received']], results['clock']


def _lateness(received, expected, rate=1.0):
    """Return each message's receive time less its recorded time / rate, less the median, ns."""
    got = np.array([stamp for _, _, stamp in received], dtype=float)
    wanted = np.array([stamp for _, _, stamp in expected], dtype=float)
    offset = (got - got[0]) - (wanted - wanted[0]) / rate
    return offset - np.median(offset)


def _check_timing(received, expected, rate=1.0):
    late = _lateness(received, expected, rate)
    worst = int(np.argmax(np.abs(late)))
    half = late.size // 2
    drift = np.median(late[half:]) - np.median(late[:half])
    detail = f'; all (ms): {np.round(late / 1e6, 2).tolist()}'
    assert np.median(np.abs(late)) <= MEDIAN_TOLERANCE_NS, (
        f'the median message is off by {np.median(np.abs(late)) / 1e6:.2f} ms' + detail)
    assert abs(late[worst]) <= WORST_TOLERANCE_NS, (
        f'message {worst} is off by {late[worst] / 1e6:.2f} ms' + detail)
    assert abs(drift) <= DRIFT_TOLERANCE_NS, (
        f'the replay drifts by {drift / 1e6:.2f} ms from its first half to its second' + detail)


def test_timing_check_fails_a_replay_at_the_wrong_rate():
    """The bounds above still catch a wrong rate, no waits, a late message, a stall."""
    _, expected = make_bag_stamps()
    for wrong in (1.02, 1.25, 100.0):
        received = [(t, i, T0 + int((stamp - T0) / wrong)) for t, i, stamp in expected]
        with pytest.raises(AssertionError, match='median message'):
            _check_timing(received, expected)
    _check_timing(list(expected), expected)
    # A stall: every message from the 25th on 12 ms late (each within the worst bound).
    stalled = [(t, i, stamp + 12_000_000 * (i >= 24)) for t, i, stamp in expected]
    with pytest.raises(AssertionError, match='drifts'):
        _check_timing(stalled, expected)
    # One message 30 ms late.
    with pytest.raises(AssertionError, match='message 7 is off'):
        _check_timing([(t, i, stamp + 30_000_000 * (i == 7)) for t, i, stamp in expected],
                      expected)
    # A late first write, as in a fresh clone: the first message 14 ms late, three catching up.
    late_start = np.zeros(len(expected), np.int64)
    late_start[:4] = np.array([14.1, 7.5, 3.2, 0.0]) * 1e6
    _check_timing([(t, i, stamp + int(d)) for (t, i, stamp), d in zip(expected, late_start)],
                  expected)


# --delay: the replay starts once it sees the listener's subscriptions; the listener's side of
# that discovery can lag on a loaded machine, and messages sent before it completes arrive in a
# late burst, so the first message waits a second more.
def _replay(ros_processes, bag, *options, sigint_ignored=False):
    def prepare():
        real_time_priority()
        if sigint_ignored:
            signal.signal(signal.SIGINT, signal.SIG_IGN)

    return ros_processes.start([sys.executable, '-m', 'mtc_planner.cli.replay', str(bag),
                                '--wait-for-subscribers', '--delay', '1.0', *options],
                               name='replay', preexec_fn=prepare)


@pytest.mark.ros
def test_replay_delivers_every_message_in_order_with_original_timing(
        ros_processes, ros_graph, tmp_path):
    bag, expected = make_bag(tmp_path)
    listener, out = _listen(ros_processes, ros_graph, tmp_path, len(expected))
    replay = _replay(ros_processes, bag)
    received, clock = _results(ros_graph, listener, out)
    assert replay.wait() == 0, replay.describe()
    received.sort(key=lambda item: item[2])
    assert [(t, i) for t, i, _ in received] == [(t, i) for t, i, _ in expected]
    _check_timing(received, expected)
    # /clock carries bag time over the replayed span, increasing.
    assert len(clock) > 20 and np.all(np.diff(clock) > 0)
    assert T0 <= clock[0] and clock[-1] <= expected[-1][2]


# 'ignored': started as a shell without job control starts a background job, with SIGINT
# ignored; a SIGINT in the middle of a publish once ended it with exit 1 (a fresh-clone run).
@pytest.mark.ros
@pytest.mark.parametrize('sigint', ['default', 'ignored'])
def test_rate_topics_offset_and_loop(ros_processes, ros_graph, tmp_path, sigint):
    bag, expected = make_bag(tmp_path)
    offset = 0.4
    kept = [e for e in expected if e[0] == '/replay_a' and e[2] >= T0 + offset * 1e9]
    listener, out = _listen(ros_processes, ros_graph, tmp_path, 2 * len(kept))
    replay = _replay(ros_processes, bag, '--rate', '2', '--topics', 'replay_a',
                     '--start-offset', str(offset), '--loop',
                     sigint_ignored=sigint == 'ignored')
    received, clock = _results(ros_graph, listener, out)
    assert replay.stop(signal.SIGINT) == 0, replay.describe()
    first, second = received[:len(kept)], received[len(kept):]
    assert [i for _, i, _ in first] == [i for _, i, _ in second] == [i for _, i, _ in kept]
    assert all(topic == '/replay_a' for topic, _, _ in received)
    _check_timing(first, kept, rate=2.0)
    assert len(clock) > 10 and clock[0] >= T0 + offset * 1e9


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
