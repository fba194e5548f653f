# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
``mtc-replay BAG``: republish a recording with its original timing.

Every message is published as the bytes that were recorded (raw CDR), on its recorded topic,
with the QoS its publishers offered, at the time offset it was received with (divided by
``--rate``). ``/clock`` (rosgraph_msgs/Clock) carries the bag's time, so nodes started with
``use_sim_time:=true`` follow the recording.

Examples
--------
::

    mtc-replay runs/rosbag2_2026_12_13-10_00_00
    mtc-replay BAG --rate 0.5 --topics /hand_position /plan_result --start-offset 2.0 --loop

"""

import argparse
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
import yaml

from mtc_planner.bag.reader import bag_info, iter_messages
from mtc_planner.ros.bag_io import message_class, offer_qos
from mtc_planner.ros.dds_env import use_project_profile
from mtc_planner.ros.runner import stop_on_sigint

__all__ = ['main', 'replay_schedule']

# The last stretch before a message's due time is waited for by polling the clock, because
# sleep() may overshoot by a scheduler tick.
_SPIN_WAIT_NS = 1_000_000
# Seconds at most to wait for reliable subscribers to acknowledge the last messages.
_ACK_TIMEOUT = 1.0


def replay_schedule(log_times, rate=1.0, start_offset=0.0):
    """
    Return when each message is due, relative to the start of the replay.

    Parameters
    ----------
    log_times : sequence of int
        Receive times of the messages in replay order, ns, shape (N,).
    rate : float, optional
        Speed factor (2 plays twice as fast).
    start_offset : float, optional
        Seconds of the recording skipped from its first message.

    Returns
    -------
    begin : int
        Recording time at which the replay starts (first message plus the offset), ns.
    schedule : list of (int, int)
        ``(index, due)`` for the messages at or after `begin`: the index into `log_times`
        and the due time in ns after the replay start.

    Raises
    ------
    ValueError
        If `rate` is not positive or `start_offset` is negative.

    """
    if not rate > 0:
        raise ValueError(f'rate must be positive, got {rate}')
    if not start_offset >= 0:
        raise ValueError(f'start_offset must be >= 0, got {start_offset}')
    if not log_times:
        return 0, []
    begin = min(log_times) + int(round(start_offset * 1e9))
    return begin, [(index, int((stamp - begin) / rate)) for index, stamp in enumerate(log_times)
                   if stamp >= begin]


def _parse(argv):
    parser = argparse.ArgumentParser(
        prog='mtc-replay', description='Republish a recording (rosbag2 MCAP folder or file) '
        'with its original timing.')
    parser.add_argument('bag', help='bag folder or .mcap file')
    parser.add_argument('--rate', type=float, default=1.0,
                        help='speed factor (default 1: original timing)')
    parser.add_argument('--loop', action='store_true', help='replay again and again')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC',
                        help='replay only these topics (default all)')
    parser.add_argument('--start-offset', type=float, default=0.0, metavar='SECONDS',
                        help='skip this much of the recording from its first message')
    parser.add_argument('--clock', type=float, default=100.0, metavar='HZ',
                        help='/clock publication rate, Hz (0: no /clock)')
    parser.add_argument('--qos-depth', type=int, default=100,
                        help='keep-last depth of the replay publishers')
    parser.add_argument('--wait-for-subscribers', action='store_true',
                        help='start only once every replayed topic has a subscriber')
    parser.add_argument('--wait-timeout', type=float, default=30.0, metavar='SECONDS',
                        help='give up waiting for subscribers after this long')
    parser.add_argument('--delay', type=float, default=0.0, metavar='SECONDS',
                        help='wait this long before the first message (after the subscribers '
                        'have been seen), so that their side of discovery completes too')
    args, ros_args = parser.parse_known_args(argv)
    if not args.rate > 0:
        parser.error(f'--rate must be positive, got {args.rate}')
    if args.start_offset < 0:
        parser.error(f'--start-offset must be >= 0, got {args.start_offset}')
    if args.clock < 0:
        parser.error(f'--clock must be >= 0, got {args.clock}')
    if args.delay < 0:
        parser.error(f'--delay must be >= 0, got {args.delay}')
    if args.qos_depth < 1:
        parser.error(f'--qos-depth must be positive, got {args.qos_depth}')
    return args, ros_args


def _wait_until(deadline_ns):
    """Sleep until the monotonic clock reaches `deadline_ns`."""
    while True:
        remaining = deadline_ns - time.monotonic_ns()
        if remaining <= 0:
            return
        if remaining > _SPIN_WAIT_NS:
            time.sleep((remaining - _SPIN_WAIT_NS) / 1e9)


class _Replayer:
    """Publishers for the recorded topics and the /clock, and the timed publication loop."""

    def __init__(self, node, info, messages, args):
        self._node = node
        self._args = args
        self._publishers = {}
        for topic in sorted({message.topic for message in messages}):
            topic_info = info.topic(topic)
            try:
                message_type = message_class(topic_info.type)
            except LookupError as error:
                node.get_logger().warning(f'not replaying {topic}: {error}')
                continue
            profiles = yaml.safe_load(topic_info.offered_qos_profiles or '[]') or []
            self._publishers[topic] = node.create_publisher(
                message_type, topic, offer_qos(profiles, args.qos_depth))
        self._messages = [message for message in messages if message.topic in self._publishers]
        self._clock = node.create_publisher(Clock, '/clock', QoSProfile(depth=10)) \
            if args.clock > 0 else None

    def wait_for_subscribers(self, timeout):
        deadline = time.monotonic() + timeout
        while any(publisher.get_subscription_count() == 0
                  for publisher in self._publishers.values()):
            if time.monotonic() > deadline:
                missing = [topic for topic, publisher in self._publishers.items()
                           if publisher.get_subscription_count() == 0]
                raise TimeoutError(f'no subscriber on {missing} after {timeout} s')
            rclpy.spin_once(self._node, timeout_sec=0.02)

    def _publish_clock(self, bag_time_ns):
        stamp = Clock()
        stamp.clock.sec, stamp.clock.nanosec = divmod(int(bag_time_ns), 1_000_000_000)
        self._clock.publish(stamp)

    def play_once(self):
        """Publish every message once at its due time; return how many were published."""
        bag_begin, schedule = replay_schedule(
            [message.log_time for message in self._messages], self._args.rate,
            self._args.start_offset)
        if not schedule:
            return 0
        clock_step = int(1e9 / self._args.clock) if self._clock else None
        start = time.monotonic_ns()
        next_clock = 0
        for index, due in schedule:
            while clock_step is not None and next_clock <= due:
                _wait_until(start + next_clock)
                self._publish_clock(bag_begin + next_clock * self._args.rate)
                next_clock += clock_step
            _wait_until(start + due)
            message = self._messages[index]
            self._publishers[message.topic].publish(message.data)
        return len(schedule)

    def wait_for_acknowledgements(self, timeout):
        """Wait until reliable subscribers acknowledged everything, `timeout` s at most."""
        deadline = time.monotonic() + timeout
        for publisher in self._publishers.values():
            remaining = max(0.0, deadline - time.monotonic())
            publisher.wait_for_all_acked(Duration(nanoseconds=int(remaining * 1e9)))


def main(argv=None):
    """
    Replay a bag; see the module docstring and ``mtc-replay --help``.

    Parameters
    ----------
    argv : list of str, optional
        Arguments after the program name (ROS arguments may follow ``--ros-args``); default
        ``sys.argv[1:]``.

    Returns
    -------
    int
        0 when the replay ended or was interrupted, 1 when the bag cannot be read or the
        subscribers awaited did not come (topics whose type is not installed are skipped with
        a warning).

    """
    args, ros_args = _parse(sys.argv[1:] if argv is None else argv)
    try:
        info = bag_info(args.bag)
        wanted = None if not args.topics else \
            [topic if topic.startswith('/') else '/' + topic for topic in args.topics]
        messages = sorted(iter_messages(args.bag, wanted, decode=False),
                          key=lambda message: message.log_time)
    except (OSError, ValueError) as error:
        print(f'mtc-replay: cannot read {args.bag}: {error}', file=sys.stderr)
        return 1

    use_project_profile()
    stop_on_sigint()
    rclpy.init(args=['mtc-replay', *ros_args])
    node = rclpy.create_node('replay')
    try:
        replayer = _Replayer(node, info, messages, args)
        if args.wait_for_subscribers:
            replayer.wait_for_subscribers(args.wait_timeout)
        time.sleep(args.delay)
        while True:
            count = replayer.play_once()
            node.get_logger().info(f'replayed {count} messages')
            if not args.loop or count == 0:
                break
        # Let the last messages reach reliable subscribers before the publishers go away
        # (DDS acknowledges on its heartbeat period, so the wait is bounded).
        replayer.wait_for_acknowledgements(_ACK_TIMEOUT)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except _rclpy.RCLError:
        # A signal shut the context down in the middle of a publish: a clean stop too.
        if rclpy.ok():
            raise
    except TimeoutError as error:
        print(f'mtc-replay: {error}', file=sys.stderr)
        return 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
