# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark of the goal stream over DDS (issue 14): goal-to-motion latency and the safe lead.

``planner_node`` and a real-time ``arm_sim_node`` in processes of their own; this process
publishes ``goal`` messages, each as soon as the previous goal's movement has started (so
every goal takes over a moving arm), alternating between two targets.

* goal-to-motion latency: from publishing the goal (system clock) to the DDS source
  timestamp of the simulator's first ``joint_states`` sample of the new profile (when the
  simulator published it, so this process's own lag on the 1 kHz stream does not count). It
  contains the lead by design: the hand-over is ``goal.lead`` after the goal's arrival.
* safe lead: for leads from long to short, N goals each; a goal is late when the planner
  logs it late ("plan late") or the simulator refuses its profile (``STATUS_REJECTED``). The
  safe lead is the shortest with no late goal in N, provided every longer one had none.
"""

from __future__ import annotations

import re
import time

import numpy as np

from bench.ros_bench import RosSession, _percentiles, _STARTUP_TIMEOUT, _TIMEOUT

__all__ = ['goal_latency']

# Two targets in front of the arm's initial posture, m.
_TARGETS = ((-0.1, 0.32), (0.1, 0.42))
# Leads tried for the safe lead, s, long to short.
_LEADS = (0.12, 0.08, 0.06, 0.04, 0.03, 0.02, 0.01)


class _Goals:
    """The client side: goal publisher, results, statuses and the first sample of each goal."""

    def __init__(self, ros):
        from geometry_msgs.msg import PointStamped
        from mtc_planner_msgs.msg import PlanResult, RolloutStatus
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState

        from mtc_planner.ros import convert

        self.ros = ros
        self.sent = 0
        self.results, self.statuses, self.first_sample = {}, {}, {}
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        ros.node.create_subscription(
            PlanResult, 'plan_result',
            lambda d: (lambda o: self.results.setdefault(o.request_id, o))(
                convert.decode_plan_result(d)), reliable, raw=True)
        ros.node.create_subscription(
            RolloutStatus, 'rollout_status',
            lambda m: self.statuses.setdefault(m.rollout_id, m), reliable)

        def on_state(data, info):
            frame = convert.decode_joint_state(data).frame_id
            if frame.startswith('goal-') and frame not in self.first_sample:
                self.first_sample[frame] = info['source_timestamp']

        ros.node.create_subscription(JointState, 'joint_states', on_state, reliable,
                                     raw=True)
        self.pub = ros.node.create_publisher(PointStamped, 'goal', 10)
        self._point = PointStamped

    def send(self, point):
        """Publish a goal; return its id and the system time of publication, ns."""
        msg = self._point()
        msg.point.x, msg.point.y = point
        self.sent += 1
        published = time.time_ns()
        self.pub.publish(msg)
        return f'goal-{self.sent}', published

    def outcome(self, goal_id):
        """Wait until the goal has moved the arm, been refused or not been planned."""
        from mtc_planner_msgs.msg import RolloutStatus

        def settled():
            result = self.results.get(goal_id)
            if result is not None and not result.ok:
                return 'not planned'
            if goal_id in self.first_sample:
                return 'moved'
            status = self.statuses.get(goal_id)
            if status is not None and status.status == RolloutStatus.STATUS_REJECTED:
                return 'refused'
            return None

        seen = []
        self.ros.spin_until(lambda: seen.append(settled()) or seen[-1],
                            f'the outcome of {goal_id}', _TIMEOUT)
        return seen[-1]


def _set_lead(ros, lead):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    client = ros.node.create_client(SetParameters, 'planner/set_parameters')
    ros.spin_until(client.service_is_ready, 'the planner\'s parameter service')
    future = client.call_async(SetParameters.Request(
        parameters=[Parameter('goal.lead', value=float(lead)).to_parameter_msg()]))
    ros.spin_until(future.done, 'the parameter change')
    ros.node.destroy_client(client)
    if not future.result().results[0].successful:
        raise RuntimeError(f'goal.lead {lead}: {future.result().results[0].reason}')


def _run_goals(ros, goals, planner, count):
    """Send `count` goals back to back; return latencies (s) and the late goals' ids."""
    latencies, late = [], []
    for k in range(count):
        goal_id, published = goals.send(_TARGETS[goals.sent % 2])
        how = goals.outcome(goal_id)
        if how == 'moved':
            latencies.append((goals.first_sample[goal_id] - published) / 1e9)
        if how == 'refused' or re.search(f'{goal_id}: plan late', ros.output(planner)):
            late.append(goal_id)
    return latencies, late


def goal_latency(quick: bool = False, goals_per_lead: int = None, leads=_LEADS,
                 lead: float = None) -> dict:
    """
    Measure the goal-to-motion latency at the default lead and the shortest safe lead.

    Parameters
    ----------
    quick : bool
        5 goals per lead instead of 30.
    goals_per_lead : int, optional
        Overrides the count.
    leads : sequence of float
        Leads to try, s, long to short.
    lead : float, optional
        Lead of the latency series, s; default the planner's ``goal.lead`` default.

    Returns
    -------
    dict
        ``default_lead_s`` (the lead of the latency series), ``latency`` (p50/p99/min/max ms
        at that lead, and the
        count), ``per_lead`` (for each lead: goals, late, latency p50/p99), ``safe_lead_s``
        (None when even the longest had a late goal) and ``goals_per_lead``.

    """
    from mtc_planner.ros.planner import PARAMETERS

    count = goals_per_lead or (5 if quick else 30)
    default = lead if lead is not None else next(
        p.default for p in PARAMETERS if p.name == 'goal.lead')
    out = {'goals_per_lead': count, 'default_lead_s': default, 'per_lead': []}
    with RosSession() as ros:
        ros.start('mtc_planner.ros.arm_sim', real_time=True)
        planner = ros.start('mtc_planner.ros.planner')
        goals = _Goals(ros)
        ros.spin_until(lambda: goals.pub.get_subscription_count() > 0
                       and ros.node.count_subscribers('torque_profile') > 0
                       and ros.node.count_publishers('joint_states') > 0,
                       'planner_node and arm_sim_node', _STARTUP_TIMEOUT)
        # The planner serves goals once it has heard the arm: the first may be refused.
        ros.spin_until(lambda: goals.outcome(goals.send(_TARGETS[goals.sent % 2])[0])
                       == 'moved', 'a first goal played')
        if lead is not None:
            _set_lead(ros, lead)
        latencies, late = _run_goals(ros, goals, planner, count)
        out['latency'] = _percentiles(latencies) if latencies else {}
        out['late_at_default'] = len(late)
        safe = None
        for tried in leads:
            _set_lead(ros, tried)
            latencies, late = _run_goals(ros, goals, planner, count)
            out['per_lead'].append({'lead_s': tried, 'goals': count, 'late': len(late),
                                    **({'latency': _percentiles(latencies)}
                                       if latencies else {})})
            if late:
                break
            safe = tried
        out['safe_lead_s'] = safe
        out['late_logged'] = len(re.findall('plan late', ros.output(planner)))
    out['latency_minus_lead_p50_ms'] = (out['latency'].get('p50_ms', np.nan)
                                        - 1e3 * default) if out['latency'] else None
    return out


if __name__ == '__main__':
    import json
    print(json.dumps(goal_latency(quick=True), indent=2))
