# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The front door of planning: one problem, either model.

``plan(problem, model='min-torque-change', **options)`` returns the minimum torque-change plan
(:func:`~mtc_planner.core.mtc.plan_min_torque_change`, options go to its solver) or, with
``model='min-jerk'``, the minimum-jerk plan of Flash & Hogan (1985) for the same movement
(:mod:`~mtc_planner.core.minjerk`, mapped to joint space by inverse kinematics, torques by
inverse dynamics). Both results carry the same fields, so a caller (the CLI, the planner
node) treats them alike.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import OptimizeResult

from mtc_planner.core.minjerk import joint_trajectory, minimum_jerk
from mtc_planner.core.mtc import plan_min_torque_change
from mtc_planner.core.problem import MovementProblem
from mtc_planner.core.metrics import torque_change_cost
from mtc_planner.core.result import Status

__all__ = ['MODELS', 'MinJerkPlan', 'plan', 'plan_min_jerk']

MODELS = ('min-torque-change', 'min-jerk')


class MinJerkPlan(OptimizeResult):
    """
    A planned minimum-jerk movement, with the fields of a torque-change result.

    The fields are those of :class:`~mtc_planner.core.result.TorqueChangeResult` but for
    ``costate`` and ``nodes``. ``torques`` come from the arm's inverse dynamics along the
    hand trajectory, ``torque_rates`` are their second-order finite-difference derivative and
    ``cost_torque_change`` is C_T of those samples; ``cost_jerk`` is C_J of the spline
    (exact). ``spline`` is the :class:`~mtc_planner.core.minjerk.MinJerkSpline`.
    """


def plan_min_jerk(problem: MovementProblem, **options) -> MinJerkPlan:
    """
    Plan the minimum-jerk movement of ``problem`` (two-link arms).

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
        option, or a hand path through a kinematic singularity or out of the workspace.

    """
    unknown = sorted(set(options) - {'method', 'tol', 'maxiter'})
    if unknown:
        raise ValueError(f"unknown option(s) {unknown} for model 'min-jerk'; accepted: "
                         "['method', 'tol', 'maxiter']")
    if problem.n != 2:
        raise ValueError(f"model 'min-jerk' maps the hand path by inverse kinematics and needs "
                         f'a two-link arm, this one has n={problem.n}')
    t0 = time.perf_counter()
    res = minimum_jerk(problem.hand_start, problem.hand_goal, problem.duration,
                       via=problem.via if problem.n_via else None, dt=problem.dt, **options)
    try:
        joints = joint_trajectory(res, problem.arm, elbow=problem.elbow)
    except ValueError as exc:
        # The straight (or via-point) hand path can cross the hole round the shoulder even
        # when its ends are reachable: say which path, not only which sample.
        raise ValueError(f"model 'min-jerk': the hand path from start to goal"
                         f"{' through the via points' if problem.n_via else ''} leaves the "
                         f'workspace: {exc}') from None
    t = joints.t
    rates = np.gradient(joints.torque, t, axis=0, edge_order=2)
    status = Status.CONVERGED if res.success else Status.MAXITER
    return MinJerkPlan(
        model='min-jerk', method=res.method, backend='numpy', t=t,
        joint_positions=joints.q, joint_velocities=joints.qd, joint_accelerations=joints.qdd,
        torques=joints.torque, torque_rates=rates, hand=res.position,
        hand_velocity=res.velocity, cost_torque_change=torque_change_cost(t, rate=rates),
        cost_jerk=float(res.cost), via_times=np.array(res.via_times, dtype=float),
        success=bool(res.success), converged=bool(res.success), status=status,
        message=res.message, nit=int(res.nit), nfev=int(res.nfev),
        solve_time=time.perf_counter() - t0, history=[], spline=res.spline, problem=problem)


def plan(problem: MovementProblem, model: str = 'min-torque-change', **options):
    """
    Plan ``problem`` with the minimum torque-change or the minimum-jerk model.

    Parameters
    ----------
    problem : MovementProblem
        The movement.
    model : {'min-torque-change', 'min-jerk'}
        Planning model.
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
    if model == 'min-torque-change':
        return plan_min_torque_change(problem, **options)
    if model == 'min-jerk':
        return plan_min_jerk(problem, **options)
    raise ValueError(f'model must be one of {MODELS}, got {model!r}')
