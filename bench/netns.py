# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Nodes on "hosts" of their own: network namespaces joined by a bridge, and latency across them.

:class:`Network` makes one namespace per host and a hub namespace holding a bridge, each host
joined to it by a veth pair, with addresses in 10.213.0.0/24 that exist only inside these
namespaces; nothing is routed to the machine's own network. DDS discovers over that subnet
(``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``) and carries data over UDP only
(``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``: the namespaces share /dev/shm, and shared memory would
bypass the link); :func:`netns_env` is that environment. It needs root and ``ip``
(iproute2): :func:`unavailable` says why not. ``test/test_reliability_netns.py`` runs the
system across it; :func:`netns_latency` is ``make bench``'s series of issue 15: a planner on
one host, ``count`` sequential torque-change requests from ``mtc_planner.client`` on another.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

from mtc_planner.ros.dds_env import local_ros_env

__all__ = ['HOSTS', 'Network', 'netns_env', 'netns_latency', 'unavailable']

SUBNET = '10.213.0'
HOSTS = ('planner', 'sim', 'ilc', 'client')


def netns_env() -> dict:
    """Return the environment of a node on a host: a random domain, subnet discovery, UDP."""
    return dict(local_ros_env(), ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET',
                FASTDDS_BUILTIN_TRANSPORTS='UDPv4')


def unavailable():
    """Return why namespaces cannot be made here, or None."""
    if shutil.which('ip') is None:
        return 'no ip command (iproute2) to make network namespaces'
    if os.geteuid() != 0:
        return 'network namespaces need root (CAP_SYS_ADMIN)'
    return None


def _ip(*args):
    return subprocess.run(['ip', *args], capture_output=True, text=True, timeout=30)


class Network:
    """Namespaces of the test: one per host and a hub with a bridge."""

    def __init__(self, hosts=HOSTS, tag=None):
        """
        Name the namespaces, links and addresses (nothing is made yet).

        `tag` (default from the pid) keeps them apart from another process's namespaces and
        from another network of this process.
        """
        tag = f'{os.getpid() % 100000}' if tag is None else tag
        self.hub = f'mtc{tag}hub'
        self.names = {host: f'mtc{tag}{host}' for host in hosts}
        self.links = {host: f'v{tag}{k}' for k, host in enumerate(hosts)}
        self.addresses = {host: f'{SUBNET}.{k + 1}' for k, host in enumerate(hosts)}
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

    def mend(self, host):
        """Bring the host's link back up, with its multicast route (gone with the link)."""
        self._run('-n', self.names[host], 'link', 'set', self.links[host], 'up')
        _ip('-n', self.names[host], 'route', 'replace', '224.0.0.0/4', 'dev', self.links[host])

    def delete(self):
        for name in reversed(self.created):
            _ip('netns', 'delete', name)
        self.created = []

    def argv(self, host, argv):
        return ['ip', 'netns', 'exec', self.names[host], *argv]


# The client host's program: sequential requests through PlannerClient, the round trips out
# as JSON. The first request's wait covers discovery across the link and the planner's start.
_CLIENT = """
import json, sys, time
import rclpy
from mtc_planner.client import PlannerClient
count, warmup, out = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
move = dict(start=(0.15, 0.5), goal=(0.15, 0.3), duration=0.5, sample_period=1e-3,
            model='min-torque-change')
rclpy.init()
node = rclpy.create_node('netns_latency_client')
client = PlannerClient(node)
client.wait_until_ready(300.0)
client.plan(timeout=300.0, **move)
trips, failed = [], 0
for k in range(warmup + count):
    answer = client.plan(timeout=30.0, **move)
    if not answer.ok:
        failed += 1
    elif k >= warmup:
        trips.append(answer.round_trip)
json.dump({'trips': trips, 'failed': failed}, open(out, 'w'))
client.destroy()
node.destroy_node()
rclpy.try_shutdown()
"""


def netns_latency(count: int = 300, warmup: int = 20, timeout: float = 600.0) -> dict:
    """
    Measure sequential torque-change requests across the link between two namespaces.

    Parameters
    ----------
    count : int
        Timed requests, after `warmup` untimed ones.
    warmup : int
        Requests sent first, not timed.
    timeout : float
        Seconds the client may take in all.

    Returns
    -------
    dict
        ``round_trip`` (p50/p90/p99/max ms and count, from ``PlannerClient.plan``),
        ``failed`` answers and ``transport``; or ``skipped`` with the reason.

    """
    reason = unavailable()
    if reason:
        return {'skipped': reason}
    net = Network(hosts=('planner', 'client'), tag=f'{os.getpid() % 10000}b')
    env = netns_env()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env['PYTHONPATH'] = os.pathsep.join(p for p in (root, env.get('PYTHONPATH', '')) if p)
    planner = None
    try:
        net.create()
        with tempfile.TemporaryDirectory(prefix='mtc-netns-') as tmp:
            log = open(os.path.join(tmp, 'planner.log'), 'wb')
            planner = subprocess.Popen(
                net.argv('planner', [sys.executable, '-m', 'mtc_planner.ros.planner']),
                env=env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
            log.close()
            out = os.path.join(tmp, 'trips.json')
            client = subprocess.run(
                net.argv('client', [sys.executable, '-c', _CLIENT, str(count), str(warmup),
                                    out]),
                env=env, capture_output=True, text=True, timeout=timeout)
            if client.returncode != 0:
                raise RuntimeError(f'netns client exited {client.returncode}:\n'
                                   f'{client.stderr[-2000:]}')
            with open(out) as stream:
                doc = json.load(stream)
    finally:
        if planner is not None:
            planner.terminate()
            try:
                planner.wait(timeout=10.0)
            except subprocess.TimeoutExpired:
                planner.kill()
                planner.wait()
        net.delete()
    trips = np.asarray(doc['trips']) * 1e3
    stats = {f'p{q}_ms': float(np.percentile(trips, q)) for q in (50, 90, 99)}
    return {'round_trip': stats | {'max_ms': float(trips.max()), 'count': int(trips.size)},
            'failed': doc['failed'], 'transport': 'UDPv4 over a veth bridge',
            'measured_at': time.strftime('%Y-%m-%dT%H:%M:%S%z')}
