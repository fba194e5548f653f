# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Load and soak runs of the running system, with a short JSON report (``make soak``).

Two runs, each on real node processes over DDS (local discovery, a random domain):

- **requests**: one planner process, ``clients`` client processes publishing ``requests`` plan
  requests between them, all at once (minimum-jerk, one in ten minimum torque-change). Each
  client counts the answers to its own ids: answered, lost (no answer within the timeout),
  duplicated and wrong (an answer whose content is not the request's). The planner's resident
  memory (VmRSS from /proc) is sampled after a warm-up round and after the run; growth beyond
  ``max_growth`` fails the run.
- **simulator**: the simulator at ``rate`` Hz, in real time, plays one torque profile of
  ``sim_seconds`` of simulated time while the recorder records ``joint_states``. The
  recording is read back: every sample of the rollout (header.frame_id = the rollout id, stamps
  one step apart) must be there exactly once, as many as the simulator reports having sent,
  and the file's size must match the messages' bytes.

Usage::

    python bench/soak.py --out bench/soak_report.json            # 1,000 requests, 600 s
    python bench/soak.py --requests 200 --sim-seconds 20 --out r.json

Exit status 0 when every check holds, 1 otherwise (the report says which).
"""

import argparse
import json
import math
import os
from pathlib import Path
import random
import signal
import struct
import subprocess
import sys
import tempfile
import time

__all__ = ['main', 'memory_kib', 'request_run', 'simulator_run', 'check_recording']

_STARTUP = 300.0   # s; a cold numba cache makes the planner's start take minutes


def _env():
    from mtc_planner.ros.dds_env import local_ros_env

    return local_ros_env(rng=random.Random())


def memory_kib(pid):
    """Return the resident memory (VmRSS) of process `pid`, KiB."""
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1])
    raise ValueError(f'no VmRSS for pid {pid}')


def _module(module, *args, **params):
    argv = [sys.executable, '-m', module, *args]
    if params:
        argv.append('--ros-args')
        for name, value in params.items():
            text = json.dumps(value) if not isinstance(value, bool) else str(value).lower()
            argv += ['-p', f'{name}:={text}']
    return argv


def _start(argv, env, log_dir, name):
    log = open(Path(log_dir) / f'{name}.log', 'wb')
    return subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL)


def _stop(proc, timeout=10.0):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            return proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            return proc.wait()
    return proc.returncode


# ============================================================================ a client
def _request_msg(client, k):
    """Return a client's k-th request: goals on a grid, so each answer's end is its own."""
    from mtc_planner_msgs.msg import PlanRequest

    msg = PlanRequest(request_id=f'c{client}-{k}', duration=0.6,
                      model='min-torque-change' if k % 10 == 0 else 'min-jerk')
    msg.start.x, msg.start.y = -0.175, 0.3
    msg.goal.x, msg.goal.y = 0.075 + 0.0001 * (k % 500), 0.3 + 0.05 * client
    return msg


def client_main(client, warm, count, timeout, workdir):
    """
    Run one client process: a warm-up round, then the measured round (a process).

    Each round publishes its requests at once and collects the answers to its own ids; the
    warm-up round's requests are numbered from 100,000. After the warm-up the client writes
    ``warm-client<c>.json`` and waits for the file ``go`` in `workdir` (the driver reads the
    planner's memory in between); after the measured round it writes ``load-client<c>.json``
    with answered, lost, duplicated and wrong ids and the latencies, s.
    """
    import rclpy
    from mtc_planner_msgs.msg import PlanRequest, PlanResult
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from mtc_planner.ros import convert
    from mtc_planner.ros.dds_env import use_project_profile
    from mtc_planner.ros.intake import ThreadSubscription

    use_project_profile()
    rclpy.init()
    node = rclpy.create_node(f'soak_client_{client}')
    qos = QoSProfile(depth=max(count, warm, 10), reliability=ReliabilityPolicy.RELIABLE)
    workdir = Path(workdir)
    state = {'msgs': {}, 'sent': {}, 'answers': {}, 'duplicated': [], 'wrong': []}

    def on_result(data):
        rid = convert.plan_result_request_id(data)
        msgs, answers = state['msgs'], state['answers']
        if rid not in msgs:
            return                # another client's: only its id is read
        outcome = convert.decode_plan_result(data)
        if rid in answers:
            state['duplicated'].append(rid)
            return
        now = time.monotonic()
        answers[rid] = now - state['sent'][rid]
        state['last'] = max(state['last'], now)
        goal = msgs[rid].goal
        if not (outcome.ok and outcome.model == msgs[rid].model and math.hypot(
                outcome.hand[-1][0] - goal.x, outcome.hand[-1][1] - goal.y) < 1e-6):
            state['wrong'].append(rid)

    def take(timeout):
        for data in results.wait(timeout):
            on_result(data)

    def spin_for(seconds):
        until = time.monotonic() + seconds
        while time.monotonic() < until:
            take(min(0.05, max(0.0, until - time.monotonic())))

    def run_round(first, n, settle):
        state.update(msgs={m.request_id: m for m in (_request_msg(client, k)
                                                     for k in range(first, first + n))},
                     sent={}, answers={}, duplicated=[], wrong=[], last=0.0)
        first_sent = time.monotonic()
        for rid, msg in state['msgs'].items():
            state['sent'][rid] = time.monotonic()
            publisher.publish(msg)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and len(state['answers']) < n:
            take(0.05)
        spin_for(settle)                     # late duplicates would arrive now
        msgs, answers = state['msgs'], state['answers']
        return {'sent': n, 'answered': len(answers), 'lost': sorted(set(msgs) - set(answers)),
                'duplicated': state['duplicated'], 'wrong': state['wrong'],
                'latencies': sorted(answers.values()),
                # CLOCK_MONOTONIC is one clock for every process of the machine.
                'first_sent': first_sent, 'last_answer': state['last'] or None}

    # Answers are taken in this thread, as mtc_planner.client takes them.
    results = ThreadSubscription(node, PlanResult, 'plan_result', QoSProfile(
        depth=1000, reliability=ReliabilityPolicy.RELIABLE), raw=True)
    publisher = node.create_publisher(PlanRequest, 'plan_request', qos)
    deadline = time.monotonic() + _STARTUP
    while time.monotonic() < deadline and not (
            publisher.get_subscription_count() and node.count_publishers('plan_result')):
        rclpy.spin_once(node, timeout_sec=0.05)
    # The planner's plan_result writer must also have matched this client's reader.
    spin_for(1.0)
    (workdir / f'warm-client{client}.json').write_text(json.dumps(
        run_round(100_000, warm, 0.0)))
    go = workdir / 'go'
    deadline = time.monotonic() + _STARTUP
    while not go.exists() and time.monotonic() < deadline:
        take(0.02)
    (workdir / f'load-client{client}.json').write_text(json.dumps(run_round(0, count, 0.5)))
    results.destroy()
    node.destroy_node()
    rclpy.shutdown()
    return 0


def _wait_files(paths, procs, timeout):
    """Wait until every path exists or its process has ended; return whether all exist."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if all(p.exists() or proc.poll() is not None for p, proc in zip(paths, procs)):
            break
        time.sleep(0.02)
    return all(p.exists() for p in paths)


def _client_results(paths, per_client):
    return [json.loads(p.read_text()) if p.exists() else
            {'sent': per_client, 'answered': 0, 'lost': ['(client failed)'], 'duplicated': [],
             'wrong': [], 'latencies': []} for p in paths]


def _percentile(values, q):
    if not values:
        return None
    values = sorted(values)
    return values[min(len(values) - 1, int(math.ceil(q * len(values))) - 1)]


def request_run(requests=1000, clients=4, warmup=100, timeout=120.0, max_growth=0.10,
                workdir=None, env=None):
    """
    Run the request load and return its report (a dict; ``ok`` says whether it held).

    Parameters
    ----------
    requests : int
        Requests of the measured round, split over `clients` processes.
    clients : int
        Client processes sending at once.
    warmup : int
        Requests of the warm-up round (also split), after which memory is the reference.
    timeout : float
        Seconds a client waits for its answers.
    max_growth : float
        Largest relative growth of the planner's resident memory over the measured round.
    workdir : path-like, optional
        Folder for the processes' logs and the clients' results; a new temporary one by
        default.
    env : dict, optional
        Environment of the processes; local discovery on a random domain by default.

    """
    env = env or _env()
    workdir = Path(workdir or tempfile.mkdtemp(prefix='soak-'))
    per_client = requests // clients
    planner = _start(_module('mtc_planner.ros.planner'), env, workdir, 'planner')
    procs = []
    try:
        # The clients start with the planner and run both rounds, so the load round is
        # timed from its first request, not from process start-ups.
        for c in range(clients):
            err = open(workdir / f'client{c}.err', 'wb')
            procs.append(subprocess.Popen(
                [sys.executable, __file__, '--client', str(c), '--warm',
                 str(max(1, warmup // clients)), '--count', str(per_client), '--timeout',
                 str(timeout), '--workdir', str(workdir)],
                env=env, stdout=subprocess.DEVNULL, stderr=err))
        _wait_files([workdir / f'warm-client{c}.json' for c in range(clients)], procs,
                    timeout + _STARTUP)
        rss_warm = memory_kib(planner.pid)
        start = time.monotonic()
        (workdir / 'go').touch()
        loads = [workdir / f'load-client{c}.json' for c in range(clients)]
        _wait_files(loads, procs, timeout + 60)
        elapsed = time.monotonic() - start
        rss_end = memory_kib(planner.pid)
        alive = planner.poll() is None
        results = _client_results(loads, per_client)
    finally:
        for proc in procs:
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
        code = _stop(planner)
    latencies = [v for r in results for v in r['latencies']]
    sent = sum(r['sent'] for r in results)
    answered = sum(r['answered'] for r in results)
    # The rate counts from the first request sent to the last answer received, not the
    # clients' settling wait for late duplicates (0.5 s) nor their result files.
    firsts = [r['first_sent'] for r in results if r.get('first_sent')]
    lasts = [r['last_answer'] for r in results if r.get('last_answer')]
    span = max(lasts) - min(firsts) if firsts and lasts else None
    report = {
        'requests': sent, 'clients': clients, 'answered': answered,
        'lost': sum(len(r['lost']) for r in results),
        'duplicated': sum(len(r['duplicated']) for r in results),
        'wrong': sum(len(r['wrong']) for r in results),
        'latency_s': {'median': _percentile(latencies, 0.5),
                      'p99': _percentile(latencies, 0.99), 'max': max(latencies, default=None)},
        'wall_time_s': elapsed, 'answering_time_s': span,
        'throughput_per_s': answered / span if span else None,
        'planner_rss_kib': {'after_warmup': rss_warm, 'after_run': rss_end,
                            'growth': (rss_end - rss_warm) / rss_warm},
        'planner_alive': alive, 'planner_exit_code': code,
    }
    report['ok'] = bool(alive and code == 0 and answered == sent and not report['lost']
                        and not report['duplicated'] and not report['wrong']
                        and report['planner_rss_kib']['growth'] <= max_growth)
    return report


# ============================================================================ the simulator
_HEADER = struct.Struct('<iII')  # after the 4-byte encapsulation: sec, nanosec, frame length


def _stamp_and_frame(data):
    sec, nanosec, length = _HEADER.unpack_from(data, 4)
    frame = data[16:16 + length - 1].decode()
    return sec * 1_000_000_000 + nanosec, frame


def check_recording(bag, rollout_id, samples, rate):
    """
    Check the joint_states of one rollout in a recording: every sample, once, in order.

    Returns
    -------
    dict
        ``recorded`` (the rollout's messages), ``dropped`` (missing steps), ``duplicated``,
        ``out_of_order``, ``other`` (joint_states outside the rollout), ``bytes`` (their
        serialized size) and ``ok``.

    """
    from mtc_planner.bag.reader import iter_messages

    step = round(1e9 / rate)
    stamps, other, payload = [], 0, 0
    for m in iter_messages(bag, topics=['/joint_states'], decode=False):
        payload += len(m.data)
        stamp, frame = _stamp_and_frame(m.data)
        if frame == rollout_id:
            stamps.append(stamp)
        else:
            other += 1
    steps = [(b - a) for a, b in zip(stamps, stamps[1:])]
    duplicated = sum(1 for s in steps if s == 0)
    out_of_order = sum(1 for s in steps if s < 0)
    # Samples missing between recorded ones, and before the first or after the last.
    dropped = max(0, samples - len(set(stamps)))
    result = {'expected': samples, 'recorded': len(stamps), 'dropped': dropped,
              'duplicated': duplicated, 'out_of_order': out_of_order,
              'gaps': sum(1 for s in steps if s > step), 'other': other,
              'message_bytes': payload}
    result['ok'] = (len(stamps) == samples and dropped == 0 and duplicated == 0
                    and out_of_order == 0 and all(s == step for s in steps))
    return result


def _recorded(status, topic):
    """Return how many messages of `topic` a RecorderStatus says were written."""
    if status.state != status.STATE_RECORDING or topic not in status.topics:
        return 0
    return int(status.message_counts[list(status.topics).index(topic)])


def simulator_run(sim_seconds=600.0, rate=1000.0, workdir=None, env=None, timeout=None,
                  sim_params=None, recorder_params=None):
    """
    Play a `sim_seconds` torque profile on the simulator with the recorder on; check the bag.

    Parameters
    ----------
    sim_seconds : float
        Simulated time of the profile, s.
    rate : float
        Simulator rate, Hz.
    workdir : path-like, optional
        Folder for the logs and the recording (``workdir/soak``); a new temporary one by
        default.
    env : dict, optional
        Environment of the processes; local discovery on a random domain by default.
    timeout : float, optional
        Seconds to wait for the rollout to end; default 120 s plus twice `sim_seconds`.
    sim_params, recorder_params : dict, optional
        Extra node parameters. The simulator runs in real time unless these say otherwise:
        as fast as possible, the recorder falls behind on a busy machine and its reliable
        keep-last subscription loses samples (measured: 9 % of 30,000 with ``block_steps``
        1, 80 % with the default 20, on two shared cores).

    Returns
    -------
    dict
        The report; ``ok`` says whether it held.

    """
    import rclpy
    from mtc_planner_msgs.msg import RecorderStatus, RolloutStatus
    from mtc_planner_msgs.srv import ResetArm
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from trajectory_msgs.msg import JointTrajectory
    import numpy as np

    from mtc_planner.bag.reader import bag_info
    from mtc_planner.ros import convert
    from mtc_planner.ros.dds_env import use_project_profile

    env = env or _env()
    workdir = Path(workdir or tempfile.mkdtemp(prefix='soak-'))
    timeout = timeout or 120.0 + 2.0 * sim_seconds
    os.environ.update(env)
    rollout = 'soak'
    # Ten seconds of samples queued on both sides: the recorder, starved of CPU for a moment
    # on a busy machine, catches up instead of losing what the default 1 s history overwrote
    # (measured with depth 1000: 21 of 600,001 samples lost in two gaps).
    depth = round(10 * rate)
    sim_params = {'real_time': True, 'qos.depth': depth, **(sim_params or {})}
    recorder_params = {'qos_depth': depth, 'status_period': 0.1, **(recorder_params or {})}
    sim = _start(_module('mtc_planner.ros.arm_sim', rate=float(rate), **sim_params), env,
                 workdir, 'arm_sim')
    recorder = _start(_module('mtc_planner.ros.recorder', output_dir=str(workdir),
                              bag_name='soak', topics=['/joint_states'],
                              **recorder_params), env, workdir, 'recorder')
    use_project_profile()
    rclpy.init()
    node = rclpy.create_node('soak_driver')
    statuses, recording = [], []
    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(RolloutStatus, 'rollout_status', statuses.append, reliable)
    node.create_subscription(RecorderStatus, 'recorder_status', recording.append, reliable)
    profile_pub = node.create_publisher(JointTrajectory, 'torque_profile', reliable)
    reset = node.create_client(ResetArm, 'reset')
    started = time.monotonic()
    try:
        deadline = time.monotonic() + _STARTUP
        while time.monotonic() < deadline and not (
                reset.service_is_ready() and profile_pub.get_subscription_count()
                and any(_recorded(s, '/joint_states') > 0 for s in recording)):
            rclpy.spin_once(node, timeout_sec=0.05)
        future = reset.call_async(ResetArm.Request(position=[0.5, 1.7], velocity=[0.0, 0.0],
                                                   effort=[0.0, 0.0]))
        rclpy.spin_until_future_complete(node, future, timeout_sec=30.0)
        # A slow zero-mean torque, 0.1 s knots: the arm sways, never reaching a limit.
        t = np.arange(0.0, sim_seconds + 1e-9, 0.1)
        z = 0.05 * np.sin(2 * np.pi * t[:, None] / np.array([5.0, 3.0]))
        before = _recorded(recording[-1], '/joint_states')
        profile_pub.publish(convert.encode_joint_trajectory(t, z=z, frame_id=rollout))
        sent = time.monotonic()
        deadline = sent + timeout
        while time.monotonic() < deadline and not any(s.rollout_id == rollout
                                                      for s in statuses):
            rclpy.spin_once(node, timeout_sec=0.05)
        played = time.monotonic() - sent
        status = next((s for s in statuses if s.rollout_id == rollout), None)
        # The recorder's queue drains before its clean stop closes the file: one writer's
        # samples arrive in order, so once the recorder counts `before` + the rollout's
        # samples, every one of them is written (or lost, which the check then finds).
        wanted = before + (int(status.samples) if status is not None else 0)
        drain = time.monotonic() + 30.0
        while time.monotonic() < drain and _recorded(recording[-1], '/joint_states') < wanted:
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        node.destroy_node()
        rclpy.shutdown()
        rec_code = _stop(recorder, timeout=120.0)
        sim_code = _stop(sim)
    report = {'sim_seconds': sim_seconds, 'rate_hz': rate, 'simulator_parameters': sim_params,
              'recorder_parameters': recorder_params,
              'rollout_status': None if status is None else int(status.status),
              'rollout_message': '' if status is None else status.message,
              'samples_sent': None if status is None else int(status.samples),
              'wall_time_s': played, 'total_time_s': time.monotonic() - started,
              'recorder_exit_code': rec_code, 'simulator_exit_code': sim_code}
    bag = workdir / 'soak'
    if status is None or not bag.exists():
        report['ok'] = False
        return report
    check = check_recording(bag, rollout, int(status.samples), rate)
    info = bag_info(bag)
    size = sum(f.stat().st_size for f in bag.glob('*.mcap'))
    # MCAP adds a 31-byte message record header, chunk and index records: about 20 % over
    # the serialized messages for small messages, never less than them.
    overhead = size / check['message_bytes'] if check['message_bytes'] else math.inf
    report.update(check, file_bytes=size, bag_message_count=int(info.message_count),
                  size_over_messages=overhead)
    report['ok'] = bool(check['ok'] and status.status == status.STATUS_DONE
                        and status.samples == round(sim_seconds * rate) + 1
                        and info.message_count == check['recorded'] + check['other']
                        and 1.0 < overhead < 2.0 and rec_code == 0 and sim_code == 0)
    return report


def main(argv=None):
    """Run the soak (or, with --client, one client of it); return the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', type=Path, help='report file (JSON)')
    parser.add_argument('--requests', type=int, default=1000)
    parser.add_argument('--clients', type=int, default=4)
    parser.add_argument('--sim-seconds', type=float, default=600.0)
    parser.add_argument('--rate', type=float, default=1000.0)
    parser.add_argument('--client', type=int, help=argparse.SUPPRESS)
    parser.add_argument('--warm', type=int, help=argparse.SUPPRESS)
    parser.add_argument('--count', type=int, help=argparse.SUPPRESS)
    parser.add_argument('--timeout', type=float, default=120.0, help=argparse.SUPPRESS)
    parser.add_argument('--workdir', type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.client is not None:
        return client_main(args.client, args.warm, args.count, args.timeout, args.workdir)
    with tempfile.TemporaryDirectory(prefix='soak-') as workdir:
        env = _env()
        report = {'command': 'python bench/soak.py ' + ' '.join(argv or sys.argv[1:]),
                  'requests': request_run(args.requests, args.clients, workdir=workdir,
                                          env=env),
                  'simulator': simulator_run(args.sim_seconds, args.rate, workdir=workdir,
                                             env=env)}
    report['ok'] = report['requests']['ok'] and report['simulator']['ok']
    text = json.dumps(report, indent=2)
    if args.out:
        args.out.write_text(text + '\n')
    print(text)
    return 0 if report['ok'] else 1


if __name__ == '__main__':
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    raise SystemExit(main())
