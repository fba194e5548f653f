# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Helpers for tests that run real ROS 2 processes: start them, wait on the graph, stop them.

In the spirit of launch_testing (which has no wheel here): processes are started from a
fixture, readiness is awaited on the ROS graph (a node, a topic's publishers, a service, a
message), never with fixed sleeps, and exit codes are checked after a SIGINT.

The fixtures ``ros_processes`` and ``ros_graph`` (declared in conftest.py) give a
:class:`ProcessGroup` and a :class:`Graph`::

    def test_recorder_records(ros_processes, ros_graph, tmp_path):
        recorder = ros_processes.start(
            ros_processes.module('mtc_planner.ros.recorder', output_dir=str(tmp_path)))
        ros_graph.wait_for_node('recorder')
        status = ros_graph.wait_for_message(RecorderStatus, 'recorder_status',
                                            lambda s: s.state == s.STATE_RECORDING)
        ...
        assert recorder.stop() == 0          # SIGINT, then the exit code

Every process gets the session's environment (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and
the session's random ``ROS_DOMAIN_ID``, set by conftest.py) and writes its stdout and stderr to
a log file, quoted in assertion messages. Processes still running at the end of a test are
stopped with SIGINT, then SIGKILL; conftest.py removes the Fast DDS shared-memory files that
killed processes leave in /dev/shm at the end of the session.
"""

import os
from pathlib import Path
import signal
import subprocess
import sys
import time

__all__ = ['DEFAULT_TIMEOUT', 'Graph', 'ProcessGroup', 'RosHarness', 'RosProcess',
           'real_time_priority', 'ros_arguments']

#: Seconds a wait gives up after (process start, discovery and first message included).
DEFAULT_TIMEOUT = 30.0
#: Seconds between two looks at the graph while waiting.
_POLL = 0.02


def ros_arguments(node_name=None, **parameters):
    """
    Return ``--ros-args`` command-line arguments setting a node name and parameters.

    Parameters
    ----------
    node_name : str, optional
        Remaps the node name (``-r __node:=NAME``).
    **parameters
        ``-p name:=value`` for each; lists become YAML lists, bools ``true``/``false``.

    Returns
    -------
    list of str
        Empty when nothing is set.

    """
    args = []
    if node_name:
        args += ['-r', f'__node:={node_name}']
    for name, value in parameters.items():
        args += ['-p', f'{name}:={_yaml_value(value)}']
    return ['--ros-args', *args] if args else []


def _yaml_value(value):
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(_yaml_value(item) for item in value) + ']'
    if isinstance(value, str):
        return "'" + value.replace("'", "''") + "'"
    return repr(value)


def real_time_priority():
    """
    Give the calling process real-time (SCHED_FIFO) priority, or at least nice -10.

    Use it as ``preexec_fn`` of a process whose timing a test measures: the machine's cores
    are shared with other jobs, which can keep a process off the CPU for several milliseconds.
    Where neither is allowed (not root), the process runs as it is.
    """
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
    except (OSError, AttributeError):
        try:
            os.nice(-10)
        except OSError:
            pass


class RosProcess:
    """
    One child process, with its log, signals and exit code.

    Parameters
    ----------
    argv : list of str
        Command line.
    env : dict
        Environment.
    log_path : pathlib.Path
        File receiving stdout and stderr.
    name : str
        Label used in messages.
    **popen_kwargs
        Passed to :class:`subprocess.Popen` (``cwd``, ``preexec_fn``...).

    """

    def __init__(self, argv, env, log_path, name, **popen_kwargs):
        self.argv = list(argv)
        self.name = name
        # Set once the test asks the process to end, so that its exit is not a failure.
        self.stopping = False
        self.log_path = Path(log_path)
        with open(self.log_path, 'wb') as log:
            self._popen = subprocess.Popen(self.argv, env=env, stdout=log,
                                           stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                           **popen_kwargs)

    @property
    def pid(self):
        """Return the process id."""
        return self._popen.pid

    @property
    def returncode(self):
        """Return the exit code, or None while the process runs."""
        return self._popen.poll()

    def running(self):
        """Return whether the process is still running."""
        return self._popen.poll() is None

    def output(self):
        """Return what the process wrote to stdout and stderr so far."""
        return self.log_path.read_text(errors='replace')

    def describe(self):
        """Return the name, command line, state and output, for assertion messages."""
        state = 'running' if self.running() else f'exited with {self.returncode}'
        return f'{self.name} ({" ".join(self.argv)}) {state}; output:\n{self.output()}'

    def died_unexpectedly(self):
        """Return whether the process failed: exited non-zero without the test asking it to."""
        return not self.stopping and self.returncode not in (None, 0)

    def send_signal(self, signum):
        """Send `signum` to the process if it still runs (an ending signal marks it stopping)."""
        if signum in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            self.stopping = True
        if self.running():
            self._popen.send_signal(signum)

    def wait(self, timeout=DEFAULT_TIMEOUT):
        """
        Wait for the process to exit and return its exit code.

        Raises
        ------
        subprocess.TimeoutExpired
            If it still runs after `timeout` seconds.

        """
        return self._popen.wait(timeout=timeout)

    def stop(self, signum=signal.SIGINT, timeout=10.0):
        """
        Ask the process to stop with `signum` and return its exit code.

        A process that has not exited after `timeout` seconds is killed and an AssertionError
        is raised, since a ROS node must stop on SIGINT/SIGTERM.
        """
        self.send_signal(signum)
        try:
            return self._popen.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.kill()
            raise AssertionError(f'{self.name} did not stop within {timeout} s of '
                                 f'{signal.Signals(signum).name}:\n{self.describe()}') from None

    def kill(self):
        """Kill the process with SIGKILL and return its exit code."""
        self.stopping = True
        if self.running():
            self._popen.kill()
        return self._popen.wait(timeout=DEFAULT_TIMEOUT)


class ProcessGroup:
    """
    Start processes for one test and stop whatever is left of them afterwards.

    Parameters
    ----------
    log_dir : pathlib.Path
        Folder for the processes' log files.
    env : dict
        Environment given to every process (the session's ROS settings).

    """

    def __init__(self, log_dir, env):
        self.log_dir = Path(log_dir)
        self.env = dict(env)
        self.processes = []

    @staticmethod
    def module(module, *args, node_name=None, **parameters):
        """
        Return the command line running ``python -m module`` with ROS parameters.

        Parameters
        ----------
        module : str
            Module with a ``main``, e.g. ``mtc_planner.ros.recorder``.
        *args : str
            Arguments before the ROS arguments.
        node_name : str, optional
            Node name remap.
        **parameters
            ROS parameters (see :func:`ros_arguments`).

        Returns
        -------
        list of str

        """
        return [sys.executable, '-m', module, *args,
                *ros_arguments(node_name=node_name, **parameters)]

    def start(self, argv, name=None, env=None, **popen_kwargs):
        """
        Start a process; it is stopped at the end of the test if still running.

        Parameters
        ----------
        argv : list of str
            Command line.
        name : str, optional
            Label for messages and the log file; default from the command line.
        env : dict, optional
            Extra environment variables, added to the group's.
        **popen_kwargs
            Passed to :class:`subprocess.Popen`.

        Returns
        -------
        RosProcess

        """
        if name is None:
            name = Path(argv[2] if argv[1:2] == ['-m'] else argv[0]).name
        label = f'{name}-{len(self.processes)}'
        process = RosProcess(argv, {**self.env, **(env or {})}, self.log_dir / f'{label}.log',
                             label, **popen_kwargs)
        self.processes.append(process)
        return process

    def stop_all(self, timeout=10.0):
        """Stop every running process with SIGINT, then SIGKILL those that do not exit."""
        for process in self.processes:
            process.send_signal(signal.SIGINT)
        deadline = time.monotonic() + timeout
        for process in self.processes:
            try:
                process.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                process.kill()


class Graph:
    """
    Look at the ROS graph from the test process and wait for things to appear on it.

    Parameters
    ----------
    node : rclpy.node.Node
        A node of the test process (its context must be initialised).
    executor : rclpy.executors.Executor
        Executor spinning `node` while waiting (delivers messages and service responses).
    processes : iterable of RosProcess, optional
        Processes whose failure (a non-zero exit the test did not ask for) ends a wait
        early, with their output in the error.

    Notes
    -----
    Every ``wait_for_*`` raises TimeoutError naming what it waited for after `timeout`
    seconds, with the output of the processes that died meanwhile.

    """

    def __init__(self, node, executor, processes=()):
        self.node = node
        self.executor = executor
        self.processes = processes

    def spin_until(self, predicate, what, timeout=DEFAULT_TIMEOUT):
        """
        Spin until `predicate()` returns a truthy value, and return that value.

        Parameters
        ----------
        predicate : callable
            Called between spins, without arguments.
        what : str
            Description for the timeout error.
        timeout : float, optional
            Seconds.

        Returns
        -------
        object
            The first truthy result.

        Raises
        ------
        TimeoutError
            After `timeout` seconds, or as soon as a watched process has died.

        """
        deadline = time.monotonic() + timeout
        while True:
            result = predicate()
            if result:
                return result
            dead = [p for p in self.processes if p.died_unexpectedly()]
            if dead or time.monotonic() > deadline:
                reason = 'a process failed' if dead else f'{timeout} s passed'
                details = '\n'.join(p.describe() for p in dead)
                raise TimeoutError(f'waiting for {what}: {reason}\n{details}')
            self.executor.spin_once(timeout_sec=_POLL)

    def _resolve(self, topic):
        return self.node.resolve_topic_name(topic)

    def wait_for_node(self, name, namespace='/', timeout=DEFAULT_TIMEOUT):
        """Wait until a node called `name` (in `namespace`) is on the graph."""
        return self.spin_until(
            lambda: (name, namespace) in self.node.get_node_names_and_namespaces(),
            f'node {namespace.rstrip("/")}/{name}', timeout)

    def wait_for_topic(self, topic, type_name=None, timeout=DEFAULT_TIMEOUT):
        """Wait until `topic` (of `type_name`, if given) is on the graph; return its types."""
        topic = self._resolve(topic)

        def found():
            types = dict(self.node.get_topic_names_and_types()).get(topic)
            if types and (type_name is None or type_name in types):
                return types
            return None

        return self.spin_until(found, f'topic {topic}', timeout)

    def wait_for_publishers(self, topic, count=1, timeout=DEFAULT_TIMEOUT):
        """Wait until `topic` has `count` publishers; return their endpoint infos."""
        topic = self._resolve(topic)
        return self.spin_until(
            lambda: (lambda infos: infos if len(infos) >= count else None)(
                self.node.get_publishers_info_by_topic(topic)),
            f'{count} publisher(s) on {topic}', timeout)

    def wait_for_subscribers(self, topic, count=1, timeout=DEFAULT_TIMEOUT):
        """Wait until `topic` has `count` subscriptions; return their endpoint infos."""
        topic = self._resolve(topic)
        return self.spin_until(
            lambda: (lambda infos: infos if len(infos) >= count else None)(
                self.node.get_subscriptions_info_by_topic(topic)),
            f'{count} subscription(s) on {topic}', timeout)

    def wait_for_service(self, service_type, name, timeout=DEFAULT_TIMEOUT):
        """Wait until service `name` is available; return a client for it."""
        client = self.node.create_client(service_type, name)
        self.spin_until(client.service_is_ready, f'service {name}', timeout)
        return client

    def call(self, service_type, name, request, timeout=DEFAULT_TIMEOUT):
        """
        Call service `name` and return its response.

        Raises
        ------
        TimeoutError
            If the service is not available, or does not answer, within `timeout` s.

        """
        client = self.wait_for_service(service_type, name, timeout)
        future = client.call_async(request)
        try:
            self.spin_until(future.done, f'the answer of {name}', timeout)
            return future.result()
        finally:
            self.node.destroy_client(client)

    def wait_for_message(self, message_type, topic, predicate=None, qos=10,
                         timeout=DEFAULT_TIMEOUT):
        """
        Subscribe to `topic` and return the first message for which `predicate` holds.

        Parameters
        ----------
        message_type : type
            Message class.
        topic : str
            Topic name.
        predicate : callable, optional
            ``predicate(message) -> bool``; default any message.
        qos : int or rclpy.qos.QoSProfile, optional
            Subscription QoS (use transient local to get a latched message).
        timeout : float, optional
            Seconds.

        Returns
        -------
        object
            The message.

        """
        matched = []

        def on_message(message):
            if not matched and (predicate is None or predicate(message)):
                matched.append(message)

        subscription = self.node.create_subscription(message_type, topic, on_message, qos)
        try:
            return self.spin_until(lambda: matched and matched[0],
                                   f'a matching message on {topic}', timeout)
        finally:
            self.node.destroy_subscription(subscription)


class RosHarness:
    """
    A test's node processes and a node of the test process, on a Context of its own.

    Subclasses add the subscriptions and helpers of their test module; :meth:`close` stops
    the processes and shuts the context down.

    Parameters
    ----------
    root : pathlib.Path
        Folder for the processes' logs.
    node_name : str
        Name of the test process's node.
    namespace : str, optional
        Its namespace.

    """

    def __init__(self, root, node_name, namespace=None):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        from mtc_planner.ros.dds_env import local_ros_env

        self.group = ProcessGroup(root, local_ros_env())
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(node_name, namespace=namespace or None,
                                      context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.graph = Graph(self.node, self.executor, self.group.processes)

    def close(self):
        """Stop every process, then the node, executor and context."""
        import rclpy

        self.group.stop_all()
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)
