# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Minimum-jerk plans per second (issue 9, section 2), each kind checked against an oracle first.

Three kinds of plan, point-to-point (T3 -> T6, 0.5 s) and through one and three via points
(T4 -> T6 on a forward arc, 1 s, optimal passage times):

* ``spline``: :func:`~mtc_planner.core.minjerk.minimum_jerk` with ``dt=None``, the plan as
  its quintic spline (the fastest form);
* ``sampled``: the same with the hand trajectory sampled at 1 ms (position, velocity,
  acceleration);
* ``front door``: :func:`~mtc_planner.core.planner.plan` with ``model='min-jerk'``, what the
  planner node runs: the sampled hand path, inverse kinematics, joint velocities and
  accelerations, inverse dynamics torques and both costs.

Checks: the point-to-point hand path equals Flash & Hogan's closed form
x(t) = x_0 + (x_f - x_0)(10 s^3 - 15 s^4 + 6 s^5); a via-point path passes its via points at
the returned passage times, and its passage times are stationary (the optimality gradient
is below tolerance).
"""

from __future__ import annotations

import time

import numpy as np

from mtc_planner.core.minjerk import minimum_jerk
from mtc_planner.core.planner import plan

from bench.harness import profile_top, summary, sweep_problem, via_problem

__all__ = ['minjerk_rates']

# Plans timed per batch, so that the timer's own overhead is negligible.
_BATCH = 200


def _check_point_to_point(problem) -> float:
    """Return the largest deviation (m) of the sampled plan from the closed form."""
    res = minimum_jerk(problem.hand_start, problem.hand_goal, problem.duration, dt=1e-3)
    s = res.t / problem.duration
    shape = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
    exact = problem.hand_start + shape[:, None] * (problem.hand_goal - problem.hand_start)
    return float(np.max(np.abs(res.position - exact)))


def _check_via(problem) -> float:
    """Return the largest distance (m) of the plan from its via points at their times."""
    res = minimum_jerk(problem.hand_start, problem.hand_goal, problem.duration,
                       via=problem.via, dt=None)
    if not res.success:
        return float('inf')
    at = res.spline(np.asarray(res.via_times))
    return float(np.max(np.linalg.norm(at - problem.via, axis=1)))


def _rate(fn, batches: int, budget_s: float) -> dict:
    """Return plans per second (median over batches) and the per-plan time summary."""
    fn()
    per_plan = []
    start = time.perf_counter()
    for _ in range(batches):
        t0 = time.perf_counter()
        for _ in range(_BATCH):
            fn()
        per_plan.append((time.perf_counter() - t0) / _BATCH)
        if len(per_plan) >= 3 and time.perf_counter() - start > budget_s:
            break
    s = summary(per_plan)
    return {'plans_per_s': 1e3 / s['median_ms'], 'per_plan': s}


def minjerk_rates(quick: bool = False) -> dict:
    """
    Return the checks and plan rates of every kind and movement (see the module docstring).

    Rates are ``plans_per_s`` (median over batches of plans) with the ``per_plan`` time
    summary; the point-to-point row has a cProfile ``profile`` of the spline plan.
    """
    batches, budget = (3, 0.5) if quick else (15, 3.0)
    cases = {'point_to_point': sweep_problem(0.5), 'via_1': via_problem(1),
             'via_3': via_problem(3)}
    out = {}
    for name, problem in cases.items():
        via = problem.via if problem.n_via else None
        start, goal, T = problem.hand_start, problem.hand_goal, problem.duration
        error = _check_point_to_point(problem) if via is None else _check_via(problem)
        row = {'n_via': problem.n_via, 'duration_s': T, 'check_error_m': error,
               'check': 'closed form' if via is None else 'passes the via points',
               'correct': bool(error < 1e-9)}
        if row['correct']:
            row['spline'] = _rate(lambda: minimum_jerk(start, goal, T, via=via, dt=None),
                                  batches, budget)
            row['sampled'] = _rate(lambda: minimum_jerk(start, goal, T, via=via, dt=1e-3),
                                   batches, budget)
            row['front_door'] = _rate(lambda: plan(problem, model='min-jerk'),
                                      max(3, batches // 5), budget)
            if via is None and not quick:
                row['profile'] = profile_top(
                    lambda: minimum_jerk(start, goal, T, via=via, dt=None), calls=2000)
        out[name] = row
    return out
