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

``python repair_probe.py --reader N`` is the reader: it prints ``ready`` once subscribed and
``done`` once it has N samples.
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
    """Count samples; report once subscribed and once `count` have come."""
    rclpy.init()
    node = rclpy.create_node('repair_probe_reader')
    received = [0]

    def on_sample(_data):
        received[0] += 1
        if received[0] == count:
            print('done', flush=True)

    node.create_subscription(JointState, TOPIC, on_sample, QOS, raw=True)
    print('ready', flush=True)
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
        while pub.get_subscription_count() < 1 or node.count_publishers(TOPIC) < 1:
            if time.monotonic() > deadline:
                raise RuntimeError('the reader did not match')
            rclpy.spin_once(node, timeout_sec=0.05)
        # Matched on this side; the reader's side matches on the same discovery exchange,
        # and a sample it has not matched for yet is repaired like any other.
        os.kill(proc.pid, signal.SIGSTOP)
        msg = JointState(name=['shoulder', 'elbow'], position=[0.0, 1.0])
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
