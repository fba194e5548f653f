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
"""

from __future__ import annotations

import time
from typing import Callable
import warnings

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
# Statuses worth a continuation: the iteration stalled or blew up. An exhausted iteration
# limit is the caller's budget and is reported as it is.
_CONTINUABLE = (Status.LINE_SEARCH, Status.SINGULAR, Status.DIVERGED)


def _member(problem: MovementProblem, lam: float) -> MovementProblem:
    """Return the family member at ``lam`` (the problem itself at 1)."""
    if lam >= 1.0:
        return problem
    return MovementProblem(arm=problem.arm, duration=problem.duration,
                           start_joints=problem.q0,
                           goal_joints=problem.q0 + lam * (problem.qf - problem.q0),
                           dt=problem.dt, start_velocity=problem.start_velocity,
                           start_torque=problem.start_torque)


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
            if lam >= 1.0:
                final = res
                break
            step *= GROW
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
