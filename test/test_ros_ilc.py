# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The learning controller node over DDS: it learns on the simulator node, in other processes.

The module's system: a planner, a simulator of the planner's own arm (Table 1) with its
learning controller, and, in the namespace ``/payload``, a simulator holding an extra 0.5 kg
the planner does not know about, with a second learning controller (its planner calls go to
the global planner). The simulators run as fast as possible, at 1 kHz. The movement is
Fig. 9's free movement T3 -> T6 in 0.6 s (``core.targets``: ``fig3b``).

Oracles: the planner node's minimum torque-change solution (``compute_plan``) for the
simulated arm's true parameters, the issue's bounds on iterations and rollouts (3n + 1 = 7 per
iteration, plus the last nominal), and Fig. 9's steady approach (the error falls by the
factor 1 - gamma per iteration, docs/ilc.md section 4).
"""

import math

from geometry_msgs.msg import Point
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from mtc_planner_msgs.msg import IlcIteration, PlanRequest
from mtc_planner_msgs.srv import ComputePlan
import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from trajectory_msgs.msg import JointTrajectory

from mtc_planner.core.arm import Arm
from mtc_planner.core.ilc import torque_change_cost
from mtc_planner.core.targets import MOVEMENTS
from mtc_planner.ros import convert
from rosutil import RosHarness

pytestmark = pytest.mark.ros

RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Bound of every wait for processes and graph; of a whole learning run.
TIMEOUT = 60.0
RUN_TIMEOUT = 180.0
MOVEMENT = MOVEMENTS['fig3b']
PAYLOAD = 0.5  # kg in the hand of the /payload simulator, unknown to the planner
# Rollouts per iteration: the nominal one and 3n = 6 perturbed ones (eq. A.7).
PER_ITERATION = 7


def goal_request(goal_id, movement=MOVEMENT, **fields):
    """Return the PlanRequest of a movement (the model's environment: none)."""
    request = PlanRequest(request_id=goal_id, **{'duration': movement.duration, **fields})
    request.start.x, request.start.y = movement.start
    request.goal.x, request.goal.y = movement.goal
    return request


class System(RosHarness):
    """The module's processes and a node of the test process listening to them."""

    def __init__(self, root):
        super().__init__(root, 'ilc_test')
        self.iterations = {}
        self.learned = {}
        self.goals = {}
        for ns in ('', '/payload'):
            self.node.create_subscription(IlcIteration, f'{ns}/ilc_iteration',
                                          self._on_iteration, RELIABLE)
            self.node.create_subscription(JointTrajectory, f'{ns}/learned_trajectory',
                                          self._on_learned, LATCHED, raw=True)
            self.goals[ns] = self.node.create_publisher(PlanRequest, f'{ns}/ilc_goal', RELIABLE)

    def _on_iteration(self, msg):
        self.iterations.setdefault(msg.goal_id, []).append(msg)

    def _on_learned(self, data):
        traj = convert.decode_joint_trajectory(data)
        self.learned[traj.frame_id] = traj

    def start(self):
        module = self.group.module
        self.group.start(module('mtc_planner.ros.planner'), name='planner')
        self.group.start(module('mtc_planner.ros.arm_sim', real_time=False), name='arm_sim')
        self.group.start(module('mtc_planner.ros.ilc'), name='ilc')
        payload = ['--ros-args', '-r', '__ns:=/payload']
        self.group.start(module('mtc_planner.ros.arm_sim', *payload, real_time=False,
                                payload_mass=PAYLOAD), name='arm_sim_payload')
        self.group.start(module('mtc_planner.ros.ilc', *payload, '-r',
                                'compute_plan:=/compute_plan',
                                initial_command='min-torque-change'), name='ilc_payload')
        self.graph.wait_for_service(ComputePlan, 'compute_plan', timeout=TIMEOUT)
        for ns, publisher in self.goals.items():
            self.graph.spin_until(lambda p=publisher: p.get_subscription_count() > 0,
                                  f'the learning controller on {ns}/ilc_goal', TIMEOUT)
            self.graph.spin_until(
                lambda t=f'{ns}/ilc_iteration': self.node.count_publishers(t) > 0,
                f'the learning controller on {ns}/ilc_iteration', TIMEOUT)
            self.graph.spin_until(
                lambda t=f'{ns}/joint_states': self.node.count_publishers(t) > 0,
                f'the simulator on {ns}/joint_states', TIMEOUT)

    def learn(self, request, ns=''):
        """Send a goal; return its ilc_iteration messages once the run has ended."""
        self.goals[ns].publish(request)
        return self.wait_end(request.request_id)

    def wait_end(self, goal_id):
        return self.graph.spin_until(
            lambda: (lambda msgs: msgs if msgs and msgs[-1].state != IlcIteration.STATE_RUNNING
                     else None)(self.iterations.get(goal_id)),
            f'the end of learning goal {goal_id}', RUN_TIMEOUT)

    def learned_of(self, goal_id):
        return self.graph.spin_until(lambda: self.learned.get(goal_id),
                                     f'the learned trajectory of {goal_id}', TIMEOUT)

    def plan(self, request_id, payload_mass=0.0):
        """Return the planner's minimum torque-change solution of the movement."""
        request = goal_request(request_id, model=PlanRequest.MODEL_MIN_TORQUE_CHANGE,
                               payload_mass=payload_mass)
        response = self.graph.call(ComputePlan, 'compute_plan',
                                   ComputePlan.Request(request=request), timeout=TIMEOUT)
        outcome = convert.outcome_from_msg(response.result)
        assert outcome.ok, outcome.message
        return outcome

    def set(self, node, **parameters):
        results = self.graph.call(SetParameters, f'{node}/set_parameters', SetParameters.Request(
            parameters=[Parameter(k, value=v).to_parameter_msg()
                        for k, v in parameters.items()]), timeout=TIMEOUT).results
        return results

    def transition(self, node, *transitions):
        for transition in transitions:
            response = self.graph.call(ChangeState, f'{node}/change_state', ChangeState.Request(
                transition=Transition(id=transition)), timeout=TIMEOUT)
            assert response.success, f'{node}: transition {transition} failed'

    def cycle(self, node):
        """Deactivate, clean up, configure and activate a lifecycle node."""
        self.transition(node, Transition.TRANSITION_DEACTIVATE, Transition.TRANSITION_CLEANUP,
                        Transition.TRANSITION_CONFIGURE, Transition.TRANSITION_ACTIVATE)


@pytest.fixture(scope='module')
def system(tmp_path_factory):
    system = System(tmp_path_factory.mktemp('ilc'))
    try:
        system.start()
        yield system
    finally:
        system.close()


@pytest.fixture(scope='module')
def optimum(system):
    """Return the planner's minimum torque-change solution for the planner's own arm."""
    return system.plan('optimum')


def _hand(arm, traj):
    return arm.forward_kinematics(traj.positions)


def _check_iterations(msgs, goal_id):
    """Check the reports of one run: numbered, counted, timed; return the final one."""
    final = msgs[-1]
    assert [m.goal_id for m in msgs] == [goal_id] * len(msgs)
    assert [m.state for m in msgs[:-1]] == [IlcIteration.STATE_RUNNING] * (len(msgs) - 1)
    assert [m.iteration for m in msgs] == list(range(len(msgs)))
    # A running report counts the nominal and the perturbed rollouts of its iteration; the
    # final one ends with its nominal rollout.
    assert [m.rollouts for m in msgs[:-1]] == [PER_ITERATION * (k + 1)
                                               for k in range(len(msgs) - 1)]
    assert final.rollouts == PER_ITERATION * final.iteration + 1
    assert all(a.wall_time < b.wall_time for a, b in zip(msgs, msgs[1:]))
    return final


def _check_learned(system, goal_id, msgs, reference, arm, path_tol, record, cost_rtol=5e-3):
    """Check the learned trajectory against the final report and a reference; record both."""
    final = msgs[-1]
    traj = system.learned_of(goal_id)
    np.testing.assert_allclose(traj.t, reference.t, atol=1e-9)
    hand = _hand(arm, traj)
    goal = np.asarray(MOVEMENT.goal)
    assert np.linalg.norm(hand[-1] - goal) == pytest.approx(final.terminal_position_error,
                                                            rel=1e-6, abs=1e-12)
    deviation = float(np.max(np.linalg.norm(hand - reference.hand, axis=1)))
    assert deviation < path_tol
    cost = torque_change_cost(traj.t, traj.effort)
    # The figures of the run, for the report (junit properties).
    for name, value in (('iterations', final.iteration), ('rollouts', final.rollouts),
                        ('wall_time_s', round(final.wall_time, 2)),
                        ('terminal_error_mm',
                         float(f'{1e3 * final.terminal_position_error:.3g}')),
                        ('path_vs_reference_mm', float(f'{1e3 * deviation:.3g}')),
                        ('cost_vs_reference_percent',
                         float(f'{100 * (cost / reference.cost_torque_change - 1):.3g}')),
                        ('errors_mm', [float(f'{1e3 * m.terminal_position_error:.3g}')
                                       for m in msgs])):
        record(name, value)
    assert cost == pytest.approx(final.cost_torque_change, rel=1e-9)
    assert cost == pytest.approx(reference.cost_torque_change, rel=cost_rtol)
    np.testing.assert_allclose(traj.velocities[[0, -1]], 0.0, atol=1e-2)
    return deviation, cost


def test_free_movement_from_rest_learns_the_torque_change_optimum(system, optimum,
                                                                  record_property):
    request = goal_request('free-rest')
    # A goal the controller cannot learn, sent while the first is being learned: it waits
    # its turn and is answered, not dropped.
    unreachable = goal_request('unreachable')
    unreachable.goal.x = 1.0
    system.goals[''].publish(request)
    system.goals[''].publish(unreachable)
    msgs = system.wait_end('free-rest')
    final = _check_iterations(msgs, 'free-rest')
    assert final.state == IlcIteration.STATE_CONVERGED, final.message
    assert final.iteration <= 6 and final.rollouts <= 43
    assert final.terminal_position_error < 1e-4
    # Iteration 0 holds the torque at rest: the hand stays at the start, C_T is zero.
    distance = np.linalg.norm(np.subtract(MOVEMENT.goal, MOVEMENT.start))
    assert msgs[0].terminal_position_error == pytest.approx(distance, rel=1e-9)
    assert msgs[0].cost_torque_change == 0.0
    _check_learned(system, 'free-rest', msgs, optimum, Arm(), 0.5e-3, record_property)
    refused = system.wait_end('unreachable')
    assert len(refused) == 1 and refused[0].state == IlcIteration.STATE_FAILED
    assert 'goal' in refused[0].message and 'unreachable' in refused[0].message
    assert refused[0].rollouts == 0
    assert refused[0].stamp.sec * 10**9 + refused[0].stamp.nanosec > \
        final.stamp.sec * 10**9 + final.stamp.nanosec


def test_free_movement_from_a_minimum_jerk_command(system, optimum, record_property):
    assert all(r.successful for r in system.set('ilc', initial_command='min-jerk'))
    try:
        msgs = system.learn(goal_request('free-min-jerk'))
    finally:
        system.set('ilc', initial_command='rest')
    final = _check_iterations(msgs, 'free-min-jerk')
    assert final.state == IlcIteration.STATE_CONVERGED, final.message
    assert final.iteration <= 6 and final.rollouts <= 43
    assert final.terminal_position_error < 1e-4
    # The minimum-jerk plan already reaches the goal; learning lowers its C_T.
    assert msgs[0].terminal_position_error < 1e-4
    assert msgs[0].cost_torque_change > 1.02 * final.cost_torque_change
    _check_learned(system, 'free-min-jerk', msgs, optimum, Arm(), 0.5e-3, record_property)


@pytest.mark.slow
def test_slowdown_gamma_04_error_falls_as_in_fig9(system, optimum, record_property):
    # 16 iterations: measured from the simulator's one-message record of each rollout (the
    # same states as its joint_states, test_ros_ilc_plant.py), which costs the controller
    # far less than 601 messages; the measurement applies at the next configure.
    assert all(r.successful for r in system.set('ilc', gamma=0.4, max_iterations=40,
                                                measurement='executed_trajectory'))
    system.cycle('ilc')
    try:
        msgs = system.learn(goal_request('gamma-0.4'))
    finally:
        system.set('ilc', gamma=1.0, max_iterations=20, measurement='joint_states')
        system.cycle('ilc')
    final = _check_iterations(msgs, 'gamma-0.4')
    assert final.state == IlcIteration.STATE_CONVERGED, final.message
    errors = np.array([m.terminal_position_error for m in msgs])
    assert np.all(np.diff(errors) < 0)
    # Each slowed-down step removes the fraction gamma of the remaining error.
    ratios = errors[1:] / errors[:-1]
    assert np.allclose(ratios[-5:], 0.6, atol=0.02)
    assert 12 <= final.iteration <= 25
    costs = np.array([m.cost_torque_change for m in msgs])
    assert np.all(np.diff(costs) > 0)
    _check_learned(system, 'gamma-0.4', msgs, optimum, Arm(), 0.5e-3, record_property)


def test_payload_unknown_to_the_planner_is_learned(system, record_property):
    # The planner's plan for its own arm (no payload) is the first command on the /payload
    # simulator: iteration 0 plays it open loop there.
    msgs = system.learn(goal_request('payload'), ns='/payload')
    final = _check_iterations(msgs, 'payload')
    assert final.state == IlcIteration.STATE_CONVERGED, final.message
    assert msgs[0].terminal_position_error > 0.02
    assert final.terminal_position_error < 0.5e-3
    true = system.plan('true-optimum', payload_mass=PAYLOAD)
    wrong = system.plan('wrong-model')
    deviation, _ = _check_learned(system, 'payload', msgs, true, Arm(), 1e-3, record_property)
    # It left the wrong model's path for the true optimum's.
    hand = _hand(Arm(), system.learned_of('payload'))
    left = float(np.max(np.linalg.norm(hand - wrong.hand, axis=1)))
    record_property('open_loop_miss_mm', float(f'{1e3 * msgs[0].terminal_position_error:.3g}'))
    record_property('path_vs_wrong_model_plan_mm', float(f'{1e3 * left:.3g}'))
    assert left > 1e-3 > deviation


@pytest.mark.parametrize('name, value, reason', [
    ('gamma', 0.0, ''),
    ('gamma', 1.5, ''),
    ('initial_command', 'random', 'initial_command must be one of'),
    ('tolerance.position', -1.0, ''),
    ('duration', 20.0, 'must not exceed max_duration'),
    ('arm.length', [0.3], 'arm.length must have 2 entries'),
    ('qos.depth', 100, ''),
], ids=['gamma-0', 'gamma-1.5', 'initial', 'tolerance', 'duration', 'arm', 'read-only'])
def test_parameter_validation_rejects_bad_values(system, name, value, reason):
    result = system.set('ilc', **{name: value})[0]
    assert not result.successful and reason in result.reason


def test_goals_it_cannot_learn_are_reported(system):
    via = goal_request('via-outside')
    via.via_points = [Point(x=1.0, y=0.4)]
    nan = goal_request('nan', duration=math.nan)
    for request in (via, nan):
        system.goals[''].publish(request)
    refused = system.wait_end('via-outside')[-1]
    assert refused.state == IlcIteration.STATE_FAILED
    assert 'via_points[0]' in refused.message
    failed = system.wait_end('nan')[-1]
    assert failed.state == IlcIteration.STATE_FAILED and 'duration' in failed.message
