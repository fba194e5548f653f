# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The planner node as a process, driven over DDS by other processes and by this one.

One planner and one simulator (as fast as possible) serve the module's tests: answers equal to
``mtc-plan``'s, 50 requests in order, bad requests and the next good one, the service, the
action with feedback and cancel, the ``goal`` topic executed on the simulator, parameter
validation; the last tests stop nodes with SIGINT and SIGTERM and check their exit codes.
"""

import itertools
import json
import math
from pathlib import Path
import re
import signal
import subprocess
import sys
import time

from geometry_msgs.msg import Point, PointStamped
from mtc_planner_msgs.action import PlanMovement
from mtc_planner_msgs.msg import PlanRequest, PlanResult, RolloutStatus
from mtc_planner_msgs.srv import ComputePlan
import numpy as np
import pytest
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.action import ActionClient
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from trajectory_msgs.msg import JointTrajectory

from mtc_planner.core.arm import Arm
from mtc_planner.ros import convert
from rosutil import Graph, ProcessGroup, RosHarness

pytestmark = pytest.mark.ros

RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
TIMEOUT = 60.0
# A planner is on the graph once its kernels are compiled; on a cold numba cache (a fresh
# checkout, or kernels just edited) that compilation alone takes tens of seconds on 2 cores.
START_TIMEOUT = 300.0


class System(RosHarness):
    """The module's planner and simulator processes and a node of the test process."""

    def __init__(self, root):
        super().__init__(root, 'planner_test')
        self.results = {}
        self.order = []
        self.node.create_subscription(PlanResult, 'plan_result', self._on_result, RELIABLE,
                                      raw=True)
        self.requests = self.node.create_publisher(PlanRequest, 'plan_request', RELIABLE)

    def _on_result(self, data):
        outcome = convert.decode_plan_result(data)
        self.order.append(outcome.request_id)
        self.results.setdefault(outcome.request_id, outcome)

    def start(self, *args, **parameters):
        """Start the planner and the simulator; wait until both serve."""
        self.planner = self.group.start(self.group.module(
            'mtc_planner.ros.planner', *args, **parameters), name='planner')
        self.sim = self.group.start(self.group.module(
            'mtc_planner.ros.arm_sim', real_time=False), name='arm_sim')
        self.graph.wait_for_service(ComputePlan, 'compute_plan', timeout=START_TIMEOUT)
        self.graph.spin_until(lambda: self.requests.get_subscription_count() > 0,
                              'the planner on plan_request', TIMEOUT)
        self.graph.spin_until(lambda: self.node.count_publishers('plan_result') > 0,
                              'the planner on plan_result', TIMEOUT)

    def send(self, *requests):
        for msg in requests:
            self.requests.publish(msg)

    def wait_results(self, ids, timeout=TIMEOUT):
        self.graph.spin_until(lambda: all(i in self.results for i in ids),
                              f'answers to {len(ids)} requests', timeout)
        return [self.results[i] for i in ids]


@pytest.fixture(scope='module')
def system(tmp_path_factory):
    system = System(tmp_path_factory.mktemp('planner'))
    try:
        system.start()
        yield system
    finally:
        system.close()


def request(request_id, model='min-jerk', start=(-0.175, 0.3), goal=(0.075, 0.3), duration=0.6,
            **fields):
    msg = PlanRequest(request_id=request_id, model=model, duration=duration, **fields)
    msg.start.x, msg.start.y = start
    msg.goal.x, msg.goal.y = goal
    return msg


# ============================================================================ answers
CLI_CASES = {
    'spring': ['--model', 'min-torque-change', '--start', '-0.175', '0.3', '--goal', '0.075',
               '0.3', '--duration', '0.6', '--spring-k', '70', '--spring-anchor', '-0.034',
               '0.253'],
    'via': ['--model', 'min-torque-change', '--start', '0.075', '0.45', '--goal', '-0.05', '0.3',
            '--via', '-0.0336', '0.4134', '--duration', '1.0', '--dt', '0.002'],
    'vertical': ['--model', 'min-jerk', '--start', '0.25', '0.4', '--goal', '0.35', '-0.2',
                 '--duration', '0.8', '--gravity', '0', '9.81', '--elbow', 'negative',
                 '--payload', '0.3'],
}


def test_answers_equal_those_of_mtc_plan(system, tmp_path):
    """mtc-request in another process gets what mtc-plan computes, to 1e-9."""
    procs = {}
    for name, options in CLI_CASES.items():
        for tool in ('plan', 'request'):
            out = tmp_path / f'{name}-{tool}.json'
            argv = [sys.executable, '-m', f'mtc_planner.cli.{tool}', *options, '--output',
                    str(out)]
            if tool == 'request':
                argv += ['--request-id', f'cli-{name}', '--timeout', '60']
            procs[name, tool] = (subprocess.Popen(argv, env=system.group.env,
                                                  stderr=subprocess.PIPE), out)
    for (name, tool), (proc, out) in procs.items():
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == 0, f'{tool} {name}: {err.decode()}'
    for name in CLI_CASES:
        planned = json.loads(procs[name, 'plan'][1].read_text())
        answered = json.loads(procs[name, 'request'][1].read_text())
        assert answered['request_id'] == f'cli-{name}' and answered['status'] == 0
        assert answered['model'] == planned['model']
        for key in ('hand', 'joint_positions', 'joint_velocities', 'torques', 'via_times'):
            np.testing.assert_allclose(answered[key], planned[key], rtol=0, atol=1e-9,
                                       err_msg=f'{name}: {key}')
        # Times travel as (sec, nanosec) stamps: exact to the nanosecond.
        np.testing.assert_allclose(answered['t'], planned['t'], rtol=0, atol=0.6e-9)
        for key in ('cost_torque_change', 'cost_jerk'):
            assert answered[key] == pytest.approx(planned[key], rel=1e-12, abs=1e-12)


def test_fifty_requests_back_to_back_are_answered_in_order(system):
    ids = [f'burst-{k}' for k in range(50)]
    msgs = [request(i, model='min-torque-change' if k % 5 == 0 else 'min-jerk',
                    goal=(0.075, 0.3 + 0.002 * k)) for k, i in enumerate(ids)]
    first = len(system.order)
    system.send(*msgs)
    outcomes = system.wait_results(ids)
    assert [i for i in system.order[first:] if i.startswith('burst-')] == ids
    for k, outcome in enumerate(outcomes):
        assert outcome.ok, outcome.message
        assert outcome.model == msgs[k].model
        np.testing.assert_allclose(outcome.hand[-1], [0.075, 0.3 + 0.002 * k], atol=1e-6)


def test_planned_trajectory_holds_the_newest_plan_of_a_burst(system):
    # The planner sends planned_trajectory once its queue is empty; the burst's last request
    # fails, so the newest successful plan is the one before it.
    ids = [f'newest-{k}' for k in range(30)]
    msgs = [request(i, goal=(0.075, 0.3 + 0.002 * k)) for k, i in enumerate(ids)]
    msgs[-1] = request(ids[-1], goal=(0.9, 0.0))          # unreachable
    system.send(*msgs)
    outcomes = system.wait_results(ids)
    assert all(o.ok for o in outcomes[:-1]) and not outcomes[-1].ok
    latest = []
    late = system.node.create_subscription(
        JointTrajectory, 'planned_trajectory', latest.append,
        QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.TRANSIENT_LOCAL))
    try:
        system.graph.spin_until(lambda: latest, 'the latched plan')
        assert latest[-1].header.frame_id == ids[-2]
        final = Arm().forward_kinematics(np.array(latest[-1].points[-1].positions))
        np.testing.assert_allclose(final, [0.075, 0.3 + 0.002 * 28], atol=1e-6)
    finally:
        system.node.destroy_subscription(late)


NAN = float('nan')
BAD = [
    ('unreachable', request('bad-far', goal=(0.9, 0.0)), PlanResult.STATUS_UNREACHABLE,
     'goal .* unreachable'),
    ('negative-duration', request('bad-duration', duration=-1.0),
     PlanResult.STATUS_INVALID_REQUEST, 'duration must be positive'),
    ('nan', request('bad-nan', goal=(NAN, 0.3)), PlanResult.STATUS_INVALID_REQUEST,
     'goal.x must be finite'),
    ('unknown-model', request('bad-model', model='min-snap'), PlanResult.STATUS_INVALID_REQUEST,
     'model must be one of'),
    ('unknown-method', request('bad-method', model='min-torque-change', method='newton'),
     PlanResult.STATUS_INVALID_REQUEST, 'method'),
]


@pytest.mark.parametrize('case, bad, status, pattern', BAD, ids=[b[0] for b in BAD])
def test_a_bad_request_is_answered_and_the_next_good_one_served(system, case, bad, status,
                                                                pattern):
    good = request(f'good-after-{case}', model='min-torque-change')
    system.send(bad, good)
    answer, next_answer = system.wait_results([bad.request_id, good.request_id])
    assert answer.status == status and answer.t.size == 0
    assert answer.cost_torque_change == 0.0
    assert re.search(pattern, answer.message), answer.message
    assert next_answer.ok and next_answer.t.size == 601
    assert system.planner.running()


def test_compute_plan_service(system):
    response = system.graph.call(ComputePlan, 'compute_plan', ComputePlan.Request(
        request=request('srv', model='min-torque-change', via_points=[Point(x=-0.05, y=0.33)])))
    result = response.result
    assert result.request_id == 'srv' and result.status == PlanResult.STATUS_SUCCESS
    outcome = convert.outcome_from_msg(result)
    assert outcome.via_times.shape == (1,) and 0 < outcome.via_times[0] < 0.6
    assert outcome.iterations >= 1
    # The service's answer is also published, like every answer.
    assert system.wait_results(['srv'])[0].ok


def _action_client(system):
    client = ActionClient(system.node, PlanMovement, 'plan_movement')
    system.graph.spin_until(client.server_is_ready, 'the plan_movement action', TIMEOUT)
    return client


def _goal_with_feedback(system, client, goal_request, feedback, wait):
    """
    Send one goal and collect its feedback into ``feedback`` before asking for its result.

    rclpy's ActionClient drops a goal's feedback callback once its result has arrived, and
    the planner sends the feedback just before the result (when the solve ends): a result
    asked for at once can arrive in the same wait as the feedback and discard it. So the
    result is asked for only after ``wait`` (``Graph.spin_until`` arguments) held or timed
    out; returns (whether it held, the result response).
    """
    goal_future = client.send_goal_async(
        PlanMovement.Goal(request=goal_request),
        feedback_callback=lambda msg: feedback.append(msg.feedback))
    handle = system.graph.spin_until(lambda: goal_future.done() and goal_future.result(),
                                     'the goal to be accepted')
    try:
        system.graph.spin_until(*wait)
        held = True
    except TimeoutError:
        held = False
    result_future = handle.get_result_async()
    system.graph.spin_until(result_future.done, 'the action result')
    return held, result_future.result()


def test_action_reports_feedback_and_its_result(system):
    client = _action_client(system)
    # The goal services can match before the feedback topic does, and feedback sent before
    # the planner's writer has matched this client's reader is lost: warm-up goals until
    # one's feedback arrives.
    deadline = time.monotonic() + TIMEOUT
    for k in itertools.count():
        warm = []
        held, _ = _goal_with_feedback(
            system, client, request(f'action-warm-up-{k}', model='min-torque-change'), warm,
            (lambda: warm, 'warm-up feedback', 2.0))
        if held:
            break
        assert time.monotonic() < deadline, f'no feedback from {k + 1} warm-up goals'
    feedback = []
    goal = request('action', model='min-torque-change')
    held, done = _goal_with_feedback(system, client, goal, feedback,
                                     (lambda: len(feedback) >= 2, 'feedback'))
    assert held, feedback
    assert done.status == 4  # GoalStatus.STATUS_SUCCEEDED
    result = done.result.result
    assert result.status == PlanResult.STATUS_SUCCESS and result.iterations >= 1
    residuals = [f.residual for f in feedback]
    assert [f.iteration for f in feedback] == list(range(len(feedback)))
    assert all(math.isfinite(r) for r in residuals) and residuals[-1] < residuals[0]
    client.destroy()


def test_action_cancelled_while_queued(system):
    client = _action_client(system)
    # Requests ahead of the goal keep it queued long enough for the cancel to arrive first.
    # The solver takes about a millisecond: 200 two-second movements (2001 samples each to
    # build and publish) keep the queue busy for well over the cancel's round trip.
    ahead = [request(f'ahead-{k}', model='min-torque-change', duration=2.0)
             for k in range(200)]
    system.send(*ahead)
    # Once the first is answered the others are in the planner's queue, ahead of the goal.
    system.graph.spin_until(lambda: 'ahead-0' in system.results, 'the first request ahead')
    goal_future = client.send_goal_async(
        PlanMovement.Goal(request=request('to-cancel', model='min-torque-change')))
    handle = system.graph.spin_until(lambda: goal_future.done() and goal_future.result(),
                                     'the goal to be accepted')
    cancel_future = handle.cancel_goal_async()
    system.graph.spin_until(cancel_future.done, 'the cancel answer')
    result_future = handle.get_result_async()
    system.graph.spin_until(result_future.done, 'the action result')
    assert result_future.result().status == 5  # GoalStatus.STATUS_CANCELED
    result = result_future.result().result.result
    assert result.status == PlanResult.STATUS_CANCELLED and 'cancelled' in result.message
    assert all(o.ok for o in system.wait_results([m.request_id for m in ahead]))
    client.destroy()


def test_goal_topic_plans_from_the_current_posture_and_runs_on_the_simulator(system):
    statuses = []
    system.node.create_subscription(RolloutStatus, 'rollout_status', statuses.append, RELIABLE)
    latest = []
    system.node.create_subscription(
        JointTrajectory, 'planned_trajectory', latest.append,
        QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.TRANSIENT_LOCAL))
    goal_pub = system.node.create_publisher(PointStamped, 'goal', 10)
    system.graph.spin_until(lambda: goal_pub.get_subscription_count() > 0, 'planner on goal')
    system.graph.wait_for_publishers('joint_states')
    system.graph.spin_until(lambda: system.node.count_publishers('rollout_status') > 0,
                            'the simulator on rollout_status')
    target = (0.075, 0.45)
    sent = []

    def posted_and_done():
        # Until the planner has heard the arm's joint_states, a goal is refused (status
        # invalid request, "posture is unknown"); post it again then.
        done = [s for s in statuses if s.rollout_id in sent]
        if done:
            return done[0]
        if not sent or (sent[-1] in system.results and not system.results[sent[-1]].ok):
            sent.append(f'goal-{len(sent) + 1}')
            goal_pub.publish(PointStamped(point=Point(x=target[0], y=target[1])))
        return None

    status = system.graph.spin_until(posted_and_done, 'the goal to be played', TIMEOUT)
    assert status.status == RolloutStatus.STATUS_DONE, status.message
    # Topics are not ordered with each other: the rollout can end before its plan_result
    # has reached this process.
    outcome = system.graph.spin_until(lambda: system.results.get(status.rollout_id),
                                      'the goal\'s plan_result')
    assert outcome.ok and outcome.model == 'min-torque-change'
    assert outcome.t[-1] == pytest.approx(0.5)  # the planner's default duration
    assert status.samples == outcome.t.size
    # It started from the simulator's initial posture (parameter initial_position).
    np.testing.assert_allclose(outcome.q[0], [0.5, 1.7], atol=1e-12)
    np.testing.assert_allclose(outcome.hand[-1], target, atol=1e-6)
    system.graph.spin_until(lambda: latest and latest[-1].header.frame_id == status.rollout_id,
                            'the latest plan on planned_trajectory')
    final = Arm().forward_kinematics(np.array(latest[-1].points[-1].positions))
    np.testing.assert_allclose(final, target, atol=1e-6)


# ============================================================================ parameters
def _set(system, *params):
    response = system.graph.call(SetParameters, 'planner/set_parameters',
                                 SetParameters.Request(
                                     parameters=[p.to_parameter_msg() for p in params]))
    return response.results


@pytest.mark.parametrize('params, reason', [
    ([Parameter('duration', value=-1.0)], ''),
    ([Parameter('model', value='min-snap')], 'model must be one of'),
    ([Parameter('method', value='newton')], 'method must be one of'),
    ([Parameter('arm.mass', value=[1.0])], 'arm.mass must have 2 entries'),
    ([Parameter('arm.length', value=[0.0, 0.35])], 'arm.length must be positive'),
    ([Parameter('arm.inertia', value=[0.001, 0.1])], 'arm.inertia'),
    ([Parameter('sample_period', value=0.9)], 'sample_period'),
    ([Parameter('qos.result_depth', value=5)], ''),
], ids=['range', 'model', 'method', 'arm-length', 'zero-length', 'parallel-axis',
        'period-above-duration', 'read-only'])
def test_parameter_validation_rejects_bad_values(system, params, reason):
    results = _set(system, *params)
    assert not results[0].successful
    assert reason in results[0].reason


def test_a_valid_parameter_change_applies_to_the_next_request(system):
    assert _set(system, Parameter('duration', value=0.7))[0].successful
    try:
        system.send(request('default-duration', duration=0.0))
        outcome = system.wait_results(['default-duration'])[0]
        assert outcome.ok and outcome.t[-1] == pytest.approx(0.7)
    finally:
        assert _set(system, Parameter('duration', value=0.5))[0].successful


def test_a_solve_stopped_early_is_not_converged_with_its_best_iterate(system):
    assert _set(system, Parameter('solver.maxiter', value=1))[0].successful
    try:
        system.send(request('one-iteration', model='min-torque-change',
                            start=(0.58, 0.1), goal=(-0.1, 0.4), duration=1.0))
        outcome = system.wait_results(['one-iteration'])[0]
    finally:
        assert _set(system, Parameter('solver.maxiter', value=0))[0].successful
    assert outcome.status == PlanResult.STATUS_NOT_CONVERGED, outcome.message
    assert 'iteration limit' in outcome.message and outcome.iterations == 1
    assert outcome.t.size == 1001 and outcome.non_finite_field() is None


# ============================================================================ signals
def test_nodes_exit_cleanly_on_sigint_and_sigterm(system, tmp_path):
    """
    Each node stops within 2 s with exit code 0, on SIGINT and on SIGTERM.

    The second pair runs in a namespace with the package's parameter files, edited.
    """
    config = Path(__file__).resolve().parents[1] / 'config'
    planner_yaml, sim_yaml = tmp_path / 'planner.yaml', tmp_path / 'arm_sim.yaml'
    planner_yaml.write_text((config / 'planner.yaml').read_text().replace(
        'duration: 0.5 ', 'duration: 0.65'))
    sim_yaml.write_text((config / 'arm_sim.yaml').read_text().replace(
        'payload_mass: 0.0 ', 'payload_mass: 0.25'))
    extra = ProcessGroup(tmp_path, system.group.env)
    namespace = ['--ros-args', '-r', '__ns:=/extra', '--params-file']
    try:
        planner = extra.start(extra.module('mtc_planner.ros.planner', *namespace,
                                           str(planner_yaml)), name='planner2')
        sim = extra.start(extra.module('mtc_planner.ros.arm_sim', *namespace, str(sim_yaml)),
                          name='arm_sim2')
        graph = Graph(system.node, system.executor, extra.processes)
        # Relative names resolve in the namespace: these are the second pair's interfaces.
        graph.wait_for_service(ComputePlan, '/extra/compute_plan', timeout=START_TIMEOUT)
        graph.wait_for_publishers('/extra/joint_states', timeout=TIMEOUT)
        for node, name, expected in (('planner', 'duration', 0.65),
                                     ('arm_sim', 'payload_mass', 0.25)):
            values = graph.call(GetParameters, f'/extra/{node}/get_parameters',
                                GetParameters.Request(names=[name])).values
            assert values[0].double_value == expected
        for proc, signum in ((system.planner, signal.SIGINT), (system.sim, signal.SIGTERM),
                             (planner, signal.SIGTERM), (sim, signal.SIGINT)):
            assert proc.stop(signum, timeout=2.0) == 0, proc.describe()
    finally:
        extra.stop_all()
