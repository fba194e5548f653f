# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
How long a reliable stream takes to repair the samples a lagging reader's transport dropped.

``python repair_probe.py N`` starts a reader process, matches a reliable writer of
``sensor_msgs/JointState`` to it, stops the reader (SIGSTOP), writes N samples, lets it go
on (SIGCONT) and prints the seconds until the reader has all N. Over shared memory a stopped
reader's port queue holds 512 samples, so with N well above that the rest are dropped and
come only when a heartbeat of the writer makes the reader ask for them: the time measures
the writers' heartbeat period (Fast DDS's default 3 s; the package profile's 0.1 s). Both
processes take the Fast DDS profile and the domain from the environment.

``python repair_probe.py --reader N`` is the reader: it prints ``ready`` once subscribed,
``matched`` once it has matched the writer, ``first`` at the writer's first sample (sent
before the reader is stopped) and ``done`` once it has the N after it.
"""

import os
import signal
import subprocess
import sys
import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

TOPIC = 'repair_probe'
# Both histories hold every sample, so nothing is lost for good: only delayed.
QOS = QoSProfile(depth=10_000, reliability=ReliabilityPolicy.RELIABLE)
MATCH_TIMEOUT = 30.0


def reader(count):
    """Count samples; report once subscribed, once matched, at the first and at the last."""
    rclpy.init()
    node = rclpy.create_node('repair_probe_reader')
    received = [0]

    def on_sample(_data):
        received[0] += 1
        if received[0] in (1, count + 1):
            print('first' if received[0] == 1 else 'done', flush=True)

    sub = node.create_subscription(JointState, TOPIC, on_sample, QOS, raw=True)
    print('ready', flush=True)

    def matched():
        if sub.get_publisher_count() >= 1:
            print('matched', flush=True)
            timer.cancel()

    timer = node.create_timer(0.02, matched)
    rclpy.spin(node)


def writer(count):
    """Return the seconds from the reader's continuing to its having all `count` samples."""
    proc = subprocess.Popen([sys.executable, __file__, '--reader', str(count)],
                            stdout=subprocess.PIPE, text=True)
    try:
        if proc.stdout.readline().strip() != 'ready':
            raise RuntimeError('the reader did not start')
        rclpy.init()
        node = rclpy.create_node('repair_probe_writer')
        pub = node.create_publisher(JointState, TOPIC, QOS)
        deadline = time.monotonic() + MATCH_TIMEOUT
        while pub.get_subscription_count() < 1:
            if time.monotonic() > deadline:
                raise RuntimeError('the reader did not match')
            time.sleep(0.02)
        # Both sides matched and one sample delivered before the reader stops. A reader
        # that matches the writer only after it goes on asks for everything at once (its
        # first acknowledgement), without a heartbeat: one CI run measured 0.31 s so with
        # Fast DDS's 3 s period.
        if proc.stdout.readline().strip() != 'matched':
            raise RuntimeError('the reader did not match the writer')
        msg = JointState(name=['shoulder', 'elbow'], position=[0.0, 1.0])
        pub.publish(msg)
        if proc.stdout.readline().strip() != 'first':
            raise RuntimeError('the reader did not receive the first sample')
        os.kill(proc.pid, signal.SIGSTOP)
        for _ in range(count):
            pub.publish(msg)
        start = time.monotonic()
        os.kill(proc.pid, signal.SIGCONT)
        if proc.stdout.readline().strip() != 'done':
            raise RuntimeError('the reader ended before it had every sample')
        return time.monotonic() - start
    finally:
        proc.kill()
        proc.wait()


if __name__ == '__main__':
    if sys.argv[1] == '--reader':
        reader(int(sys.argv[2]))
    else:
        print(f'{writer(int(sys.argv[1])):.3f}')
