# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark of a node's stop: time from SIGINT or SIGTERM to the process's end, and how it ends.

A node must end within 2 s of SIGINT or SIGTERM, with exit code 0. Each stop starts a fresh
node process (the simulator as fast as possible, the busiest stop, or the planner), waits
until its topics are on the graph and a seeded random 0.3 to 1.3 s more, sends the signal
(SIGTERM and SIGINT alternately) and waits up to 6 s. ``busy`` processes spinning on the CPU
load the two cores meanwhile, as the test suite's other jobs do. Reported: the stop times'
distribution, and the stops that ended with another code (an abort shows as -6), that hung
(killed after 6 s) or took longer than 2 s.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import numpy as np

from bench.ros_bench import RosSession, _percentiles

__all__ = ['stop_times']

_BUDGET_S = 2.0
_HANG_S = 6.0
_NODES = {'arm_sim': ('mtc_planner.ros.arm_sim', {'real_time': False}, 'joint_states'),
          'planner': ('mtc_planner.ros.planner', {}, 'plan_result')}


def stop_times(stops: int = 40, node: str = 'arm_sim', busy: int = 2, seed: int = 0) -> dict:
    """
    Start and stop a node `stops` times; return the stop times and the bad endings.

    Parameters
    ----------
    stops : int
        Number of node processes started and stopped.
    node : {'arm_sim', 'planner'}
        Which node.
    busy : int
        Processes spinning on the CPU meanwhile.
    seed : int
        Seed of the waits before the signals.

    Returns
    -------
    dict
        ``node``, ``busy``, ``stops``, ``time`` (p50/p99/min/max ms of the stops that ended),
        ``over_budget`` (ended after more than 2 s), ``hung`` (killed after 6 s) and
        ``bad_exit`` (a list of the other exit codes, with the process's last output).

    """
    module, parameters, topic = _NODES[node]
    rng = np.random.default_rng(seed)
    loaders = [subprocess.Popen([sys.executable, '-c', 'while True: pass'])
               for _ in range(busy)]
    times, over, hung, bad = [], 0, 0, []
    try:
        with RosSession() as ros:
            for k in range(stops):
                proc = ros.start(module, **parameters)
                ros.spin_until(lambda: ros.node.count_publishers(topic) > 0,
                               f'{node} on {topic}', 300.0)
                time.sleep(float(rng.uniform(0.3, 1.3)))
                signum = signal.SIGTERM if k % 2 == 0 else signal.SIGINT
                t0 = time.monotonic()
                proc.send_signal(signum)
                try:
                    code = proc.wait(timeout=_HANG_S)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
                    hung += 1
                    continue
                elapsed = time.monotonic() - t0
                times.append(elapsed)
                over += elapsed > _BUDGET_S
                if code != 0:
                    bad.append({'code': code, 'signal': signal.Signals(signum).name,
                                'output': ros.output(proc)[-300:]})
                # The graph must forget this node before the next one is waited for.
                ros.spin_until(lambda: ros.node.count_publishers(topic) == 0,
                               f'{node} gone from the graph', 60.0)
    finally:
        for loader in loaders:
            loader.kill()
            loader.wait()
    return {'node': node, 'busy': busy, 'stops': stops,
            'time': _percentiles(times) if times else {}, 'over_budget': over,
            'hung': hung, 'bad_exit': bad}


if __name__ == '__main__':
    import argparse
    import json

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--stops', type=int, default=40)
    parser.add_argument('--node', choices=sorted(_NODES), default='arm_sim')
    parser.add_argument('--busy', type=int, default=2)
    args = parser.parse_args()
    print(json.dumps(stop_times(args.stops, args.node, args.busy), indent=2))
