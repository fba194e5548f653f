# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Tests of :mod:`mtc_planner.client` against a real planner node in another process.

One planner process serves the module (its start includes numba's compilation); the restart
test stops it last and starts a second one.
"""

import json
import signal
import time
import warnings

import numpy as np
import pytest

from mtc_planner.client import (PlannerClient, PlannerTimeout, PlannerUnavailable,
                                build_request)
from mtc_planner.ros import convert

pytestmark = pytest.mark.ros

# A cold numba cache makes the planner's start take minutes (its kernels compile first).
STARTUP = 300.0
MOVE = dict(start=(0.15, 0.5), goal=(0.15, 0.3), duration=0.5, model='min-torque-change')


@pytest.fixture(scope='module')
def group(tmp_path_factory):
    from mtc_planner.ros.dds_env import local_ros_env
    from rosutil import ProcessGroup

    procs = ProcessGroup(tmp_path_factory.mktemp('logs'), local_ros_env())
    yield procs
    procs.stop_all()


def _start_planner(group):
    return group.start(group.module('mtc_planner.ros.planner'), name='planner')


@pytest.fixture(scope='module')
def planner(group):
    return _start_planner(group)


@pytest.fixture(scope='module')
def node():
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    n = rclpy.create_node('test_client', context=context)
    yield n
    n.destroy_node()
    rclpy.shutdown(context=context)


@pytest.fixture(scope='module')
def client(node, planner):
    c = PlannerClient(node)
    c.wait_until_ready(STARTUP)
    # The first answer may wait for compilation.
    assert c.plan(timeout=STARTUP, **MOVE).ok
    yield c
    c.destroy()


def _local_plan(**fields):
    """Plan the same request in this process, as the node does, with its default settings."""
    from mtc_planner.core.planner import plan
    from mtc_planner.ros.planner import PARAMETERS, config_from_values

    config = config_from_values({s.name: s.default for s in PARAMETERS})
    spec = convert.plan_spec_from_request(build_request('local', **fields), config.defaults)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)
        result = plan(spec.problem, model=spec.model,
                      **config.solver_options(spec.model, spec.method))
    return convert.PlanOutcome.from_result('local', result)


@pytest.mark.parametrize('fields', [MOVE, dict(MOVE, model='min-jerk', via_points=[(0.1, 0.4)])],
                         ids=['torque-change', 'min-jerk-via'])
def test_plan_returns_the_arrays_of_the_in_process_planner(client, fields):
    answer = client.plan(timeout=60.0, **fields)
    local = _local_plan(**fields)
    assert answer.ok and answer.status_name == 'success', answer.message
    for name in ('t', 'q', 'qd', 'qdd', 'z', 'hand', 'via_times'):
        np.testing.assert_allclose(getattr(answer, name), getattr(local, name), rtol=1e-9,
                                   atol=1e-12, err_msg=name)
    assert answer.q.shape == (501, 2) and answer.hand.shape == (501, 2)
    assert answer.cost_torque_change == pytest.approx(local.cost_torque_change, rel=1e-9)
    assert answer.solve_time > 0 and answer.queue_time >= 0 and answer.round_trip > 0


def test_plan_async_with_several_requests_in_flight(client):
    goals = [(0.15, 0.3), (0.1, 0.35), (0.05, 0.4), (0.2, 0.35)]
    futures = [client.plan_async(**dict(MOVE, goal=g)) for g in goals]
    assert len({f.request_id for f in futures}) == len(goals)
    answers = [f.result(timeout=60.0) for f in futures]
    for future, answer, goal in zip(futures, answers, goals):
        assert future.done() and answer.request_id == future.request_id
        assert answer.ok, answer.message
        np.testing.assert_allclose(answer.hand[-1], goal, atol=1e-6)


def test_bad_request_returns_the_status_and_a_message_naming_the_field(client):
    answer = client.plan(timeout=60.0, **dict(MOVE, duration=-1.0))
    assert answer.status == convert.STATUS_INVALID_REQUEST and not answer.ok
    assert 'duration' in answer.message and answer.t.size == 0


def test_client_side_checks_name_the_field(client):
    with pytest.raises(ValueError, match='goal'):
        client.plan_async(**dict(MOVE, goal=(1.0, 2.0, 3.0, 4.0)))
    with pytest.raises(TypeError, match='duration'):
        client.plan_async(**dict(MOVE, duration='fast'))
    with pytest.raises(ValueError, match='via_points'):
        client.plan_async(**dict(MOVE, via_points=[1.0, 2.0]))


def test_a_node_spun_in_another_thread_is_waited_on(client, node):
    from threading import Thread

    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    thread = Thread(target=executor.spin, daemon=True)
    thread.start()
    try:
        assert client.plan(timeout=60.0, **MOVE).ok
    finally:
        executor.shutdown()
        thread.join(10.0)
        executor.remove_node(node)


def test_plan_from_a_callback_of_the_executor_that_spins_the_node(client, node):
    # The answers are not delivered by the executor, so a blocking plan() inside one of
    # its callbacks gets its answer (through an executor it would wait for ever).
    from threading import Event, Thread

    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    outcome, done = {}, Event()

    def in_callback():
        timer.cancel()
        try:
            outcome['answer'] = client.plan(timeout=60.0, **MOVE)
        finally:
            done.set()

    timer = node.create_timer(0.01, in_callback)
    thread = Thread(target=executor.spin, daemon=True)
    thread.start()
    try:
        assert done.wait(90.0)
        assert outcome['answer'].ok, outcome['answer'].message
    finally:
        executor.shutdown()
        thread.join(10.0)
        executor.remove_node(node)
        node.destroy_timer(timer)


def test_threads_waiting_at_once_each_get_their_own_answer(client):
    from concurrent.futures import ThreadPoolExecutor

    goals = [(0.15, 0.3), (0.1, 0.35), (0.05, 0.4), (0.2, 0.35), (0.12, 0.32), (0.0, 0.45)]
    with ThreadPoolExecutor(len(goals)) as pool:
        answers = list(pool.map(lambda g: client.plan(timeout=60.0, **dict(MOVE, goal=g)),
                                goals))
    for answer, goal in zip(answers, goals):
        assert answer.ok, answer.message
        np.testing.assert_allclose(answer.hand[-1], goal, atol=1e-6)
    assert len({a.request_id for a in answers}) == len(goals)


def test_no_planner_raises_unavailable_within_the_timeout(node):
    c = PlannerClient(node, namespace='nobody_here')
    try:
        begin = time.monotonic()
        with pytest.raises(PlannerUnavailable, match='no planner subscribes'):
            c.plan(timeout=0.5, **MOVE)
        assert time.monotonic() - begin < 0.5 + 2.0
    finally:
        c.destroy()


def test_stopped_planner_times_out_and_its_late_answer_is_ignored(client, planner):
    planner.send_signal(signal.SIGSTOP)
    try:
        begin = time.monotonic()
        with pytest.raises(PlannerTimeout, match='no answer'):
            client.plan(timeout=0.5, **MOVE)
        assert time.monotonic() - begin < 0.5 + 2.0
    finally:
        planner.send_signal(signal.SIGCONT)
    ignored = client.ignored
    answer = client.plan(timeout=60.0, **dict(MOVE, goal=(0.1, 0.35)))
    assert answer.ok
    np.testing.assert_allclose(answer.hand[-1], (0.1, 0.35), atol=1e-6)
    # The late answer to the timed-out request arrives before the next one (in order).
    assert client.ignored == ignored + 1


CLI_MOVE = ['--model', 'min-torque-change', '--start', '0.15', '0.5', '--goal', '0.15', '0.3',
            '--duration', '0.5']


def test_mtc_request_repeat_through_the_client(client, tmp_path, capsys):
    from mtc_planner.cli import request as request_cli

    out = tmp_path / 'answer.json'
    code = request_cli.main([*CLI_MOVE, '--repeat', '3', '--request-id', 'cli',
                             '--timeout', '60', '--output', str(out)])
    err = capsys.readouterr().err
    assert code == 0, err
    assert '3 answers; round trip median' in err
    answer = json.loads(out.read_text())
    assert answer['request_id'] == 'cli-3' and answer['status_name'] == 'success'
    np.testing.assert_allclose(answer['hand'][-1], (0.15, 0.3), atol=1e-6)


def test_mtc_request_without_planner_exits_5(node, capsys):
    from mtc_planner.cli import request as request_cli

    code = request_cli.main([*CLI_MOVE, '--timeout', '0.5', '--ros-args', '-r',
                             '__ns:=/nobody_here'])
    assert code == request_cli.EXIT_TIMEOUT
    assert 'no planner subscribes to /nobody_here/plan_request' in capsys.readouterr().err


def test_planner_restarted_mid_series(client, group, planner):
    """Last in the module: stops the shared planner and starts another."""
    assert client.plan(timeout=60.0, **MOVE).ok
    planner.kill()
    with pytest.raises(PlannerTimeout):
        client.plan(timeout=1.0, **MOVE)
    second = _start_planner(group)
    deadline = time.monotonic() + STARTUP
    # The dead planner's endpoints may still be matched until their lease ends; the client
    # answers come once the new planner is discovered.
    while True:
        try:
            answer = client.plan(timeout=5.0, **MOVE)
            break
        except PlannerTimeout:
            assert time.monotonic() < deadline and second.running(), second.output()
    assert answer.ok, answer.message
    assert client.plan(timeout=60.0, **MOVE).ok
