# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""Tests for mtc_planner.core.arm and mtc_planner.core.forces."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mtc_planner.core.arm import Arm, ArmParams
from mtc_planner.core.forces import CallableForce, Environment, Spring

G = 9.81


def _three_link(inertia3=0.0, **kw):
    """Return Table 1 plus a zero-length, massless third link."""
    base = ArmParams.uno1989()
    return ArmParams(mass=np.r_[base.mass, 0.0], length=np.r_[base.length, 0.0],
                     com=np.r_[base.com, 0.0], inertia=np.r_[base.inertia, inertia3],
                     viscosity=np.r_[base.viscosity, 0.0])


def _generic_three_link():
    return ArmParams(mass=(0.9, 1.1, 0.4), length=(0.25, 0.35, 0.12), com=(0.11, 0.15, 0.06),
                     inertia=(0.065, 0.1, 0.003), viscosity=(0.08, 0.08, 0.05))


def _damped_force():
    """Velocity-dependent force with analytic Jacobians (F = -K (p - a) - C v)."""
    k = np.array([[60.0, 10.0], [5.0, 80.0]])
    c = np.array([[3.0, 0.5], [0.0, 2.0]])
    a = np.array([0.05, 0.2])
    return CallableForce(lambda p, v, t: -k @ (p - a) - c @ v * (1.0 + 0.1 * t),
                         jac_p=lambda p, v, t: -k, jac_v=lambda p, v, t: -c * (1.0 + 0.1 * t))


ARMS = {
    'uno': lambda: Arm(),
    'gravity_spring_payload': lambda: Arm(gravity=(0.0, G), payload_mass=0.4,
                                          hand_force=Spring(70.0, (0.1, 0.25))),
    'tilted_gravity': lambda: Arm(gravity=(3.0, -7.0)),
    'callable_force': lambda: Arm(hand_force=_damped_force(), gravity=(0.0, G)),
    'three_link': lambda: Arm(_generic_three_link(), gravity=(0.0, G),
                              hand_force=Spring(70.0, (0.0, 0.3))),
}


def _random_state(rng, n, size=None):
    shape = (n,) if size is None else (size, n)
    return (rng.uniform(-np.pi, np.pi, shape), rng.uniform(-3.0, 3.0, shape),
            rng.uniform(-5.0, 5.0, shape))


def _central_diff(fun, x, h=1e-6):
    """Central-difference Jacobian of fun at x, shape (len(f), len(x))."""
    cols = []
    for i in range(x.size):
        dx = np.zeros_like(x)
        dx[i] = h
        cols.append((fun(x + dx) - fun(x - dx)) / (2 * h))
    return np.stack(cols, axis=-1)


# ---------------------------------------------------------------- parameters
def test_table1_values():
    p = ArmParams.uno1989()
    assert p.n == 2
    np.testing.assert_array_equal(p.mass, [0.9, 1.1])
    np.testing.assert_array_equal(p.length, [0.25, 0.35])
    np.testing.assert_array_equal(p.com, [0.11, 0.15])
    np.testing.assert_array_equal(p.inertia, [0.065, 0.100])
    np.testing.assert_array_equal(p.viscosity, [0.08, 0.08])


def test_params_roundtrip_and_immutability():
    p = ArmParams.uno1989()
    assert ArmParams.from_dict(p.to_dict()) == p
    assert hash(ArmParams.from_dict(p.to_dict())) == hash(p)
    with pytest.raises(ValueError):
        p.mass[0] = 3.0
    with pytest.raises(AttributeError):
        p.mass = np.ones(2)


def test_params_and_environment_compare_by_value():
    p = ArmParams.uno1989()
    d = p.to_dict()
    d['com'] = [-0.0 * x for x in d['com']]
    zero_com = ArmParams.from_dict(d)
    d['com'] = [0.0, 0.0]
    assert zero_com == ArmParams.from_dict(d)            # -0.0 == 0.0, as numbers compare
    assert hash(zero_com) == hash(ArmParams.from_dict(d))
    assert zero_com != p
    other = p.to_dict()
    other['viscosity'] = [0.08, 0.0800001]
    assert ArmParams.from_dict(other) != p
    three = ArmParams(mass=(1.0, 1.0, 1.0), length=(0.3, 0.3, 0.3), com=(0.1, 0.1, 0.1),
                      inertia=(0.05, 0.05, 0.05), viscosity=(0.1, 0.1, 0.1))
    assert three != p
    assert Arm(gravity=(0.0, 9.81)).environment == Arm(gravity=(-0.0, 9.81)).environment
    assert Arm(gravity=(0.0, 9.81)).environment != Arm(gravity=(0.0, 9.8)).environment
    assert Arm(payload_mass=0.5).environment != Arm().environment
    spring = Arm(hand_force=Spring(70.0, (0.1, 0.2))).environment
    assert spring == Arm(hand_force=Spring(70.0, (0.1, 0.2))).environment
    assert hash(spring) == hash(Arm(hand_force=Spring(70.0, (0.1, 0.2))).environment)
    assert spring != Arm(hand_force=Spring(70.0, (0.1, 0.25))).environment


def test_with_payload_folds_point_mass():
    p = ArmParams.uno1989().with_payload(0.5)
    np.testing.assert_allclose(p.mass, [0.9, 1.6])
    np.testing.assert_allclose(p.com[1], (1.1 * 0.15 + 0.5 * 0.35) / 1.6)
    np.testing.assert_allclose(p.inertia[1], 0.1 + 0.5 * 0.35 ** 2)
    assert ArmParams.uno1989().with_payload(0.0) == ArmParams.uno1989()


@pytest.mark.parametrize('field, value, pattern', [
    ('mass', (-0.9, 1.1), 'mass'),
    ('length', (0.25, 0.35, 0.1), 'length'),
    ('com', (np.nan, 0.15), 'com'),
    ('inertia', (0.001, 0.1), 'inertia'),
    ('viscosity', (0.08, -0.1), 'viscosity'),
    ('mass', [[0.9, 1.1]], 'mass'),
])
def test_params_validation_names_field(field, value, pattern):
    kw = ArmParams.uno1989().to_dict()
    kw[field] = value
    with pytest.raises(ValueError, match=pattern):
        ArmParams(**kw)


def test_from_dict_rejects_unknown_and_missing():
    d = ArmParams.uno1989().to_dict()
    with pytest.raises(ValueError, match='masses'):
        ArmParams.from_dict({**d, 'masses': [1, 2]})
    del d['com']
    with pytest.raises(ValueError, match='com'):
        ArmParams.from_dict(d)


def test_environment_and_force_validation():
    with pytest.raises(ValueError, match='gravity'):
        Arm(gravity=(0.0, 9.81, 0.0))
    with pytest.raises(ValueError, match='gravity'):
        Arm(gravity=(0.0, np.inf))
    with pytest.raises(ValueError, match='payload_mass'):
        Arm(payload_mass=-0.1)
    with pytest.raises(ValueError, match='stiffness'):
        Spring(-70.0, (0.0, 0.0))
    with pytest.raises(ValueError, match='anchor'):
        Spring(70.0, (0.0, 0.0, 1.0))
    with pytest.raises(ValueError, match='hand_force'):
        Arm(hand_force=lambda p, v, t: p)
    with pytest.raises(ValueError, match='fun'):
        CallableForce(lambda p, v, t: np.zeros(3))
    with pytest.raises(ValueError, match='jac_p'):
        CallableForce(lambda p, v, t: np.zeros(2), jac_p=lambda p, v, t: np.zeros(2))
    with pytest.raises(ValueError, match='params'):
        Arm(params={'mass': [1, 1]})


def test_array_input_validation_names_argument():
    arm = Arm()
    with pytest.raises(ValueError, match='q must have shape'):
        arm.forward_kinematics(np.zeros(3))
    with pytest.raises(ValueError, match='q must be finite'):
        arm.inertia_matrix([np.nan, 0.0])
    with pytest.raises(ValueError, match='qdd'):
        arm.inverse_dynamics(np.zeros(2), np.zeros(2), np.zeros((5, 2)))
    with pytest.raises(ValueError, match='X must have shape'):
        arm.state_derivative(0.0, np.zeros(5), np.zeros(2))
    with pytest.raises(ValueError, match='u must'):
        arm.state_derivative(0.0, np.zeros(6), np.zeros(3))
    with pytest.raises(ValueError, match='X must be finite'):
        arm.state_jacobian(0.0, np.full(6, np.nan), np.zeros(2))


# ---------------------------------------------------------------- kinematics
def test_forward_kinematics_and_joint_positions():
    arm = Arm()
    np.testing.assert_allclose(arm.forward_kinematics([0.0, 0.0]), [0.6, 0.0], atol=1e-15)
    np.testing.assert_allclose(arm.forward_kinematics([np.pi / 2, -np.pi / 2]), [0.35, 0.25],
                               atol=1e-15)
    pts = arm.joint_positions([np.pi / 2, np.pi / 2])
    np.testing.assert_allclose(pts, [[0, 0], [0, 0.25], [-0.35, 0.25]], atol=1e-15)
    q = np.random.default_rng(0).uniform(-3, 3, (7, 2))
    np.testing.assert_allclose(arm.joint_positions(q)[:, -1], arm.forward_kinematics(q))


@pytest.mark.parametrize('name', ['uno', 'three_link'])
def test_jacobian_and_jdot_against_finite_differences(name):
    arm = ARMS[name]()
    rng = np.random.default_rng(1)
    for _ in range(5):
        q, qd, _ = _random_state(rng, arm.n)
        jac_fd = _central_diff(arm.forward_kinematics, q)
        np.testing.assert_allclose(arm.jacobian(q), jac_fd, atol=1e-9)
        # dJ/dt = d/ds J(q + s qd) at s = 0.
        jdot_fd = (arm.jacobian(q + 1e-6 * qd) - arm.jacobian(q - 1e-6 * qd)) / 2e-6
        np.testing.assert_allclose(arm.jacobian_dot(q, qd), jdot_fd, atol=1e-8)
        qdd = rng.normal(size=arm.n)
        acc_fd = (arm.hand_velocity(q + 1e-6 * qd, qd + 1e-6 * qdd)
                  - arm.hand_velocity(q - 1e-6 * qd, qd - 1e-6 * qdd)) / 2e-6
        np.testing.assert_allclose(arm.hand_acceleration(q, qd, qdd), acc_fd, atol=1e-7)


def test_batched_kinematics_match_single_samples():
    arm = ARMS['three_link']()
    rng = np.random.default_rng(2)
    q, qd, qdd = _random_state(rng, 3, size=6)
    jac, jdot = arm.jacobian(q), arm.jacobian_dot(q, qd)
    for k in range(6):
        np.testing.assert_allclose(jac[k], arm.jacobian(q[k]), rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(jdot[k], arm.jacobian_dot(q[k], qd[k]), rtol=1e-14,
                                   atol=1e-15)


@pytest.mark.parametrize('elbow', ['positive', 'negative'])
def test_inverse_kinematics_roundtrip(elbow):
    arm = Arm()
    rng = np.random.default_rng(3)
    r = rng.uniform(0.11, 0.59, 50)
    a = rng.uniform(-np.pi, np.pi, 50)
    p = np.stack([r * np.cos(a), r * np.sin(a)], axis=-1)
    q = arm.inverse_kinematics(p, elbow=elbow)
    np.testing.assert_allclose(arm.forward_kinematics(q), p, atol=1e-13)
    assert np.all(q[:, 1] > 0) if elbow == 'positive' else np.all(q[:, 1] < 0)
    for k in range(3):
        np.testing.assert_allclose(arm.inverse_kinematics(p[k], elbow), q[k], atol=1e-14)


def test_inverse_kinematics_boundary_and_errors():
    arm = Arm()
    np.testing.assert_allclose(arm.inverse_kinematics([0.6, 0.0]), [0.0, 0.0], atol=1e-7)
    # Fully folded: the upper arm points along +Y and the longer forearm folds back past it.
    np.testing.assert_allclose(arm.inverse_kinematics([0.0, -0.1]), [np.pi / 2, np.pi],
                               atol=1e-7)
    with pytest.raises(ValueError, match='unreachable'):
        arm.inverse_kinematics([0.7, 0.0])
    with pytest.raises(ValueError, match='unreachable'):
        arm.inverse_kinematics([[0.3, 0.2], [0.05, 0.0]])
    with pytest.raises(ValueError, match='elbow'):
        arm.inverse_kinematics([0.3, 0.3], elbow='up')
    with pytest.raises(ValueError, match='p must'):
        arm.inverse_kinematics([0.3, 0.3, 0.0])
    with pytest.raises(ValueError, match='n == 2'):
        Arm(_generic_three_link()).inverse_kinematics([0.3, 0.3])


# ---------------------------------------------------------------- dynamics
def test_inertia_and_coriolis_match_uno_eq_3_1():
    arm = Arm()
    m2 = 1.1
    l1, s2 = 0.25, 0.15
    i1, i2 = 0.065, 0.1
    rng = np.random.default_rng(4)
    for _ in range(5):
        q, qd, _ = _random_state(rng, 2)
        c2, s2n = np.cos(q[1]), np.sin(q[1])
        k = m2 * l1 * s2
        m_ref = np.array([[i1 + i2 + 2 * k * c2 + m2 * l1 ** 2, i2 + k * c2],
                          [i2 + k * c2, i2]])
        h_ref = np.array([-k * (2 * qd[0] + qd[1]) * qd[1] * s2n, k * qd[0] ** 2 * s2n])
        np.testing.assert_allclose(arm.inertia_matrix(q), m_ref, rtol=1e-14)
        np.testing.assert_allclose(arm.coriolis(q, qd), h_ref, rtol=1e-12, atol=1e-15)
        assert np.all(np.linalg.eigvalsh(m_ref) > 0)


@pytest.mark.parametrize('name', sorted(ARMS))
def test_inverse_forward_roundtrip(name):
    arm = ARMS[name]()
    rng = np.random.default_rng(5)
    q, qd, z = _random_state(rng, arm.n, size=20)
    t = rng.uniform(0, 1, 20)
    qdd = arm.forward_dynamics(q, qd, z, t)
    np.testing.assert_allclose(arm.inverse_dynamics(q, qd, qdd, t), z, rtol=0, atol=1e-10)
    for k in range(3):
        qdd_k = arm.forward_dynamics(q[k], qd[k], z[k], t[k])
        np.testing.assert_allclose(qdd_k, qdd[k], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(arm.inverse_dynamics(q[k], qd[k], qdd_k, t[k]), z[k],
                                   atol=1e-10)


@pytest.mark.parametrize('name', ['uno', 'gravity_spring_payload', 'three_link'])
def test_power_balance(name):
    """dE/dt = qd . (z - B qd) for conservative environments, at random states."""
    arm = ARMS[name]()
    b = arm.effective_params.viscosity
    rng = np.random.default_rng(6)
    for _ in range(5):
        q, qd, z = _random_state(rng, arm.n)
        qdd = arm.forward_dynamics(q, qd, z)
        h = 1e-6
        de = (arm.energy(q + h * qd, qd + h * qdd) - arm.energy(q - h * qd, qd - h * qdd)) / 2 / h
        np.testing.assert_allclose(de, qd @ z - qd @ (b * qd), rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize('with_spring', [False, True])
def test_energy_conserved_without_viscosity(with_spring):
    base = ArmParams.uno1989().to_dict()
    base['viscosity'] = [0.0, 0.0]
    arm = Arm(ArmParams.from_dict(base), gravity=(0.0, G), payload_mass=0.2,
              hand_force=Spring(70.0, (0.2, 0.1)) if with_spring else None)
    y0 = np.array([0.3, 1.4, 2.0, -3.0])
    zero = np.zeros(2)

    def rhs(t, y):
        return np.concatenate([y[2:], arm.forward_dynamics(y[:2], y[2:], zero)])

    sol = solve_ivp(rhs, (0.0, 2.0), y0, method='DOP853', rtol=1e-10, atol=1e-12,
                    dense_output=False, t_eval=np.linspace(0, 2, 41))
    assert sol.success
    energy = arm.energy(sol.y[:2].T, sol.y[2:].T)
    swing = np.ptp(arm.energy(sol.y[:2].T, np.zeros((41, 2))))   # potential energy varies
    assert swing > 0.1
    np.testing.assert_allclose(energy, energy[0], rtol=0, atol=1e-8)


def test_energy_decreases_with_viscosity():
    arm = Arm(gravity=(0.0, G))

    def rhs(t, y):
        return np.concatenate([y[2:], arm.forward_dynamics(y[:2], y[2:], np.zeros(2))])

    sol = solve_ivp(rhs, (0.0, 1.0), [0.3, 1.4, 2.0, -3.0], rtol=1e-9, atol=1e-11,
                    t_eval=np.linspace(0, 1, 21))
    energy = arm.energy(sol.y[:2].T, sol.y[2:].T)
    assert np.all(np.diff(energy) < 0)


@pytest.mark.parametrize('name', sorted(ARMS))
def test_state_jacobian_against_finite_differences(name):
    arm = ARMS[name]()
    rng = np.random.default_rng(7)
    n = arm.n
    for _ in range(4):
        q, qd, z = _random_state(rng, n)
        x = np.concatenate([q, qd, z])
        u = rng.normal(size=n)
        t = 0.3
        jac = arm.state_jacobian(t, x, u)
        jac_fd = _central_diff(lambda xx: arm.state_derivative(t, xx, u), x)
        scale = 1.0 + np.abs(jac_fd)
        assert np.max(np.abs(jac - jac_fd) / scale) < 1e-6
        np.testing.assert_array_equal(jac[:n], np.hstack([np.zeros((n, n)), np.eye(n),
                                                          np.zeros((n, n))]))
        np.testing.assert_array_equal(jac[2 * n:], 0.0)
        f_u = _central_diff(lambda uu: arm.state_derivative(t, x, uu), u)
        np.testing.assert_allclose(arm.control_jacobian(), f_u, atol=1e-9)


def test_state_jacobian_batched_matches_single():
    arm = ARMS['gravity_spring_payload']()
    rng = np.random.default_rng(8)
    q, qd, z = _random_state(rng, 2, size=5)
    x = np.hstack([q, qd, z])
    u = np.zeros((5, 2))
    jac = arm.state_jacobian(0.0, x, u)
    f = arm.state_derivative(0.0, x, u)
    for k in range(5):
        np.testing.assert_allclose(jac[k], arm.state_jacobian(0.0, x[k], u[k]), rtol=1e-13,
                                   atol=1e-13)
        np.testing.assert_allclose(f[k], arm.state_derivative(0.0, x[k], u[k]), rtol=1e-13,
                                   atol=1e-13)


def test_callable_force_finite_difference_jacobians():
    analytic = _damped_force()
    numeric = CallableForce(analytic.fun)
    rng = np.random.default_rng(9)
    p, v = rng.normal(size=(4, 2)), rng.normal(size=(4, 2))
    t = np.linspace(0, 1, 4)
    for a, b in zip(analytic.jacobians(p, v, t), numeric.jacobians(p, v, t)):
        np.testing.assert_allclose(a, b, rtol=1e-8, atol=1e-8)
    assert np.isnan(numeric.potential(p[0]))
    arm_a = Arm(hand_force=analytic)
    arm_n = Arm(hand_force=numeric)
    x = np.r_[0.4, 1.3, 1.0, -2.0, 0.5, 0.1]
    np.testing.assert_allclose(arm_a.state_jacobian(0.5, x), arm_n.state_jacobian(0.5, x),
                               rtol=1e-7, atol=1e-7)


def test_payload_equals_point_mass_dynamics():
    """The folded payload adds J^T m (a_hand - g) to the joint torque."""
    m = 0.35
    g = np.array([0.0, G])
    bare, loaded = Arm(gravity=g), Arm(gravity=g, payload_mass=m)
    rng = np.random.default_rng(10)
    q, qd, qdd = _random_state(rng, 2, size=8)
    acc = bare.hand_acceleration(q, qd, qdd)
    extra = np.einsum('nij,ni->nj', bare.jacobian(q), m * (acc - g))
    np.testing.assert_allclose(loaded.inverse_dynamics(q, qd, qdd),
                               bare.inverse_dynamics(q, qd, qdd) + extra, rtol=1e-12,
                               atol=1e-12)


def test_three_link_with_null_link_matches_two_link():
    two = Arm(gravity=(1.0, G), hand_force=Spring(70.0, (0.1, 0.3)))
    env = Environment(gravity=(1.0, G), hand_force=Spring(70.0, (0.1, 0.3)))
    three = Arm.from_environment(_three_link(), env)
    rng = np.random.default_rng(11)
    q, qd, qdd = _random_state(rng, 3, size=10)
    np.testing.assert_allclose(three.forward_kinematics(q), two.forward_kinematics(q[:, :2]),
                               atol=1e-15)
    np.testing.assert_allclose(three.jacobian(q)[:, :, :2], two.jacobian(q[:, :2]), atol=1e-15)
    np.testing.assert_allclose(three.inertia_matrix(q)[:, :2, :2],
                               two.inertia_matrix(q[:, :2]), rtol=1e-14)
    z3 = three.inverse_dynamics(q, qd, qdd)
    z2 = two.inverse_dynamics(q[:, :2], qd[:, :2], qdd[:, :2])
    np.testing.assert_allclose(z3[:, :2], z2, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(z3[:, 2], 0.0, atol=1e-14)
    np.testing.assert_allclose(three.energy(q, qd), two.energy(q[:, :2], qd[:, :2]),
                               rtol=1e-13)
    # With a small free flywheel as the third link and no torque on it, the flywheel keeps a
    # constant absolute angular velocity and the first two joints behave as the 2-link arm.
    fly = Arm.from_environment(_three_link(inertia3=1e-3), env)
    z = rng.normal(size=(10, 3))
    z[:, 2] = 0.0
    acc3 = fly.forward_dynamics(q, qd, z)
    acc2 = two.forward_dynamics(q[:, :2], qd[:, :2], z[:, :2])
    np.testing.assert_allclose(acc3[:, :2], acc2, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(acc3.sum(axis=1), 0.0, atol=1e-10)


def test_holding_torque_gravity_closed_form():
    arm = Arm(gravity=(0.0, G))
    # Arm stretched along +X, Y down: gravity rotates the arm towards +theta, so holding it
    # needs a negative torque equal to the weight moments about each joint.
    expected = -G * np.array([0.9 * 0.11 + 1.1 * (0.25 + 0.15), 1.1 * 0.15])
    np.testing.assert_allclose(arm.holding_torque([0.0, 0.0]), expected, rtol=1e-14)
    # Hanging straight down (along +Y) needs no torque.
    np.testing.assert_allclose(arm.holding_torque([np.pi / 2, 0.0]), 0.0, atol=1e-14)
    loaded = Arm(gravity=(0.0, G), payload_mass=0.5)
    np.testing.assert_allclose(loaded.holding_torque([0.0, 0.0]),
                               expected - G * 0.5 * np.array([0.6, 0.35]), rtol=1e-14)


def test_holding_torque_is_potential_gradient():
    spring = Spring(70.0, (0.05, 0.25))
    arm = Arm(gravity=(2.0, G), payload_mass=0.3, hand_force=spring)
    rng = np.random.default_rng(12)
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, 2)
        grad = _central_diff(lambda qq: np.atleast_1d(arm.energy(qq, np.zeros(2))), q)[0]
        np.testing.assert_allclose(arm.holding_torque(q), grad, rtol=1e-7, atol=1e-8)
        p = arm.forward_kinematics(q)
        np.testing.assert_allclose(
            Arm(hand_force=spring).holding_torque(q),
            arm.jacobian(q).T @ (spring.stiffness * (p - spring.anchor)), rtol=1e-13)


def test_external_torque_is_jacobian_transpose_force():
    force = _damped_force()
    arm = Arm(hand_force=force)
    q, qd = np.array([0.4, 1.1]), np.array([0.7, -0.2])
    p, v = arm.forward_kinematics(q), arm.hand_velocity(q, qd)
    np.testing.assert_allclose(arm.external_torque(q, qd, 0.5),
                               arm.jacobian(q).T @ force.force(p, v, 0.5), rtol=1e-14)
    np.testing.assert_array_equal(Arm().external_torque(q, qd), 0.0)
