# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The learning controller node on a noisy simulator node, and via-point goals (issue 16).

The system: ``arm_sim_node`` with sensor noise 1e-4 rad and rad/s (``noise.*``, seeded), as
fast as possible, and ``ilc_node`` learning from rest. Oracle: the in-process planner's
minimum torque-change movement; the learned command (``learned_trajectory``'s effort) is
played on the noise-free in-process arm, with the in-process targets of
``test_core_ilc_noise`` and ``test_core_ilc_via``.
"""

from geometry_msgs.msg import Point
from mtc_planner_msgs.msg import IlcIteration, PlanRequest
import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from trajectory_msgs.msg import JointTrajectory

from mtc_planner.core.arm import Arm
from mtc_planner.core.mtc import plan_min_torque_change
from mtc_planner.core.plant import simulate
from mtc_planner.core.problem import MovementProblem
from mtc_planner.core.targets import MOVEMENTS
from mtc_planner.ros import convert
from rosutil import RosHarness

pytestmark = pytest.mark.ros

RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
TIMEOUT = 60.0
RUN_TIMEOUT = 400.0
SIGMA = 1e-4   # rad and rad/s


def goal_request(goal_id, movement, **fields):
    request = PlanRequest(request_id=goal_id, duration=movement.duration, **fields)
    request.start.x, request.start.y = movement.start
    request.goal.x, request.goal.y = movement.goal
    request.via_points = [Point(x=p[0], y=p[1]) for p in movement.via]
    return request


class System(RosHarness):
    """A noisy simulator, a learning controller, and a listener."""

    def __init__(self, root):
        super().__init__(root, 'ilc_noise_test')
        self.iterations = {}
        self.learned = {}
        self.node.create_subscription(IlcIteration, 'ilc_iteration', self._on_iteration,
                                      RELIABLE)
        self.node.create_subscription(JointTrajectory, 'learned_trajectory', self._on_learned,
                                      LATCHED, raw=True)
        self.goals = self.node.create_publisher(PlanRequest, 'ilc_goal', RELIABLE)

    def _on_iteration(self, msg):
        self.iterations.setdefault(msg.goal_id, []).append(msg)

    def _on_learned(self, data):
        traj = convert.decode_joint_trajectory(data)
        self.learned[traj.frame_id] = traj

    def start(self):
        module = self.group.module
        self.group.start(module('mtc_planner.ros.arm_sim', real_time=False, **{
            'noise.position': SIGMA, 'noise.velocity': SIGMA, 'noise.seed': 3}),
            name='arm_sim')
        self.group.start(module('mtc_planner.ros.ilc', measurement='executed_trajectory'),
                         name='ilc')
        self.graph.spin_until(lambda: self.goals.get_subscription_count() > 0,
                              'the learning controller on ilc_goal', TIMEOUT)
        self.graph.spin_until(lambda: self.node.count_publishers('joint_states') > 0,
                              'the simulator on joint_states', TIMEOUT)

    def learn(self, request):
        self.goals.publish(request)
        msgs = self.graph.spin_until(
            lambda: (lambda m: m if m and m[-1].state != IlcIteration.STATE_RUNNING else None)(
                self.iterations.get(request.request_id)),
            f'the end of learning goal {request.request_id}', RUN_TIMEOUT)
        return msgs


@pytest.fixture(scope='module')
def system(tmp_path_factory):
    system = System(tmp_path_factory.mktemp('ilc_noise'))
    try:
        system.start()
        yield system
    finally:
        system.close()


def _optimum(movement):
    return plan_min_torque_change(MovementProblem(arm=Arm(), duration=movement.duration,
                                                  start=movement.start, goal=movement.goal,
                                                  via=movement.via_array))


def _played(system, goal_id, plan):
    """Return (terminal error m, path deviation m) of the learned command on a perfect arm."""
    traj = system.graph.spin_until(lambda: system.learned.get(goal_id),
                                   f'the learned trajectory of {goal_id}', TIMEOUT)
    arm = Arm()
    q0 = plan.joint_positions[0]
    x0 = np.r_[q0, 0.0, 0.0, traj.effort[0]]
    states = simulate(arm, x0, traj.t, traj.effort).states
    hand = arm.forward_kinematics(states[:, :2])
    return (float(np.linalg.norm(hand[-1] - plan.hand[-1])),
            float(np.max(np.linalg.norm(hand - plan.hand, axis=1))))


def test_learning_on_the_noisy_simulator_reaches_the_in_process_accuracy(
        system, record_property):
    movement = MOVEMENTS['fig3b']
    msgs = system.learn(goal_request('noisy', movement, measurement_noise=[SIGMA]))
    final = msgs[-1]
    assert final.state in (IlcIteration.STATE_CONVERGED, IlcIteration.STATE_FAILED)
    assert final.rollouts <= 300
    assert list(final.measurement_noise) == [SIGMA] * 4
    assert final.tolerance == pytest.approx(1e-4)
    if final.state == IlcIteration.STATE_FAILED:
        assert 'under the stated noise' in final.message
    terminal, path = _played(system, 'noisy', _optimum(movement))
    for name, value in (('terminal_error_mm', 1e3 * terminal), ('path_mm', 1e3 * path),
                        ('rollouts', final.rollouts), ('state', final.state)):
        record_property(name, value)
    assert terminal < 0.2e-3 and path < 0.5e-3


def test_bad_measurement_noise_of_a_goal_is_reported(system):
    movement = MOVEMENTS['fig3b']
    for goal_id, noise in (('negative', [-1e-4]), ('length', [1e-4] * 3)):
        final = system.learn(goal_request(goal_id, movement, measurement_noise=noise))[-1]
        assert final.state == IlcIteration.STATE_FAILED
        assert 'measurement_noise' in final.message and final.rollouts == 0


@pytest.mark.slow
def test_via_point_goal_on_the_noisy_simulator(system, record_property):
    movement = MOVEMENTS['fig5b']
    plan = _optimum(movement)
    msgs = system.learn(goal_request('via', movement, measurement_noise=[SIGMA]))
    final = msgs[-1]
    assert len(final.via_times) == 1
    path = _played(system, 'via', plan)[1]
    for name, value in (('path_mm', 1e3 * path), ('via_time_s', final.via_times[0]),
                        ('via_time_optimum_s', plan.via_times[0]),
                        ('rollouts', final.rollouts)):
        record_property(name, value)
    assert abs(final.via_times[0] - plan.via_times[0]) < 5e-3
    assert path < 1e-3
