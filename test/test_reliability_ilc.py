# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The simulator killed while the learning controller runs (not covered by test_ros_ilc.py).

The controller must report the run failed within its ``rollout_timeout`` and learn the next
goal once a simulator is back. The first simulator runs in real time, so that a learning run
lasts seconds, and is killed as soon as it has played the run's first rollout: the kill lands
in the run's middle. The simulator brought back runs as fast as possible (the next goal's
first iteration takes a fraction of a second instead of seven movement times).
"""

import importlib.util

from mtc_planner_msgs.msg import IlcIteration, PlanRequest, RolloutStatus
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy

pytestmark = [pytest.mark.ros, pytest.mark.slow]

if importlib.util.find_spec('mtc_planner.ros.ilc') is None:
    pytest.skip('the learning controller (mtc_planner.ros.ilc) is not installed',
                allow_module_level=True)

RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
ROLLOUT_TIMEOUT = 1.5  # s; three movement times
STARTUP = 300.0


def _goal(goal_id):
    msg = PlanRequest(request_id=goal_id, duration=0.5)
    msg.start.x, msg.start.y = -0.175, 0.3
    msg.goal.x, msg.goal.y = 0.075, 0.3
    return msg


def test_simulator_killed_mid_run_fails_the_run_and_the_next_goal_is_learned(
        ros_processes, ros_graph):
    reports, rollouts = [], []
    ros_graph.node.create_subscription(IlcIteration, 'ilc_iteration', reports.append,
                                       RELIABLE)
    ros_graph.node.create_subscription(RolloutStatus, 'rollout_status', rollouts.append,
                                       RELIABLE)
    goals = ros_graph.node.create_publisher(PlanRequest, 'ilc_goal', RELIABLE)
    sim = ros_processes.start(ros_processes.module('mtc_planner.ros.arm_sim'), name='arm_sim')
    ilc = ros_processes.start(ros_processes.module(
        'mtc_planner.ros.ilc', rollout_timeout=ROLLOUT_TIMEOUT, simulator_timeout=60.0,
        max_iterations=50), name='ilc')
    ros_graph.spin_until(lambda: goals.get_subscription_count() > 0,
                         'the learning controller on ilc_goal', STARTUP)
    ros_graph.wait_for_publishers('joint_states', timeout=STARTUP)

    def report(goal_id, states):
        return next((r for r in reports if r.goal_id == goal_id and r.state in states), None)

    def measured(goal_id):
        # A rollout of the goal's run, not one of the readiness probes played before it.
        return any(r.rollout_id.startswith(f'{goal_id}#') and '.probe' not in r.rollout_id
                   and r.status == RolloutStatus.STATUS_DONE for r in rollouts)

    goals.publish(_goal('first'))
    ros_graph.spin_until(lambda: measured('first'), 'the first rollout of the run', STARTUP)
    sim.kill()
    ended = {IlcIteration.STATE_FAILED, IlcIteration.STATE_CONVERGED}
    # The rollout in progress times out; a whole rollout's wait is the bound.
    failed = ros_graph.spin_until(lambda: report('first', ended),
                                  'the run to end after the kill', 4 * ROLLOUT_TIMEOUT + 10)
    assert failed.state == IlcIteration.STATE_FAILED, failed.message
    assert failed.message
    assert ilc.running(), ilc.describe()

    ros_processes.start(ros_processes.module('mtc_planner.ros.arm_sim', real_time=False),
                        name='arm_sim2')
    goals.publish(_goal('second'))
    second = ros_graph.spin_until(lambda: report('second', {IlcIteration.STATE_RUNNING}
                                                 | ended), 'the next goal to be learned',
                                  STARTUP)
    assert second.state != IlcIteration.STATE_FAILED, second.message
    assert ilc.running(), ilc.describe()
