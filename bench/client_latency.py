# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Round trips through :class:`mtc_planner.client.PlannerClient` and through a plain rclpy client.

:func:`client_latency` starts one ``planner_node`` process and sends ``count`` sequential
torque-change requests, (0.15, 0.5) -> (0.15, 0.3) m in 0.5 s sampled at 1 ms (501 samples),
first through ``PlannerClient.plan`` (raw subscription decoded by
:func:`~mtc_planner.ros.convert.decode_plan_result`), then through a node with a plain
``create_subscription(PlanResult, ...)`` (rclpy deserialises every answer). It also times the
two decodings of one captured answer in this process.

Run: ``python -c "from bench.client_latency import client_latency as f; print(f(200))"``.
"""

from __future__ import annotations

import time

import numpy as np

from bench.ros_bench import RosSession, _STARTUP_TIMEOUT, _TIMEOUT

__all__ = ['client_latency']

_MOVE = dict(start=(0.15, 0.5), goal=(0.15, 0.3), duration=0.5, sample_period=1e-3,
             model='min-torque-change')


def _stats(samples_s) -> dict:
    x = np.asarray(samples_s, dtype=float) * 1e3
    return {f'p{q}_ms': float(np.percentile(x, q)) for q in (50, 90, 99)} | {
        'max_ms': float(x.max()), 'count': int(x.size)}


def _decode_costs(data, repeats=200) -> dict:
    """Time decode_plan_result and rclpy's deserialize_message on one serialised answer."""
    from mtc_planner_msgs.msg import PlanResult
    from rclpy.serialization import deserialize_message

    from mtc_planner.ros.convert import decode_plan_result

    out = {'bytes': len(data)}
    for name, fun in (('decode_plan_result_ms', decode_plan_result),
                      ('rclpy_deserialize_ms', lambda d: deserialize_message(d, PlanResult))):
        begin = time.perf_counter()
        for _ in range(repeats):
            fun(data)
        out[name] = 1e3 * (time.perf_counter() - begin) / repeats
    return out


def _plain_client(session, count):
    """Sequential requests through a deserialising subscription; return the round trips."""
    from mtc_planner_msgs.msg import PlanRequest, PlanResult
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from mtc_planner.client import build_request

    import rclpy

    node = rclpy.create_node('bench_plain_client', context=session.context)
    executor = SingleThreadedExecutor(context=session.context)
    executor.add_node(node)
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    got = {}
    raw = []
    pub = node.create_publisher(PlanRequest, 'plan_request', qos)
    node.create_subscription(PlanResult, 'plan_result',
                             lambda m: got.setdefault(m.request_id, time.perf_counter()), qos)
    node.create_subscription(PlanResult, 'plan_result', lambda d: raw.append(d) if not raw
                             else None, qos, raw=True)
    try:
        deadline = time.monotonic() + _TIMEOUT
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
        trips = []
        for k in range(count + 1):
            rid = f'plain-{k}'
            sent = time.perf_counter()
            pub.publish(build_request(rid, **_MOVE))
            deadline = time.monotonic() + _TIMEOUT
            while rid not in got:
                if time.monotonic() > deadline:
                    raise TimeoutError(f'no answer to {rid}')
                executor.spin_once(timeout_sec=0.05)
            if k:       # the first one warms up the new endpoints
                trips.append(got[rid] - sent)
        return trips, raw[0]
    finally:
        executor.shutdown()
        node.destroy_node()


def client_latency(count: int = 200) -> dict:
    """
    Return the round-trip distributions of both clients, ms, and the decoding costs.

    Parameters
    ----------
    count : int
        Sequential requests per client (after one warm-up request each).

    Returns
    -------
    dict
        ``planner_client`` and ``plain_rclpy_client``: p50/p90/p99/max in ms and count;
        ``client_decode_ms``: the client's mean decode time in its callback; ``decode``: the
        two decodings of one answer in this process, ms; ``load``: the 1-minute load average.

    """
    import os

    import rclpy

    from mtc_planner.client import PlannerClient

    with RosSession() as session:
        session.start('mtc_planner.ros.planner')
        node = rclpy.create_node('bench_planner_client', context=session.context)
        client = PlannerClient(node)
        try:
            client.wait_until_ready(_STARTUP_TIMEOUT)
            client.plan(timeout=_STARTUP_TIMEOUT, **_MOVE)
            trips = []
            for _ in range(count):
                answer = client.plan(timeout=_TIMEOUT, **_MOVE)
                if not answer.ok:
                    raise RuntimeError(f'planner failed: {answer.message}')
                trips.append(answer.round_trip)
            decode_ms = 1e3 * client.decode_time / max(1, client.decoded)
        finally:
            client.destroy()
            node.destroy_node()
        plain, data = _plain_client(session, count)
    return {'planner_client': _stats(trips), 'plain_rclpy_client': _stats(plain),
            'client_decode_ms': decode_ms, 'decode': _decode_costs(data),
            'load': os.getloadavg()[0]}
