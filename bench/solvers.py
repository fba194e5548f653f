# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Minimum torque-change solve times (issue 9, sections 1 and 6), each checked for accuracy.

For every movement of :data:`~bench.harness.BENCH_MOVEMENTS` and every method (the project's
solvers ``mtc_planner.core.mtc.METHODS`` on the backend this process has, the CasADi/IPOPT
collocation baseline and scipy's solve_bvp), the script

1. solves once and checks that the method solved *the same problem*: its boundary values
   (joint angles, velocities and torques at both ends) match X_0 and X_f of eq. 5.4 and its
   C_T agrees with the reference's within :data:`CT_RTOL`;
2. measures the largest hand-path difference (mm) from the reference, the most accurate
   solution at hand: scipy's solve_bvp at tol 1e-8 (:data:`REFERENCE_TOL`; C_T agrees with
   the project's multiple shooting on a 10 ms DOP853 step to 1e-12 relative, and the hand
   paths to 1e-8 mm), an algorithm independent of the project's solvers and computed the
   same way in every process;
3. only then times repeated solves (median, quartiles, extremes).

A project solve is ``plan_min_torque_change(problem, method)``: solver set-up, iterations
and the result sampled at 1 ms; building the ``MovementProblem`` (inverse kinematics,
holding torques) is timed apart. ``MTC_PLANNER_NO_NUMBA=1`` in the environment hides numba
(``run_all.py`` runs this module once so, in a subprocess, for the numpy figures).

Usage: ``python -m bench.solvers [--quick] [--project-only] --json FILE``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings

import numpy as np

from mtc_planner.core.hamiltonian import HAVE_NUMBA
from mtc_planner.core.mtc import METHODS, plan_min_torque_change, solver_for, warmup
from mtc_planner.core.problem import MovementProblem

from bench.harness import (bench_problem, BENCH_MOVEMENTS, free_posture_problem,
                           hand_path_difference_mm, measure, measure_interleaved, profile_top,
                           summary, sweep_problem, three_link_problem, via_problem)

__all__ = ['reference', 'check_solution', 'project_rows', 'breakdown', 'baseline_rows',
           'scaling',
           'CT_RTOL', 'BC_ATOL', 'ACCURACY_MM', 'main']

# C_T of a method must agree with the reference's to this relative tolerance (issue 4: the
# two solvers agree within 0.01 %).
CT_RTOL = 1e-4
# Boundary values must match X_0 and X_f to this (rad, rad/s, N m).
BC_ATOL = 1e-6
# The accuracy at which speed is reported (issue 9): hand paths within 0.01 mm.
ACCURACY_MM = 0.01
# A project solve slower than this (s) is timed once and not run on the other movements.
_SLOW_S = 5.0
# solve_bvp's tolerance for the reference solution (see the module docstring).
REFERENCE_TOL = 1e-8


def reference(problem: MovementProblem):
    """Return the reference solution of ``problem`` (see the module docstring)."""
    from bench.baselines.solve_bvp import solve_state_costate_bvp

    res = solve_state_costate_bvp(problem, tol=REFERENCE_TOL)
    if not res.success:
        raise RuntimeError(f'the reference solve failed: {res.message}')
    return res


def check_solution(problem: MovementProblem, res, ref) -> dict:
    """
    Check that ``res`` solves ``problem`` and measure it against the reference ``ref``.

    Parameters
    ----------
    problem : MovementProblem
        The movement.
    res : mapping
        A result with ``t`` (M,), ``joint_positions``, ``joint_velocities``, ``torques``
        (M, n), ``hand`` (M, 2), ``cost_torque_change`` and ``success``.
    ref : OptimizeResult
        The reference solution (:func:`reference`).

    Returns
    -------
    dict
        ``bc_error`` (largest boundary-value error over rad, rad/s, N m), ``ct``,
        ``ct_rel_diff``, ``path_diff_mm``, ``same_problem`` (boundary values within
        :data:`BC_ATOL` and C_T within :data:`CT_RTOL`) and ``converged``.

    """
    n = problem.n
    ends = np.concatenate([res['joint_positions'][[0, -1]], res['joint_velocities'][[0, -1]],
                           res['torques'][[0, -1]]], axis=1)
    wanted = np.stack([problem.x0, problem.xf])
    wanted = np.concatenate([wanted[:, :n], wanted[:, n:2 * n], wanted[:, 2 * n:]], axis=1)
    bc_error = float(np.max(np.abs(ends - wanted)))
    ct = float(res['cost_torque_change'])
    ct_rel = abs(ct / ref.cost_torque_change - 1.0)
    path = hand_path_difference_mm(problem, res['t'], res['hand'], ref)
    return {'bc_error': bc_error, 'ct': ct, 'ct_rel_diff': ct_rel, 'path_diff_mm': path,
            'converged': bool(res['success']),
            'same_problem': bool(res['success'] and bc_error <= BC_ATOL and ct_rel <= CT_RTOL
                                 and np.isfinite(path))}


def _quiet(fn):
    """Return ``fn`` with the solvers' non-convergence warnings silenced (they are checked)."""
    def call():
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', RuntimeWarning)
            return fn()
    return call


def _applicable(problem, method) -> str:
    """Return '' if ``method`` takes ``problem``, else the reason it does not."""
    try:
        solver_for(problem, method)
    except ValueError as error:
        return str(error)
    return ''


def project_rows(keys, repeats: int, budget_s: float, profile: bool = True,
                 methods=tuple(METHODS)) -> list:
    """
    Check and time the project's solvers on the movements ``keys``, on this process's backend.

    ``methods`` are the solvers to run (default all: ``msn`` and the paper's ``shooting``).

    Returns
    -------
    list of dict
        One row per movement and method: ``movement``, ``method``, ``backend``, ``time``
        (:func:`~bench.harness.summary`), ``nit``, the checks of :func:`check_solution`, and
        for the default method a cProfile ``profile`` of where the time goes.

    """
    rows = []
    too_slow = {}
    for key in keys:
        problem = bench_problem(key)
        ref = reference(problem)
        build, _ = measure(lambda: bench_problem(key), repeats=min(repeats, 50), budget_s=1.0)
        for method in methods:
            why = _applicable(problem, method) or too_slow.get(method, '')
            if why:
                rows.append({'movement': key, 'method': method, 'skipped': why})
                continue
            solve = _quiet(lambda: plan_min_torque_change(problem, method=method))
            t0 = time.perf_counter()
            res = solve()
            first = time.perf_counter() - t0
            row = {'movement': key, 'method': method, 'backend': res.backend,
                   'nit': int(res.nit), 'samples': int(res.t.size),
                   **check_solution(problem, res, ref), 'problem_build': build}
            if row['same_problem']:
                if first > _SLOW_S:
                    # Keep the suite within its time: one timed call, and the method is not
                    # run on the remaining movements.
                    row['time'] = summary([first])
                    too_slow[method] = (f'one solve took {first:.1f} s on {key!r} '
                                        f'(limit {_SLOW_S:g} s): not repeated')
                else:
                    row['time'], _ = measure(solve, repeats=repeats, budget_s=budget_s,
                                             warmup=0)
                if profile and method == 'msn':
                    row['profile'] = profile_top(solve, calls=min(repeats, 20))
                    row['breakdown'] = breakdown(problem, repeats)
            rows.append(row)
    return rows


def breakdown(problem: MovementProblem, repeats: int = 50) -> dict:
    """
    Return where a default solve's time goes, from the solver's public pieces (medians, ms).

    ``solver_construction`` (option checks, kernels: ``solver_for``), ``minimum_jerk_guess``
    (the minimum-jerk reference of the initial guess, ``reference_trajectory``),
    ``sampling`` (the result at the output period from the solution's nodes,
    ``TorqueChangeResult.from_nodes``), ``total`` (``plan_min_torque_change``) and
    ``newton_and_rest`` (total less the three: costate guess, mesh, Newton iterations,
    final nodes).
    """
    from mtc_planner.core.initial_guess import reference_trajectory
    from mtc_planner.core.result import TorqueChangeResult

    res = _quiet(lambda: plan_min_torque_change(problem))()

    def sample():
        return TorqueChangeResult.from_nodes(problem, res.nodes, method=res.method,
                                             status=res.status, message=res.message,
                                             nit=res.nit, nfev=res.nfev, solve_time=0.0,
                                             history=res.history, backend=res.backend)

    parts = {'solver_construction': lambda: solver_for(problem),
             'minimum_jerk_guess': lambda: reference_trajectory(problem),
             'sampling': sample,
             'total': _quiet(lambda: plan_min_torque_change(problem))}
    out = {name: measure(fn, repeats=repeats, budget_s=1.0)[0]['median_ms']
           for name, fn in parts.items()}
    out['newton_and_rest'] = out['total'] - (out['solver_construction']
                                             + out['minimum_jerk_guess'] + out['sampling'])
    return out


def _casadi_rows(key, problem, ref, repeats, budget_s):
    from bench.baselines.casadi_collocation import HermiteSimpson

    rows = []
    # Solve alone: the expanded (SX) NLP, IPOPT's fastest evaluation; build + solve for both
    # the expanded and the unexpanded (MX, quicker to build) NLP.
    hs = HermiteSimpson(problem, expand=True)
    res = hs.solve()
    check = check_solution(problem, res, ref)
    row = {'movement': key, 'method': 'casadi-hs', 'variant': 'solve alone (SX)',
           'backend': 'casadi', 'nit': int(res.nit), 'samples': int(res.t.size), **check,
           'build_time_s': hs.build_time}
    if check['same_problem']:
        times = []
        for _ in range(repeats):
            times.append(hs.solve().solve_time)
            if len(times) >= 3 and sum(times) > budget_s:
                break
        row['time'] = summary(times)
    rows.append(row)
    for expand, label in ((True, 'build + solve (SX)'), (False, 'build + solve (MX)')):
        def build_and_solve(expand=expand):
            return HermiteSimpson(problem, expand=expand).solve()
        res = build_and_solve()
        check = check_solution(problem, res, ref)
        row = {'movement': key, 'method': 'casadi-hs', 'variant': label, 'backend': 'casadi',
               'nit': int(res.nit), 'samples': int(res.t.size), **check}
        if check['same_problem']:
            row['time'], _ = measure(build_and_solve, repeats=max(3, repeats // 4),
                                     budget_s=budget_s, warmup=0)
        rows.append(row)
    return rows


def baseline_rows(keys, repeats: int, budget_s: float) -> list:
    """Check and time the CasADi/IPOPT and solve_bvp baselines (rows as :func:`project_rows`)."""
    from bench.baselines.solve_bvp import solve_state_costate_bvp

    rows = []
    for key in keys:
        problem = bench_problem(key)
        ref = reference(problem)
        rows += _casadi_rows(key, problem, ref, repeats, budget_s)
        res = solve_state_costate_bvp(problem)
        check = check_solution(problem, res, ref)
        row = {'movement': key, 'method': 'solve_bvp', 'backend': 'numpy', 'nit': None,
               'samples': int(res.t.size), **check}
        if check['same_problem']:
            row['time'], _ = measure(lambda: solve_state_costate_bvp(problem),
                                     repeats=max(3, repeats // 4), budget_s=budget_s, warmup=0)
        rows.append(row)
    return rows


def _scaling_row(axis, value, problem, repeats, budget_s, with_casadi):
    ref = reference(problem)
    solve = _quiet(lambda: plan_min_torque_change(problem))
    res = solve()
    row = {'axis': axis, 'value': value, 'samples': int(res.t.size), 'n': problem.n,
           'n_via': problem.n_via, 'backend': res.backend, 'nit': int(res.nit),
           **check_solution(problem, res, ref)}
    if row['same_problem']:
        row['time'], _ = measure(solve, repeats=repeats, budget_s=budget_s)
    if with_casadi:
        from bench.baselines.casadi_collocation import HermiteSimpson

        hs = HermiteSimpson(problem)
        out = hs.solve()
        check = check_solution(problem, out, ref)
        row['casadi'] = {'same_problem': check['same_problem'],
                         'path_diff_mm': check['path_diff_mm']}
        if check['same_problem']:
            times = [hs.solve().solve_time for _ in range(max(3, min(repeats, 10)))]
            row['casadi']['time'] = summary(times)
    return row


def scaling(repeats: int, budget_s: float, quick: bool = False, with_casadi: bool = True):
    """
    Return how the default solver's time grows (issue 9, section 6).

    Axes: ``duration`` (0.25 to 2 s of T3 -> T6 at 1 ms output: 250 to 2000 samples),
    ``via`` (0 to 5 via points on T4 -> T6, :func:`~bench.harness.via_problem`) and ``links``
    (2 to 4, :func:`~bench.harness.three_link_problem`, and the three-link hand goal with the
    posture free, :func:`~bench.harness.free_posture_problem`); CasADi's solve alone beside
    each.
    """
    durations = (0.25, 1.0) if quick else (0.25, 0.5, 1.0, 2.0)
    vias = (0, 2) if quick else (0, 1, 2, 3, 4, 5)
    rows = []
    for d in durations:
        rows.append(_scaling_row('duration', d, sweep_problem(d), repeats, budget_s,
                                 with_casadi))
    for m in vias:
        rows.append(_scaling_row('via', m, via_problem(m), repeats, budget_s, with_casadi))
    for links in (2, 3, 4):
        rows.append(_scaling_row('links', links, three_link_problem(links), repeats, budget_s,
                                 with_casadi))
    rows.append(_free_posture_row(repeats, budget_s, with_casadi))
    return rows


def _free_posture_row(repeats, budget_s, with_casadi):
    """
    Return the scaling row of the three-link hand goal with the final posture free.

    The reference is solve_bvp on the same movement with the final posture fixed at the
    chosen one (the same optimum if the choice is right); CasADi solves it with the posture
    left free, and its path is compared with the project's.
    """
    problem = free_posture_problem()
    solve = _quiet(lambda: plan_min_torque_change(problem))
    res = solve()
    fixed = MovementProblem(arm=problem.arm, duration=problem.duration,
                            start_joints=problem.q0, goal_joints=res.joint_positions[-1])
    row = {'axis': 'links, posture free', 'value': problem.n, 'samples': int(res.t.size),
           'n': problem.n, 'n_via': 0, 'backend': res.backend, 'nit': int(res.nit),
           **check_solution(fixed, res, reference(fixed))}
    if row['same_problem']:
        row['time'], _ = measure(solve, repeats=repeats, budget_s=budget_s)
        # Issue 17's ratio, from calls in alternation with the two-link joint movement of
        # the 'links' rows: the two rows' medians are taken seconds apart, as the host's
        # speed drifts.
        two = _quiet(lambda p=three_link_problem(2): plan_min_torque_change(p))
        (t2, t3), ratios = measure_interleaved([two, solve], repeats=repeats,
                                               budget_s=2 * budget_s)
        row['against_two_link'] = {'two_link': t2, 'three_link': t3,
                                   'ratio_median': float(np.median(ratios[0])),
                                   'ratio_q1': float(np.percentile(ratios[0], 25)),
                                   'ratio_q3': float(np.percentile(ratios[0], 75))}
    if with_casadi:
        from bench.baselines.casadi_collocation import HermiteSimpson

        hs = HermiteSimpson(problem)
        out = hs.solve()
        hand = problem.arm.forward_kinematics(res.nodes.sample(out.t)['q'])
        diff = 1e3 * float(np.max(np.linalg.norm(hand - out.hand, axis=1)))
        same = bool(out.success and abs(out.cost_torque_change / res.cost_torque_change - 1.0)
                    <= CT_RTOL)
        row['casadi'] = {'same_problem': same, 'path_diff_mm': diff}
        if same:
            times = [hs.solve().solve_time for _ in range(max(3, min(repeats, 10)))]
            row['casadi']['time'] = summary(times)
    return row


def main(argv=None) -> int:
    """Run the project's solvers (and, unless --project-only, the baselines); write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--json', required=True, help='output file')
    parser.add_argument('--quick', action='store_true', help='fewer repeats and movements')
    parser.add_argument('--project-only', action='store_true',
                        help="only the project's solvers (no baselines, no scaling)")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    warm = warmup()
    keys = ('free', 'via') if args.quick else tuple(BENCH_MOVEMENTS)
    repeats, budget = (5, 1.0) if args.quick else (50, 4.0)
    out = {'numba_available': HAVE_NUMBA, 'warmup_s': warm,
           'project': project_rows(keys, repeats, budget)}
    if not args.project_only:
        out['baselines'] = baseline_rows(keys, repeats, budget)
        out['scaling'] = scaling(repeats, budget, quick=args.quick)
    out['wall_s'] = time.perf_counter() - t0
    with open(args.json, 'w') as f:
        json.dump(out, f, indent=1)
    return 0


if __name__ == '__main__':
    sys.exit(main())
