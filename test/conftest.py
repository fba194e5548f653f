# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Session-wide test set-up: local-only DDS discovery, a domain of our own, numpy state.

The environment is set here, at import, because rclpy reads it when a context is created and
every subprocess a test starts inherits it.
"""

import os
import random

import numpy as np
import pytest

from mtc_planner.ros.dds_env import clean_stale_shm, local_ros_env

# A domain per test session keeps parallel runs on this machine (other developers, CI) apart.
# ROS_DOMAIN_ID set by the caller (the Makefile draws one) is kept, and so is a Fast DDS
# profile of the caller's; otherwise the package's (mtc_planner/ros/fastdds_profile.xml).
os.environ.update(local_ros_env(rng=random.Random()))


@pytest.fixture(autouse=True)
def _restore_numpy_state():
    """Restore numpy's floating-point error handling and print options after every test."""
    err = np.geterr()
    printopts = np.get_printoptions()
    yield
    np.seterr(**err)
    np.set_printoptions(**printopts)


@pytest.fixture
def ros_env():
    """Environment for ROS subprocesses: the session's local-only discovery settings."""
    return local_ros_env()


@pytest.fixture
def rclpy_context():
    """Yield an initialised rclpy context of the test's own, shut down afterwards."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        if context.ok():
            rclpy.shutdown(context=context)


def pytest_sessionfinish(session, exitstatus):
    """Remove Fast DDS shm files left by processes the tests killed on purpose."""
    clean_stale_shm()


@pytest.fixture
def ros_processes(tmp_path, ros_env):
    """
    Start ROS processes for one test (:class:`rosutil.ProcessGroup`); stop them afterwards.

    Logs go to ``tmp_path/logs``; processes still running at teardown get SIGINT, then
    SIGKILL.
    """
    from rosutil import ProcessGroup

    log_dir = tmp_path / 'logs'
    log_dir.mkdir(exist_ok=True)
    group = ProcessGroup(log_dir, ros_env)
    try:
        yield group
    finally:
        group.stop_all()


@pytest.fixture
def ros_graph(rclpy_context, ros_processes):
    """
    Yield a :class:`rosutil.Graph`: a node of the test process to wait on the ROS graph.

    Waits end early, with the output, when a process of ``ros_processes`` fails.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rosutil import Graph

    node = rclpy.create_node('test_graph', context=rclpy_context)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    try:
        yield Graph(node, executor, ros_processes.processes)
    finally:
        executor.shutdown()
        node.destroy_node()
