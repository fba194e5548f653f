# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The front door of planning: one problem, either model.

``plan(problem, model='min-torque-change', **options)`` returns the minimum torque-change plan
(:func:`~mtc_planner.core.mtc.plan_min_torque_change`, options go to its solver) or, with
``model='min-jerk'``, the minimum-jerk plan of Flash & Hogan (1985) for the same movement
(:mod:`~mtc_planner.core.minjerk`, mapped to joint space by inverse kinematics, torques by
inverse dynamics). Both results carry the same fields, so a caller (the CLI, the planner
node) treats them alike. A problem may start from a moving state; for minimum jerk the
keyword ``min_jerk_takeover`` then chooses between replanning from that state ('replan') and
Flash & Henis's superposition on the ongoing plan ('superpose', with ``ongoing`` and
``ongoing_time``).
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import OptimizeResult

from mtc_planner.core.hamiltonian import make_kernels
from mtc_planner.core.minjerk import joint_trajectory, minimum_jerk
from mtc_planner.core.mtc import plan_min_torque_change
from mtc_planner.core.problem import MovementProblem
from mtc_planner.core.metrics import jerk_cost, torque_change_cost
from mtc_planner.core.result import Status
from mtc_planner.core.superposition import superpose

__all__ = ['MODELS', 'TAKEOVERS', 'MinJerkPlan', 'plan', 'plan_min_jerk',
           'plan_min_jerk_superposed', 'state_at']

MODELS = ('min-torque-change', 'min-jerk')
# A moving start posture and the inverse kinematics of its hand position agree to this, rad.
_BRANCH_ATOL = 1e-6


class MinJerkPlan(OptimizeResult):
    """
    A planned minimum-jerk movement, with the fields of a torque-change result.

    The fields are those of :class:`~mtc_planner.core.result.TorqueChangeResult` but for
    ``costate`` and ``nodes``. ``torques`` come from the arm's inverse dynamics along the
    hand trajectory, ``torque_rates`` are their second-order finite-difference derivative and
    ``cost_torque_change`` is C_T of those samples; ``cost_jerk`` is C_J of the spline
    (exact). ``spline`` is the :class:`~mtc_planner.core.minjerk.MinJerkSpline`.
    """


_MIN_JERK_OPTIONS = ('method', 'tol', 'maxiter')
TAKEOVERS = ('replan', 'superpose')


def _check_min_jerk(problem: MovementProblem, options) -> None:
    """Reject options and arms the minimum-jerk model does not take."""
    unknown = sorted(set(options) - set(_MIN_JERK_OPTIONS))
    if unknown:
        raise ValueError(f"unknown option(s) {unknown} for model 'min-jerk'; accepted: "
                         f'{list(_MIN_JERK_OPTIONS)}')
    if problem.n != 2:
        raise ValueError(f"model 'min-jerk' maps the hand path by inverse kinematics and needs "
                         f'a two-link arm, this one has n={problem.n}')


def _joint_plan(problem: MovementProblem, hand: dict, what: str):
    """
    Map sampled hand motion to joint space (IK, inverse dynamics), on the start's branch.

    ``hand`` has ``t``, ``position``, ``velocity``, ``acceleration`` (SI); ``what`` names
    the path in the error raised where it leaves the workspace.
    """
    kernels = make_kernels(problem.arm)

    def inverse_dynamics(q, qd, qdd, t):
        # The arm's model compiled (Arm.inverse_dynamics to round-off, at a tenth of its
        # 0.3 ms for 601 samples).
        return kernels.inverse_dynamics(problem.arm, t, q, qd, qdd)[0]

    try:
        joints = joint_trajectory(hand, problem.arm, elbow=problem.elbow,
                                  inverse_dynamics=inverse_dynamics)
    except ValueError as exc:
        # The straight (or via-point) hand path can cross the hole round the shoulder even
        # when its ends are reachable: say which path, not only which sample.
        raise ValueError(f"model 'min-jerk': {what} leaves the workspace: {exc}") from None
    # theta_1 of the inverse kinematics is in (-pi, pi]: keep the start's turn.
    turns = np.round((problem.q0[0] - joints.q[0, 0]) / (2.0 * np.pi))
    if turns:
        joints.q[:, 0] += 2.0 * np.pi * turns
    if not problem.at_rest and not np.allclose(joints.q[0], problem.q0, rtol=0.0,
                                               atol=_BRANCH_ATOL):
        raise ValueError(f"model 'min-jerk': the start posture {problem.q0.tolist()} rad is "
                         f"not on the elbow branch {problem.elbow!r} of the hand path (theta_2 "
                         f'has the other sign); give the matching elbow')
    return joints


def _min_jerk_plan(problem: MovementProblem, res, hand: dict, trajectory, t0: float,
                   what: str, **extra) -> MinJerkPlan:
    """Assemble a :class:`MinJerkPlan` from a hand result ``res`` and its samples."""
    joints = _joint_plan(problem, hand, what)
    t = joints.t
    rates = np.gradient(joints.torque, t, axis=0, edge_order=2)
    status = Status.CONVERGED if res['success'] else Status.MAXITER
    return MinJerkPlan(
        model='min-jerk', method=res['method'], backend='numpy', t=t,
        joint_positions=joints.q, joint_velocities=joints.qd, joint_accelerations=joints.qdd,
        torques=joints.torque, torque_rates=rates, hand=hand['position'],
        hand_velocity=hand['velocity'], cost_torque_change=torque_change_cost(t, rate=rates),
        cost_jerk=float(res['cost']), via_times=np.array(res['via_times'], dtype=float),
        success=bool(res['success']), converged=bool(res['success']), status=status,
        message=res['message'], nit=int(res['nit']), nfev=int(res['nfev']),
        solve_time=time.perf_counter() - t0, history=[], spline=trajectory, problem=problem,
        **extra)


def plan_min_jerk(problem: MovementProblem, **options) -> MinJerkPlan:
    """
    Plan the minimum-jerk movement of ``problem`` (two-link arms).

    From a moving start the hand leaves with the start's velocity J(q_0) qd_0 and
    acceleration J qdd_0 + Jdot qd_0 (qdd_0 from the arm's forward dynamics at X_0, torque
    included) and ends at rest at the goal: the quintic of Flash & Hogan with those boundary
    values (and through the via points at their optimal times), replanned from the state
    (Hoff & Arbib 1993).

    Parameters
    ----------
    problem : MovementProblem
        The movement.
    **options
        ``method``, ``tol``, ``maxiter`` of :func:`~mtc_planner.core.minjerk.minimum_jerk`
        (the passage-time search).

    Returns
    -------
    MinJerkPlan

    Raises
    ------
    ValueError
        For arms other than two-link (the hand path needs inverse kinematics), an unknown
        option, a hand path through a kinematic singularity or out of the workspace, or a
        moving start posture off the problem's elbow branch.

    """
    _check_min_jerk(problem, options)
    t0 = time.perf_counter()
    moving = {} if problem.at_rest else {
        'start_velocity': problem.hand_start_velocity,
        'start_acceleration': problem.hand_start_acceleration}
    res = minimum_jerk(problem.hand_start, problem.hand_goal, problem.duration,
                       via=problem.via if problem.n_via else None, dt=problem.dt,
                       **moving, **options)
    what = f"the hand path from start to goal{' through the via points' if problem.n_via else ''}"
    return _min_jerk_plan(problem, res, res, res.spline, t0, what)


def plan_min_jerk_superposed(problem: MovementProblem, ongoing, switch_time: float,
                             **options) -> MinJerkPlan:
    """
    Plan the Flash & Henis (1991) superposition of a movement to the goal on an ongoing one.

    The hand follows the ongoing minimum-jerk trajectory plus a minimum-jerk movement from 0
    to (goal - the ongoing movement's goal) of ``problem.duration``, started at
    ``switch_time`` (:func:`~mtc_planner.core.superposition.superpose`). The plan is sampled
    from the jump on (t = 0 at the hand-over) until both movements have ended,
    max(T1 - t_s, T2); ``problem`` gives the goal, the duration T2, the arm, the elbow branch
    and the sampling period, its start only the branch of theta_1 (the hand path comes from
    the ongoing plan, not from the start: ``start_mismatch`` says how far, m, the problem's
    start hand position is from the ongoing plan's at the jump).

    Parameters
    ----------
    problem : MovementProblem
        The new movement (no via points).
    ongoing : MinJerkPlan
        The minimum-jerk plan being executed (itself possibly superposed), on its own clock.
    switch_time : float
        Hand-over time on the ongoing plan's clock, s.
    **options
        None are taken (the ``min-jerk`` options concern via points).

    Returns
    -------
    MinJerkPlan
        With ``spline`` the :class:`~mtc_planner.core.superposition.SuperposedTrajectory`,
        ``takeover`` 'superpose', ``switch_time`` and ``start_mismatch``.

    Raises
    ------
    ValueError
        For via points, an ongoing plan that is not a minimum-jerk plan, a bad switch time,
        an arm other than two-link, or a path leaving the workspace.

    """
    _check_min_jerk(problem, options)
    if options:
        raise ValueError(f"min_jerk_takeover='superpose' takes no options, got {sorted(options)}")
    if problem.n_via:
        raise ValueError("min_jerk_takeover='superpose' adds a point-to-point movement; this "
                         f'problem has {problem.n_via} via point(s)')
    if not isinstance(ongoing, MinJerkPlan):
        raise ValueError("min_jerk_takeover='superpose' needs the ongoing minimum-jerk plan "
                         f'(a MinJerkPlan) as ongoing, got {type(ongoing).__name__}')
    t0 = time.perf_counter()
    trajectory = superpose(ongoing.spline, switch_time, problem.hand_goal, problem.duration)
    hand = trajectory.sample(problem.dt)
    mismatch = float(np.linalg.norm(hand['position'][0] - problem.hand_start))
    cost = jerk_cost(hand['t'], jerk=hand['jerk'])
    res = {'success': True, 'method': 'superposition', 'cost': cost,
           'via_times': trajectory.via_times, 'nit': 0, 'nfev': 0,
           'message': f'Flash & Henis superposition at t_s = {float(switch_time):.6g} s'}
    return _min_jerk_plan(problem, res, hand, trajectory, t0, 'the superposed hand path',
                          takeover='superpose',
                          switch_time=float(switch_time), start_mismatch=mismatch)


def plan(problem: MovementProblem, model: str = 'min-torque-change', *,
         min_jerk_takeover: str = 'replan', ongoing=None, ongoing_time=None, **options):
    """
    Plan ``problem`` with the minimum torque-change or the minimum-jerk model.

    Parameters
    ----------
    problem : MovementProblem
        The movement (from rest or from a moving state).
    model : {'min-torque-change', 'min-jerk'}
        Planning model.
    min_jerk_takeover : {'replan', 'superpose'}
        How 'min-jerk' takes over a moving arm. 'replan' (default): the minimum-jerk
        movement from the problem's start state (hand position, velocity and acceleration)
        to the goal, :func:`plan_min_jerk` (Hoff & Arbib 1993). 'superpose': Flash & Henis
        (1991), the ongoing plan continues and a second minimum-jerk movement to the new
        goal is added, :func:`plan_min_jerk_superposed`; needs ``ongoing`` and
        ``ongoing_time``. Ignored by 'min-torque-change', which always plans from the state.
    ongoing : MinJerkPlan, optional
        For 'superpose': the plan being executed.
    ongoing_time : float, optional
        For 'superpose': the hand-over time on ``ongoing``'s clock, s.
    **options
        For 'min-torque-change': ``method`` and the solver's options
        (:func:`~mtc_planner.core.mtc.plan_min_torque_change`); for 'min-jerk': see
        :func:`plan_min_jerk`.

    Returns
    -------
    TorqueChangeResult or MinJerkPlan

    """
    if not isinstance(problem, MovementProblem):
        raise ValueError(f'problem must be a MovementProblem, got {type(problem).__name__}')
    if min_jerk_takeover not in TAKEOVERS:
        raise ValueError(f'min_jerk_takeover must be one of {TAKEOVERS}, got '
                         f'{min_jerk_takeover!r}')
    if model == 'min-torque-change':
        return plan_min_torque_change(problem, **options)
    if model == 'min-jerk':
        if min_jerk_takeover == 'superpose':
            if ongoing is None or ongoing_time is None:
                raise ValueError("min_jerk_takeover='superpose' needs ongoing (the plan being "
                                 'executed) and ongoing_time (the hand-over time on its '
                                 'clock, s)')
            return plan_min_jerk_superposed(problem, ongoing, ongoing_time, **options)
        return plan_min_jerk(problem, **options)
    raise ValueError(f'model must be one of {MODELS}, got {model!r}')


def state_at(result, t: float) -> np.ndarray:
    """
    Return the arm state X = (q, qd, z) a plan prescribes at time ``t`` on its clock.

    The state to replan from when the plan is handed over at ``t`` (the arm is assumed to
    follow the plan). Torque-change plans interpolate their solver nodes (septic Hermite,
    as their samples); minimum-jerk plans map their hand trajectory (spline or
    superposition) by inverse kinematics and dynamics at ``t``. Before 0 the start state,
    after the plan's end the final state at rest.

    Parameters
    ----------
    result : TorqueChangeResult or MinJerkPlan
        A plan of :func:`plan`.
    t : float
        Time since the plan's first sample, s.

    Returns
    -------
    ndarray, shape (3n,)
        rad, rad/s, N m.

    """
    t = float(np.clip(t, result.t[0], result.t[-1]))
    problem = result.problem
    if result.model == 'min-torque-change':
        smp = result.nodes.sample(np.array([t]))
        return np.concatenate([smp['q'][0], smp['qd'][0], smp['z'][0]])
    arm = problem.arm
    q = arm.inverse_kinematics(result.spline(t), elbow=problem.elbow)
    # Keep theta_1 on the plan's turn (its samples are unwrapped from its start).
    k = int(np.clip(np.searchsorted(result.t, t), 0, result.t.size - 1))
    q[0] += 2.0 * np.pi * np.round((result.joint_positions[k, 0] - q[0]) / (2.0 * np.pi))
    jac = arm.jacobian(q)
    qd = np.linalg.solve(jac, result.spline(t, 1))
    qdd = np.linalg.solve(jac, result.spline(t, 2) - arm.jacobian_dot(q, qd) @ qd)
    return np.concatenate([q, qd, arm.inverse_dynamics(q, qd, qdd, t)])
