# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
``mtc-request``: ask a running planner node for a plan, as ``ros2 topic pub`` would, and print it.

Takes the options of ``mtc-plan`` (the same parser), publishes the movement as a
``mtc_planner_msgs/PlanRequest`` on ``plan_request`` and waits for the ``PlanResult`` with the
same request id on ``plan_result`` (through :class:`mtc_planner.client.PlannerClient`), then
writes it as JSON (the keys of ``mtc-plan`` plus
``request_id``, ``status``, ``status_name``, ``message`` and ``joint_accelerations``)::

    mtc-request --model min-torque-change --start -0.175 0.3 --goal 0.075 0.3 --duration 0.6
    mtc-request --start 0.075 0.45 --goal -0.05 0.3 --via 0.03 0.4 --duration 1 --repeat 50
    mtc-request --start-joints 0.3 1.2 --goal-joints 1.0 0.9 --duration 1
    mtc-request ... --ros-args -r __ns:=/robot1     # a planner in another namespace

``--repeat N`` sends N requests (ids ``ID-1`` .. ``ID-N``), each when the previous one is
answered, or all at once with ``--burst``, and reports the round-trip latencies (median and
99th percentile, from publishing to receiving) on standard error; the JSON is the last
answer. ``--plot`` draws the planned hand path and speed.

Exit status: 0 success; 2 invalid input (one line naming the option); 3 the solver did not
converge (the JSON is still written); 4 the planner answered with an error status (the JSON
holds its message); 5 no planner, or no answer within ``--timeout`` seconds.
"""

import json
import math
import os
import sys
import time

import numpy as np

from mtc_planner.cli.plan import build_parser as plan_parser, start_error
from mtc_planner.client import PlannerClient, PlannerTimeout, PlannerUnavailable
from mtc_planner.ros import convert
from mtc_planner.ros.dds_env import use_project_profile
from mtc_planner.ros.runner import stop_on_sigint

__all__ = ['main', 'build_parser', 'request_from_args', 'outcome_to_json']

EXIT_OK = 0
EXIT_USAGE = 2
EXIT_NOT_CONVERGED = 3
EXIT_PLANNER_ERROR = 4
EXIT_TIMEOUT = 5


class _UsageError(Exception):
    """Invalid command-line input; the message names the option."""


def build_parser():
    """Return the parser: ``mtc-plan``'s options plus the request options."""
    parser = plan_parser()
    parser.prog = 'mtc-request'
    parser.description = ('Send a PlanRequest to a running planner node and print its '
                          'PlanResult as JSON.')
    parser.add_argument('--request-id', metavar='ID',
                        help='request id (default: mtc-request-<pid>)')
    parser.add_argument('--timeout', type=float, default=10.0, metavar='S',
                        help='seconds to wait for a planner and for each answer (default 10)')
    parser.add_argument('--burst', action='store_true',
                        help='with --repeat: send all requests at once instead of each after '
                             'the answer to the previous one')
    return parser


def request_from_args(args, request_id):
    """
    Return the PlanRequest that the parsed ``mtc-plan`` options describe.

    Raises
    ------
    _UsageError
        For options that go together but are not both given, or an unreadable --arm file.

    """
    from geometry_msgs.msg import Point
    from mtc_planner_msgs.msg import PlanRequest

    if (args.spring_k is None) != (args.spring_anchor is None):
        raise _UsageError('argument --spring-k: --spring-k and --spring-anchor go together')
    params = _load_arm(args.arm) if args.arm else None
    msg = PlanRequest(request_id=request_id, model=args.model, duration=float(args.duration),
                      sample_period=float(args.dt), elbow=args.elbow or '',
                      method=args.method or '', payload_mass=float(args.payload),
                      spring_stiffness=float(args.spring_k or 0.0))
    n = len(params.mass) if args.arm else _links_of_start_state(args.start_state)
    error = start_error(args, n)
    if error:
        raise _UsageError(error)
    if args.start_state is not None:
        # The full state goes in start_state (position, velocity, effort); start stays 0.
        state = [float(v) for v in args.start_state]
        msg.start_state.position = state[:n]
        msg.start_state.velocity = state[n:2 * n]
        msg.start_state.effort = state[2 * n:]
    elif args.start_joints is not None:
        # At rest at these joint angles (rad): position only.
        msg.start_state.position = [float(q) for q in args.start_joints]
    else:
        msg.start.x, msg.start.y = args.start
    if args.goal_joints is not None:
        msg.goal_joints = [float(q) for q in args.goal_joints]
    else:
        msg.goal.x, msg.goal.y = args.goal
    if args.arm:
        for option, q in (('--start-joints', args.start_joints),
                          ('--goal-joints', args.goal_joints)):
            if q is not None and len(q) != n:
                raise _UsageError(f'argument {option}: needs {n} joint angles (one per link '
                                  f'of --arm), got {len(q)}')
    msg.via_points = [Point(x=x, y=y) for x, y in args.via]
    msg.gravity.x, msg.gravity.y = args.gravity
    if args.spring_anchor is not None:
        msg.spring_anchor.x, msg.spring_anchor.y = args.spring_anchor
    if args.arm:
        for name, value in params.to_dict().items():
            setattr(msg.arm, name, value)
    return msg


def _links_of_start_state(state):
    """
    Return the joints a ``--start-state`` gives without ``--arm``: the planner's arm, unknown.

    Its 3n numbers say n (the planner node checks n against its own arm and answers with a
    status naming the field); with no state, or a count no arm has, two links, so that the
    message names the count the Table 1 arm needs.

    """
    if state is None or len(state) % 3 or len(state) < 6:
        return 2
    return len(state) // 3


def _load_arm(path):
    import yaml

    from mtc_planner.core.arm import ArmParams

    try:
        with open(path, encoding='utf-8') as f:
            return ArmParams.from_dict(yaml.safe_load(f))
    except OSError as exc:
        raise _UsageError(f'argument --arm: cannot read {path!r}: {exc.strerror}') from None
    except (yaml.YAMLError, ValueError, TypeError) as exc:
        raise _UsageError(f'argument --arm: {path!r}: {exc}') from None


def outcome_to_json(outcome):
    """Return the JSON document of an answer (``mtc-plan``'s keys and the request's status)."""
    doc = outcome.to_dict()
    doc['solver'] = {'converged': outcome.status == convert.STATUS_SUCCESS,
                     'iterations': outcome.iterations, 'solve_time_s': outcome.solve_time,
                     'message': outcome.message}
    return doc


def _percentile(values, q):
    return float(np.percentile(np.asarray(values), q)) if values else math.nan


def _plot(outcome, path):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 4.5))
    ax.plot(outcome.hand[:, 0], outcome.hand[:, 1], 'k-', label=outcome.model)
    ax.plot(*outcome.hand[0], 'o', color='tab:green', label='start')
    ax.plot(*outcome.hand[-1], 's', color='tab:red', label='goal')
    ax.set_aspect('equal', adjustable='datalim')
    ax.set(xlabel='X (m)', ylabel='Y (m)', title=f'hand path ({outcome.request_id})')
    ax.legend(fontsize=8)
    speed = np.linalg.norm(np.gradient(outcome.hand, outcome.t, axis=0), axis=1)
    ax2.plot(outcome.t, speed, 'k-')
    ax2.set(xlabel='t (s)', ylabel='hand speed (m/s)', title='speed')
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv=None):
    """Run ``mtc-request``; return the exit status (see the module docstring)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions
    from rclpy.utilities import remove_ros_args

    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser()
    try:
        args = parser.parse_args(remove_ros_args(['mtc-request', *argv])[1:])
    except Exception as exc:  # noqa: B902 - mtc-plan's parser raises its own usage error
        sys.stderr.write(f'mtc-request: error: {exc}\n')
        return EXIT_USAGE
    try:
        if not (math.isfinite(args.timeout) and args.timeout > 0):
            raise _UsageError(f'argument --timeout: must be positive, got {args.timeout}')
        # mtc-plan's parser leaves them optional for its --urdf-only use; a request needs both.
        if args.goal is None and args.goal_joints is None:
            raise _UsageError('the following arguments are required: --goal (or --goal-joints)')
        if args.duration is None:
            raise _UsageError('the following arguments are required: --duration')
        base_id = args.request_id or f'mtc-request-{os.getpid()}'
        ids = [base_id] if args.repeat == 1 else [f'{base_id}-{k}'
                                                  for k in range(1, args.repeat + 1)]
        requests = [request_from_args(args, rid) for rid in ids]
    except _UsageError as exc:
        sys.stderr.write(f'mtc-request: error: {exc}\n')
        return EXIT_USAGE
    context = Context()
    use_project_profile()
    stop_on_sigint()
    rclpy.init(args=['mtc-request', *argv], context=context,
               signal_handler_options=SignalHandlerOptions.NO)
    node = client = None
    answers = {}
    try:
        node = rclpy.create_node(f'mtc_request_{os.getpid()}', context=context)
        client = PlannerClient(node)
        try:
            # Only the request side: the answers' publisher is matched by then in practice,
            # and a planner that does not answer is reported as such below.
            if not client._wait_for(lambda: client._pub.get_subscription_count() > 0,
                                    args.timeout):
                raise PlannerUnavailable(f'no planner subscribes to {client.request_topic} '
                                         f'(waited {args.timeout} s)')
        except PlannerUnavailable as exc:
            sys.stderr.write(f'mtc-request: error: {exc}\n')
            return EXIT_TIMEOUT
        batches = [requests] if args.burst else [[msg] for msg in requests]
        for batch in batches:
            futures = [client.send(msg) for msg in batch]
            wait = args.timeout * len(batch)
            deadline = time.monotonic() + wait
            for future in futures:
                try:
                    answers[future.request_id] = future.result(
                        max(0.0, deadline - time.monotonic()))
                except PlannerTimeout:
                    pass
            missing = [f.request_id for f in futures if f.request_id not in answers]
            if missing:
                sys.stderr.write(f'mtc-request: error: no answer to {len(missing)} of '
                                 f'{len(batch)} request(s) within {wait:g} s (first: '
                                 f'{missing[0]!r}); is a planner running on this ROS '
                                 'domain?\n')
                return EXIT_TIMEOUT
    except KeyboardInterrupt:
        return 130
    finally:
        if client is not None:
            client.destroy()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
    latencies = [answers[i].round_trip for i in ids]
    if len(ids) > 1:
        sys.stderr.write(f'mtc-request: {len(ids)} answers; round trip median '
                         f'{1e3 * _percentile(latencies, 50):.3f} ms, 99th percentile '
                         f'{1e3 * _percentile(latencies, 99):.3f} ms\n')
    outcome = answers[ids[-1]]
    text = json.dumps(outcome_to_json(outcome), allow_nan=False)
    try:
        if args.output:
            with open(args.output, 'w', encoding='utf-8') as f:
                f.write(text + '\n')
        else:
            sys.stdout.write(text + '\n')
        if args.plot and outcome.t.size:
            _plot(outcome, args.plot)
    except OSError as exc:
        sys.stderr.write(f'mtc-request: error: cannot write {exc.filename!r}: '
                         f'{exc.strerror}\n')
        return EXIT_USAGE
    if outcome.status == convert.STATUS_SUCCESS:
        return EXIT_OK
    sys.stderr.write(f'mtc-request: {convert.STATUS_NAMES.get(outcome.status, "error")}: '
                     f'{outcome.message}\n')
    return EXIT_NOT_CONVERGED if outcome.status == convert.STATUS_NOT_CONVERGED else \
        EXIT_PLANNER_ERROR


if __name__ == '__main__':
    sys.exit(main())
