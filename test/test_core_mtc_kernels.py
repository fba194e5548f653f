# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""Tests of the state-costate kernels, the Runge-Kutta tableaus and the Hermite sampling."""

import dataclasses

import numpy as np
import pytest

from mtc_planner.core.arm import Arm, ArmParams
from mtc_planner.core.forces import CallableForce, Spring
from mtc_planner.core.hamiltonian import (HAVE_NUMBA, idx, KernelModel, Kernels, make_kernels,
                                          resolve_backend, state_size)
from mtc_planner.core.metrics import jerk_cost
from mtc_planner.core.result import _HERMITE, NodeTrajectory
from mtc_planner.core.tableaus import DOP853, RK4, TABLEAUS

needs_numba = pytest.mark.skipif(not HAVE_NUMBA, reason='numba not available')
BACKENDS = ['numpy', pytest.param('numba', marks=needs_numba)]

THREE_LINK = ArmParams(mass=(0.9, 1.1, 0.4), length=(0.25, 0.35, 0.12),
                       com=(0.11, 0.15, 0.06), inertia=(0.065, 0.1, 0.003),
                       viscosity=(0.08, 0.08, 0.05))

LINEAR_ARMS = {
    'free': lambda: Arm(),
    'gravity_spring_payload': lambda: Arm(gravity=(0.0, 9.81), payload_mass=0.4,
                                          hand_force=Spring(70.0, (0.1, 0.25))),
    'tilted_gravity': lambda: Arm(gravity=(3.0, -7.0)),
    'three_link': lambda: Arm(THREE_LINK, gravity=(0.0, 9.81),
                              hand_force=Spring(70.0, (0.0, 0.3))),
}


def _damped_force():
    """Position- and velocity-dependent, time-varying force with analytic Jacobians."""
    k = np.array([[60.0, 10.0], [5.0, 80.0]])
    c = np.array([[3.0, 0.5], [0.0, 2.0]])
    a = np.array([0.05, 0.2])
    return CallableForce(lambda p, v, t: -k @ (p - a) - c @ v * (1.0 + 0.1 * t),
                         jac_p=lambda p, v, t: -k, jac_v=lambda p, v, t: -c * (1.0 + 0.1 * t))


def hermite(s, h, ends0, ends1):
    """
    Evaluate a Hermite interpolant and its first two time derivatives, sample by sample.

    The reference the numpy sampler (per-interval coefficients) is checked against.

    Parameters
    ----------
    s : ndarray, shape (N,)
        Position in the interval, 0..1.
    h : ndarray, shape (N,)
        Interval length, s.
    ends0, ends1 : sequence of k ndarrays, shape (N, d)
        Value and time derivatives up to order k - 1 (k = 3 or 4) at the interval's ends.

    Returns
    -------
    value, first, second : ndarray, shape (N, d)

    """
    k = len(ends0)
    w = _HERMITE[k]
    deg = 2 * k
    j = np.arange(deg)
    powers = s[:, None] ** j
    d1 = np.zeros_like(powers)
    d1[:, 1:] = powers[:, :-1] * j[1:]
    d2 = np.zeros_like(powers)
    d2[:, 2:] = powers[:, :-2] * (j[2:] * (j[2:] - 1))
    hc = h[:, None]
    scaled = ([e * hc ** r for r, e in enumerate(ends0)]
              + [e * hc ** r for r, e in enumerate(ends1)])
    data = np.stack(scaled, axis=1)                      # (N, 2k, d)
    basis = np.stack([powers @ w, d1 @ w, d2 @ w], axis=1)   # (N, 3, 2k)
    out = np.einsum('nbk,nkd->nbd', basis, data)
    return out[:, 0], out[:, 1] / hc, out[:, 2] / (hc * hc)


def _random_y(rng, n, rows):
    """Random augmented states of moderate size (angles, velocities, torques, costates)."""
    y = np.zeros((rows, 6 * n + 1))
    y[:, idx.theta(n)] = rng.uniform(-np.pi, np.pi, (rows, n))
    y[:, idx.theta_dot(n)] = rng.uniform(-3.0, 3.0, (rows, n))
    y[:, idx.z(n)] = rng.uniform(-5.0, 5.0, (rows, n))
    y[:, idx.psi(n)] = rng.normal(0.0, 50.0, (rows, 3 * n))
    return y


def _reference_field(arm, t, y):
    """Return (f, -(df/dX)^T psi, |psi_z|^2 / 2) from the Arm's own analytic Jacobian."""
    n = arm.n
    out = np.empty_like(y)
    for b in range(y.shape[0]):
        x, psi = y[b, idx.x(n)], y[b, idx.psi(n)]
        u = psi[2 * n:]
        jac = arm.state_jacobian(t[b], x, u)
        out[b, idx.x(n)] = arm.state_derivative(t[b], x, u)
        out[b, idx.psi(n)] = -jac.T @ psi
        out[b, idx.cost(n)] = 0.5 * u @ u
    return out


@pytest.mark.parametrize('backend', BACKENDS)
@pytest.mark.parametrize('name', sorted(LINEAR_ARMS))
def test_field_matches_arm_state_jacobian(name, backend):
    arm = LINEAR_ARMS[name]()
    rng = np.random.default_rng(1)
    y = _random_y(rng, arm.n, 6)
    t = np.zeros(6)
    got = make_kernels(arm, backend).rhs(t, y)
    ref = _reference_field(arm, t, y)
    np.testing.assert_allclose(got, ref, rtol=1e-11, atol=1e-9 * np.abs(ref).max())


def test_field_with_time_dependent_callable_force():
    arm = Arm(hand_force=_damped_force(), gravity=(0.0, 9.81))
    rng = np.random.default_rng(2)
    y = _random_y(rng, 2, 5)
    t = rng.uniform(0.0, 2.0, 5)
    kern = make_kernels(arm)
    assert kern.backend == 'numpy'
    ref = _reference_field(arm, t, y)
    np.testing.assert_allclose(kern.rhs(t, y), ref, rtol=1e-10, atol=1e-9 * np.abs(ref).max())


@pytest.mark.parametrize('name', ['free', 'gravity_spring_payload', 'three_link'])
def test_costate_equation_against_finite_differences_of_state_equation(name):
    # dpsi/dt = -(df/dX)^T psi with df/dX from central differences of f alone.
    arm = LINEAR_ARMS[name]()
    n = arm.n
    rng = np.random.default_rng(3)
    y = _random_y(rng, n, 3)
    kern = make_kernels(arm, 'numpy')
    got = kern.rhs(np.zeros(3), y)[:, idx.psi(n)]
    for b in range(3):
        x, psi = y[b, idx.x(n)], y[b, idx.psi(n)]
        u = psi[2 * n:]
        cols = []
        for j in range(3 * n):
            h = 1e-6 * max(1.0, abs(x[j]))
            dx = np.zeros(3 * n)
            dx[j] = h
            cols.append((arm.state_derivative(0.0, x + dx, u)
                         - arm.state_derivative(0.0, x - dx, u)) / (2 * h))
        fd = np.stack(cols, axis=1)
        np.testing.assert_allclose(got[b], -fd.T @ psi, rtol=1e-6,
                                   atol=1e-6 * np.abs(psi).max())


@needs_numba
@pytest.mark.parametrize('tableau', [RK4, DOP853], ids=lambda t: t.name)
@pytest.mark.parametrize('name', ['gravity_spring_payload', 'three_link'])
def test_numba_and_numpy_integrations_agree(name, tableau):
    arm = LINEAR_ARMS[name]()
    rng = np.random.default_rng(4)
    y0 = _random_y(rng, arm.n, 4) * 0.1
    steps = np.array([3, 5, 1, 4])
    h = np.array([0.02, 0.01, 0.04, 0.015])
    a_end, a_traj = make_kernels(arm, 'numba').integrate(y0, 0.0, h, steps, tableau, True)
    b_end, b_traj = make_kernels(arm, 'numpy').integrate(y0, 0.0, h, steps, tableau, True)
    scale = 1e-11 * np.abs(b_end).max()
    np.testing.assert_allclose(a_end, b_end, rtol=1e-10, atol=scale)
    for row, k in enumerate(steps):
        np.testing.assert_allclose(a_traj[row, :k + 1], b_traj[row, :k + 1], rtol=1e-10,
                                   atol=scale)


@needs_numba
@pytest.mark.parametrize('name', ['free', 'gravity_spring_payload', 'three_link'])
def test_numba_and_numpy_flow_derivatives_agree(name):
    arm = LINEAR_ARMS[name]()
    rng = np.random.default_rng(5)
    y = _random_y(rng, arm.n, 6) * 0.1
    t = np.linspace(0.0, 0.5, 6)
    a = make_kernels(arm, 'numba').flow_derivatives(t, y, 3e-6)
    b = make_kernels(arm, 'numpy').flow_derivatives(t, y, 3e-6)
    for x, x_ref in zip(a, b):
        np.testing.assert_allclose(x, x_ref, rtol=1e-7, atol=1e-7 * np.abs(x_ref).max())
    # The first derivative is the field; the second the field's derivative along the flow,
    # checked against the field at states stepped along the flow by +-1e-4 s.
    kern = make_kernels(arm, 'numpy')
    np.testing.assert_allclose(a[0], kern.rhs(t, y), rtol=1e-12, atol=1e-12)
    second = (kern.rhs(t, y + 1e-4 * a[0]) - kern.rhs(t, y - 1e-4 * a[0])) / 2e-4
    np.testing.assert_allclose(a[1], second, rtol=1e-4, atol=1e-6 * np.abs(second).max())


@needs_numba
@pytest.mark.parametrize('name', ['free', 'gravity_spring_payload', 'three_link'])
def test_numba_and_numpy_fastest_rates_agree(name):
    arm = LINEAR_ARMS[name]()
    rng = np.random.default_rng(6)
    x = _random_y(rng, arm.n, 3)[:, :3 * arm.n] * 0.3
    a = make_kernels(arm, 'numba').fastest_rate(x, 1e-6)
    b = make_kernels(arm, 'numpy').fastest_rate(x, 1e-6)
    assert a == pytest.approx(b, rel=1e-6)
    jac = np.stack([make_kernels(arm, 'numpy').state_jacobian(s, 1e-6) for s in x])
    assert a == pytest.approx(np.abs(np.linalg.eigvals(jac)).max(), rel=1e-6)


def test_cost_component_integrates_psi_z_squared():
    # psi = 0 except psi_z, a free arm at rest: psi_z stays constant, c grows linearly.
    arm = Arm()
    y0 = np.zeros((1, 13))
    y0[0, idx.psi_z(2)] = (3.0, -4.0)
    y_end = make_kernels(arm, 'numpy').integrate(y0, 0.0, 0.01, 50, RK4)
    assert y_end[0, idx.cost(2)] == pytest.approx(0.5 * 25.0 * 0.5, rel=1e-12)


def _integrate_scalar(tableau, steps):
    """Integrate y' = -y^2 cos(t) + y from y(0) = 1 to t = 1 with the tableau (exact: below)."""
    h = 1.0 / steps
    y, t = 1.0, 0.0
    for _ in range(steps):
        k = []
        for i in range(tableau.stages):
            yi = y + h * sum(tableau.a[i, j] * k[j] for j in range(i))
            ti = t + tableau.c[i] * h
            k.append(-yi * yi * np.cos(ti) + yi)
        y += h * sum(tableau.b[i] * k[i] for i in range(tableau.stages))
        t += h
    return y


def _exact_scalar():
    """Solve the Bernoulli equation above: 1/y = e^-t (1 + int_0^t e^s cos s ds)."""
    t = 1.0
    integral = 0.5 * (np.exp(t) * (np.cos(t) + np.sin(t)) - 1.0)
    return 1.0 / (np.exp(-t) * (1.0 + integral))


@pytest.mark.parametrize('tableau', list(TABLEAUS.values()), ids=lambda t: t.name)
def test_tableau_order_of_convergence(tableau):
    exact = _exact_scalar()
    coarse, fine = (4, 8) if tableau.order > 4 else (16, 32)
    e1 = abs(_integrate_scalar(tableau, coarse) - exact)
    e2 = abs(_integrate_scalar(tableau, fine) - exact)
    assert np.log2(e1 / e2) == pytest.approx(tableau.order, abs=0.6)


def test_tableaus_are_consistent():
    for tab in TABLEAUS.values():
        assert tab.b.sum() == pytest.approx(1.0, abs=1e-14)
        np.testing.assert_allclose(tab.a.sum(axis=1), tab.c, atol=1e-14)


@pytest.mark.parametrize('k', [3, 4])
def test_hermite_reproduces_polynomials_of_its_degree(k):
    rng = np.random.default_rng(5)
    coeff = rng.normal(size=(2 * k, 3))
    poly = [np.polynomial.Polynomial(coeff[:, j]) for j in range(3)]

    def derivs(x):
        return [np.array([[p.deriv(r)(xx) if r else p(xx) for p in poly] for xx in x])
                for r in range(k)]

    t0, t1 = np.array([0.2, 0.2]), np.array([0.5, 0.5])
    s = np.array([0.3, 0.9])
    val, first, second = hermite(s, t1 - t0, derivs(t0), derivs(t1))
    x = t0 + s * (t1 - t0)
    for r, got in enumerate((val, first, second)):
        want = np.array([[p.deriv(r)(xx) if r else p(xx) for p in poly] for xx in x])
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10)


def test_backend_selection_and_errors():
    free = KernelModel.from_arm(Arm())
    callable_force = KernelModel.from_arm(Arm(hand_force=_damped_force()))
    assert resolve_backend('auto', free) == ('numba' if HAVE_NUMBA else 'numpy')
    assert resolve_backend('auto', callable_force) == 'numpy'
    with pytest.raises(ValueError, match='backend'):
        resolve_backend('fortran', free)
    with pytest.raises(ValueError, match='numba'):
        Kernels(callable_force, 'numba')


def test_numpy_field_with_damped_cross_coupled_linear_force():
    # A linear force with damping and cross stiffness (KernelModel fields a Spring leaves at
    # zero and diagonal) on the numpy two-link path, against the arm's analytic Jacobian of
    # the same force given as a callable.
    kp = np.array([[-70.0, 12.0], [5.0, -40.0]])
    kv = np.array([[-3.0, 1.0], [0.5, -2.0]])
    anchor = np.array([0.1, 0.2])
    arm = Arm(gravity=(0.5, 9.81),
              hand_force=CallableForce(lambda p, v, t: (p - anchor) @ kp.T + v @ kv.T,
                                       jac_p=lambda p, v, t: kp, jac_v=lambda p, v, t: kv))
    base = KernelModel.from_arm(Arm(gravity=(0.5, 9.81), hand_force=Spring(70.0, anchor)))
    packed = base.packed.copy()
    packed[12:16], packed[18:22] = kp.ravel(), kv.ravel()
    model = dataclasses.replace(base, kp=kp, kv=kv, packed=packed)
    y = _random_y(np.random.default_rng(7), 2, 8)
    t = np.zeros(8)
    got = Kernels(model, 'numpy').rhs(t, y)
    ref = _reference_field(arm, t, y)
    np.testing.assert_allclose(got, ref, rtol=1e-11, atol=1e-9 * np.abs(ref).max())


@pytest.mark.parametrize('name', ['free', 'gravity_spring_payload', 'tilted_gravity'])
def test_numpy_inverse_dynamics_matches_arm(name):
    arm = LINEAR_ARMS[name]()
    q, qd, qdd = np.random.default_rng(3).uniform(-2.0, 2.0, (3, 9, 2))
    t = np.zeros(9)
    z, mass = make_kernels(arm, 'numpy').inverse_dynamics(arm, t, q, qd, qdd)
    np.testing.assert_allclose(z, arm.inverse_dynamics(q, qd, qdd, t), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(mass, arm.inertia_matrix(q), rtol=1e-12, atol=1e-14)


def test_numpy_sampler_matches_hermite_and_arm_kinematics():
    arm = LINEAR_ARMS['gravity_spring_payload']()
    kernels = make_kernels(arm, 'numpy')
    rng = np.random.default_rng(11)
    t = np.array([0.0, 0.1, 0.25, 0.25, 0.4])          # a via time: left and right limits
    y = _random_y(rng, 2, t.size)
    y[:, idx.psi(2)] *= 0.1
    y[3] = y[2]
    y[3, idx.psi_theta(2)] += rng.normal(0.0, 1.0, 2)  # the costate jump
    nodes = NodeTrajectory.from_phases(kernels, [t], [y], [0.25])
    ts = np.linspace(0.0, 0.4, 33)
    got = nodes.sample(ts)
    # Reference: the generic Hermite evaluation, samples at the via time on its right.
    i = np.array([max(j for j in range(t.size - 1) if t[j] <= x and t[j + 1] > t[j])
                  for x in ts])
    h, s = t[i + 1] - t[i], (ts - t[i]) / (t[i + 1] - t[i])
    cols, cols2 = np.r_[0:2, 4:6], np.r_[2:4, 10:12]

    def ends(r):
        return [y[r][:, cols], nodes.dy[r][:, cols], nodes.dy[r][:, cols2],
                nodes.ddy[r][:, cols2]]

    val, first, _ = hermite(s, h, ends(i), ends(i + 1))
    ps = idx.psi(2)
    psi, _, _ = hermite(s, h, [y[i][:, ps], nodes.dy[i][:, ps], nodes.ddy[i][:, ps]],
                        [y[i + 1][:, ps], nodes.dy[i + 1][:, ps], nodes.ddy[i + 1][:, ps]])
    for key, want in (('q', val[:, :2]), ('z', val[:, 2:]), ('qd', first[:, :2]),
                      ('zd', first[:, 2:]), ('psi', psi)):
        np.testing.assert_allclose(got[key], want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
    q, qd, qdd = got['q'], got['qd'], got['qdd']
    np.testing.assert_allclose(got['hand'], arm.forward_kinematics(q), atol=1e-14)
    np.testing.assert_allclose(got['hand_velocity'], arm.hand_velocity(q, qd), atol=1e-12)
    acc = arm.hand_acceleration(q, qd, qdd)
    np.testing.assert_allclose(got['hand_acceleration'], acc, atol=1e-10)
    assert got['cost_jerk'] == pytest.approx(jerk_cost(ts, acceleration=acc), rel=1e-12)


@pytest.mark.skipif(not HAVE_NUMBA, reason='numba is not available')
def test_warmup_compiles_what_the_python_entry_points_call():
    # A kernel compiled again in a later process is not in the cache that
    # tools/compile_kernels.py fills: 20 s or more on a fresh clone's first use.
    from mtc_planner.core import hamiltonian
    from mtc_planner.core.mtc import warmup
    warmup()
    entry = (hamiltonian._integrate_nb, hamiltonian._rhs_batch_nb,
             hamiltonian._inverse_dynamics_nb)
    compiled = [len(k.signatures) for k in entry]
    arm = Arm(ArmParams.uno1989_with_hand(), gravity=(0.0, 9.81))
    kernels = make_kernels(arm, 'numba')
    y = np.random.default_rng(3).normal(0.0, 0.1, (4, state_size(3)))
    kernels.rhs(np.zeros(4), y)
    for h, nsteps in ((1e-3, 2), (np.full(4, 1e-3), np.full(4, 2))):   # scalars, then (B,)
        for record in (False, True):
            kernels.integrate(y, 0.0, h, nsteps, RK4, record=record)
    q, qd, qdd = (y[:, k:k + 3] for k in (0, 3, 6))      # strided views: copied
    kernels.inverse_dynamics(arm, np.zeros(4), q, qd, qdd)
    assert [len(k.signatures) for k in entry] == compiled
