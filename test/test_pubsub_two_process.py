# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""A PlanRequest crosses real DDS from one process to another."""

import subprocess
import sys
import textwrap
import time

import pytest

pytestmark = pytest.mark.ros

PUBLISHER = textwrap.dedent('''
    import sys, time
    import rclpy
    from geometry_msgs.msg import Point
    from mtc_planner_msgs.msg import PlanRequest

    rclpy.init()
    node = rclpy.create_node('plan_request_publisher')
    pub = node.create_publisher(PlanRequest, 'plan_request', 10)
    deadline = time.monotonic() + 30.0
    while pub.get_subscription_count() == 0:
        if time.monotonic() > deadline:
            sys.exit(3)
        rclpy.spin_once(node, timeout_sec=0.05)
    msg = PlanRequest(request_id='two-process', model=PlanRequest.MODEL_MIN_TORQUE_CHANGE,
                      start=Point(x=0.1, y=0.2), goal=Point(x=-0.15, y=0.45),
                      via_points=[Point(x=0.05, y=0.4)], duration=0.5,
                      spring_stiffness=70.0, payload_mass=0.5)
    # Publish until the subscriber acknowledges by going away, bounded in time.
    while pub.get_subscription_count() > 0 and time.monotonic() < deadline:
        pub.publish(msg)
        rclpy.spin_once(node, timeout_sec=0.1)
    node.destroy_node()
    rclpy.shutdown()
''')


def test_plan_request_between_processes(rclpy_context, ros_env):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from mtc_planner_msgs.msg import PlanRequest

    proc = subprocess.Popen([sys.executable, '-c', PUBLISHER], env=ros_env)
    try:
        node = rclpy.create_node('plan_request_listener', context=rclpy_context)
        executor = SingleThreadedExecutor(context=rclpy_context)
        executor.add_node(node)
        received = []
        sub = node.create_subscription(PlanRequest, 'plan_request', received.append, 10)
        deadline = time.monotonic() + 30.0
        while not received and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        node.destroy_subscription(sub)
        node.destroy_node()
        executor.shutdown()
        assert received, 'no PlanRequest arrived from the publisher process'
        msg = received[0]
        assert msg.request_id == 'two-process'
        assert msg.model == 'min-torque-change'
        assert (msg.start.x, msg.start.y, msg.goal.x, msg.goal.y) == (0.1, 0.2, -0.15, 0.45)
        assert [(p.x, p.y) for p in msg.via_points] == [(0.05, 0.4)]
        assert (msg.duration, msg.spring_stiffness, msg.payload_mass) == (0.5, 70.0, 0.5)
        assert proc.wait(timeout=30) == 0
    finally:
        if proc.poll() is None:
            proc.terminate()
            proc.wait(timeout=10)
