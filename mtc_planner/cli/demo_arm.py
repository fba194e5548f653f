# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The scenarios of ``mtc-demo --arm FILE``: the whole system on an arm of any number of links.

The arm file is the one ``mtc-plan --arm`` reads (:func:`mtc_planner.cli.plan.load_arm_params`,
e.g. ``config/arm_three_link.yaml``). Every node gets it as its ``arm.*`` parameters
(:func:`node_arguments`): the planner's model, the simulated plant (with a start posture and
position limits of as many joints) and the learning controller's model; the recorder records
the run to MCAP as in the two-link demo. The movement is in the free horizontal plane:

- from the start posture :func:`postures` (rad) at rest,
- to a hand goal (m), the hand point of the goal posture of :func:`postures` on this arm (so it
  is reachable whatever the arm). On an arm of more than two links the final posture is then
  free: the planner's minimum torque-change criterion chooses it (``docs/redundant_arm.md``),

in :data:`DURATION` s. Scenarios (:func:`plan_and_play`, :func:`learn`):

1. ``arm_plan_and_play``: plan the hand goal (``plan_movement``), play the planned torques on
   the simulator from the start posture, compare the executed hand path and final posture
   with the plan;
2. ``arm_learn``: give the simulated arm :data:`EXTRA_PAYLOAD` kg the models do not know, show
   the plan missing the goal open loop, and have the learning controller learn the hand goal
   on the heavier arm, from the planner's plan (``initial_command: min-torque-change``)
   towards the final posture the planner chose.
"""

import numpy as np

from mtc_planner.core.arm import Arm, ArmParams, joint_names

__all__ = ['DURATION', 'ILC_EPS', 'postures', 'hand_goal', 'node_arguments', 'request',
           'plan_and_play', 'learn']

#: Movement time, s.
DURATION = 1.0
# Start and goal angles of the first three joints, rad (the bench's three-link movement:
# bench/harness.py three_link_problem), and of every further joint.
_START = (0.3, 1.2, 0.4)
_GOAL = (1.0, 0.9, -0.2)
_FURTHER = (0.2, 0.3)
#: The learning controller's eps (rad, rad/s, N m): with the default 1e-6 the forward
#: differences of a three-link arm with a light hand leave the command change above
#: tolerance.step (3e-3 against 1e-3, by core/ilc.py on the plant model); 1e-5 converges in
#: 4 iterations.
ILC_EPS = 1e-5
#: Payload of the simulated arm in :func:`learn` that the models do not know, kg.
EXTRA_PAYLOAD = 0.2


def postures(n):
    """Return the start posture and the goal posture (whose hand is the goal), rad, (n,) each."""
    start = np.array(_START[:n] + (_FURTHER[0],) * max(0, n - 3))
    goal = np.array(_GOAL[:n] + (_FURTHER[1],) * max(0, n - 3))
    return start, goal


def hand_goal(params: ArmParams):
    """Return the hand goal of the movement on an arm, m, (2,)."""
    return Arm(params).forward_kinematics(postures(params.n)[1])


def _floats(values):
    return '[' + ', '.join(repr(float(v)) for v in values) + ']'


def node_arguments(params: ArmParams):
    """
    Return the ROS arguments giving each node the arm: {node: ['-p', 'name:=value', ...]}.

    The simulator also gets the start posture as ``initial_position`` and position limits of
    n joints (the defaults' first joint, +-2 pi rad, and +-pi rad for the others); the
    learning controller :data:`ILC_EPS`, ``measurement: executed_trajectory`` and the
    planner's plan as its first command (which a hand goal on a redundant arm needs: the
    learner moves towards the plan's final posture).
    """
    n = params.n
    arm = [arg for name, values in params.to_dict().items()
           for arg in ('-p', f'arm.{name}:={_floats(values)}')]
    upper = np.r_[2.0 * np.pi, np.full(n - 1, np.pi)]
    sim = arm + ['-p', f'initial_position:={_floats(postures(n)[0])}',
                 '-p', f'limits.position_lower:={_floats(-upper)}',
                 '-p', f'limits.position_upper:={_floats(upper)}']
    # The learner reads each rollout's single executed_trajectory record: one message, not
    # 1000 joint_states (1.4 s a 1 s rollout on two shared cores, against ...).
    ilc = arm + ['-p', f'eps:={ILC_EPS!r}', '-p', 'measurement:=executed_trajectory',
                 '-p', 'initial_command:=min-torque-change']
    return {'planner': arm, 'arm_sim': sim, 'ilc': ilc}


def request(request_id, n, goal=None, goal_joints=None):
    """Return the PlanRequest of the movement: from the start posture to a hand or joint goal."""
    from mtc_planner_msgs.msg import PlanRequest

    msg = PlanRequest(request_id=request_id, model='min-torque-change', duration=DURATION)
    msg.start_state.position = postures(n)[0].tolist()
    if goal_joints is not None:
        msg.goal_joints = [float(v) for v in goal_joints]
    else:
        msg.goal.x, msg.goal.y = (float(v) for v in goal)
    return msg


def _angles(q):
    return '(' + ', '.join(f'{v:.3f}' for v in q) + ')'


def plan_and_play(demo):
    """
    Plan the hand goal on the arm and play the planned torques on the simulator.

    The plan is kept in ``demo.plan`` for :func:`learn`.

    Returns
    -------
    dict
        The joint names, the start and chosen final postures (rad), C_T, the planned and the
        executed final hand errors (m), the largest planned-to-executed hand-path distance
        (m), and the summary lines.

    """
    from mtc_planner.cli.demo import DemoError, plan_by_action

    params = demo.params
    n = params.n
    goal = hand_goal(params)
    plan = plan_by_action(demo, request(f'demo-arm{n}', n, goal=goal))
    names = tuple(plan.joint_names)
    if names != joint_names(n):
        raise DemoError(f'the plan names the joints {names}, not {joint_names(n)}')
    demo.plan = plan
    samples, hand = demo.play(plan, f'demo-arm{n}-rollout')
    planned_error = float(np.linalg.norm(plan.hand[-1] - goal))
    final_error = float(np.linalg.norm(hand[-1] - goal))
    deviation = float(np.max(np.linalg.norm(hand - plan.hand[:hand.shape[0]], axis=1)))
    demo.paths[f'planned ({n} links, min torque change)'] = (plan.t, plan.hand, 'k-')
    demo.paths[f'played on the {n}-link simulator'] = (plan.t[:hand.shape[0]], hand, 'r--')
    free = 'chosen by the criterion' if n > 2 else 'the hand goal\'s'
    return {
        'scenario': 'arm_plan_and_play', 'links': n, 'joint_names': list(names),
        'start_posture': plan.q[0].tolist(), 'final_posture': plan.q[-1].tolist(),
        'hand_goal': goal.tolist(), 'cost_torque_change': plan.cost_torque_change,
        'solve_time': plan.solve_time, 'iterations': plan.iterations, 'samples': samples,
        'planned_final_hand_error': planned_error, 'final_hand_error': final_error,
        'max_path_deviation': deviation,
        'lines': [
            f'arm          {n} links ({", ".join(names)}), {demo.arm_file}',
            f'movement     from {_angles(plan.q[0])} rad to the hand goal ({goal[0]:.3f}, '
            f'{goal[1]:.3f}) m in {DURATION:g} s',
            f'posture      final {_angles(plan.q[-1])} rad ({free}); planned hand '
            f'{1e3 * planned_error:.2g} mm from the goal',
            f'C_T          {plan.cost_torque_change:.6g} N^2 m^2/s (planned in '
            f'{1e3 * plan.solve_time:.1f} ms, {plan.iterations} iterations)',
            f'final error  {1e3 * final_error:.4f} mm from the goal after playing the plan on '
            f'the simulator ({samples} samples); path within {1e3 * deviation:.4f} mm of it'],
    }


def learn(demo):
    """
    Give the simulated arm a payload the models do not know; play the plan, then learn it.

    Returns
    -------
    dict
        The open-loop miss (m), iterations, rollouts (3n + 1 an iteration), wall time,
        terminal error (m), and the summary lines.

    """
    from mtc_planner.cli.demo import _figures

    params = demo.params
    n = params.n
    goal = hand_goal(params)
    demo.reconfigure_simulator(payload_mass=EXTRA_PAYLOAD)
    _, hand = demo.play(demo.plan, f'demo-arm{n}-payload-open-loop')
    miss = float(np.linalg.norm(hand[-1] - goal))
    goal_id = f'demo-arm{n}-payload-learn'
    run = demo.learn(goal_id, request=request(goal_id, n, goal=goal))
    demo.paths[f'plan played with +{EXTRA_PAYLOAD:g} kg'] = (
        demo.plan.t[:hand.shape[0]], hand, 'm-.')
    demo.paths[f'learned with +{EXTRA_PAYLOAD:g} kg'] = (run['t'], run['hand'], 'b:')
    return {
        'scenario': 'arm_learn', 'links': n, 'extra_payload': EXTRA_PAYLOAD,
        'open_loop_final_error': miss, **_figures(run),
        'lines': [f'payload      +{EXTRA_PAYLOAD:g} kg on the simulated {n}-link arm only: the '
                  f'plan misses the goal by {1e3 * miss:.2f} mm; learned from it in '
                  f'{run["iterations"]} iterations, {run["rollouts"]} rollouts '
                  f'({3 * n + 1} an iteration), {run["wall_time"]:.1f} s, to '
                  f'{1e3 * run["terminal_error"]:.4f} mm'],
    }
