# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""Planning from a moving state: Bellman, minimum jerk from a moving hand, superposition."""

import numpy as np
import pytest
from scipy.integrate import simpson
from scipy.optimize import minimize, minimize_scalar

from mtc_planner.core.arm import Arm
from mtc_planner.core.continuation import _member
from mtc_planner.core.minjerk import minimum_jerk
from mtc_planner.core.mtc import plan_min_torque_change
from mtc_planner.core.planner import MinJerkPlan, plan, plan_min_jerk
from mtc_planner.core.problem import MovementProblem
from mtc_planner.core.superposition import superpose
from mtc_planner.core.targets import movement, TARGETS

# Hand-over times of the double-step experiments, s.
SWITCH_TIMES = (0.05, 0.1, 0.2)
# One of each environment: free, via point, spring, gravity, gravity with payload.
BELLMAN_MOVEMENTS = ('fig3b', 'fig5b', 'fig6c', 'fig7a', 'fig7a_payload')


def _problem(name, **kw):
    mv = movement(name)
    return MovementProblem(arm=mv.arm(), duration=mv.duration, start=mv.start, goal=mv.goal,
                           via=mv.via_array, elbow=mv.elbow, **kw)


def _state(res, k):
    return np.concatenate([res.joint_positions[k], res.joint_velocities[k], res.torques[k]])


@pytest.fixture(scope='module')
def optimal():
    """Return the minimum torque-change solution of every Bellman movement (default solver)."""
    return {name: plan_min_torque_change(_problem(name)) for name in BELLMAN_MOVEMENTS}


# ============================================================== the problem from a state
def test_rest_state_is_the_old_problem_exactly():
    for name in ('fig3b', 'fig6c', 'fig7a_payload'):
        old = _problem(name)
        state = np.concatenate([old.q0, np.zeros(2), old.x0[4:]])
        new = MovementProblem.from_state(old.arm, state, duration=old.duration, goal=old.hand_goal,
                                         via=old.via if old.n_via else None)
        assert new.at_rest and new.elbow == old.elbow
        np.testing.assert_array_equal(new.x0, old.x0)
        np.testing.assert_array_equal(new.xf, old.xf)
        np.testing.assert_array_equal(new.qdd0, np.zeros(2))
        a, b = plan_min_torque_change(old), plan_min_torque_change(new)
        np.testing.assert_array_equal(a.hand, b.hand)
        assert a.cost_torque_change == b.cost_torque_change
        ja, jb = plan(old, model='min-jerk'), plan(new, model='min-jerk')
        np.testing.assert_array_equal(ja.joint_positions, jb.joint_positions)
    # Zero velocity given explicitly, torque left out: the same problem too.
    old = _problem('fig3b')
    same = _problem('fig3b', start_velocity=(0.0, 0.0))
    np.testing.assert_array_equal(same.x0, old.x0)


def test_moving_state_fields_and_start_acceleration():
    arm = Arm(gravity=(0.0, 9.81))
    q, qd, z = np.array([0.3, 1.4]), np.array([0.8, -1.1]), np.array([2.0, 0.5])
    prob = MovementProblem.from_state(arm, np.r_[q, qd, z], duration=0.4, goal=(0.1, 0.4))
    np.testing.assert_array_equal(prob.x0, np.r_[q, qd, z])
    assert not prob.at_rest
    np.testing.assert_allclose(arm.inverse_dynamics(q, qd, prob.qdd0), z, rtol=0, atol=1e-12)
    np.testing.assert_allclose(prob.hand_start_velocity, arm.jacobian(q) @ qd, atol=1e-15)
    np.testing.assert_array_equal(prob.xf[2:4], 0.0)
    # Negative elbow postures get the negative branch for the goal.
    neg = MovementProblem.from_state(arm, np.r_[0.3, -1.4, qd, z], duration=0.4,
                                     goal=(0.1, 0.4))
    assert neg.elbow == 'negative' and neg.qf[1] < 0


@pytest.mark.parametrize('kwargs, field', [
    (dict(start_velocity=(1.0,)), 'start_velocity'),
    (dict(start_velocity=(1.0, np.nan)), 'start_velocity'),
    (dict(start_torque=(np.inf, 0.0)), 'start_torque'),
    (dict(start_torque='ab'), 'start_torque'),
])
def test_moving_state_validation(kwargs, field):
    with pytest.raises(ValueError, match=field):
        MovementProblem(arm=Arm(), duration=0.5, start=(0.0, 0.4), goal=(0.1, 0.4), **kwargs)


def test_from_state_validation():
    with pytest.raises(ValueError, match=r'state must have shape \(6,\)'):
        MovementProblem.from_state(Arm(), np.zeros(4), duration=0.5, goal=(0.1, 0.4))
    with pytest.raises(ValueError, match='state must be finite'):
        MovementProblem.from_state(Arm(), [0.1, 1.0, np.nan, 0, 0, 0], duration=0.5,
                                   goal=(0.1, 0.4))


def test_continuation_members_keep_the_start_state():
    prob = MovementProblem.from_state(Arm(), [0.1, 1.2, 0.5, -0.3, 0.2, 0.1], duration=0.5,
                                      goal_joints=(1.5, 0.6))
    member = _member(prob, 0.5)
    np.testing.assert_array_equal(member.x0, prob.x0)
    np.testing.assert_allclose(member.qf, prob.q0 + 0.5 * (prob.qf - prob.q0))


# ============================================================== Bellman's principle
def _check_remainder(full, part, k):
    """Check that the replanned part reproduces ``full`` from sample k: 0.01 mm, 1e-4 C_T."""
    assert part.success, part.message
    assert part.t.size == full.t.size - k
    path = np.max(np.linalg.norm(part.hand - full.hand[k:], axis=1))
    assert path < 1e-5, f'hand path differs by {path * 1e3:.3g} mm'
    # C_T of the remainder of the original by Simpson's rule on its torque rates, against
    # the replanned solver's own integral.
    rest = 0.5 * simpson(np.sum(full.torque_rates[k:] ** 2, axis=1), x=full.t[k:])
    assert abs(part.cost_torque_change / rest - 1.0) < 1e-4
    np.testing.assert_allclose(part.torques[0], full.torques[k], rtol=0, atol=1e-9)


@pytest.mark.parametrize('name', BELLMAN_MOVEMENTS)
@pytest.mark.parametrize('switch', SWITCH_TIMES)
def test_bellman_principle_min_torque_change(optimal, name, switch):
    full = optimal[name]
    prob = full.problem
    k = int(round(switch / prob.dt))
    part = plan_min_torque_change(MovementProblem.from_state(
        prob.arm, _state(full, k), duration=prob.duration - full.t[k], goal=prob.hand_goal,
        via=prob.via if prob.n_via else None, elbow=prob.elbow))
    _check_remainder(full, part, k)


@pytest.mark.parametrize('method, options', [('msn', {'backend': 'numpy'}),
                                             ('shooting', {})])
def test_bellman_principle_other_solvers(method, options):
    for name in ('fig3b', 'fig6c'):
        full = plan_min_torque_change(_problem(name), method, **options)
        prob = full.problem
        k = 100
        part = plan_min_torque_change(MovementProblem.from_state(
            prob.arm, _state(full, k), duration=prob.duration - full.t[k],
            goal=prob.hand_goal, elbow=prob.elbow), method, **options)
        _check_remainder(full, part, k)


def test_moving_start_boundary_values():
    """From an arbitrary moving state the plan starts there and ends at rest at the goal."""
    arm = Arm(gravity=(0.0, 9.81))
    prob = MovementProblem.from_state(arm, [0.2, 1.5, 1.2, -0.8, 3.0, 1.0], duration=0.5,
                                      goal=(0.05, 0.45))
    res = plan_min_torque_change(prob)
    assert res.success
    np.testing.assert_allclose(res.joint_positions[0], prob.q0, atol=1e-12)
    np.testing.assert_allclose(res.joint_velocities[0], prob.qd0, atol=1e-12)
    np.testing.assert_allclose(res.torques[0], prob.z0, atol=1e-12)
    np.testing.assert_allclose(res.hand[-1], prob.hand_goal, atol=1e-9)
    np.testing.assert_allclose(res.joint_velocities[-1], 0.0, atol=1e-8)
    np.testing.assert_allclose(res.torques[-1], prob.xf[4:], atol=1e-7)


# ============================================================== minimum jerk from a moving hand
def _quintic_closed_form(x0, v0, a0, x1, T):
    """Coefficients (6, 2) in physical time of the quintic with the six boundary values."""
    rows = []
    for t, order in ((0.0, 0), (0.0, 1), (0.0, 2), (T, 0), (T, 1), (T, 2)):
        row = np.zeros(6)
        for j in range(order, 6):
            row[j] = np.prod(np.arange(j - order + 1, j + 1)) * t ** (j - order)
        rows.append(row)
    rhs = np.stack([x0, v0, a0, x1, np.zeros(2), np.zeros(2)])
    return np.linalg.solve(np.array(rows), rhs)


def _moving_problem(**kw):
    arm = Arm()
    return MovementProblem.from_state(arm, [0.3, 1.6, 1.5, -0.9, 0.4, -0.2], duration=0.45,
                                      **kw)


def test_min_jerk_from_moving_hand_matches_closed_form():
    prob = _moving_problem(goal=TARGETS['T6'])
    res = plan_min_jerk(prob)
    v0, a0 = prob.hand_start_velocity, prob.hand_start_acceleration
    arm = prob.arm
    # The hand's initial velocity and acceleration from the state, by their definitions.
    jac = arm.jacobian(prob.q0)
    np.testing.assert_allclose(v0, jac @ prob.qd0, atol=1e-14)
    qdd = np.linalg.solve(arm.inertia_matrix(prob.q0), prob.z0 - arm.inverse_dynamics(
        prob.q0, prob.qd0, np.zeros(2)))
    np.testing.assert_allclose(a0, jac @ qdd + arm.jacobian_dot(prob.q0, prob.qd0) @ prob.qd0,
                               atol=1e-12)
    coef = _quintic_closed_form(prob.hand_start, v0, a0, prob.hand_goal, prob.duration)
    powers = res.t[:, None] ** np.arange(6)
    np.testing.assert_allclose(res.hand, powers @ coef, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.hand_velocity, (powers[:, :5] * np.arange(1, 6)) @ coef[1:],
                               rtol=0, atol=1e-11)
    # Joint space: the plan starts in the state itself, torque included.
    np.testing.assert_allclose(res.joint_positions[0], prob.q0, atol=1e-12)
    np.testing.assert_allclose(res.joint_velocities[0], prob.qd0, atol=1e-11)
    np.testing.assert_allclose(res.torques[0], prob.z0, atol=1e-9)
    np.testing.assert_allclose(res.hand_velocity[-1], 0.0, atol=1e-12)


def test_min_jerk_from_moving_hand_is_the_numerical_minimum():
    """SLSQP over degree-9 polynomials (exact C_J by Gauss-Legendre) finds the quintic."""
    prob = _moving_problem(goal=TARGETS['T6'])
    res = plan_min_jerk(prob)
    T, deg = prob.duration, 9
    nodes, weights = np.polynomial.legendre.leggauss(12)
    s, w = 0.5 * (nodes + 1.0), 0.5 * weights
    j = np.arange(deg + 1)

    def basis(s, order):
        out = np.zeros((s.size, deg + 1))
        for k in range(order, deg + 1):
            out[:, k] = np.prod(np.arange(k - order + 1, k + 1)) * s ** (k - order)
        return out
    jerk = basis(s, 3)
    ends = np.vstack([basis(np.zeros(1), o) for o in range(3)]
                     + [basis(np.ones(1), o) for o in range(3)])
    values = np.stack([prob.hand_start, prob.hand_start_velocity * T,
                       prob.hand_start_acceleration * T ** 2, prob.hand_goal, np.zeros(2),
                       np.zeros(2)])

    def cost(c):
        c = c.reshape(deg + 1, 2)
        return 0.5 * float(np.sum(w[:, None] * (jerk @ c) ** 2))

    def grad(c):
        c = c.reshape(deg + 1, 2)
        return (jerk.T @ (w[:, None] * (jerk @ c))).ravel()
    cons = {'type': 'eq', 'fun': lambda c: (ends @ c.reshape(deg + 1, 2) - values).ravel(),
            'jac': lambda c: np.kron(ends, np.eye(2))}
    start = np.zeros((deg + 1, 2))
    start[0] = prob.hand_start
    out = minimize(cost, start.ravel(), jac=grad, constraints=[cons], method='SLSQP',
                   options={'ftol': 1e-14, 'maxiter': 500})
    assert out.success, out.message
    c = out.x.reshape(deg + 1, 2)
    assert abs(out.fun / T ** 5 / res.cost_jerk - 1.0) < 1e-6
    path = basis(res.t / T, 0) @ c
    assert np.max(np.linalg.norm(path - res.hand, axis=1)) < 1e-6
    del j


def test_min_jerk_via_point_from_moving_hand_is_the_numerical_minimum():
    """Two degree-9 pieces joined C2 at a passage time found by minimize_scalar."""
    via = np.array([0.02, 0.42])
    prob = _moving_problem(goal=TARGETS['T6'], via=via)
    res = plan_min_jerk(prob)
    T, deg = prob.duration, 9
    nodes, weights = np.polynomial.legendre.leggauss(12)

    def basis(x, order):
        out = np.zeros((np.size(x), deg + 1))
        x = np.atleast_1d(x)
        for k in range(order, deg + 1):
            out[:, k] = np.prod(np.arange(k - order + 1, k + 1)) * x ** (k - order)
        return out

    def solve(s1):
        # Unknowns: coefficients of both pieces in local time u = s - a (per axis).
        size = 2 * (deg + 1)
        gram = np.zeros((size, size))
        for p, (a, b) in enumerate(((0.0, s1), (s1, 1.0))):
            u = 0.5 * (b - a) * (nodes + 1.0)
            jb = basis(u, 3)
            blk = slice(p * (deg + 1), (p + 1) * (deg + 1))
            gram[blk, blk] = jb.T @ (0.5 * (b - a) * weights[:, None] * jb)
        rows, rhs = [], []
        first, second = slice(0, deg + 1), slice(deg + 1, size)
        for o, val in enumerate((prob.hand_start, prob.hand_start_velocity * T,
                                 prob.hand_start_acceleration * T ** 2)):
            r = np.zeros(size)
            r[first] = basis(0.0, o)
            rows.append(r)
            rhs.append(val)
        for o, val in enumerate((prob.hand_goal, np.zeros(2), np.zeros(2))):
            r = np.zeros(size)
            r[second] = basis(1.0 - s1, o)
            rows.append(r)
            rhs.append(val)
        r = np.zeros(size)
        r[first] = basis(s1, 0)
        rows.append(r)
        rhs.append(via)
        for o in range(3):
            r = np.zeros(size)
            r[first] = basis(s1, o)
            r[second] = -basis(0.0, o)
            rows.append(r)
            rhs.append(np.zeros(2))
        a = np.array(rows)
        kkt = np.block([[gram, a.T], [a, np.zeros((len(rows), len(rows)))]])
        sol = np.linalg.solve(kkt, np.vstack([np.zeros((size, 2)), np.array(rhs)]))
        c = sol[:size]
        return 0.5 * float(np.sum(c * (gram @ c))), c

    best = minimize_scalar(lambda s1: solve(s1)[0], bounds=(0.05, 0.95), method='bounded',
                           options={'xatol': 1e-10})
    cost, c = solve(best.x)
    assert abs(best.x * T - res.via_times[0]) < 1e-5
    assert abs(cost / T ** 5 / res.cost_jerk - 1.0) < 1e-8
    s = res.t / T
    first = s <= best.x
    path = np.where(first[:, None], basis(s, 0) @ c[:deg + 1],
                    basis(s - best.x, 0) @ c[deg + 1:])
    assert np.max(np.linalg.norm(path - res.hand, axis=1)) < 1e-6
    d = np.linalg.norm(res.hand - via, axis=1)
    assert d.min() < 2e-3


def test_min_jerk_wrong_elbow_for_a_moving_start_is_named():
    prob = MovementProblem.from_state(Arm(), [0.3, 1.6, 1.5, -0.9, 0.4, -0.2], duration=0.45,
                                      goal=TARGETS['T6'], elbow='negative')
    with pytest.raises(ValueError, match='elbow'):
        plan_min_jerk(prob)


# ============================================================== Flash & Henis superposition
def _first_movement():
    start, goal, T1 = TARGETS['T3'], TARGETS['T6'], 0.6
    prob = MovementProblem(arm=Arm(), duration=T1, start=start, goal=goal)
    return prob, plan(prob, model='min-jerk')


@pytest.mark.parametrize('switch', SWITCH_TIMES)
def test_superposition_is_the_sum_of_two_minimum_jerk_movements(switch):
    prob1, first = _first_movement()
    new_goal, T2 = np.array(TARGETS['T5']), 0.5
    k = int(round(switch / prob1.dt))
    second = MovementProblem.from_state(prob1.arm, _state(first, k), duration=T2,
                                        goal=new_goal)
    sup = plan(second, model='min-jerk', min_jerk_takeover='superpose', ongoing=first,
               ongoing_time=first.t[k])
    assert isinstance(sup, MinJerkPlan) and sup.takeover == 'superpose'
    T1 = prob1.duration
    total = max(T1 - first.t[k], T2)
    assert abs(sup.t[-1] - total) < 1e-12
    x1 = minimum_jerk(prob1.hand_start, prob1.hand_goal, T1, dt=None).spline
    x2 = minimum_jerk(np.zeros(2), new_goal - prob1.hand_goal, T2, dt=None).spline
    tt = first.t[k] + sup.t
    expected = x1(np.minimum(tt, T1)) + x2(np.minimum(sup.t, T2))
    np.testing.assert_allclose(sup.hand, expected, rtol=0, atol=1e-13)
    vel = np.where((tt <= T1)[:, None], x1(np.minimum(tt, T1), 1), 0.0) + \
        np.where((sup.t <= T2)[:, None], x2(np.minimum(sup.t, T2), 1), 0.0)
    np.testing.assert_allclose(sup.hand_velocity, vel, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sup.hand[-1], new_goal, atol=1e-13)
    assert sup.start_mismatch < 1e-12
    # Continuous hand-over: position, velocity, acceleration; joint state and torque.
    for nu in range(3):
        np.testing.assert_allclose(sup.spline(0.0, nu), first.spline(first.t[k], nu),
                                   rtol=0, atol=1e-12)
    np.testing.assert_allclose(sup.joint_positions[0], first.joint_positions[k], atol=1e-12)
    np.testing.assert_allclose(sup.joint_velocities[0], first.joint_velocities[k], atol=1e-11)
    np.testing.assert_allclose(sup.torques[0], first.torques[k], atol=1e-9)


def test_superposition_chains_and_replan_differs():
    prob1, first = _first_movement()
    k = 100
    second = MovementProblem.from_state(prob1.arm, _state(first, k), duration=0.5,
                                        goal=TARGETS['T5'])
    sup = plan(second, model='min-jerk', min_jerk_takeover='superpose', ongoing=first,
               ongoing_time=0.1)
    # A third target 0.1 s later is superposed on the superposition.
    third_goal = np.array(TARGETS['T4'])
    traj = superpose(sup.spline, 0.1, third_goal, 0.4)
    np.testing.assert_allclose(traj(traj.duration), third_goal, atol=1e-13)
    for nu in range(3):
        np.testing.assert_allclose(traj(0.0, nu), sup.spline(0.1, nu), atol=1e-12)
    # When the second movement ends with the first (T2 = T1 - t_s) the sum is the quintic
    # with the replan's six boundary values: the two strategies coincide.
    rep = plan(second, model='min-jerk', min_jerk_takeover='replan')
    np.testing.assert_allclose(rep.hand, sup.hand, rtol=0, atol=1e-12)
    # Otherwise the same state and goal give another path.
    shorter = MovementProblem.from_state(prob1.arm, _state(first, k), duration=0.35,
                                         goal=TARGETS['T5'])
    sup = plan(shorter, model='min-jerk', min_jerk_takeover='superpose', ongoing=first,
               ongoing_time=0.1)
    rep = plan(shorter, model='min-jerk')
    np.testing.assert_allclose(rep.hand[0], sup.hand[0], atol=1e-12)
    np.testing.assert_allclose(rep.hand_velocity[0], sup.hand_velocity[0], atol=1e-11)
    assert sup.t[-1] > rep.t[-1] + 0.1
    assert np.max(np.abs(rep.hand - sup.hand[:rep.t.size])) > 1e-3


def test_front_door_takeover_errors():
    prob1, first = _first_movement()
    with pytest.raises(ValueError, match='min_jerk_takeover must be one of'):
        plan(prob1, model='min-jerk', min_jerk_takeover='blend')
    with pytest.raises(ValueError, match='needs ongoing'):
        plan(prob1, model='min-jerk', min_jerk_takeover='superpose')
    mtc = plan_min_torque_change(prob1)
    with pytest.raises(ValueError, match='MinJerkPlan'):
        plan(prob1, model='min-jerk', min_jerk_takeover='superpose', ongoing=mtc,
             ongoing_time=0.1)
    with pytest.raises(ValueError, match='switch_time'):
        plan(prob1, model='min-jerk', min_jerk_takeover='superpose', ongoing=first,
             ongoing_time=-1.0)


def test_state_at_matches_the_samples_of_both_models():
    from mtc_planner.core.planner import state_at

    prob = _problem('fig7a')
    for model in ('min-torque-change', 'min-jerk'):
        res = plan(prob, model=model)
        for k in (0, 137, 400, res.t.size - 1):
            np.testing.assert_allclose(state_at(res, res.t[k]), _state(res, k), rtol=0,
                                       atol=1e-9)
        np.testing.assert_allclose(state_at(res, res.t[-1] + 1.0), _state(res, -1), atol=1e-9)
    # A superposed plan too (its spline is the superposition).
    prob1, first = _first_movement()
    second = MovementProblem.from_state(prob1.arm, _state(first, 50), duration=0.4,
                                        goal=TARGETS['T5'])
    sup = plan(second, model='min-jerk', min_jerk_takeover='superpose', ongoing=first,
               ongoing_time=first.t[50])
    np.testing.assert_allclose(state_at(sup, sup.t[321]), _state(sup, 321), atol=1e-9)


def test_goal_stream_sweep_every_take_over_converges():
    """Seeded random double steps on the target set: every take-over plans and is continuous."""
    from mtc_planner.core.planner import state_at

    rng = np.random.default_rng(14)
    names = [f'T{i}' for i in range(1, 7)]
    arm = Arm()
    for _ in range(30):
        a, b, c = rng.choice(names, 3, replace=False)
        first_duration = rng.uniform(0.4, 0.9)
        switch = rng.uniform(0.02, 0.9 * first_duration)
        start = MovementProblem(arm=arm, duration=first_duration, start=TARGETS[a],
                                goal=TARGETS[b])
        for model in ('min-torque-change', 'min-jerk'):
            first = plan(start, model=model)
            state = state_at(first, switch)
            problem = MovementProblem.from_state(arm, state, duration=rng.uniform(0.25, 0.8),
                                                 goal=TARGETS[c])
            takeovers = ['replan'] + (['superpose'] if model == 'min-jerk' else [])
            for takeover in takeovers:
                res = plan(problem, model=model, min_jerk_takeover=takeover, ongoing=first,
                           ongoing_time=switch)
                assert res.success, (a, b, c, model, res.message)
                np.testing.assert_allclose(np.r_[res.joint_positions[0],
                                                 res.joint_velocities[0], res.torques[0]],
                                           state, rtol=0, atol=1e-8)
                np.testing.assert_allclose(res.hand[-1], TARGETS[c], atol=1e-9)
