# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The learning controller when things go wrong: the simulator killed, deactivation, signals.

A simulator (as fast as possible) and a learning controller with a short rollout timeout run
as processes in the namespace ``/fault``. Killed with SIGKILL mid-learning, the simulator
leaves the controller waiting for a rollout that never ends: the failure must be reported
within the rollout timeout, goals sent while no simulator runs must be reported, and the next
goal after a new simulator starts must be learned. Deactivation cancels a run and keeps the
goals that arrive meanwhile; SIGINT mid-run ends the process cleanly. The goals are a
faster version of Fig. 9's movement, to keep the module short.
"""

import signal
import time

from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from mtc_planner_msgs.msg import IlcIteration, PlanRequest
from mtc_planner_msgs.srv import ResetArm
import pytest
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from trajectory_msgs.msg import JointTrajectory

from mtc_planner.core.targets import MOVEMENTS
from mtc_planner.ros import convert
from mtc_planner.ros.dds_env import local_ros_env
from rosutil import ProcessGroup, RosHarness

pytestmark = pytest.mark.ros

NS = '/fault'
RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
TIMEOUT = 60.0
# The controller's bounds, s: one rollout, and the wait for a simulator when a goal starts.
ROLLOUT_TIMEOUT = 3.0
SIMULATOR_TIMEOUT = 5.0
# Slack for the report to travel and the processes to be scheduled on a loaded machine, s.
SLACK = 10.0
MOVEMENT = MOVEMENTS['fig3b']
# Twice as fast as Fig. 9's movement: half the samples per rollout, learned as quickly
# (4 iterations from rest on the in-process plant).
DURATION = 0.3
SAMPLES = 301


def goal_request(goal_id):
    request = PlanRequest(request_id=goal_id, duration=DURATION)
    request.start.x, request.start.y = MOVEMENT.start
    request.goal.x, request.goal.y = MOVEMENT.goal
    return request


class Faults(RosHarness):
    """The simulator and controller processes and a node of the test process."""

    def __init__(self, root):
        super().__init__(root, 'ilc_fault_test', NS)
        self.reports = {}
        self.arrivals = {}
        self.learned = {}
        self.node.create_subscription(IlcIteration, 'ilc_iteration', self._on_report, RELIABLE)
        self.node.create_subscription(
            JointTrajectory, 'learned_trajectory', self._on_learned,
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL), raw=True)
        self.goals = self.node.create_publisher(PlanRequest, 'ilc_goal', RELIABLE)
        self.ilc = self.group.start(self.group.module(
            'mtc_planner.ros.ilc', '--ros-args', '-r', f'__ns:={NS}',
            rollout_timeout=ROLLOUT_TIMEOUT, simulator_timeout=SIMULATOR_TIMEOUT), name='ilc')
        self.sim = self.start_sim()
        self.graph.spin_until(lambda: self.goals.get_subscription_count() > 0,
                              'the controller on ilc_goal', TIMEOUT)
        self.graph.spin_until(lambda: self.node.count_publishers('ilc_iteration') > 0,
                              'the controller on ilc_iteration', TIMEOUT)

    def _on_report(self, msg):
        self.reports.setdefault(msg.goal_id, []).append(msg)
        self.arrivals.setdefault(msg.goal_id, []).append(time.monotonic())

    def _on_learned(self, data):
        traj = convert.decode_joint_trajectory(data)
        self.learned[traj.frame_id] = traj

    def start_sim(self, name='arm_sim'):
        # A killed simulator lingers on the graph until its lease ends, services included: a
        # new one is told apart by its name.
        sim = self.group.start(self.group.module(
            'mtc_planner.ros.arm_sim', '--ros-args', '-r', f'__ns:={NS}', node_name=name,
            real_time=False), name=name)
        self.graph.wait_for_node(name, NS, timeout=TIMEOUT)
        self.graph.wait_for_service(ResetArm, 'reset', timeout=TIMEOUT)
        return sim

    def send(self, goal_id):
        self.goals.publish(goal_request(goal_id))

    def wait_report(self, goal_id, count=1, timeout=TIMEOUT):
        return self.graph.spin_until(
            lambda: (lambda r: r if r and len(r) >= count else None)(self.reports.get(goal_id)),
            f'{count} report(s) of goal {goal_id}', timeout)

    def wait_end(self, goal_id, timeout=TIMEOUT):
        return self.graph.spin_until(
            lambda: (lambda r: r if r and r[-1].state != IlcIteration.STATE_RUNNING else None)(
                self.reports.get(goal_id)), f'the end of goal {goal_id}', timeout)

    def transition(self, transition):
        response = self.graph.call(ChangeState, 'ilc/change_state', ChangeState.Request(
            transition=Transition(id=transition)), timeout=TIMEOUT)
        assert response.success


@pytest.fixture(scope='module')
def faults(tmp_path_factory):
    faults = Faults(tmp_path_factory.mktemp('ilc_faults'))
    try:
        yield faults
    finally:
        faults.close()


def test_a_killed_simulator_is_reported_and_the_next_goal_served(faults, record_property):
    faults.send('killed')
    faults.wait_report('killed')
    killed_at = time.monotonic()
    faults.sim.kill()
    # Bounded by the rollout timeout (plus slack), never a hang.
    reports = faults.wait_end('killed', timeout=ROLLOUT_TIMEOUT + SLACK)
    latency = faults.arrivals['killed'][-1] - killed_at
    record_property('failure_report_latency_s', round(latency, 3))
    final = reports[-1]
    assert final.state == IlcIteration.STATE_FAILED
    assert 'stopped answering' in final.message or 'did not answer' in final.message, \
        final.message
    # The iteration measured before the kill is repeated with the failure.
    assert final.iteration == reports[-2].iteration and final.rollouts > reports[-2].rollouts
    assert 'killed' not in faults.learned
    # With no simulator, a goal is reported failed (no simulator, or one that never answers:
    # the killed one may linger on the graph until its lease ends).
    faults.send('while-down')
    down = faults.wait_end('while-down', timeout=SIMULATOR_TIMEOUT + ROLLOUT_TIMEOUT + SLACK)
    assert len(down) == 1 and down[0].state == IlcIteration.STATE_FAILED
    assert any(text in down[0].message for text in
               ('no simulator', 'stopped answering', 'did not answer')), down[0].message
    faults.sim = faults.start_sim('arm_sim_restarted')
    faults.send('after-restart')
    served = faults.wait_end('after-restart', timeout=120.0)
    assert served[-1].state == IlcIteration.STATE_CONVERGED, served[-1].message
    assert served[-1].iteration <= 6 and served[-1].terminal_position_error < 1e-4
    assert faults.graph.spin_until(lambda: faults.learned.get('after-restart'),
                                   'the learned trajectory', TIMEOUT).t.size == SAMPLES
    assert faults.ilc.running()


def test_deactivation_cancels_the_run_and_keeps_goals_for_the_next_activation(faults):
    faults.send('cancelled')
    faults.wait_report('cancelled')
    faults.transition(Transition.TRANSITION_DEACTIVATE)
    final = faults.wait_end('cancelled')[-1]
    assert final.state == IlcIteration.STATE_CANCELLED and 'deactivated' in final.message
    # A goal sent while inactive waits for the activation (one iteration is enough here).
    assert faults.graph.call(SetParameters, 'ilc/set_parameters', SetParameters.Request(
        parameters=[Parameter('max_iterations', value=1).to_parameter_msg()]),
        timeout=TIMEOUT).results[0].successful
    faults.send('while-inactive')
    faults.transition(Transition.TRANSITION_ACTIVATE)
    reports = faults.wait_end('while-inactive')
    assert [r.state for r in reports] == [IlcIteration.STATE_RUNNING,
                                          IlcIteration.STATE_FAILED]
    assert 'maximum number of iterations' in reports[-1].message
    assert reports[-1].rollouts == 8
    # Its last measured command is still published as the learned trajectory.
    learned = faults.graph.spin_until(lambda: faults.learned.get('while-inactive'),
                                      'the learned trajectory', TIMEOUT)
    assert learned.t.size == SAMPLES and learned.effort.shape == (SAMPLES, 2)


def test_sigint_mid_run_stops_the_controller_cleanly(faults):
    # rclpy handles SIGINT and SIGTERM alike (the context is shut down): one is enough here.
    faults.send('interrupted')
    faults.wait_report('interrupted')
    assert faults.ilc.stop(signal.SIGINT, timeout=5.0) == 0, faults.ilc.describe()


def test_a_start_up_parameter_out_of_range_exits_with_2_naming_it(tmp_path):
    # (Combinations of values are checked by config_from_values: test_ros_ilc_config.py.)
    group = ProcessGroup(tmp_path, local_ros_env())
    process = group.start(group.module('mtc_planner.ros.ilc', gamma=2.0), name='bad_ilc')
    assert process.wait(timeout=TIMEOUT) == 2
    assert 'gamma out of range' in process.output() and 'Traceback' not in process.output()
