# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Latency distributions of the planning service over DDS, as a user sees them (issue 15).

* :func:`sequential_latency`: fresh ``planner_node`` processes, each answering sequential
  torque-change requests (0.15, 0.5) -> (0.15, 0.3) m in 0.5 s at 1 ms, timed in this
  process from publishing the PlanRequest to receiving its PlanResult two ways: a raw
  subscription (the recorder's view, no decoding; the answer is read with
  :func:`~mtc_planner.ros.convert.decode_plan_result`) and a plain
  ``create_subscription(PlanResult, ...)`` client that rclpy deserialises. Each answer is
  split by its own stamps: arrival (publish -> the node's callback, estimated from the
  answer's ``stamp`` less its ``solve_time`` and ``queue_time``), queue, solve, delivery
  (the answer's ``stamp`` -> received).
* :func:`simulator_stalls`: ``arm_sim_node`` as fast as possible playing the same rollout
  many times; a stall is a rollout whose wall time exceeds the runs' median by more than
  100 ms (the 3 s stalls of earlier sessions were lost-sample repairs).

Burst throughput is :func:`bench.soak.request_run` (1,000 requests from 4 client processes).
"""

from __future__ import annotations

import time

import numpy as np

from bench.ros_bench import _STARTUP_TIMEOUT, _TIMEOUT, RosSession

__all__ = ['sequential_latency', 'simulator_stalls', 'distribution', 'latency_section']

#: The movement of the issue's latency figures: hand start and goal (m), duration (s).
START, GOAL, DURATION = (0.15, 0.5), (0.15, 0.3), 0.5


def distribution(samples_ms) -> dict:
    """Return p50, p90, p99, max, min and count of latencies given in ms (NaN = lost)."""
    x = np.asarray(samples_ms, dtype=float)
    ok = x[np.isfinite(x)]
    if not ok.size:
        return {'count': int(x.size), 'lost': int(x.size)}
    return {'p50_ms': float(np.percentile(ok, 50)), 'p90_ms': float(np.percentile(ok, 90)),
            'p99_ms': float(np.percentile(ok, 99)), 'max_ms': float(ok.max()),
            'min_ms': float(ok.min()), 'count': int(x.size), 'lost': int(x.size - ok.size),
            'over_100ms': int(np.sum(ok > 100.0))}


def _request(request_id):
    from mtc_planner_msgs.msg import PlanRequest

    msg = PlanRequest(request_id=request_id, model='min-torque-change', duration=DURATION)
    msg.start.x, msg.start.y = START
    msg.goal.x, msg.goal.y = GOAL
    return msg


def _series(ros, pub, answers, prefix, count, timeout):
    """Send `count` sequential requests; return one row (sent, received, stamp...) each."""
    rows = []
    for k in range(count):
        request_id = f'{prefix}-{k}'
        msg = _request(request_id)
        sent = time.time()
        pub.publish(msg)
        try:
            ros.spin_until(lambda: request_id in answers, 'an answer', timeout=timeout)
        except TimeoutError:
            rows.append((sent, np.nan, np.nan, np.nan, np.nan, -1))
            continue
        received, stamp, solve, queue, status = answers.pop(request_id)
        rows.append((sent, received, stamp, solve, queue, status))
    return np.array(rows, dtype=float)


def _split(rows) -> dict:
    sent, received, stamp, solve, queue, status = rows.T
    total = (received - sent) * 1e3
    return {'end_to_end': distribution(total),
            'arrival': distribution((stamp - sent) * 1e3 - (solve + queue) * 1e3),
            'queue': distribution(queue * 1e3), 'solve': distribution(solve * 1e3),
            'delivery': distribution((received - stamp) * 1e3),
            'failed': int(np.sum((status != 0) & np.isfinite(received)))}


def sequential_latency(quick: bool = False, processes: int = None, requests: int = None,
                       timeout: float = 5.0) -> dict:
    """
    Return the latency distributions of sequential requests to fresh planner processes.

    Parameters
    ----------
    quick : bool
        One process and 50 requests per client kind (a smoke run).
    processes : int, optional
        Fresh ``planner_node`` processes, one after the other (default 5).
    requests : int, optional
        Sequential requests per process and client kind (default 1,000).
    timeout : float
        Wait for one answer before it counts as lost, s.

    Returns
    -------
    dict
        ``raw`` and ``plain``: :func:`distribution` of every part (``end_to_end``,
        ``arrival``, ``queue``, ``solve``, ``delivery``) over all processes; ``per_process``
        the end-to-end distributions of each process.

    """
    from mtc_planner_msgs.msg import PlanRequest, PlanResult
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from mtc_planner.ros import convert

    processes = processes or (1 if quick else 5)
    requests = requests or (50 if quick else 1000)
    raw_rows, plain_rows, per_process = [], [], []
    for p in range(processes):
        with RosSession() as ros:
            qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
            answers = {}

            def on_raw(data):
                received = time.time()
                outcome = convert.decode_plan_result(data)
                sec, nanosec = convert.plan_result_stamp(data)
                answers[outcome.request_id] = (received, sec + 1e-9 * nanosec,
                                               outcome.solve_time, outcome.queue_time,
                                               outcome.status)

            def on_plain(msg):
                received = time.time()
                answers[msg.request_id] = (received, msg.stamp.sec + 1e-9 * msg.stamp.nanosec,
                                           msg.solve_time, msg.queue_time, msg.status)

            pub = ros.node.create_publisher(PlanRequest, 'plan_request', qos)
            raw = ros.node.create_subscription(PlanResult, 'plan_result', on_raw, qos,
                                               raw=True)
            ros.start('mtc_planner.ros.planner')
            ros.spin_until(lambda: pub.get_subscription_count() > 0 and
                           raw.get_publisher_count() > 0, 'planner_node',
                           timeout=_STARTUP_TIMEOUT)
            # Discovery settles (the last participant announcements) before timing.
            _series(ros, pub, answers, f'warm{p}', 20, _TIMEOUT)
            rows = _series(ros, pub, answers, f'raw{p}', requests, timeout)
            raw_rows.append(rows)
            ros.node.destroy_subscription(raw)
            plain = ros.node.create_subscription(PlanResult, 'plan_result', on_plain, qos)
            ros.spin_until(lambda: plain.get_publisher_count() > 0, 'the plain subscription')
            _series(ros, pub, answers, f'warm-plain{p}', 20, _TIMEOUT)
            rows_plain = _series(ros, pub, answers, f'plain{p}', requests, timeout)
            plain_rows.append(rows_plain)
            per_process.append({'raw': distribution((rows[:, 1] - rows[:, 0]) * 1e3),
                                'plain': distribution((rows_plain[:, 1] - rows_plain[:, 0])
                                                      * 1e3)})
    return {'processes': processes, 'requests_per_process': requests,
            'movement': {'start': START, 'goal': GOAL, 'duration': DURATION},
            'raw': _split(np.vstack(raw_rows)), 'plain': _split(np.vstack(plain_rows)),
            'per_process': per_process}


def simulator_stalls(quick: bool = False, runs: int = None, duration: float = 5.0) -> dict:
    """
    Return the wall times of repeated as-fast-as-possible rollouts and the stalls among them.

    Parameters
    ----------
    quick : bool
        5 runs instead of 30.
    runs : int, optional
        Rollouts played on one ``arm_sim_node`` (default 30).
    duration : float
        Simulated time of each rollout, s (1 kHz; joint_states every 10th step).

    Returns
    -------
    dict
        ``wall_s`` distribution (in s), ``stalls`` (runs slower than the median by more than
        100 ms) and ``correct`` (every run played whole and equal to the core plant).

    """
    from bench.ros_bench import _profile_torques, _simulator_runs
    from mtc_planner.core.arm import Arm
    from mtc_planner.core.plant import simulate

    runs = runs or (5 if quick else 30)
    dt = 1e-3
    t, z = _profile_torques(duration, dt)
    x0 = np.array([0.5, 1.7, 0.0, 0.0, 0.0, 0.0])
    expect = simulate(Arm(), x0, t, z, dt=dt).states
    rows = _simulator_runs(t, z, x0, expect, runs, 10)
    walls = np.array([r['wall_s'] for r in rows])
    median = float(np.median(walls))
    return {'runs': runs, 'simulated_s': duration, 'wall_median_s': median,
            'wall_max_s': float(walls.max()), 'wall_min_s': float(walls.min()),
            'stalls': int(np.sum(walls - median > 0.1)),
            'worst_excess_ms': float((walls.max() - median) * 1e3),
            'correct': all(r['done'] and r['state_error'] <= 1e-9 for r in rows)}


def latency_section(quick: bool = False) -> dict:
    """
    Return every latency measurement of issue 15 for ``make bench``.

    ``sequential`` (:func:`sequential_latency`), ``client`` (``PlannerClient.plan`` and a
    plain rclpy client, :func:`bench.client_latency.client_latency`), ``burst``
    (:func:`bench.soak.request_run`: 1,000 requests from 4 client processes at once),
    ``simulator`` (:func:`simulator_stalls`) and ``netns`` (:func:`bench.netns.netns_latency`:
    300 requests across network namespaces). A part that fails is reported as an error.
    """
    from bench.client_latency import client_latency
    from bench.netns import netns_latency
    from bench.soak import request_run

    parts = {'sequential': lambda: sequential_latency(quick),
             'client': lambda: client_latency(50 if quick else 1000),
             'burst': lambda: request_run(requests=200 if quick else 1000, clients=4,
                                          warmup=20 if quick else 100),
             'simulator': lambda: simulator_stalls(quick),
             'netns': lambda: netns_latency(100 if quick else 300)}
    out = {}
    for name, run in parts.items():
        try:
            out[name] = run()
        except Exception as error:  # noqa: B902 - a failed part is a result too
            out[name] = {'error': repr(error)}
    return out
