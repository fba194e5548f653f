# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Continuation on the goal posture, for movements whose Newton iteration fails from the guess.

The minimum-jerk guess of :mod:`~mtc_planner.core.initial_guess` is close to the optimum of
short and moderate movements, and Newton's method converges from it in a few steps. Fast
movements with large joint rotations (a shoulder swing of 2 to 3 rad in under a second, say)
bend the optimal path far from it, and the damped Newton iteration can stall on the way.
Those are solved by *natural-parameter continuation* (E. L. Allgower & K. Georg, Numerical
Continuation Methods, Springer 1990, ch. 1): the family of movements

    q_f(lambda) = q_0 + lambda (q_f - q_0),    0 < lambda <= 1,

with the same arm, environment and duration, goes from a short movement, which the direct
solve handles, to the requested one. Each member is solved with the previous member's
state and costate as its initial guess (``MultipleShooting(initial=...)``); the step in
lambda grows by :data:`GROW` after a success and halves after a failure. The family ends at
the requested problem itself, so the answer is its solution; the continuation only changes
where Newton's method starts.

The goal moves in joint space, so every member is reachable and keeps the elbow branch,
and the holding torques at the goal (gravity, spring) follow it. Every member starts from
the problem's start state (moving or at rest). Movements with via points
are not continued (their passage times and multipliers would need a path of their own).
A free final posture (a hand goal on a redundant arm) is continued to its starting guess
``problem.qf`` held fixed, and then released: the last solve is the free problem started
from the solution of the last member, or of the one before if that fails (up to three);
failing that, the fixed posture first descends C_T over the goal's posture manifold
(the gradient is the transversality residual of the fixed solution) and is released after
each step.
"""

from __future__ import annotations

import time
from typing import Callable
import warnings

import numpy as np

from mtc_planner.core.free_posture import manifold_gradient, onto_goal
from mtc_planner.core.problem import MovementProblem
from mtc_planner.core.result import Status, TorqueChangeResult

__all__ = ['continue_on_goal', 'FIRST_STEP', 'GROW', 'MIN_STEP', 'MAX_SOLVES']

# First member tried: a quarter of the way to the goal.
FIRST_STEP = 0.25
# Growth of the lambda step after a successful member.
GROW = 1.5
# The continuation gives up when the lambda step falls below this.
MIN_STEP = 1.0 / 256.0
# ... or after this many solves in all.
MAX_SOLVES = 40
# Members from which the free final posture is released, at most (the last ones first).
_FREE_STARTS = 3
# A free posture still not released is moved down the C_T gradient over its manifold: the
# first step's largest joint change (rad), and at most this many steps.
DESCENT_STEP = 0.05
DESCENT_ITER = 8
# Statuses worth a continuation: the iteration stalled or blew up. An exhausted iteration
# limit is the caller's budget and is reported as it is.
_CONTINUABLE = (Status.LINE_SEARCH, Status.SINGULAR, Status.DIVERGED)


def _member(problem: MovementProblem, lam: float) -> MovementProblem:
    """Return the family member at ``lam`` (the problem itself at 1 unless its goal is free)."""
    if lam >= 1.0 and not problem.free_goal:
        return problem
    return MovementProblem(arm=problem.arm, duration=problem.duration,
                           start_joints=problem.q0,
                           goal_joints=problem.q0 + lam * (problem.qf - problem.q0),
                           dt=problem.dt, start_velocity=problem.start_velocity,
                           start_torque=problem.start_torque)


def _descend(problem: MovementProblem, fixed: TorqueChangeResult, solve, record):
    """
    Release a free final posture after a descent of C_T over the posture manifold.

    From the fixed-posture solution ``fixed``: steps along minus
    :func:`~mtc_planner.core.free_posture.manifold_gradient` (first of
    :data:`DESCENT_STEP` rad, then Barzilai-Borwein lengths, halved until C_T falls), each
    posture solved fixed from the previous solution, and after every accepted step a release
    of the posture. Returns the free solution or None, and the (iterations, evaluations) of
    all its solves; ``record`` gets every solve.
    """
    counts = [0, 0]

    def run(member, initial, **entry):
        out = solve(member, initial)
        counts[0] += int(out.nit)
        counts[1] += int(out.nfev)
        record.append({'fraction': 1.0, 'success': bool(out.success), 'nit': int(out.nit),
                       **entry})
        return out

    arm, hand, t_f = problem.arm, problem.hand_goal, problem.duration
    res = fixed
    q = res.nodes.y[-1, :problem.n].copy()
    grad = manifold_gradient(arm, res.nodes.y[-1], t_f)
    length = DESCENT_STEP / max(float(np.max(np.abs(grad))), 1e-300)
    for _ in range(DESCENT_ITER):
        for _ in range(4):
            q_new = onto_goal(arm, q - length * grad, hand)
            member = MovementProblem(arm=arm, duration=t_f, start_joints=problem.q0,
                                     goal_joints=q_new, dt=problem.dt)
            trial = run(member, res, descent=True)
            if trial.success and trial.cost_torque_change < res.cost_torque_change:
                break
            length *= 0.5
        else:
            return None, counts
        new_grad = manifold_gradient(arm, trial.nodes.y[-1], t_f)
        step, change = q_new - q, new_grad - grad
        curvature = float(step @ change)
        length = float(step @ step) / curvature if curvature > 0.0 else 2.0 * length
        q, grad, res = q_new, new_grad, trial
        free = run(problem, res, free=True)
        if free.success:
            return free, counts
    return None, counts


def continue_on_goal(problem: MovementProblem, failed: TorqueChangeResult,
                     solve: Callable[[MovementProblem, TorqueChangeResult],
                                     TorqueChangeResult]) -> TorqueChangeResult:
    """
    Solve ``problem`` by continuation on its goal posture after a direct solve failed.

    Parameters
    ----------
    problem : MovementProblem
        A point-to-point movement.
    failed : TorqueChangeResult
        The direct solve's result (not converged).
    solve : callable
        ``solve(member, initial)`` returns the solver's result for a member problem started
        from ``initial`` (a previous member's result, or None for the minimum-jerk guess).

    Returns
    -------
    TorqueChangeResult
        The requested problem's solution, or ``failed`` when the continuation does not
        reach it. Either way ``continuation`` lists every member tried (``fraction``
        lambda, ``success``, ``nit``), ``nit``, ``nfev`` and ``solve_time`` count every
        solve including the direct one, and the message says what happened.

    """
    if problem.n_via or failed.success or Status(failed.status) not in _CONTINUABLE:
        return failed
    t0 = time.perf_counter()
    record = []
    nit, nfev = int(failed.nit), int(failed.nfev)
    done, step, last = 0.0, FIRST_STEP, None
    final = None
    solved = []
    with warnings.catch_warnings():
        # Failed members are part of the method; only the overall outcome is reported.
        warnings.simplefilter('ignore', RuntimeWarning)
        while len(record) < MAX_SOLVES and step >= MIN_STEP:
            lam = min(1.0, done + step)
            res = solve(_member(problem, lam), last)
            nit, nfev = nit + int(res.nit), nfev + int(res.nfev)
            record.append({'fraction': lam, 'success': bool(res.success), 'nit': int(res.nit)})
            if not res.success:
                step *= 0.5
                continue
            done, last = lam, res
            solved.append(res)
            if lam >= 1.0:
                final = res
                break
            step *= GROW
        if problem.free_goal:
            # The family ends at the free posture's guess, held fixed; release it, from the
            # last member back (the free optimum may lie nearer an earlier one).
            final = None
            for start in solved[::-1][:_FREE_STARTS]:
                res = solve(problem, start)
                nit, nfev = nit + int(res.nit), nfev + int(res.nfev)
                record.append({'fraction': 1.0, 'success': bool(res.success),
                               'nit': int(res.nit), 'free': True})
                if res.success:
                    final = res
                    break
            if final is None and done >= 1.0:
                final, counts = _descend(problem, solved[-1], solve, record)
                nit, nfev = nit + counts[0], nfev + counts[1]
    solve_time = float(failed.solve_time) + time.perf_counter() - t0
    if final is None:
        out = failed
        out.message = (f'{failed.message}; continuation on the goal reached '
                       f'{done:.3g} of the way in {len(record)} solves')
    else:
        out = final
        out.message = (f'{final.message} (continuation on the goal in {len(record)} solves, '
                       f'after the direct solve: {failed.message})')
    out.update(continuation=record, nit=nit, nfev=nfev, solve_time=solve_time)
    return out
