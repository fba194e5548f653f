# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
``mtc-plan``: plan one arm movement from the command line and write it as JSON.

Coordinates are metres with the shoulder at the origin (horizontal plane: X to the side, Y
forward); ``--gravity`` is a vector in the plane's coordinates (the paper's vertical plane,
Y down: ``--gravity 0 9.81``). The default arm is Table 1 of Uno et al. (1989); ``--arm``
reads ArmParams from YAML (keys mass, length, com, inertia, viscosity; lists, SI units) with
any number of links. Each end is a hand position (``--start``, ``--goal``) or joint angles
(``--start-joints``, ``--goal-joints``, rad, one per link); an arm of more than two links
starts from joint angles, and with ``--goal`` its final posture is the one the criterion
chooses (``docs/redundant_arm.md``).

Output JSON keys: ``model``, ``t`` (N, s), ``hand`` (N x 2, m), ``joint_positions`` (N x n,
rad), ``joint_velocities`` (N x n, rad/s), ``torques`` (N x n, N m), ``cost_torque_change``
(C_T), ``cost_jerk`` (C_J), ``via_times`` (s) and ``solver`` (``method``, ``converged``,
``iterations``, ``solve_time_s``, ``repeat``, ``backend``, ``message``). Without
``--output`` the JSON goes to standard output.

``--urdf FILE`` writes the arm's URDF (the ``robot_description`` that ``arm_sim_node``
publishes for the same ``--arm`` and ``--payload``, with the simulator's default limits;
:mod:`mtc_planner.core.urdf`); without ``--start``, ``--goal`` and ``--duration`` nothing is
planned.

Exit status: 0 success; 2 invalid input (one line on standard error naming the option);
3 the solver did not converge (the JSON is still written, with ``converged: false``).

Examples
--------
::

    mtc-plan --start 0.075 0.45 --goal 0.075 0.30 --duration 0.6
    mtc-plan --model min-jerk --start 0.075 0.45 --goal -0.05 0.30 --via 0.03 0.40
        --duration 1.0 --output plan.json --plot plan.png      (one line)
    mtc-plan --start 0.25 0.40 --goal 0.35 -0.20 --duration 0.8 --gravity 0 9.81
        --elbow negative --repeat 20                           (one line)
    mtc-plan --arm three_link.yaml --start-joints 0.3 1.2 0.4 --goal 0.25 0.3
        --duration 1.0                                         (one line)
    mtc-plan --start-state 0.3 1.6 1.5 -0.9 0.4 -0.2 --goal -0.05 0.30 --duration 0.45
    mtc-plan --urdf arm.urdf --arm my_arm.yaml

``--start-state`` starts from a moving arm (joint angles, velocities and torques) instead of
a hand position at rest; the movement ends at rest at the goal.

"""

import argparse
import json
import math
import sys
import warnings

import numpy as np
import yaml

from mtc_planner.core.arm import Arm, ArmParams
from mtc_planner.core.forces import Spring
from mtc_planner.core.metrics import curvature, hand_speed
from mtc_planner.core.mtc import warmup
from mtc_planner.core.planner import MODELS, plan
from mtc_planner.core.problem import MovementProblem

__all__ = ['main', 'build_parser', 'result_to_json', 'load_arm_params', 'UsageError']

# Curvature is drawn where the speed exceeds this fraction of its peak.
_CURVATURE_MIN_SPEED = 0.05

EXIT_OK = 0
EXIT_USAGE = 2
EXIT_NOT_CONVERGED = 3

# Problem fields and arm settings, mapped to the option that sets them (for error messages).
_FIELD_OPTIONS = {'start': '--start', 'state': '--start-state', 'start_joints': '--start-joints',
                  'start_velocity': '--start-state', 'start_torque': '--start-state',
                  'goal': '--goal', 'goal_joints': '--goal-joints', 'via': '--via',
                  'duration': '--duration',
                  'dt': '--dt', 'elbow': '--elbow', 'stiffness': '--spring-k',
                  'anchor': '--spring-anchor', 'gravity': '--gravity',
                  'payload_mass': '--payload'}


class UsageError(Exception):
    """Invalid command-line input; the message names the option."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line and raise instead of exiting."""

    def error(self, message):
        """Raise a usage error carrying argparse's message."""
        raise UsageError(message)


def _finite(text: str) -> float:
    """Parse a finite float (argparse type)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not a number: {text!r}') from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f'must be finite, got {text!r}')
    return value


def _positive(text: str) -> float:
    """Parse a positive finite float (argparse type)."""
    value = _finite(text)
    if value <= 0.0:
        raise argparse.ArgumentTypeError(f'must be positive, got {text!r}')
    return value


def _non_negative(text: str) -> float:
    """Parse a finite float >= 0 (argparse type)."""
    value = _finite(text)
    if value < 0.0:
        raise argparse.ArgumentTypeError(f'must be >= 0, got {text!r}')
    return value


def _count(text: str) -> int:
    """Parse a positive integer (argparse type)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not an integer: {text!r}') from None
    if value < 1:
        raise argparse.ArgumentTypeError(f'must be >= 1, got {text!r}')
    return value


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``mtc-plan``."""
    p = _Parser(prog='mtc-plan', description='Plan an arm movement (minimum jerk or minimum '
                'torque change) and write it as JSON.')
    p.add_argument('--model', choices=MODELS, default='min-torque-change',
                   help='planning model (default: min-torque-change)')
    add_end_options(p)
    p.add_argument('--via', nargs=2, type=_finite, action='append', default=[],
                   metavar=('X', 'Y'), help='via point, m (repeat for several, in order)')
    p.add_argument('--duration', type=_positive, metavar='S',
                   help='movement time, s (required unless only --urdf is wanted)')
    p.add_argument('--spring-k', type=_non_negative, metavar='N_PER_M',
                   help='hand spring stiffness, N/m (needs --spring-anchor)')
    p.add_argument('--spring-anchor', nargs=2, type=_finite, metavar=('X', 'Y'),
                   help='fixed end of the hand spring, m')
    p.add_argument('--gravity', nargs=2, type=_finite, default=[0.0, 0.0],
                   metavar=('GX', 'GY'), help='gravity in the plane, m/s^2 (default 0 0)')
    p.add_argument('--payload', type=_non_negative, default=0.0, metavar='KG',
                   help='mass held in the hand, kg')
    p.add_argument('--elbow', choices=('positive', 'negative'),
                   help='inverse-kinematics branch (default positive: 0 < theta2 < pi; with '
                        "--start-state the state's own)")
    p.add_argument('--arm', metavar='PARAMS.yaml', help='arm parameters (default Table 1)')
    p.add_argument('--dt', type=_positive, default=1e-3, metavar='S',
                   help='sampling period of the output, s (default 0.001)')
    p.add_argument('--method', metavar='NAME',
                   help="solver: 'msn' (default) or 'shooting' for min-torque-change; "
                        "'auto', 'appendix_c' or 'bfgs' (passage times) for min-jerk")
    p.add_argument('--repeat', type=_count, default=1, metavar='N',
                   help='solve N times and report the median solve time')
    p.add_argument('--output', metavar='FILE.json', help='write the JSON here (default stdout)')
    p.add_argument('--plot', metavar='FILE.png',
                   help='draw the hand path beside the speed (and curvature) profile')
    p.add_argument('--urdf', metavar='FILE.urdf',
                   help="write the arm's URDF (robot_description) here")
    return p


def add_end_options(p: argparse.ArgumentParser) -> None:
    """
    Add the movement's ends to ``p``.

    ``--start``, ``--start-joints`` or ``--start-state``; ``--goal`` or ``--goal-joints``: one
    of each (argparse names both of --start and --start-joints, or of the goals, when both are
    given; :func:`start_error` checks the rest).
    """
    start = p.add_mutually_exclusive_group()
    start.add_argument('--start', nargs=2, type=_finite, metavar=('X', 'Y'),
                       help='start hand position at rest, m (two-link arms)')
    start.add_argument('--start-joints', nargs='+', type=_finite, metavar='Q',
                       help='start joint angles at rest, rad (one per link)')
    p.add_argument('--start-state', nargs='+', type=_finite, metavar='V',
                   help='start from a moving arm: Q1 Q2 W1 W2 Z1 Z2, joint angles (rad), '
                        'velocities (rad/s) and torques (N m); 3n numbers for an n-link '
                        '--arm (instead of --start or --start-joints)')
    # Not required by argparse: --urdf alone plans nothing (main checks the goal).
    goal = p.add_mutually_exclusive_group()
    goal.add_argument('--goal', nargs=2, type=_finite, metavar=('X', 'Y'),
                      help='goal hand position, m (on an arm of more than two links the '
                           'final posture is then chosen by the criterion)')
    goal.add_argument('--goal-joints', nargs='+', type=_finite, metavar='Q',
                      help='goal joint angles, rad (one per link)')


def _write_urdf(args) -> None:
    """Write the URDF of --arm/--payload to args.urdf, or raise UsageError."""
    # The simulator's own description for two links, so the file equals what it publishes.
    from mtc_planner.ros import arm_sim
    from mtc_planner.core.urdf import arm_urdf

    params = load_arm_params(args.arm) if args.arm else ArmParams.uno1989()
    vals = {spec.name: spec.default for spec in arm_sim.PARAMETERS}
    vals['payload_mass'] = float(args.payload)
    try:
        if params.n == 2:
            vals.update({f'arm.{k}': v for k, v in params.to_dict().items()})
            text = arm_sim.robot_description(arm_sim.config_from_values(vals))
        else:
            # The simulator's default posture and position limits are for two joints: other
            # arms get its torque and velocity limits and unbounded (continuous) joints.
            text = arm_urdf(params, velocity=vals['limits.velocity'],
                            effort=vals['limits.torque'], payload_mass=args.payload)
    except ValueError as exc:
        raise UsageError(f'argument --arm: {exc}') from None
    try:
        with open(args.urdf, 'w', encoding='utf-8') as f:
            f.write(text)
    except OSError as exc:
        raise UsageError(f'argument --urdf: cannot write {args.urdf!r}: {exc.strerror}') \
            from None


def load_arm_params(path: str) -> ArmParams:
    """
    Read ArmParams from a YAML file (the ``--arm`` file), or raise UsageError naming --arm.

    The file maps ``mass``, ``length``, ``com``, ``inertia`` and ``viscosity`` to one value
    per link (:meth:`~mtc_planner.core.arm.ArmParams.from_dict`), e.g.
    ``config/arm_three_link.yaml``; ``mtc-demo --arm`` reads it here too.
    """
    try:
        with open(path, encoding='utf-8') as f:
            data = yaml.safe_load(f)
        return ArmParams.from_dict(data)
    except OSError as exc:
        raise UsageError(f'argument --arm: cannot read {path!r}: {exc.strerror}') from None
    except (yaml.YAMLError, ValueError, TypeError) as exc:
        detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise UsageError(f'argument --arm: {path!r}: {detail}') from None


def _option_for(message: str) -> str:
    """Return the option whose field the ValueError message names first."""
    first = message.split()[0].rstrip(':') if message else ''
    first = first.split('[')[0]
    return _FIELD_OPTIONS.get(first, '--start/--goal/--via')


def start_error(args, n: int):
    """
    Return why the start options are wrong, or None.

    One of --start, --start-joints and --start-state (3n numbers for an n-link arm) must be given;
    the message names the option.
    """
    for option, value in (('--start', args.start), ('--start-joints', args.start_joints)):
        if value is not None and args.start_state is not None:
            return f'argument --start-state: give either {option} or --start-state, not both'
    if args.start is None and args.start_state is None and args.start_joints is None:
        return ('argument --start: one of --start (X Y), --start-joints (Q...) and '
                '--start-state (Q1 Q2 W1 W2 Z1 Z2) is required')
    if args.start_state is not None and len(args.start_state) != 3 * n:
        return (f'argument --start-state: expected {3 * n} numbers (angles, velocities, '
                f'torques of {n} joints), got {len(args.start_state)}')
    return None


def _problem(args) -> MovementProblem:
    """Build the movement problem from parsed arguments, or raise UsageError."""
    if (args.spring_k is None) != (args.spring_anchor is None):
        raise UsageError('argument --spring-k: --spring-k and --spring-anchor go together')
    params = load_arm_params(args.arm) if args.arm else None
    try:
        force = Spring(args.spring_k, args.spring_anchor) if args.spring_k else None
        arm = Arm(params, gravity=args.gravity, payload_mass=args.payload, hand_force=force)
        error = start_error(args, arm.n)
        if error:
            raise UsageError(error)
        if args.start_state is not None:
            return MovementProblem.from_state(arm, args.start_state, duration=args.duration,
                                              goal=args.goal, goal_joints=args.goal_joints,
                                              via=args.via or None,
                                              elbow=args.elbow, dt=args.dt)
        return MovementProblem(arm=arm, duration=args.duration, start=args.start,
                               goal=args.goal, start_joints=args.start_joints,
                               goal_joints=args.goal_joints, via=args.via or None,
                               elbow=args.elbow or 'positive', dt=args.dt)
    except ValueError as exc:
        raise UsageError(f'argument {_option_for(str(exc))}: {exc}') from None


def _json_array(values) -> list:
    """Return a nested list of floats with non-finite values as None (JSON null)."""
    arr = np.asarray(values, dtype=float)
    out = arr.tolist()
    if np.all(np.isfinite(arr)):
        return out

    def clean(x):
        if isinstance(x, list):
            return [clean(v) for v in x]
        return x if math.isfinite(x) else None

    return clean(out)


def _json_float(value):
    """Return a float, or None when it is not finite."""
    value = float(value)
    return value if math.isfinite(value) else None


def result_to_json(result, solve_times) -> dict:
    """
    Return the JSON document of a plan.

    Parameters
    ----------
    result : TorqueChangeResult or MinJerkPlan
        The plan.
    solve_times : sequence of float
        Solve times of the repetitions, s; their median is reported.

    Returns
    -------
    dict

    """
    return {
        'model': result.model,
        't': _json_array(result.t),
        'hand': _json_array(result.hand),
        'joint_positions': _json_array(result.joint_positions),
        'joint_velocities': _json_array(result.joint_velocities),
        'torques': _json_array(result.torques),
        'cost_torque_change': _json_float(result.cost_torque_change),
        'cost_jerk': _json_float(result.cost_jerk),
        'via_times': _json_array(result.via_times),
        'solver': {'method': result.method, 'converged': bool(result.converged),
                   'iterations': int(result.nit), 'solve_time_s': float(np.median(solve_times)),
                   'repeat': len(solve_times), 'backend': result.backend,
                   'message': str(result.message)},
    }


def _plot(result, problem: MovementProblem, path: str) -> None:
    """Draw the hand path beside the speed (and curvature, with via points) profile."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    t, hand, vel = result.t, result.hand, result.hand_velocity
    speed = hand_speed(vel)
    with_curv = problem.n_via > 0
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
    ax = axes[0]
    ax.plot(hand[:, 0], hand[:, 1], 'k-', lw=1.5, label=result.model)
    ax.plot(*problem.hand_start, 'o', color='tab:green', label='start')
    ax.plot(*problem.hand_goal, 's', color='tab:red', label='goal')
    if problem.n_via:
        ax.plot(problem.via[:, 0], problem.via[:, 1], 'x', color='tab:blue', ms=8,
                label='via')
    ax.plot(0.0, 0.0, 'k+', ms=10)
    ax.set_aspect('equal', adjustable='datalim')
    ax.set_xlabel('X (m)')
    ax.set_ylabel('Y (m)')
    ax.set_title('hand path')
    ax.legend(loc='best', fontsize=8)
    ax = axes[1]
    ax.plot(t, speed, 'k-', label='speed (m/s)')
    ax.set_xlabel('t (s)')
    ax.set_ylabel('hand speed (m/s)')
    for tv in result.via_times:
        ax.axvline(tv, color='tab:blue', ls=':', lw=1)
    if with_curv:
        acc = np.gradient(vel, t, axis=0, edge_order=2)
        curv = curvature(vel, acc)
        # Near rest the curvature is dominated by round-off: show it where the hand moves.
        curv[speed < _CURVATURE_MIN_SPEED * speed.max()] = np.nan
        ax2 = ax.twinx()
        ax2.plot(t, curv, color='tab:orange', lw=1, label='curvature (1/m)')
        ax2.set_ylabel('curvature (1/m)')
    ax.set_title('speed' + (' and curvature' if with_curv else ''))
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _write(doc: dict, path) -> None:
    """Write the JSON document to ``path`` or standard output."""
    text = json.dumps(doc, allow_nan=False)
    if path is None:
        sys.stdout.write(text + '\n')
        return
    with open(path, 'w', encoding='utf-8') as f:
        f.write(text + '\n')


def main(argv=None) -> int:
    """Run ``mtc-plan``; return the exit status (0, 2 or 3)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.urdf:
            _write_urdf(args)
        missing = [option for option, given in (
            ('--goal (or --goal-joints)', args.goal is not None or args.goal_joints is not None),
            ('--duration', args.duration is not None)) if not given]
        no_start = args.start is None and args.start_state is None and \
            args.start_joints is None
        if args.urdf and len(missing) == 2 and no_start:
            return EXIT_OK
        if missing:
            raise UsageError(f'the following arguments are required: {", ".join(missing)}')
        problem = _problem(args)
        options = {} if args.method is None else {'method': args.method}
        if args.model == 'min-torque-change':
            warmup()            # compiled kernels are loaded before any timed solve
        results, times = [], []
        with warnings.catch_warnings():
            # Non-convergence is reported by the exit status and the JSON, not a warning.
            warnings.simplefilter('ignore', RuntimeWarning)
            for _ in range(args.repeat):
                try:
                    res = plan(problem, model=args.model, **options)
                except ValueError as exc:
                    if args.method is not None and 'method' in str(exc):
                        raise UsageError(f'argument --method: {exc}') from None
                    if 'elbow' in str(exc):
                        raise UsageError(f'argument --elbow: {exc}') from None
                    raise UsageError(f'argument --model: {exc}') from None
                results.append(res)
                times.append(res.solve_time)
    except UsageError as exc:
        sys.stderr.write(f'mtc-plan: error: {exc}\n')
        return EXIT_USAGE
    result = results[-1]
    try:
        _write(result_to_json(result, times), args.output)
    except OSError as exc:
        sys.stderr.write(f'mtc-plan: error: argument --output: cannot write {args.output!r}: '
                         f'{exc.strerror}\n')
        return EXIT_USAGE
    if args.plot:
        try:
            _plot(result, problem, args.plot)
        except OSError as exc:
            sys.stderr.write(f'mtc-plan: error: argument --plot: cannot write {args.plot!r}: '
                             f'{exc.strerror}\n')
            return EXIT_USAGE
    return EXIT_OK if result.converged else EXIT_NOT_CONVERGED


if __name__ == '__main__':
    sys.exit(main())
