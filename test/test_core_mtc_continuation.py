# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Tests of the continuation on the goal posture and of the solver's ``initial`` guess.

The hard movements are fast swings of the shoulder by 2 to 3.6 rad that the direct Newton
iteration from the minimum-jerk guess does not solve (found in a seeded sweep of 294 random
movements, 6 of which needed the continuation). Their continued solutions are checked
against an independent method, CasADi/IPOPT direct collocation of C_T (bench/baselines),
and by playing their torques on the arm.
"""

from pathlib import Path
import sys
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicHermiteSpline

from mtc_planner.core import continuation
from mtc_planner.core.arm import Arm
from mtc_planner.core.forces import Spring
from mtc_planner.core.metrics import torque_change_cost
from mtc_planner.core.minjerk import joint_trajectory, minimum_jerk
from mtc_planner.core.mtc import plan_min_torque_change
from mtc_planner.core.problem import MovementProblem
from mtc_planner.core.result import Status

ROOT = Path(__file__).resolve().parents[1]

# (start, goal) hand positions (m) and duration (s), free horizontal arm.
HARD = {
    'swing_0.84s': ((-0.2482, 0.5139), (0.3577, -0.0111), 0.841),
    'swing_0.5s': ((0.5746, 0.0713), (-0.3444, 0.2319), 0.502),
    'side_to_front_1s': ((0.5, 0.0), (-0.234, 0.511), 1.0),
}


def _hard(name) -> MovementProblem:
    start, goal, duration = HARD[name]
    return MovementProblem(arm=Arm(), duration=duration, start=start, goal=goal)


def _quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)
        return fn(*args, **kwargs)


@pytest.mark.parametrize('name', sorted(HARD))
def test_hard_movement_fails_directly_and_converges_by_continuation(name):
    prob = _hard(name)
    direct = _quiet(plan_min_torque_change, prob, continuation=False)
    assert not direct.success
    assert direct.status == Status.LINE_SEARCH
    assert 'continuation' not in direct
    with warnings.catch_warnings():
        warnings.simplefilter('error', RuntimeWarning)     # a success warns of nothing
        res = plan_min_torque_change(prob)
    assert res.success, res.message
    assert res.problem is prob
    steps = res.continuation
    assert steps[-1] == {'fraction': 1.0, 'success': True, 'nit': steps[-1]['nit']}
    assert all(0.0 < a['fraction'] < b['fraction'] or not a['success']
               for a, b in zip(steps, steps[1:]))
    assert 'continuation on the goal' in res.message
    assert res.nit == direct.nit + sum(s['nit'] for s in steps)
    # Boundary conditions of eq. 5.4 at the samples.
    np.testing.assert_allclose(res.joint_positions[[0, -1]], [prob.q0, prob.qf], atol=1e-8)
    np.testing.assert_allclose(res.joint_velocities[[0, -1]], 0.0, atol=1e-7)
    np.testing.assert_allclose(res.torques[[0, -1]], 0.0, atol=1e-6)
    # Better than the minimum-jerk movement's torque change (the guess it started from).
    mj = minimum_jerk(prob.hand_start, prob.hand_goal, prob.duration, dt=prob.dt)
    jt = joint_trajectory(mj, prob.arm, elbow=prob.elbow)
    assert res.cost_torque_change < torque_change_cost(jt.t, torque=jt.torque)


@pytest.mark.parametrize('name', sorted(HARD))
def test_continued_torques_played_on_the_arm_reach_the_goal(name):
    # The planned torques through the arm's forward dynamics (scipy, tight tolerances): the
    # plan is a movement of this arm that ends at rest at the goal.
    prob = _hard(name)
    res = _quiet(plan_min_torque_change, prob)
    arm = prob.arm
    torque = CubicHermiteSpline(res.t, res.torques, res.torque_rates)
    sol = solve_ivp(lambda t, x: np.concatenate([x[2:], arm.forward_dynamics(
        x[:2], x[2:], torque(t), t)]), (0.0, prob.duration),
        np.concatenate([prob.q0, np.zeros(2)]), method='DOP853', rtol=1e-11, atol=1e-12,
        t_eval=res.t)
    assert sol.success
    hand = arm.forward_kinematics(sol.y[:2].T)
    assert np.max(np.linalg.norm(hand - res.hand, axis=1)) < 1e-4
    assert np.linalg.norm(hand[-1] - prob.hand_goal) < 1e-4
    np.testing.assert_allclose(sol.y[2:, -1], 0.0, atol=1e-3)


@pytest.mark.slow
def test_continued_solution_equals_direct_collocation():
    # CasADi/IPOPT minimises C_T over a Hermite-Simpson discretisation from the minimum-jerk
    # movement: a direct method, independent of the costate equations and of the guess.
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    from bench.baselines.casadi_collocation import HermiteSimpson

    prob = _hard('swing_0.84s')
    res = _quiet(plan_min_torque_change, prob)
    col = HermiteSimpson(prob).solve()
    assert col.success
    assert res.cost_torque_change == pytest.approx(col.cost_torque_change, rel=1e-6)
    hand = np.stack([np.interp(res.t, col.t, col.hand[:, i]) for i in range(2)], axis=1)
    assert np.max(np.linalg.norm(hand - res.hand, axis=1)) < 0.05e-3


def test_initial_guess_from_the_solution_converges_at_once():
    prob = MovementProblem(arm=Arm(), duration=0.5, start=(0.1, 0.45), goal=(-0.2, 0.3))
    res = plan_min_torque_change(prob)
    again = plan_min_torque_change(prob, initial=res)
    assert again.success
    assert again.nit <= 1
    np.testing.assert_allclose(again.hand, res.hand, atol=1e-9)
    # From a neighbouring movement's solution: converged, the same as from the guess.
    near = MovementProblem(arm=Arm(), duration=0.5, start=(0.1, 0.45), goal=(-0.19, 0.31))
    from_near = plan_min_torque_change(near, initial=res)
    direct = plan_min_torque_change(near)
    assert from_near.success
    np.testing.assert_allclose(from_near.hand, direct.hand, atol=1e-8)


def test_initial_guess_must_fit_the_problem():
    prob = MovementProblem(arm=Arm(), duration=0.5, start=(0.1, 0.45), goal=(-0.2, 0.3))
    res = plan_min_torque_change(prob)
    longer = MovementProblem(arm=Arm(), duration=0.6, start=(0.1, 0.45), goal=(-0.2, 0.3))
    with pytest.raises(ValueError, match='duration'):
        plan_min_torque_change(longer, initial=res)
    via = MovementProblem(arm=Arm(), duration=0.5, start=(0.1, 0.45), goal=(-0.2, 0.3),
                          via=(0.0, 0.42))
    with pytest.raises(ValueError, match='via'):
        plan_min_torque_change(via, initial=res)
    with pytest.raises(ValueError, match='TorqueChangeResult'):
        plan_min_torque_change(prob, initial={'t': res.t})


def test_via_point_and_paper_scheme_are_not_continued():
    prob = MovementProblem(arm=Arm(), duration=0.5, start=(0.1, 0.45), goal=(-0.2, 0.3),
                           via=(0.0, 0.42))
    assert 'continuation' not in plan_min_torque_change(prob)


class _Result(dict):
    """A stand-in solver result for the driver's bookkeeping (attributes are keys)."""

    __getattr__ = dict.__getitem__

    def update(self, **kw):
        dict.update(self, kw)


def _fake_solver(limit):
    """Return a solve(member, initial) that converges for members up to ``limit`` only."""
    calls = []

    def solve(member, initial):
        frac = float(np.max(np.abs(member.qf - member.q0)))
        calls.append((frac, initial))
        ok = frac <= limit + 1e-12
        return _Result(success=ok, status=Status.CONVERGED if ok else Status.LINE_SEARCH,
                       nit=2, nfev=10, message='m', solve_time=0.0)
    return solve, calls


def test_continuation_stops_where_members_stop_converging():
    prob = MovementProblem(arm=Arm(), duration=0.5, start_joints=(0.0, 1.0),
                           goal_joints=(1.0, 1.0))
    failed = _Result(success=False, status=Status.LINE_SEARCH, nit=7, nfev=100,
                     message='damping factor below its minimum', solve_time=0.0)
    solve, calls = _fake_solver(limit=0.6)
    out = continuation.continue_on_goal(prob, failed, solve)
    assert out is failed and not out.success
    fractions = [c['fraction'] for c in out.continuation]
    assert fractions[:2] == [0.25, 0.625]                # 0.25, then a step of 1.5 x 0.25
    reached = max(c['fraction'] for c in out.continuation if c['success'])
    assert 0.6 - 2 * continuation.MIN_STEP < reached <= 0.6
    assert len(calls) <= continuation.MAX_SOLVES
    assert f'reached {reached:.3g} of the way' in out.message
    assert out.nit == 7 + 2 * len(calls)
    # Every member after the first starts from the last converged member.
    assert calls[0][1] is None and all(c[1] is not None for c in calls[1:])


def test_continuation_is_not_tried_after_success_or_an_exhausted_iteration_limit():
    prob = MovementProblem(arm=Arm(), duration=0.5, start_joints=(0.0, 1.0),
                           goal_joints=(1.0, 1.0))
    solve, calls = _fake_solver(limit=1.0)
    for status in (Status.CONVERGED, Status.MAXITER):
        first = _Result(success=status == Status.CONVERGED, status=status, nit=3, nfev=1,
                        message='', solve_time=0.0)
        assert continuation.continue_on_goal(prob, first, solve) is first
    assert calls == []
    with pytest.warns(RuntimeWarning, match='iteration limit'):
        res = plan_min_torque_change(_hard('swing_0.5s'), maxiter=2)
    assert res.status == Status.MAXITER and 'continuation' not in res


def _random_movements(seed, count):
    """Yield seeded random reachable rest-to-rest movements: free, vertical, spring."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        radius = rng.uniform(0.2, 0.6, 2)
        angle = rng.uniform(-0.3, 2.6, 2)
        start, goal = (radius[:, None] * np.stack([np.cos(angle), np.sin(angle)], 1))
        duration = rng.uniform(0.3, 1.5)
        kind = rng.integers(3)
        arm = (Arm() if kind == 0 else Arm(gravity=(0.0, 9.81)) if kind == 1
               else Arm(hand_force=Spring(rng.uniform(10.0, 80.0), (0.0, 0.3))))
        if np.linalg.norm(goal - start) < 0.05:
            continue
        yield MovementProblem(arm=arm, duration=duration, start=start, goal=goal)


def test_every_movement_of_a_random_sweep_converges():
    # 294 movements (hand 0.2 to 0.6 m from the shoulder, 0.3 to 1.5 s, a third each free,
    # vertical and against a spring): without the continuation 12 of them fail.
    results = [_quiet(plan_min_torque_change, prob) for prob in _random_movements(11, 300)]
    assert len(results) == 294
    failed = [r.message for r in results if not r.success]
    assert failed == []
    continued = [r for r in results if 'continuation' in r]
    assert 1 <= len(continued) <= 20
    for res in results:
        np.testing.assert_allclose(res.hand[-1], res.problem.hand_goal, atol=1e-7)
