# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Bad input, through the planning function and through a planner process, and random requests.

Every bad request of issue 10 gets its status and a message naming the field, from
:func:`~mtc_planner.ros.convert.plan_spec_from_request` (what the node runs) and from a running
planner, which then serves the next good request. Hypothesis (derandomised, bounded) draws
thousands of requests, valid and invalid, for the planning function and a few hundred for the
node: each is answered by a trajectory meeting its boundary conditions or by an error status,
and nothing the node publishes holds NaN.
"""

import itertools
import math
import re
import warnings

from hypothesis import HealthCheck, Phase, given, settings, strategies as st
from mtc_planner_msgs.msg import PlanResult
import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from trajectory_msgs.msg import JointTrajectory

from mtc_planner.core.arm import Arm
from mtc_planner.core.planner import plan
from mtc_planner.core.problem import MovementProblem
from mtc_planner.ros import convert
from reliability import arm_fields, check_outcome, request, requests
from rosutil import RosHarness

NAN, INF = math.nan, math.inf
INVALID, UNREACHABLE = PlanResult.STATUS_INVALID_REQUEST, PlanResult.STATUS_UNREACHABLE
DEFAULTS = convert.PlannerDefaults()
TIMEOUT = 60.0
RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
# Request ids unique over the module's node tests (hypothesis draws the same ids again).
_IDS = itertools.count()

# (id, request, status, pattern the message must match: it names the field)
BAD = [
    ('unreachable-start', request(start=(0.9, 0.0)), UNREACHABLE, r'^start .* unreachable'),
    ('unreachable-goal', request(goal=(0.0, 0.01)), UNREACHABLE, r'^goal .* unreachable'),
    ('unreachable-via', request(via=[(0.3, 0.3), (2.0, 0.0)]), UNREACHABLE,
     r'^via_points\[1\] .* unreachable'),
    ('start-equals-goal', request(goal=(-0.175, 0.3)), INVALID, r'goal equals start'),
    ('start-equals-goal-mtc', request(model='min-torque-change', goal=(-0.175, 0.3)), INVALID,
     r'goal equals start'),
    ('via-on-start', request(via=[(-0.175, 0.3)]), INVALID,
     r'via_points\[0\] coincides with the start'),
    ('via-on-goal', request(via=[(0.0, 0.35), (0.075, 0.3)]), INVALID,
     r'via_points\[1\] coincides with the goal'),
    ('negative-duration', request(duration=-0.5), INVALID, r'^duration must be positive'),
    ('nan-duration', request(duration=NAN), INVALID, r'^duration must be finite'),
    ('inf-duration', request(duration=INF), INVALID, r'^duration must be finite'),
    ('tiny-duration', request(duration=1e-300), INVALID, r'^duration must be at least'),
    ('huge-duration', request(duration=1e9), INVALID, r'^duration must be at most'),
    ('three-joints', request(arm=arm_fields(mass=[1.0, 1.0, 1.0])), INVALID,
     r'^arm\.mass must have 2 entries'),
    ('one-length', request(arm=arm_fields(length=[0.3])), INVALID,
     r'^arm\.length must have 2 entries'),
    ('negative-mass', request(arm=arm_fields(mass=[-0.9, 1.1])), INVALID, r'^arm\.mass'),
    ('zero-length', request(arm=arm_fields(length=[0.0, 0.35])), INVALID,
     r'^arm\.length must be positive'),
    ('nan-inertia', request(arm=arm_fields(inertia=[NAN, 0.1])), INVALID,
     r'^arm\.inertia must be finite'),
    ('unknown-model', request(model='min-snap'), INVALID, r'^model must be one of'),
    ('nan-start', request(start=(NAN, 0.3)), INVALID, r'^start\.x must be finite'),
    ('inf-goal', request(goal=(0.075, INF)), INVALID, r'^goal\.y must be finite'),
    ('minus-inf-via', request(via=[(-INF, 0.3)]), INVALID, r'^via_points\[0\]\.x must be finite'),
    ('nan-anchor', request(spring_stiffness=10.0, anchor=(0.0, NAN)), INVALID,
     r'^spring_anchor\.y must be finite'),
    ('nan-gravity', request(gravity=(NAN, 0.0)), INVALID, r'^gravity\.x must be finite'),
    ('negative-stiffness', request(spring_stiffness=-5.0), INVALID,
     r'^spring_stiffness must be >= 0'),
    ('nan-stiffness', request(spring_stiffness=NAN), INVALID, r'^spring_stiffness must be finite'),
    ('negative-payload', request(payload_mass=-0.1), INVALID, r'^payload_mass must be >= 0'),
    ('negative-sample-period', request(sample_period=-1e-3), INVALID,
     r'^sample_period must be positive'),
    ('sample-period-above-duration', request(sample_period=0.7), INVALID,
     r'^sample_period \(0.7 s\) must not exceed the duration'),
    ('billion-samples', request(sample_period=0.6e-9), INVALID,
     r'^sample_period 6e-10 s would make 1e\+09 samples'),
    ('unknown-elbow', request(elbow='up'), INVALID, r'^elbow must be'),
    ('unknown-method', request(model='min-torque-change', method='newton'), INVALID, r'method'),
]
BAD_IDS = [case[0] for case in BAD]


def answer(msg, defaults=DEFAULTS):
    """
    Answer a PlanRequest in-process as the planner node does, and return the PlanOutcome.

    Request errors become their status; a ValueError of the solver (a hand path through a
    singularity, an unknown method) is an invalid request; anything else propagates.
    """
    try:
        spec = convert.plan_spec_from_request(msg, defaults)
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', RuntimeWarning)
            result = plan(spec.problem, model=spec.model,
                          **({'method': spec.method} if spec.method else {}))
    except convert.RequestError as error:
        return convert.PlanOutcome.failure(msg.request_id, error.status, error.message)
    except ValueError as error:
        return convert.PlanOutcome.failure(msg.request_id, INVALID, str(error))
    return convert.PlanOutcome.from_result(msg.request_id, result)


# ============================================================================ in-process
@pytest.mark.parametrize('case, bad, status, pattern', BAD, ids=BAD_IDS)
def test_bad_request_refused_by_the_planning_function(case, bad, status, pattern):
    outcome = answer(bad)
    assert outcome.status == status and outcome.t.size == 0, outcome.message
    assert re.search(pattern, outcome.message), outcome.message


def test_zero_sample_period_and_duration_are_the_defaults():
    outcome = answer(request(duration=0.0, sample_period=0.0))
    assert outcome.ok, outcome.message
    assert outcome.t[-1] == DEFAULTS.duration
    np.testing.assert_allclose(np.diff(outcome.t), DEFAULTS.sample_period, rtol=1e-9)


@pytest.mark.parametrize('fields, pattern', [
    ({'duration': -1.0}, r'^duration must be positive'),
    ({'duration': NAN}, r'^duration must be positive'),
    ({'dt': 0.0}, r'^dt must be positive'),
    ({'dt': 2.0}, r'^dt \(2.0 s\) must not exceed duration'),
    ({'goal': [NAN, 0.3]}, r'^goal must be finite'),
    ({'goal': [0.9, 0.0]}, r'^goal .* m: '),
    ({'via': [[-0.175, 0.3]]}, r'^via\[0\] coincides with the start'),
    ({'via': [[2.0, 0.0]]}, r'^via\[0\] .* unreachable'),
    ({'elbow': 'up'}, r'^elbow must be one of'),
], ids=['negative-duration', 'nan-duration', 'zero-dt', 'dt-above-duration', 'nan-goal',
        'unreachable-goal', 'via-on-start', 'unreachable-via', 'elbow'])
def test_bad_problem_refused_by_the_core(fields, pattern):
    """The core's own checks name the argument (its spelling: dt, via)."""
    args = {'arm': Arm(), 'duration': 1.0, 'start': [-0.175, 0.3], 'goal': [0.075, 0.3],
            **fields}
    with pytest.raises(ValueError, match=pattern):
        MovementProblem(**args)


def test_non_convergence_is_reported_with_the_best_iterate():
    """One iteration cannot converge: not success, the best iterate's finite numbers."""
    msg = request(model='min-torque-change', start=(0.58, 0.1), goal=(-0.1, 0.4), duration=1.0)
    spec = convert.plan_spec_from_request(msg, DEFAULTS)
    with pytest.warns(RuntimeWarning):
        result = plan(spec.problem, model='min-torque-change', maxiter=1)
    assert not result.success and result.nit == 1
    outcome = convert.PlanOutcome.from_result(msg.request_id, result)
    assert outcome.status == convert.STATUS_NOT_CONVERGED
    assert outcome.non_finite_field() is None and outcome.t.size == 1001
    # The best iterate, not the target: its end misses the goal (so it must not be success).
    full = plan(spec.problem, model='min-torque-change')
    assert full.success
    assert np.linalg.norm(outcome.hand[-1] - full.hand[-1]) > 1e-6
    assert result.cost_torque_change > 0 and math.isfinite(result.cost_torque_change)


def _check_in_process(msg):
    outcome = answer(msg)
    assert outcome.status != convert.STATUS_INTERNAL_ERROR, outcome.message
    check_outcome(msg, outcome)
    return outcome


@settings(max_examples=1500, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(requests(torque_change_share=0.0))
def test_random_minimum_jerk_requests_through_the_planning_function(msg):
    _check_in_process(msg)


@settings(max_examples=500, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(requests(torque_change_share=0.0, wild_share=0.0))
def test_random_valid_minimum_jerk_requests_are_planned(msg):
    """Reachable points, sane fields: planned, unless the path crosses the hole at the shoulder."""
    outcome = _check_in_process(msg)
    if not outcome.ok:
        assert re.search('leaves the workspace|singular|coincide|equals', outcome.message), \
            outcome.message


@settings(max_examples=150, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(requests(torque_change_share=1.0))
def test_random_torque_change_requests_through_the_planning_function(msg):
    _check_in_process(msg)


# ============================================================================ the node
class Planner(RosHarness):
    """A planner process and a node of the test process sending it requests."""

    def __init__(self, root):
        super().__init__(root, 'reliability_input')
        self.results = {}
        self.bad_published = []
        self.node.create_subscription(PlanResult, 'plan_result', self._on_result, RELIABLE,
                                      raw=True)
        self.node.create_subscription(
            JointTrajectory, 'planned_trajectory', self._on_trajectory,
            QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE), raw=True)
        self.publisher = self.node.create_publisher(type(request()), 'plan_request', RELIABLE)
        self.process = self.group.start(self.group.module('mtc_planner.ros.planner'),
                                        name='planner')
        self.graph.spin_until(lambda: self.publisher.get_subscription_count() > 0,
                              'the planner on plan_request', TIMEOUT)
        self.graph.spin_until(lambda: self.node.count_publishers('plan_result') > 0,
                              'the planner on plan_result', TIMEOUT)

    def _on_result(self, data):
        outcome = convert.decode_plan_result(data)
        # Answered exactly once: a second answer to an id is kept aside as a failure.
        if outcome.request_id in self.results:
            self.bad_published.append(f'second answer to {outcome.request_id}')
        self.results[outcome.request_id] = outcome

    def _on_trajectory(self, data):
        traj = convert.decode_joint_trajectory(data)
        for name in ('t', 'positions', 'velocities', 'accelerations', 'effort'):
            if not np.all(np.isfinite(getattr(traj, name))):
                self.bad_published.append(f'planned_trajectory {traj.frame_id}: NaN in {name}')

    def ask(self, *msgs, timeout=TIMEOUT):
        for msg in msgs:
            self.publisher.publish(msg)
        ids = [m.request_id for m in msgs]
        self.graph.spin_until(lambda: all(i in self.results for i in ids),
                              f'answers to {len(ids)} requests', timeout)
        return [self.results[i] for i in ids]


@pytest.fixture(scope='module')
def planner(tmp_path_factory):
    system = Planner(tmp_path_factory.mktemp('reliability_input'))
    try:
        yield system
    finally:
        system.close()


@pytest.mark.ros
def test_bad_requests_answered_by_the_node_which_goes_on_serving(planner):
    msgs = []
    for k, (case, bad, _, _) in enumerate(BAD):
        bad.request_id = f'bad-{case}'
        msgs += [bad, request(f'good-after-{case}', goal=(0.075, 0.3 + 0.001 * k))]
    outcomes = planner.ask(*msgs)
    for (case, bad, status, pattern), answer_, next_ in zip(BAD, outcomes[::2], outcomes[1::2]):
        assert answer_.status == status, f'{case}: {answer_.message}'
        assert re.search(pattern, answer_.message), f'{case}: {answer_.message}'
        assert answer_.t.size == 0 and answer_.non_finite_field() is None
        assert next_.ok, f'after {case}: {next_.message}'
    assert planner.process.running(), planner.process.describe()
    assert planner.bad_published == []


@pytest.mark.ros
@settings(max_examples=15, derandomize=True, deadline=None,
          # Shrinking a burst sent to a process takes minutes: report the burst as drawn.
          phases=[Phase.explicit, Phase.reuse, Phase.generate],
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                 HealthCheck.function_scoped_fixture])
@given(st.lists(requests(torque_change_share=0.1), min_size=20, max_size=20))
def test_random_requests_through_the_node(planner, msgs):
    """A few hundred random requests in bursts of 20: each answered once, none with NaN."""
    for msg in msgs:
        msg.request_id = f'node-{next(_IDS)}'
    for msg, outcome in zip(msgs, planner.ask(*msgs)):
        assert outcome.status != convert.STATUS_INTERNAL_ERROR, outcome.message
        check_outcome(msg, outcome)
    assert planner.process.running(), planner.process.describe()
    assert planner.bad_published == []
