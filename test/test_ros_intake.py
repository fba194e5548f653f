# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Tests of :mod:`mtc_planner.ros.intake`: a subscription that one thread reads outside executors.

Real rclpy over real DDS (a publisher and the subscription in this process's participant).
"""

import threading
import time

import pytest

pytestmark = pytest.mark.ros

WAIT = 30.0


@pytest.fixture
def node(rclpy_context):
    import rclpy

    n = rclpy.create_node('intake_test', context=rclpy_context)
    yield n
    n.destroy_node()


def _wait_matched(pub, timeout=WAIT):
    deadline = time.monotonic() + timeout
    while pub.get_subscription_count() == 0:
        assert time.monotonic() < deadline, 'the subscription never matched'
        time.sleep(0.01)


def _take(intake, count, timeout=WAIT):
    got, deadline = [], time.monotonic() + timeout
    while len(got) < count and time.monotonic() < deadline:
        got += intake.wait(0.1)
    return got


def test_messages_go_to_the_waiting_thread_and_never_to_the_executor(node):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from mtc_planner.ros.intake import ThreadSubscription

    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    intake = ThreadSubscription(node, String, 'intake_topic', qos)
    pub = node.create_publisher(String, 'intake_topic', qos)
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        _wait_matched(pub)
        for k in range(50):
            pub.publish(String(data=f'm{k}'))
        got = _take(intake, 50)
        # The executor spun all along: had it taken one, the callback would have raised in
        # its thread and the message would be missing here.
        assert [m.data for m in got] == [f'm{k}' for k in range(50)]
        assert intake.subscription.topic_name == '/intake_topic'
    finally:
        executor.shutdown()
        spinner.join(10.0)
        intake.destroy()


def test_raw_messages_are_bytes(node):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import String

    from mtc_planner.ros.intake import ThreadSubscription

    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    intake = ThreadSubscription(node, String, 'intake_raw', qos, raw=True)
    pub = node.create_publisher(String, 'intake_raw', qos)
    try:
        _wait_matched(pub)
        pub.publish(String(data='raw'))
        (data,) = _take(intake, 1)
        assert isinstance(data, bytes)
        assert deserialize_message(data, String).data == 'raw'
    finally:
        intake.destroy()


def test_wake_ends_a_wait_without_messages_and_destroy_ends_all(node):
    from rclpy.qos import QoSProfile
    from std_msgs.msg import String

    from mtc_planner.ros.intake import ThreadSubscription

    intake = ThreadSubscription(node, String, 'intake_wake', QoSProfile(depth=10))
    out, started = [], threading.Event()

    def waiter():
        started.set()
        out.append(intake.wait(None))

    thread = threading.Thread(target=waiter, daemon=True)
    thread.start()
    assert started.wait(WAIT)
    time.sleep(0.05)    # let it block (the test checks the wake, not a race with it)
    assert thread.is_alive(), 'wait(None) returned with nothing to return'
    intake.wake()
    thread.join(WAIT)
    assert not thread.is_alive() and out == [[]]
    intake.destroy()
    intake.destroy()    # twice is harmless
    assert intake.wait(None) == [] and intake.take() == []
    intake.wake()       # after destroy: no error
