# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmarks over DDS with real processes (issue 9, sections 3, 4 and 5).

* :func:`planner_latency`: ``planner_node`` in its own process; this process publishes
  ``PlanRequest`` messages and times each until its ``PlanResult`` arrives (the first request
  after the node came up, then sequential requests for both models, then a burst of 200).
  Every answer must be a success whose hand path equals the in-process plan of the same
  movement.
* :func:`simulator_speed`: ``arm_sim_node`` as fast as possible at 1 kHz, publishing
  joint_states every step (the default) and every 10th step (``fast.joint_states_every``);
  a torque profile of several simulated seconds is played and timed from publishing it to
  its ``rollout_status``; the executed trajectory must equal the core plant's simulation of
  the same profile.
* :func:`learning_over_ros`: ``ilc_node`` learning the free movement on ``arm_sim_node``
  (both as fast as possible), timed by the node's own ``IlcIteration`` reports.

Every session (:class:`RosSession`) draws a random ``ROS_DOMAIN_ID`` of its own and gives it,
with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, to its processes
(:func:`~mtc_planner.ros.dds_env.local_ros_env`) and to this process's rclpy context.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

from mtc_planner.core.arm import Arm
from mtc_planner.core.plant import simulate
from mtc_planner.core.planner import plan
from mtc_planner.ros.dds_env import clean_stale_shm, local_ros_env, use_project_profile

from bench.harness import profile_top, sweep_problem

__all__ = ['RosSession', 'planner_latency', 'first_request_after', 'simulator_speed',
           'learning_over_ros']

# Longest wait for an answer, s.
_TIMEOUT = 60.0
# Longest wait for a node to come up, s: with a cold numba cache the planner compiles its
# kernels before it joins the graph, which takes minutes on this machine.
_STARTUP_TIMEOUT = 300.0
# A hand path from the node must equal the in-process plan to this, m (the same code runs).
_PATH_ATOL = 1e-9


def _percentiles(samples_s) -> dict:
    x = np.asarray(samples_s, dtype=float) * 1e3
    return {'p50_ms': float(np.percentile(x, 50)), 'p99_ms': float(np.percentile(x, 99)),
            'min_ms': float(x.min()), 'max_ms': float(x.max()), 'count': int(x.size)}


class RosSession:
    """
    A local-only ROS domain of its own: node processes and one client node in this process.

    Use as a context manager; it stops its processes (SIGINT, then SIGKILL) and shuts its
    context down on exit.
    """

    def __init__(self):
        """Choose the environment (a random domain, local discovery); start nothing yet."""
        self.env = local_ros_env(base={k: v for k, v in os.environ.items()
                                       if k != 'ROS_DOMAIN_ID'})
        # The nodes run the code of this tree, whichever copy of the package is installed.
        root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        self.env['PYTHONPATH'] = os.pathsep.join(
            p for p in (root, self.env.get('PYTHONPATH', '')) if p)
        # This process's participant: local discovery too, the session's domain (given to
        # rclpy.init, so the caller's own ROS_DOMAIN_ID is left alone).
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        os.environ.pop('ROS_LOCALHOST_ONLY', None)
        self.domain_id = int(self.env['ROS_DOMAIN_ID'])
        self.processes = []
        self.logs = tempfile.TemporaryDirectory(prefix='mtc-bench-')
        self.context = None
        self.node = None
        self.executor = None

    def __enter__(self):
        """Start rclpy in a context of its own and create the client node."""
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        self.context = Context()
        use_project_profile()
        rclpy.init(context=self.context, domain_id=self.domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(f'mtc_bench_{os.getpid()}', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        return self

    def __exit__(self, *exc):
        """Stop the processes and the context."""
        for proc in self.processes:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for proc in self.processes:
            try:
                proc.wait(timeout=10.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=10.0)
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()
        self.logs.cleanup()
        clean_stale_shm()
        return False

    def start(self, module: str, **parameters) -> subprocess.Popen:
        """Start ``python -m module --ros-args -p name:=value ...`` and return it."""
        args = [sys.executable, '-m', module]
        if parameters:
            args.append('--ros-args')
            for name, value in parameters.items():
                text = ('true' if value else 'false') if isinstance(value, bool) else repr(value)
                args += ['-p', f'{name}:={text}']
        log = open(os.path.join(self.logs.name, f'{module}-{len(self.processes)}.log'), 'wb')
        proc = subprocess.Popen(args, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL)
        log.close()
        self.processes.append(proc)
        return proc

    def output(self, proc) -> str:
        """Return the log of a started process."""
        k = self.processes.index(proc)
        names = sorted(os.listdir(self.logs.name))
        for name in names:
            if name.endswith(f'-{k}.log'):
                with open(os.path.join(self.logs.name, name), errors='replace') as f:
                    return f.read()
        return ''

    def spin_until(self, predicate, what: str, timeout: float = _TIMEOUT):
        """Spin the client node until ``predicate()`` holds; raise TimeoutError naming ``what``."""
        deadline = time.monotonic() + timeout
        while not predicate():
            dead = [p for p in self.processes if p.poll() not in (None, 0)]
            if dead or time.monotonic() > deadline:
                detail = '\n'.join(self.output(p) for p in dead)
                raise TimeoutError(f'waiting for {what}: '
                                   f'{"a process died" if dead else "timed out"}\n{detail}')
            self.executor.spin_once(timeout_sec=0.01)


def _request(request_id: str, problem, model: str):
    from geometry_msgs.msg import Point
    from mtc_planner_msgs.msg import PlanRequest

    msg = PlanRequest(request_id=request_id, model=model, duration=float(problem.duration))
    msg.start = Point(x=float(problem.hand_start[0]), y=float(problem.hand_start[1]))
    msg.goal = Point(x=float(problem.hand_goal[0]), y=float(problem.hand_goal[1]))
    return msg


def planner_latency(quick: bool = False, sequential: int = None, burst: int = None) -> dict:
    """
    Return end-to-end planner latencies (see the module docstring).

    Parameters
    ----------
    quick : bool
        20 sequential requests per model and bursts of 20 instead of 200 and 200.
    sequential, burst : int, optional
        Override the request counts.

    Returns
    -------
    dict
        ``startup_s`` (process start to matched endpoints), ``first_request_ms`` (the first
        torque-change request, sent as soon as the endpoints matched) with the node's
        ``first_request_solve_ms`` (compilation would show there), per model
        ``sequential`` latencies (p50, p99, extremes, ms) with the node's reported
        ``solve_time`` p50 beside them, and ``burst`` (requests published at once: wall
        time to the last answer, throughput, latency percentiles); ``correct`` whether every
        answer succeeded with the in-process path. Unless ``quick``, ``first_after_settle``:
        the first request to a second, fresh node sent one second after its endpoints
        matched (:func:`first_request_after`), which separates DDS start-up from the node.

    """
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from mtc_planner.ros import convert

    problem = sweep_problem(0.5)
    expected = {model: plan(problem, model=model).hand
                for model in ('min-torque-change', 'min-jerk')}
    sequential = sequential or (20 if quick else 200)
    burst = burst or (20 if quick else 200)
    out = {'movement': 'free (T3 -> T6, 0.5 s, 1 ms samples)', 'errors': []}
    with RosSession() as ros:
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        answers = {}

        def on_result(data):
            arrived = time.perf_counter()
            outcome = convert.decode_plan_result(data)
            answers[outcome.request_id] = (arrived, outcome)

        pub, t0 = _start_planner(ros, qos, on_result)
        out['startup_s'] = time.perf_counter() - t0
        sent = {}

        def send(rid, model):
            msg = _request(rid, problem, model)
            sent[rid] = time.perf_counter()
            pub.publish(msg)

        def check(rid, model):
            outcome = answers[rid][1]
            if outcome.status != convert.STATUS_SUCCESS:
                out['errors'].append(f'{rid}: status {outcome.status} {outcome.message}')
            elif np.max(np.abs(outcome.hand - expected[model])) > _PATH_ATOL:
                out['errors'].append(f'{rid}: hand path differs from the in-process plan')

        send('first', 'min-torque-change')
        ros.spin_until(lambda: 'first' in answers, 'the first answer')
        out['first_request_ms'] = 1e3 * (answers['first'][0] - sent['first'])
        out['first_request_solve_ms'] = 1e3 * answers['first'][1].solve_time
        check('first', 'min-torque-change')
        for model in ('min-torque-change', 'min-jerk'):
            lat, solve = [], []
            for k in range(sequential):
                rid = f'{model}-{k}'
                send(rid, model)
                ros.spin_until(lambda: rid in answers, f'answer {rid}')
                lat.append(answers[rid][0] - sent[rid])
                solve.append(answers[rid][1].solve_time)
                check(rid, model)
            out[model] = {'sequential': _percentiles(lat),
                          'solve_time_p50_ms': float(1e3 * np.median(solve))}
            ids = [f'{model}-burst-{k}' for k in range(burst)]
            start = time.perf_counter()
            for rid in ids:
                send(rid, model)
            ros.spin_until(lambda: all(r in answers for r in ids), f'{burst} answers')
            wall = max(answers[r][0] for r in ids) - start
            for rid in ids:
                check(rid, model)
            out[model]['burst'] = {'requests': burst, 'wall_s': wall,
                                   'throughput_per_s': burst / wall,
                                   'latency': _percentiles([answers[r][0] - sent[r]
                                                            for r in ids])}
    out['correct'] = not out['errors']
    if not quick:
        out['first_after_settle'] = first_request_after(1.0)
    return out


def _start_planner(ros, qos, on_result):
    """Start planner_node, wait until both topics are matched; return (publisher, t_start)."""
    from mtc_planner_msgs.msg import PlanRequest, PlanResult

    pub = ros.node.create_publisher(PlanRequest, 'plan_request', qos)
    sub = ros.node.create_subscription(PlanResult, 'plan_result', on_result, qos, raw=True)
    t0 = time.perf_counter()
    ros.start('mtc_planner.ros.planner')
    ros.spin_until(lambda: pub.get_subscription_count() > 0 and sub.get_publisher_count() > 0,
                   'planner_node', timeout=_STARTUP_TIMEOUT)
    return pub, t0


def first_request_after(settle_s: float) -> dict:
    """
    Return the first torque-change request's latency to a fresh planner, ``settle_s`` after.

    Returns
    -------
    dict
        ``settle_s``, ``latency_ms`` (publish to answer) and ``solve_ms`` (node-reported).

    """
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from mtc_planner.ros import convert

    problem = sweep_problem(0.5)
    answers = {}
    with RosSession() as ros:
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)

        def on_result(data):
            answers['first'] = (time.perf_counter(), convert.decode_plan_result(data))

        pub, _ = _start_planner(ros, qos, on_result)
        end = time.monotonic() + settle_s
        while time.monotonic() < end:
            ros.executor.spin_once(timeout_sec=0.01)
        start = time.perf_counter()
        pub.publish(_request('first', problem, 'min-torque-change'))
        ros.spin_until(lambda: 'first' in answers, 'the first answer')
    arrived, outcome = answers['first']
    return {'settle_s': settle_s, 'latency_ms': 1e3 * (arrived - start),
            'solve_ms': 1e3 * outcome.solve_time,
            'success': outcome.status == convert.STATUS_SUCCESS}


def _profile_torques(duration: float, dt: float) -> tuple:
    """Return a smooth torque profile from rest: t (N,) s and z (N, 2) N m."""
    t = np.arange(int(round(duration / dt)) + 1) * dt
    shape = np.sin(np.pi * t / duration) ** 2
    z = 0.05 * np.column_stack([shape * np.sin(2 * np.pi * t), shape * np.cos(3 * np.pi * t)
                                - shape])
    return t, z


def _core_plant_speed(x0, t, z, dt, block) -> dict:
    """Return the real-time factor of the core plant stepping ``block`` steps at a time."""
    arm = Arm()

    def run():
        x = x0
        for k in range(0, t.size - 1, block):
            x = simulate(arm, x, t[k:k + block + 1] - t[k], z[k:k + block + 1],
                         dt=dt).states[-1]
        return x

    t0 = time.perf_counter()
    run()
    wall = time.perf_counter() - t0
    return {'wall_s': wall, 'real_time_factor': float(t[-1] / wall),
            'profile': profile_top(run, calls=1)}


# Attempts at a reset call, within _TIMEOUT in all.
_RESET_ATTEMPTS = 4
# The as-fast-as-possible setting measured besides the default: joint_states for every
# 10th sample of a rollout (``fast.joint_states_every``), 100 Hz of simulated time.
_SIM_FAST_EVERY = 10


def _simulator_runs(t, z, x0, expect, repeats, every, markers_rate=None) -> list:
    """
    Play the profile `repeats` times on a fresh ``arm_sim_node``; return one row a run.

    `markers_rate` sets ``markers.rate`` (None: the node's default); this process subscribes
    to arm_markers (reliable) as a viewer would.
    """
    from mtc_planner_msgs.msg import RolloutStatus
    from mtc_planner_msgs.srv import ResetArm
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory
    from visualization_msgs.msg import MarkerArray

    from mtc_planner.ros import convert

    # Samples a rollout publishes: every `every`-th from the first, and the last.
    published = len(set(range(0, t.size, every)) | {t.size - 1})
    rows = []
    with RosSession() as ros:
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        statuses, executed, counter = {}, {}, [0]
        ros.node.create_subscription(
            RolloutStatus, 'rollout_status',
            lambda m: statuses.setdefault(m.rollout_id, (time.perf_counter(), m)), reliable)
        ros.node.create_subscription(
            JointTrajectory, 'executed_trajectory',
            lambda d: executed.setdefault(*(lambda tr: (tr.frame_id, tr))(
                convert.decode_joint_trajectory(d))), reliable, raw=True)
        ros.node.create_subscription(JointState, 'joint_states',
                                     lambda d: counter.__setitem__(0, counter[0] + 1),
                                     reliable, raw=True)
        ros.node.create_subscription(MarkerArray, 'arm_markers', lambda d: None, reliable,
                                     raw=True)
        pub = ros.node.create_publisher(JointTrajectory, 'torque_profile', reliable)
        options = {'fast.joint_states_every': every}
        if markers_rate is not None:
            options['markers.rate'] = float(markers_rate)
        ros.start('mtc_planner.ros.arm_sim', real_time=False,
                  rate=float(round(1.0 / (t[1] - t[0]), 6)), **options)
        client = ros.node.create_client(ResetArm, 'reset')
        ros.spin_until(lambda: client.service_is_ready() and pub.get_subscription_count() > 0
                       and ros.node.count_publishers('rollout_status') > 0
                       and ros.node.count_publishers('joint_states') > 0, 'arm_sim_node',
                       timeout=_STARTUP_TIMEOUT)
        for k in range(repeats):
            request = ResetArm.Request(position=x0[:2].tolist(), velocity=[0.0, 0.0],
                                       effort=[0.0, 0.0])
            # A reset is idempotent: it is repeated in case a request or its answer is lost
            # to a service that has only just matched (seen once in ten sessions here).
            for attempt in range(_RESET_ATTEMPTS):
                future = client.call_async(request)
                try:
                    ros.spin_until(future.done, 'the reset', timeout=_TIMEOUT / _RESET_ATTEMPTS)
                    break
                except TimeoutError:
                    if attempt == _RESET_ATTEMPTS - 1:
                        raise
            rid = f'bench-{k}'
            # Serialised beforehand, as the learning controller does: rclpy's conversion of a
            # 10,000-point JointTrajectory message alone takes about 50 ms.
            data = convert.encode_joint_trajectory(t, z=z, frame_id=rid)
            before = counter[0]
            start = time.perf_counter()
            pub.publish(data)
            ros.spin_until(lambda: rid in statuses and rid in executed,
                           'the rollout status', timeout=_TIMEOUT + t[-1])
            wall = statuses[rid][0] - start
            status = statuses[rid][1]
            traj = executed[rid]
            states = np.column_stack([traj.positions, traj.velocities, traj.effort])
            error = float(np.max(np.abs(states - expect))) if states.shape == expect.shape \
                else float('inf')
            rows.append({'wall_s': wall, 'samples': int(status.samples),
                         'expected_samples': published, 'received': counter[0] - before,
                         'state_error': error,
                         'done': status.status == RolloutStatus.STATUS_DONE})
    return rows


def _speed(duration, rows) -> dict:
    walls = [r['wall_s'] for r in rows]
    wall = float(np.median(walls))
    return {'wall_s': wall, 'wall_min_s': float(min(walls)), 'wall_max_s': float(max(walls)),
            'real_time_factor': duration / wall, 'runs': rows,
            'correct': all(r['done'] and r['state_error'] <= 1e-9 and
                           r['samples'] == r['expected_samples'] for r in rows)}


def simulator_speed(quick: bool = False, duration: float = None, repeats: int = None) -> dict:
    """
    Return the simulator's real-time factor as fast as possible at 1 kHz, with publishing.

    Two settings, each on a node of its own: the default (joint_states for every step) and
    ``fast.joint_states_every`` = 10 (every 10th sample of a rollout and its last; the
    executed_trajectory record keeps every step). hand_position and /clock go out every 20
    steps in both (``fast.aux_every``). This process subscribes to joint_states (reliable),
    as a recorder or a learning controller would.

    Parameters
    ----------
    quick : bool
        One profile of 2 s instead of three of 10 s.
    duration, repeats : optional
        Override the profile length (s) and the number of profiles played.

    Returns
    -------
    dict
        The default setting at the top level: ``simulated_s``, ``wall_s`` (median of the
        runs, publishing the profile to its rollout_status), ``wall_min_s``, ``wall_max_s``,
        ``real_time_factor``, ``runs`` (each with ``samples``: joint_states the node reports
        published, ``expected_samples``, ``received``: joint_states this process received,
        and ``state_error``), ``correct`` (every run done, its executed states equal to the
        core plant's simulation of the profile to 1e-9, and as many samples as the setting
        publishes); ``decimated``: the same for ``fast.joint_states_every`` (with
        ``joint_states_every``); ``joint_states_publish_us``: the wall time one more
        joint_states message costs (the difference of the two medians over the difference
        of their sample counts); ``core_plant``: the core plant's own speed in this process,
        without ROS, with a cProfile of it; ``markers_off``: the default setting again with
        ``markers.rate:=0`` (no arm_markers, no executed_hand_speed; robot_description is
        published once either way), and ``markers_overhead``: the default's median wall time
        over that one's, minus 1 (issue 18 allows 0.05).

    """
    duration = duration or (2.0 if quick else 10.0)
    dt = 1e-3
    x0 = np.array([0.5, 1.7, 0.0, 0.0, 0.0, 0.0])
    repeats = repeats or (1 if quick else 3)
    t, z = _profile_torques(duration, dt)
    expect = simulate(Arm(), x0, t, z, dt=dt).states
    every_step = _speed(duration, _simulator_runs(t, z, x0, expect, repeats, 1))
    decimated = _speed(duration, _simulator_runs(t, z, x0, expect, repeats, _SIM_FAST_EVERY))
    decimated['joint_states_every'] = _SIM_FAST_EVERY
    markers_off = _speed(duration, _simulator_runs(t, z, x0, expect, repeats, 1, 0.0))
    extra = every_step['runs'][0]['expected_samples'] - decimated['runs'][0]['expected_samples']
    # The core plant alone (no ROS, no publishing), in blocks of the node's fast default size,
    # separates the integrator's own speed from the node's.
    core = _core_plant_speed(x0, t, z, dt, block=200)
    return {'rate_hz': 1.0 / dt, 'simulated_s': duration, **every_step,
            'joint_states_every': 1, 'decimated': decimated,
            'joint_states_publish_us': (every_step['wall_s'] - decimated['wall_s']) / extra * 1e6,
            'core_plant': core, 'markers_off': markers_off,
            'markers_overhead': every_step['wall_s'] / markers_off['wall_s'] - 1.0,
            'correct': every_step['correct'] and decimated['correct'] and markers_off['correct']}


def learning_over_ros(quick: bool = False) -> dict:
    """
    Return the learning controller's run on the simulator over DDS (issue 9, section 5).

    Returns
    -------
    dict
        ``available`` (whether ``mtc_planner.ros.ilc`` exists), ``state``, ``message``,
        ``iterations``, ``rollouts``, ``wall_time_s`` (from the node's report: goal arrival to
        the end), ``bench_wall_s`` (publishing the goal to the final report) and
        ``terminal_position_error_m``.

    """
    try:
        from mtc_planner_msgs.msg import IlcIteration, PlanRequest
    except ImportError as error:
        return {'available': False, 'reason': str(error)}
    import importlib.util
    if importlib.util.find_spec('mtc_planner.ros.ilc') is None:
        return {'available': False, 'reason': 'mtc_planner.ros.ilc does not exist'}
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    problem = sweep_problem(0.5)
    with RosSession() as ros:
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        reports = []
        ros.node.create_subscription(IlcIteration, 'ilc_iteration',
                                     lambda m: reports.append((time.perf_counter(), m)),
                                     reliable)
        pub = ros.node.create_publisher(PlanRequest, 'ilc_goal', reliable)
        ros.start('mtc_planner.ros.arm_sim', real_time=False, rate=1000.0)
        ros.start('mtc_planner.ros.ilc')
        ros.spin_until(lambda: pub.get_subscription_count() > 0 and
                       ros.node.count_publishers('ilc_iteration') > 0 and
                       ros.node.count_subscribers('torque_profile') > 0 and
                       ros.node.count_publishers('torque_profile') > 0, 'ilc_node and arm_sim',
                       timeout=_STARTUP_TIMEOUT)
        start = time.perf_counter()
        pub.publish(_request('ilc-bench', problem, 'min-torque-change'))
        final = (IlcIteration.STATE_CONVERGED, IlcIteration.STATE_FAILED,
                 IlcIteration.STATE_CANCELLED)
        ros.spin_until(lambda: any(m.state in final for _, m in reports),
                       'the end of the learning run', timeout=120.0)
        arrived, last = next((a, m) for a, m in reports if m.state in final)
    return {'available': True, 'movement_s': problem.duration,
            'converged': last.state == IlcIteration.STATE_CONVERGED,
            'state': int(last.state), 'message': last.message, 'iterations': int(last.iteration),
            'rollouts': int(last.rollouts), 'wall_time_s': float(last.wall_time),
            'bench_wall_s': arrived - start,
            'terminal_position_error_m': float(last.terminal_position_error)}
