# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The process life of a node (``mtc_planner.ros.runner``): the stop watchdog and SIGINT.

Each test runs a small program in a process of its own, since both act on the process: the
watchdog ends it with ``_exit(0)``, and SIGINT goes to the whole process.
"""

import signal
import subprocess
import sys
import textwrap
import time

import pytest

pytestmark = pytest.mark.ros

# The watchdog must fire while the main thread holds the GIL in a C call (a hang inside a ROS
# call): ctypes.PyDLL calls keep the GIL, so libc's sleep here blocks every Python thread.
WATCHDOG = textwrap.dedent('''
    import ctypes, sys, time
    from mtc_planner.ros import runner
    assert runner._arm_stop_watchdog(float(sys.argv[1]))
    print('armed', flush=True)
    ctypes.PyDLL(None).sleep(20)
    print('the watchdog did not fire', flush=True)
    sys.exit(3)
''')

# A node whose callbacks take long: SIGINT must end the spin between two of them (an
# ExternalShutdownException there), never as a KeyboardInterrupt inside one.
BUSY_NODE = textwrap.dedent('''
    import sys, time
    import rclpy
    from mtc_planner.ros import runner

    state = {'inside': False, 'broken': False}

    def busy():
        state['inside'] = True
        try:
            deadline = time.monotonic() + 0.05
            while time.monotonic() < deadline:
                pass
        except KeyboardInterrupt:
            state['broken'] = True
            raise
        state['inside'] = False

    def make():
        node = rclpy.create_node('busy_node')
        node.create_timer(0.001, busy)
        node.create_timer(0.5, lambda: print('spinning', flush=True))
        return node

    def stop(node):
        print('interrupted inside a callback' if state['broken'] else 'stopped between '
              'callbacks', flush=True)

    sys.exit(runner.run_node('busy_node', make, ['busy_node'], stop=stop))
''')


def test_the_watchdog_ends_the_process_with_0_while_the_gil_is_held(ros_env):
    proc = subprocess.Popen([sys.executable, '-c', WATCHDOG, '0.5'], env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == 'armed'
    armed = time.monotonic()
    out, err = proc.communicate(timeout=30)
    elapsed = time.monotonic() - armed
    assert proc.returncode == 0 and 'did not fire' not in out, out + err
    # It fires after its delay, and well before the 20 s the program would block.
    assert 0.3 < elapsed < 10.0, elapsed


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_a_signal_stops_a_node_between_callbacks(ros_env, signum):
    proc = subprocess.Popen([sys.executable, '-c', BUSY_NODE], env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == 'spinning', proc.stderr.read()
        # Most of the node's time is inside a 50 ms callback: a KeyboardInterrupt would land
        # there.
        proc.send_signal(signum)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, out + err
    assert 'stopped between callbacks' in out, out + err
