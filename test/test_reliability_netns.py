# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The system spread over "hosts": nodes in network namespaces of the test's own, over DDS.

The test makes one namespace per host (planner, simulator, learning controller, client)
and a hub namespace holding a bridge, each host joined to it by a veth pair, with addresses
in 10.213.0.0/24 that exist only inside these namespaces; nothing is routed to the test's own
network. DDS discovers
over that subnet (``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``) and carries data over UDP only
(``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``: the namespaces share /dev/shm, and shared memory would
bypass the link). The namespaces are deleted afterwards whatever happens. Where they cannot
be made (not root, no ``ip``), the tests skip with that reason.

The network and the three nodes are the module's: they start at once, side by side, and every
test leaves them as it found them (the cut link is put back up). A learning run crosses the
link too when the learning controller is installed; it reads each rollout from the
simulator's ``executed_trajectory``, the measurement the simulator's documentation gives for
a simulator running as fast as possible (its every-step ``joint_states`` stream outruns a
Python subscriber, and here it would also cross a UDP link).
"""

import importlib.util
import json
import os
from pathlib import Path
import subprocess
import sys
import time

import pytest

from bench.netns import Network, netns_env, unavailable
from rosutil import ProcessGroup

pytestmark = [pytest.mark.ros, pytest.mark.netns, pytest.mark.slow]

STARTUP = 300.0
MOVE = ['--model', 'min-jerk', '--start', '-0.175', '0.3', '--goal', '0.075', '0.3',
        '--duration', '0.6']


@pytest.fixture(scope='module')
def network(request):
    reason = unavailable()
    if reason:
        pytest.skip(reason)
    net = Network()
    request.addfinalizer(net.delete)
    try:
        net.create()
    except OSError as error:
        pytest.skip(f'cannot make network namespaces here: {error}')
    return net


class Hosts:
    """The module's node processes, one per host, and how to run a program on a host."""

    def __init__(self, network, root):
        self.network = network
        self.group = ProcessGroup(root, netns_env())
        self.env = self.group.env
        self.planner = self._start('planner', 'mtc_planner.ros.planner')
        # As fast as possible: a learning run takes a fraction of a second.
        self.sim = self._start('sim', 'mtc_planner.ros.arm_sim', real_time=False)
        self.ilc = (self._start('ilc', 'mtc_planner.ros.ilc',
                                measurement='executed_trajectory')
                    if importlib.util.find_spec('mtc_planner.ros.ilc') else None)

    def _start(self, host, module, **parameters):
        return self.group.start(self.network.argv(host, self.group.module(module, **parameters)),
                                name=host)

    def describe(self):
        return ''.join(p.describe() for p in self.group.processes)

    def run(self, host, argv, timeout, **kwargs):
        """Run `argv` on `host` to its end; return the CompletedProcess."""
        return subprocess.run(self.network.argv(host, argv), env=self.env, capture_output=True,
                              text=True, timeout=timeout, **kwargs)

    def popen(self, host, argv):
        return subprocess.Popen(self.network.argv(host, argv), env=self.env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.fixture(scope='module')
def hosts(network, tmp_path_factory):
    system = Hosts(network, tmp_path_factory.mktemp('netns'))
    try:
        yield system
    finally:
        system.group.stop_all()


def _request_argv(timeout, *extra):
    return [sys.executable, '-m', 'mtc_planner.cli.request', *MOVE, '--timeout', str(timeout),
            *extra]


@pytest.fixture(scope='module')
def first_answer(hosts, tmp_path_factory):
    """Send the first plan request across the link (its wait covers the planner's start-up)."""
    out = tmp_path_factory.mktemp('netns_answer') / 'answer.json'
    result = hosts.run('client', _request_argv(STARTUP, '--request-id', 'across',
                                               '--output', str(out)), timeout=STARTUP * 2)
    return result, out


# Across the link from the client host: reset the simulator to a state of the probe's own
# (a service call), then read that state back on joint_states (the simulator, idle, publishes
# it again and again).
_PROBE_SIMULATOR = """
import rclpy
from mtc_planner_msgs.srv import ResetArm
from sensor_msgs.msg import JointState
rclpy.init()
node = rclpy.create_node('netns_probe')
got = []
node.create_subscription(JointState, 'joint_states', got.append, 10)
reset = node.create_client(ResetArm, 'reset')
while not reset.service_is_ready():
    rclpy.spin_once(node, timeout_sec=0.05)
future = reset.call_async(ResetArm.Request(position=[0.45, 1.65], velocity=[0.0, 0.0],
                                           effort=[0.0, 0.0]))
rclpy.spin_until_future_complete(node, future)
assert future.result().success, future.result().message
while not any(abs(m.position[0] - 0.45) < 1e-12 for m in got):
    rclpy.spin_once(node, timeout_sec=0.05)
m = next(m for m in got if abs(m.position[0] - 0.45) < 1e-12)
print(m.position[0], m.position[1])
"""


def test_plan_request_and_simulator_across_the_link(hosts, first_answer):
    probe = hosts.popen('client', [sys.executable, '-c', _PROBE_SIMULATOR])
    try:
        result, out = first_answer
        assert result.returncode == 0, result.stderr + hosts.describe()
        answer = json.loads(out.read_text())
        assert answer['request_id'] == 'across' and answer['status'] == 0
        stdout, stderr = probe.communicate(timeout=STARTUP)
    finally:
        if probe.poll() is None:
            probe.kill()
    assert probe.returncode == 0, stderr + hosts.describe()
    assert [float(v) for v in stdout.split()] == pytest.approx([0.45, 1.65], abs=1e-12)


def _has_udp_socket(pid):
    """Return whether process `pid` holds a UDP socket (its DDS participant exists)."""
    try:
        table = Path(f'/proc/{pid}/net/udp').read_text().splitlines()[1:]
        udp = {line.split()[9] for line in table}
        held = {os.readlink(fd) for fd in Path(f'/proc/{pid}/fd').iterdir()}
    except OSError:
        return False
    return any(f'socket:[{inode}]' in held for inode in udp)


# Seconds mtc-request waits for a planner and for each answer in the series. Most answers
# across the link take 5 ms, but series of 60 measured here (2026-12-14, with and without the
# test's Fast DDS profile) had answers of up to 5 s.
SERIES_TIMEOUT = 5.0
# Seconds from the client's DDS participant to the cut, for the client to find the planner.
DISCOVERY = 2.0


def test_cutting_the_link_mid_run_is_reported_not_hung_on(hosts, first_answer):
    result, _ = first_answer
    assert result.returncode == 0, result.stderr + hosts.describe()
    # A long series, one request after each answer; the planner's link goes down meanwhile.
    client = hosts.popen('client', _request_argv(SERIES_TIMEOUT, '--repeat', '100000',
                                                 '--request-id', 'series'))
    try:
        deadline = time.monotonic() + STARTUP
        while not _has_udp_socket(client.pid) and client.poll() is None \
                and time.monotonic() < deadline:
            time.sleep(0.02)
        # Time to discover the planner (a fraction of a second with the test's Fast DDS
        # profile). The client's report tells which it was at the cut: "no answer to" a
        # request sent, i.e. mid-series, or "no planner subscribes" (not found yet).
        try:
            client.wait(timeout=DISCOVERY)
        except subprocess.TimeoutExpired:
            pass
        else:
            pytest.fail('the series ended before the cut: ' + client.communicate()[1])
        hosts.network.cut('planner')
        try:
            _, err = client.communicate(timeout=60)
        finally:
            hosts.network.mend('planner')
    finally:
        if client.poll() is None:
            client.kill()
    assert client.returncode == 5, err  # no answer within --timeout
    assert 'no answer to' in err and 'within' in err, err
    assert hosts.planner.running(), hosts.planner.describe()


_LEARN = """
import rclpy
from mtc_planner_msgs.msg import IlcIteration, PlanRequest
from rclpy.qos import QoSProfile, ReliabilityPolicy
rclpy.init()
node = rclpy.create_node('netns_learner')
qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
ended = []
node.create_subscription(IlcIteration, 'ilc_iteration',
                         lambda r: r.state != r.STATE_RUNNING and ended.append(r), qos)
pub = node.create_publisher(PlanRequest, 'ilc_goal', qos)
while not (pub.get_subscription_count() and node.count_publishers('ilc_iteration')):
    rclpy.spin_once(node, timeout_sec=0.05)
goal = PlanRequest(request_id='across', duration=0.5)
goal.start.x, goal.start.y, goal.goal.x, goal.goal.y = -0.175, 0.3, 0.075, 0.3
pub.publish(goal)
while not ended:
    rclpy.spin_once(node, timeout_sec=0.05)
print(ended[0].state, ended[0].iteration, ended[0].terminal_position_error, ended[0].message)
"""


@pytest.mark.skipif(importlib.util.find_spec('mtc_planner.ros.ilc') is None,
                    reason='the learning controller (mtc_planner.ros.ilc) is not installed')
def test_learning_run_across_the_link(hosts):
    run = hosts.run('client', [sys.executable, '-c', _LEARN], timeout=STARTUP)
    assert run.returncode == 0, run.stderr + hosts.describe()
    state, iteration, error, *message = run.stdout.split()
    assert int(state) == 1, run.stdout + hosts.ilc.describe()  # IlcIteration.STATE_CONVERGED
    assert float(error) < 1e-4 and int(iteration) >= 1, run.stdout


def test_the_benchmark_series_across_namespaces_runs(network):
    """``make bench``'s netns series, short: a planner and a client on hosts of their own."""
    from bench.netns import netns_latency
    out = netns_latency(count=5, warmup=1, timeout=STARTUP)
    assert out['failed'] == 0 and out['round_trip']['count'] == 5, out
    # A round trip over the veth link cannot beat the solve (about 1 ms) nor take seconds.
    assert 0.5 < out['round_trip']['p50_ms'] < 2000, out
