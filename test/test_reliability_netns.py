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

A learning run crosses the link too when the learning controller is installed.
"""

import importlib.util
import json
import os
import shutil
import subprocess
import sys

import pytest

from rosutil import ProcessGroup

pytestmark = [pytest.mark.ros, pytest.mark.netns, pytest.mark.slow]

SUBNET = '10.213.0'
STARTUP = 300.0
HOSTS = ('planner', 'sim', 'ilc', 'client')
MOVE = ['--model', 'min-jerk', '--start', '-0.175', '0.3', '--goal', '0.075', '0.3',
        '--duration', '0.6']


def _ip(*args):
    return subprocess.run(['ip', *args], capture_output=True, text=True, timeout=30)


class Network:
    """Namespaces of the test: one per host and a hub with a bridge."""

    def __init__(self):
        tag = f'{os.getpid() % 100000}'
        self.hub = f'mtc{tag}hub'
        self.names = {host: f'mtc{tag}{host}' for host in HOSTS}
        self.links = {host: f'v{tag}{k}' for k, host in enumerate(HOSTS)}
        self.addresses = {host: f'{SUBNET}.{k + 1}' for k, host in enumerate(HOSTS)}
        self.created = []

    def _run(self, *args):
        result = _ip(*args)
        if result.returncode != 0:
            raise OSError(f'ip {" ".join(args)}: {result.stderr.strip()}')

    def create(self):
        for name in (self.hub, *self.names.values()):
            self._run('netns', 'add', name)
            self.created.append(name)
        self._run('-n', self.hub, 'link', 'add', 'br0', 'type', 'bridge')
        self._run('-n', self.hub, 'link', 'set', 'br0', 'up')
        for host, ns in self.names.items():
            link = self.links[host]
            self._run('link', 'add', link, 'netns', ns, 'type', 'veth', 'peer', 'name',
                      link + 'b', 'netns', self.hub)
            self._run('-n', self.hub, 'link', 'set', link + 'b', 'master', 'br0', 'up')
            self._run('-n', ns, 'addr', 'add', f'{self.addresses[host]}/24', 'dev', link)
            self._run('-n', ns, 'link', 'set', 'lo', 'up')
            self._run('-n', ns, 'link', 'set', link, 'up', 'multicast', 'on')
            # DDS discovery is multicast: route it to the link, the namespace's only one.
            self._run('-n', ns, 'route', 'add', '224.0.0.0/4', 'dev', link)

    def cut(self, host):
        """Take the host's link down (its cable pulled)."""
        self._run('-n', self.names[host], 'link', 'set', self.links[host], 'down')

    def delete(self):
        for name in reversed(self.created):
            _ip('netns', 'delete', name)
        self.created = []

    def argv(self, host, argv):
        return ['ip', 'netns', 'exec', self.names[host], *argv]


@pytest.fixture
def network(request):
    if shutil.which('ip') is None:
        pytest.skip('no ip command (iproute2) to make network namespaces')
    if os.geteuid() != 0:
        pytest.skip('network namespaces need root (CAP_SYS_ADMIN)')
    net = Network()
    request.addfinalizer(net.delete)
    try:
        net.create()
    except OSError as error:
        pytest.skip(f'cannot make network namespaces here: {error}')
    return net


@pytest.fixture
def hosts(network, tmp_path, ros_env):
    env = dict(ros_env, ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET',
               FASTDDS_BUILTIN_TRANSPORTS='UDPv4')
    group = ProcessGroup(tmp_path, env)
    try:
        yield network, group
    finally:
        group.stop_all()


def _request(network, group, out, timeout, *extra):
    return subprocess.run(
        network.argv('client', [sys.executable, '-m', 'mtc_planner.cli.request', *MOVE,
                                '--timeout', str(timeout), '--output', str(out), *extra]),
        env=group.env, capture_output=True, text=True, timeout=timeout * 3 + STARTUP)


_WAIT_FOR_JOINT_STATES = '''
import sys, rclpy
from sensor_msgs.msg import JointState
rclpy.init()
node = rclpy.create_node('netns_probe')
got = []
node.create_subscription(JointState, 'joint_states', got.append, 10)
while not got:
    rclpy.spin_once(node, timeout_sec=0.1)
print(got[0].position[0], got[0].position[1])
'''


def test_plan_request_and_simulator_across_the_link(hosts, tmp_path):
    network, group = hosts
    planner = group.start(network.argv('planner', group.module('mtc_planner.ros.planner')),
                          name='planner')
    sim = group.start(network.argv('sim', group.module('mtc_planner.ros.arm_sim')),
                      name='arm_sim')
    out = tmp_path / 'answer.json'
    # The first wait covers the planner's start-up (compiled kernels) and discovery.
    result = _request(network, group, out, STARTUP, '--request-id', 'across')
    assert result.returncode == 0, result.stderr + planner.describe()
    answer = json.loads(out.read_text())
    assert answer['request_id'] == 'across' and answer['status'] == 0
    probe = subprocess.run(network.argv('client', [sys.executable, '-c',
                                                   _WAIT_FOR_JOINT_STATES]),
                           env=group.env, capture_output=True, text=True, timeout=120)
    assert probe.returncode == 0, probe.stderr + sim.describe()
    assert [float(v) for v in probe.stdout.split()] == pytest.approx([0.5, 1.7])


def test_cutting_the_link_mid_run_is_reported_not_hung_on(hosts, tmp_path):
    network, group = hosts
    planner = group.start(network.argv('planner', group.module('mtc_planner.ros.planner')),
                          name='planner')
    warm = _request(network, group, tmp_path / 'warm.json', STARTUP)
    assert warm.returncode == 0, warm.stderr + planner.describe()
    # A long series, one request after each answer; the planner's link goes down meanwhile.
    client = subprocess.Popen(
        network.argv('client', [sys.executable, '-m', 'mtc_planner.cli.request', *MOVE,
                                '--timeout', '10', '--repeat', '100000',
                                '--request-id', 'series']),
        env=group.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # A client without a planner gives up after its 10 s timeout: one still running after
        # 12 s has found the planner and is being answered, mid-series.
        with pytest.raises(subprocess.TimeoutExpired):
            client.wait(timeout=12.0)
        network.cut('planner')
        _, err = client.communicate(timeout=60)
    finally:
        if client.poll() is None:
            client.kill()
    assert client.returncode == 5, err  # no answer within --timeout
    assert 'no answer to' in err and 'within' in err, err
    assert planner.running(), planner.describe()


_LEARN = '''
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
while not pub.get_subscription_count():
    rclpy.spin_once(node, timeout_sec=0.1)
goal = PlanRequest(request_id='across', duration=0.5)
goal.start.x, goal.start.y, goal.goal.x, goal.goal.y = -0.175, 0.3, 0.075, 0.3
pub.publish(goal)
while not ended:
    rclpy.spin_once(node, timeout_sec=0.1)
print(ended[0].state, ended[0].iteration, ended[0].terminal_position_error, ended[0].message)
'''


@pytest.mark.skipif(importlib.util.find_spec('mtc_planner.ros.ilc') is None,
                    reason='the learning controller (mtc_planner.ros.ilc) is not installed')
def test_learning_run_across_the_link(hosts):
    network, group = hosts
    sim = group.start(network.argv('sim', group.module('mtc_planner.ros.arm_sim',
                                                       real_time=False)), name='arm_sim')
    ilc = group.start(network.argv('ilc', group.module('mtc_planner.ros.ilc')), name='ilc')
    run = subprocess.run(network.argv('client', [sys.executable, '-c', _LEARN]),
                         env=group.env, capture_output=True, text=True, timeout=STARTUP)
    assert run.returncode == 0, run.stderr + sim.describe() + ilc.describe()
    state, iteration, error, *message = run.stdout.split()
    assert int(state) == 1, run.stdout + ilc.describe()  # IlcIteration.STATE_CONVERGED
    assert float(error) < 1e-4 and int(iteration) >= 1, run.stdout
