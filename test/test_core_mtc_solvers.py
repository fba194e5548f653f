# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The minimum torque-change solvers against the optimality conditions and each other.

Oracles: the minimum-jerk plan of the same movement (a feasible competitor), feasible
perturbations of the solution (joint-trajectory bumps that keep every boundary and via
condition, so the torque profile moves in the null space of the constraints), the
stationarity relations of eq. 5.6 recomputed from the returned trajectory by the arm's own
inverse dynamics, an independent re-simulation with scipy's solve_ivp, the paper's scheme
against the fast solver, and mesh refinement.
"""

import functools
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicHermiteSpline

from mtc_planner.core.arm import Arm, ArmParams
from mtc_planner.core.forces import CallableForce, Spring
from mtc_planner.core.hamiltonian import HAVE_NUMBA, idx
from mtc_planner.core.metrics import torque_change_cost
from mtc_planner.core.mtc import plan_min_torque_change, solver_for
from mtc_planner.core.planner import plan
from mtc_planner.core.problem import MovementProblem
from mtc_planner.core.targets import MOVEMENTS

needs_numba = pytest.mark.skipif(not HAVE_NUMBA, reason='numba not available')
# The paper's scheme integrates at the 1 ms sampling period; without numba that takes
# seconds per solve, so the numpy leg uses 10 ms RK4 steps (as accurate as needed here).
SHOOTING = {} if HAVE_NUMBA else {'max_step': 0.01}


def _slow_without_numba(test):
    """Mark ``test`` slow when numba is missing (its numpy kernels take seconds there)."""
    return test if HAVE_NUMBA else pytest.mark.slow(test)


def _problem(name, **kw) -> MovementProblem:
    mv = MOVEMENTS[name]
    args = dict(arm=mv.arm(), duration=mv.duration, start=mv.start, goal=mv.goal,
                via=mv.via_array, elbow=mv.elbow)
    args.update(kw)
    return MovementProblem(**args)


@functools.lru_cache(maxsize=None)
def _solved(name, method='msn'):
    """Solve a paper movement once per test session."""
    options = SHOOTING if method == 'shooting' else {}
    return plan_min_torque_change(_problem(name), method=method, **options)


@pytest.mark.parametrize('name', sorted(MOVEMENTS))
def test_fast_solver_converges_on_every_paper_movement_and_beats_min_jerk(name):
    res = _solved(name)
    assert res.success, res.message
    assert res.nit <= 12
    mj = plan(_problem(name), model='min-jerk')
    assert res.cost_torque_change < mj.cost_torque_change
    prob = res.problem
    # Boundary conditions of eq. 5.4 hold on the sampled plan.
    for k, x in ((0, prob.x0), (-1, prob.xf)):
        np.testing.assert_allclose(res.joint_positions[k], x[:2], atol=1e-9)
        np.testing.assert_allclose(res.joint_velocities[k], 0.0, atol=1e-8)
        np.testing.assert_allclose(res.torques[k], x[4:], atol=1e-8)
    for v, tv in zip(prob.via, res.via_times):
        hand = prob.arm.forward_kinematics(res.nodes.sample([tv])['q'][0])
        np.testing.assert_allclose(hand, v, atol=1e-8)


@_slow_without_numba
def test_paper_scheme_converges_from_zero_with_slowdown_04():
    # Fig. 9: T3 -> T6 from alpha = 0 with gamma = 0.4.
    res = _solved('fig9', 'shooting')
    assert res.success, res.message
    hist = res.history
    np.testing.assert_array_equal(hist[0]['alpha'], 0.0)
    err = np.array([h['scaled_error'] for h in hist])
    assert err[-1] <= 1e-9 < err[0]
    # Once the Newton model is good, the error falls at the rate 1 - gamma every iteration.
    tail = err[5:]
    assert np.all(np.diff(tail) < 0)
    np.testing.assert_allclose(tail[1:] / tail[:-1], 0.6, atol=0.05)
    # "The optimal trajectory was almost perfectly realized by the tenth iteration."
    best = _solved('fig9').nodes.sample(hist[10]['t'])['q']
    best = res.problem.arm.forward_kinematics(best)
    assert np.max(np.linalg.norm(hist[10]['hand'] - best, axis=1)) < 5e-3
    assert np.max(np.linalg.norm(hist[0]['hand'] - best, axis=1)) > 0.1
    assert len(hist) == res.nit + 1
    assert hist[0]['t'][-1] == pytest.approx(res.problem.duration)
    assert hist[0]['hand'].shape == (hist[0]['t'].size, 2)


@pytest.mark.parametrize('name', ['fig9', 'fig4', 'fig6c', 'fig7a_payload'])
@_slow_without_numba
def test_paper_scheme_and_fast_solver_agree(name):
    paper, fast = _solved(name, 'shooting'), _solved(name)
    assert paper.success and fast.success
    np.testing.assert_array_equal(paper.t, fast.t)
    assert np.max(np.linalg.norm(paper.hand - fast.hand, axis=1)) < 1e-5
    assert fast.cost_torque_change == pytest.approx(paper.cost_torque_change, rel=1e-4)


@pytest.mark.parametrize('name', ['fig3c', 'fig4', 'fig5c', 'fig6c', 'fig7a'])
def test_mesh_refinement_changes_cost_by_less_than_1e4(name):
    coarse = _solved(name)
    default = solver_for(_problem(name))
    fine = plan_min_torque_change(_problem(name), max_step=default.max_step / 2,
                                  min_steps=2 * default.min_steps)
    assert fine.success
    assert fine.cost_torque_change == pytest.approx(coarse.cost_torque_change, rel=1e-4)
    assert np.max(np.linalg.norm(fine.hand - coarse.hand, axis=1)) < 1e-5


def _bump(t, duration, knots, k):
    """Return b, b', b'', b''' of s^3 (1 - s)^3 sin(k pi s) prod (s - s_v), s = t / T."""
    s = np.polynomial.Polynomial([0.0, 1.0])
    poly = s ** 3 * (1 - s) ** 3
    for kv in knots:
        poly = poly * (s - kv)
    x = t / duration
    sin = np.sin(k * np.pi * x)
    cos = np.cos(k * np.pi * x)
    w = k * np.pi
    p = [poly.deriv(r)(x) if r else poly(x) for r in range(4)]
    # Leibniz rule for poly(x) sin(w x) in x, then the chain rule to t.
    sd = [sin, w * cos, -w * w * sin, -w ** 3 * cos]
    out = []
    for r in range(4):
        coef = [1, r, r * (r - 1) // 2, 1 if r == 3 else 0][:r + 1]
        if r == 3:
            coef = [1, 3, 3, 1]
        val = sum(c * p[j] * sd[r - j] for j, c in enumerate(coef))
        out.append(val / duration ** r)
    return out


def _cost_of_joint_path(arm, t, q, qd, qdd, qddd):
    """C_T of a joint trajectory: z = inverse dynamics, dz/dt by the chain rule numerically."""
    z = arm.inverse_dynamics(q, qd, qdd, t)
    # dz/dt = dz/dq qd + dz/dqd qdd + M qddd: directional central differences along the path.
    h = 1e-6
    zp = arm.inverse_dynamics(q + h * qd, qd + h * qdd, qdd + h * qddd, t + h)
    zm = arm.inverse_dynamics(q - h * qd, qd - h * qdd, qdd - h * qddd, t - h)
    rate = (zp - zm) / (2 * h)
    return torque_change_cost(t, rate=rate), z


@pytest.mark.parametrize('name', ['fig3c', 'fig5b', 'fig6c', 'fig7a'])
def test_solution_beats_feasible_perturbations(name):
    res = _solved(name)
    prob, arm = res.problem, res.problem.arm
    t = np.linspace(0.0, prob.duration, 2001)
    smp = res.nodes.sample(t)
    # Third derivative of the solution from the torque rate: M qddd = u - (dz/dq qd + ...).
    h = 1e-6
    zp = arm.inverse_dynamics(smp['q'] + h * smp['qd'], smp['qd'] + h * smp['qdd'], smp['qdd'],
                              t + h)
    zm = arm.inverse_dynamics(smp['q'] - h * smp['qd'], smp['qd'] - h * smp['qdd'], smp['qdd'],
                              t - h)
    qddd = np.linalg.solve(arm.inertia_matrix(smp['q']),
                           (smp['zd'] - (zp - zm) / (2 * h))[..., None])[..., 0]
    base, _ = _cost_of_joint_path(arm, t, smp['q'], smp['qd'], smp['qdd'], qddd)
    assert base == pytest.approx(res.cost_torque_change, rel=1e-5)
    knots = res.via_times / prob.duration
    rng = np.random.default_rng(7)
    for k in (1, 2, 3):
        direction = rng.normal(size=2)
        direction /= np.linalg.norm(direction)
        bumps = _bump(t, prob.duration, knots, k)
        increases = []
        for eps in (0.2, 0.4):      # bump amplitudes 3 and 6 mrad
            d = [eps * b[:, None] * direction for b in bumps]
            cost, z = _cost_of_joint_path(arm, t, smp['q'] + d[0], smp['qd'] + d[1],
                                          smp['qdd'] + d[2], qddd + d[3])
            # Still feasible: same ends at rest with the holding torques, vias kept.
            np.testing.assert_allclose(z[[0, -1]], [prob.x0[4:], prob.xf[4:]], atol=1e-9)
            increases.append(cost - base)
        assert increases[0] > 0.0 and increases[1] > 0.0
        # Second-order growth: doubling the perturbation quadruples the excess cost.
        assert increases[1] / increases[0] == pytest.approx(4.0, rel=0.02)


@pytest.mark.parametrize('name', ['fig3b', 'fig5c', 'fig6c', 'fig7a_payload'])
def test_first_order_conditions_hold_along_the_solution(name):
    # u = psi_z and psi_thetadot = -M d2z/dt2, with z recomputed by the arm's inverse dynamics
    # from the returned joint trajectory and differentiated numerically.
    res = _solved(name)
    arm, t = res.problem.arm, res.t
    z = arm.inverse_dynamics(res.joint_positions, res.joint_velocities,
                             res.joint_accelerations, t)
    np.testing.assert_allclose(z, res.torques, atol=1e-6 * np.abs(res.torques).max() + 1e-9)
    dz = np.gradient(z, t, axis=0, edge_order=2)
    psi_z = res.costate[:, 4:6]            # costate columns: psi_theta, psi_thetadot, psi_z
    scale = np.abs(psi_z).max()
    inner = slice(5, -5)
    np.testing.assert_allclose(dz[inner], psi_z[inner], atol=1e-4 * scale)
    # Two interpolants of one function (septic z', quintic psi_z) between nodes up to
    # 0.125 s apart: a few 1e-5 of the scale.
    np.testing.assert_allclose(res.torque_rates, psi_z, atol=5e-5 * scale)
    ddz = np.gradient(dz, t, axis=0, edge_order=2)
    mass = arm.inertia_matrix(res.joint_positions)
    psi_w = -np.einsum('nij,nj->ni', mass, ddz)
    ref = res.costate[:, 2:4]
    keep = np.ones(t.size, bool)
    for tv in res.via_times:
        keep &= np.abs(t - tv) > 3e-3     # d3z/dt3 jumps at a via point
    keep[:5] = keep[-5:] = False
    np.testing.assert_allclose(psi_w[keep], ref[keep], atol=2e-3 * np.abs(ref).max())


@pytest.mark.parametrize('name', ['fig3b', 'fig5b', 'fig6c', 'fig7a_payload'])
def test_resimulated_torques_reach_the_goal(name):
    res = _solved(name)
    prob, arm = res.problem, res.problem.arm
    torque = CubicHermiteSpline(res.t, res.torques, res.torque_rates)

    def rhs(t, x):
        q, qd = x[:2], x[2:]
        return np.concatenate([qd, arm.forward_dynamics(q, qd, torque(t), t)])

    sol = solve_ivp(rhs, (0.0, prob.duration), np.concatenate([prob.q0, np.zeros(2)]),
                    method='DOP853', rtol=1e-11, atol=1e-12, t_eval=res.t)
    assert sol.success
    hand = arm.forward_kinematics(sol.y[:2].T)
    assert np.linalg.norm(hand[-1] - prob.hand_goal) < 1e-4
    assert np.max(np.linalg.norm(hand - res.hand, axis=1)) < 1e-4
    np.testing.assert_allclose(sol.y[2:, -1], 0.0, atol=1e-3)


def test_via_time_satisfies_hamiltonian_continuity():
    # At the via point psi_theta jumps by J^T nu with nu . (hand velocity) = 0 (eq. H+ = H-).
    res = _solved('fig5c')
    nodes, n = res.nodes, 2
    k = int(np.flatnonzero(np.diff(nodes.t) == 0.0)[0])
    left, right = nodes.y[k], nodes.y[k + 1]
    np.testing.assert_allclose(left[:6], right[:6], atol=1e-8)
    np.testing.assert_allclose(left[idx.psi_theta_dot(n)], right[idx.psi_theta_dot(n)],
                               atol=1e-6)
    arm = res.problem.arm
    q, qd = right[:2], right[2:4]
    jac = arm.jacobian(q)
    jump = right[idx.psi_theta(n)] - left[idx.psi_theta(n)]
    nu = np.linalg.solve(jac.T, jump)
    vel = jac @ qd
    assert np.linalg.norm(jump) > 1.0
    assert abs(nu @ vel) < 1e-7 * np.linalg.norm(nu) * np.linalg.norm(vel)
    assert 0.2 * res.problem.duration < res.via_times[0] < 0.8 * res.problem.duration


def test_several_via_points():
    prob = MovementProblem(arm=Arm(), duration=1.2, start=(0.075, 0.45), goal=(-0.175, 0.30),
                           via=[(0.12, 0.36), (0.0, 0.27), (-0.15, 0.40)])
    res = plan_min_torque_change(prob)
    assert res.success, res.message
    assert np.all(np.diff(np.r_[0.0, res.via_times, prob.duration]) > 0.05)
    for v, tv in zip(prob.via, res.via_times):
        hand = prob.arm.forward_kinematics(res.nodes.sample([tv])['q'][0])
        np.testing.assert_allclose(hand, v, atol=1e-8)
    assert res.cost_torque_change < plan(prob, model='min-jerk').cost_torque_change


@needs_numba
@pytest.mark.parametrize('name', ['fig5b', 'fig6c'])
def test_numba_and_numpy_backends_agree(name):
    prob = _problem(name)
    same = dict(integrator='dop853', max_step=0.1, steps_per_segment=1)
    a = plan_min_torque_change(prob, backend='numba', **same)
    b = plan_min_torque_change(prob, backend='numpy', **same)
    assert a.backend == 'numba' and b.backend == 'numpy'
    # The compiled iteration keeps Jacobians the numpy one recomputes: the two stop at
    # different iterates of the same solution, within the Newton tolerance.
    np.testing.assert_allclose(a.hand, b.hand, atol=1e-8)
    assert a.cost_torque_change == pytest.approx(b.cost_torque_change, rel=1e-8)
    default = plan_min_torque_change(prob, backend='numpy')
    assert np.max(np.linalg.norm(default.hand - _solved(name).hand, axis=1)) < 1e-5


def test_callable_force_matches_the_spring():
    mv = MOVEMENTS['fig6c']
    k, anchor = mv.spring_stiffness, np.array(mv.spring_anchor)
    force = CallableForce(lambda p, v, t: -k * (p - anchor), jac_p=lambda p, v, t: -k * np.eye(2),
                          jac_v=lambda p, v, t: np.zeros((2, 2)), vectorized=False)
    mesh = dict(integrator='dop853', max_step=0.1, steps_per_segment=1)
    res = plan_min_torque_change(_problem('fig6c', arm=Arm(hand_force=force)), **mesh)
    assert res.success and res.backend == 'numpy'
    ref = plan_min_torque_change(_problem('fig6c'), **mesh)
    np.testing.assert_allclose(res.hand, ref.hand, atol=1e-8)


def test_redundant_three_link_arm():
    params = ArmParams(mass=(0.9, 1.1, 0.4), length=(0.25, 0.35, 0.12), com=(0.11, 0.15, 0.06),
                       inertia=(0.065, 0.1, 0.003), viscosity=(0.08, 0.08, 0.05))
    arm = Arm(params, gravity=(0.0, 9.81), hand_force=Spring(20.0, (0.2, 0.2)))
    q0, qf = np.array([0.3, 1.2, 0.4]), np.array([1.0, 0.9, -0.2])
    hand_mid = arm.forward_kinematics(0.5 * (q0 + qf)) + np.array([0.02, 0.0])
    prob = MovementProblem(arm=arm, duration=1.0, start_joints=q0, goal_joints=qf,
                           via=[hand_mid])
    res = plan_min_torque_change(prob)
    assert res.success, res.message
    np.testing.assert_allclose(res.joint_positions[-1], qf, atol=1e-9)
    hand = arm.forward_kinematics(res.nodes.sample(res.via_times)['q'][0])
    np.testing.assert_allclose(hand, hand_mid, atol=1e-8)
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        fine = plan_min_torque_change(prob, max_step=0.04, min_steps=6)
    assert fine.cost_torque_change == pytest.approx(res.cost_torque_change, rel=1e-4)


@pytest.mark.skipif(not HAVE_NUMBA, reason='numba not available')
@pytest.mark.parametrize('name', ['fig3b', 'fig6b', 'fig7a'])
def test_compiled_mesh_guess_equals_the_numpy_one(name):
    from mtc_planner.core.hamiltonian import make_kernels
    from mtc_planner.core.initial_guess import (costate_along, costate_on_mesh,
                                                reference_trajectory, SIDES)
    prob = _problem(name, via=None)
    ref = reference_trajectory(prob)
    bounds, steps = np.array([0.0, 0.2, prob.duration]), np.array([4, 6])
    y_nb, first = costate_on_mesh(prob, ref, make_kernels(prob.arm, 'numba'), bounds, steps)
    y_np, first_np = costate_on_mesh(prob, ref, make_kernels(prob.arm, 'numpy'), bounds, steps)
    np.testing.assert_array_equal(first, [0, 5])
    np.testing.assert_array_equal(first_np, first)
    scale = np.abs(y_np).max(axis=0) + 1e-12
    np.testing.assert_allclose(y_nb / scale, y_np / scale, rtol=0, atol=1e-6)
    # The same rows as costate_along at the node times with their stencil sides.
    times = np.r_[np.linspace(0.0, 0.2, 5), np.linspace(0.2, prob.duration, 7)]
    sides = np.full(12, SIDES['central'])
    sides[[0, 5]], sides[[4, 11]] = SIDES['forward'], SIDES['backward']
    y_along = costate_along(prob, ref, make_kernels(prob.arm, 'numpy'), times, sides)
    # (node times differ from linspace's in the last bit; third-derivative stencils of a
    # 1 ms spacing amplify that to about 1e-8 of the scale)
    np.testing.assert_allclose(y_np / scale, y_along / scale, rtol=0, atol=1e-7)
    np.testing.assert_allclose(y_nb[:, idx.theta(prob.n)], y_along[:, idx.theta(prob.n)],
                               rtol=0, atol=1e-12)


@needs_numba
@pytest.mark.parametrize('knob, value', [('_JACOBIAN_SCHEME', None), ('_BANDED_RATE', 0.0)])
def test_jacobian_scheme_and_factorisation_change_the_iteration_not_the_solution(
        monkeypatch, knob, value):
    # The Newton matrix (RK6 rows or DOP853's own; condensed or factorised whole) only
    # steers the iteration: the residuals, and so the solution, are the same.
    import mtc_planner.core.multiple_shooting as ms
    params = ArmParams.uno1989_with_hand()
    prob = MovementProblem(arm=Arm(params), duration=1.0, start_joints=(0.3, 1.2, 0.4),
                           goal=(0.2, 0.45))
    default = plan_min_torque_change(prob)
    monkeypatch.setattr(ms, knob, value)
    solver = solver_for(prob)
    other = solver.solve()
    assert default.success and other.success
    np.testing.assert_allclose(other.hand, default.hand, atol=1e-9)
    assert other.cost_torque_change == pytest.approx(default.cost_torque_change, rel=1e-9)
    if knob == '_BANDED_RATE':
        # The same Newton steps (the three-link system is conditioned well enough to
        # condense), solved another way.
        assert solver.banded
        np.testing.assert_allclose([h['max_residual'] for h in other.history],
                                   [h['max_residual'] for h in default.history], rtol=1e-3,
                                   atol=1e-12)
    else:
        assert solver.jacobian_tableau is solver.tableau
        assert other.nfev > default.nfev
