# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""Tests for mtc_planner.core.minjerk (Flash & Hogan 1985 minimum-jerk planning)."""

import warnings

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import minimize, minimize_scalar

from mtc_planner.core.arm import Arm
from mtc_planner.core.forces import Spring
from mtc_planner.core.minjerk import (joint_trajectory, minimum_jerk, optimal_via_time,
                                      point_to_point_coefficients, sample_times)

START = np.array([-0.1, 0.3])
GOAL = np.array([0.15, 0.45])
VIA = np.array([0.1, 0.25])


def _rotation(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def _exact_cost(spline):
    """C_J by adaptive quadrature of the spline's jerk, piece by piece."""
    edges = np.concatenate([[0.0], spline.via_times, [spline.duration]])
    total = 0.0
    for a, b in zip(edges[:-1], edges[1:]):
        total += quad(lambda t: float(np.sum(spline(t, 3) ** 2)), a, b, epsabs=0,
                      epsrel=1e-12, limit=200)[0]
    return 0.5 * total


# ---------------------------------------------------------------- point to point
@pytest.mark.parametrize('duration', [0.4, 1.0, 2.5])
def test_point_to_point_peaks_and_cost(duration):
    res = minimum_jerk(START, GOAL, duration)
    amp = np.linalg.norm(GOAL - START)
    spline = res.spline
    speed_mid = np.linalg.norm(spline(duration / 2, 1))
    np.testing.assert_allclose(speed_mid, 1.875 * amp / duration, rtol=1e-14)
    # Peak acceleration at s = 1/2 - sqrt(3)/6 equals (10/sqrt(3)) A/T^2 = 5.7735 A/T^2.
    t_acc = duration * (0.5 - np.sqrt(3.0) / 6.0)
    np.testing.assert_allclose(np.linalg.norm(spline(t_acc, 2)), 10 / np.sqrt(3) * amp
                               / duration ** 2, rtol=1e-13)
    assert abs(10 / np.sqrt(3) - 5.77) < 0.005
    speed = np.linalg.norm(res.velocity, axis=1)
    acc = np.linalg.norm(res.acceleration, axis=1)
    assert speed.max() <= 1.875 * amp / duration * (1 + 1e-12)
    np.testing.assert_allclose(speed.max(), 1.875 * amp / duration, rtol=1e-5)
    np.testing.assert_allclose(acc.max(), 5.7735 * amp / duration ** 2, rtol=1e-4)
    np.testing.assert_allclose(res.cost, 360 * amp ** 2 / duration ** 5, rtol=1e-13)
    np.testing.assert_allclose(_exact_cost(spline), res.cost, rtol=1e-10)
    assert res.success and res.method == 'closed_form' and res.via_times.shape == (0,)


def test_point_to_point_boundary_values_and_straight_path():
    res = minimum_jerk(START, GOAL, 0.8)
    np.testing.assert_allclose(res.position[0], START, atol=1e-15)
    np.testing.assert_allclose(res.position[-1], GOAL, atol=1e-15)
    for name in ('velocity', 'acceleration'):
        np.testing.assert_allclose(res[name][[0, -1]], 0.0, atol=1e-13)
    chord = (GOAL - START) / np.linalg.norm(GOAL - START)
    rel = res.position - START
    perp = rel[:, 0] * chord[1] - rel[:, 1] * chord[0]
    assert np.max(np.abs(perp)) < 1e-15
    along = rel @ chord
    assert np.all(np.diff(along) >= -1e-16)
    # Eq. 2 of both papers: x(t) = x0 + (x1 - x0)(10 tau^3 - 15 tau^4 + 6 tau^5).
    tau = res.t / 0.8
    eq2 = START + np.outer(10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5, GOAL - START)
    np.testing.assert_allclose(res.position, eq2, atol=1e-15)


def test_sampling_grid_and_derivatives_consistent():
    res = minimum_jerk(START, GOAL, 0.7005, via=VIA)
    t = res.t
    assert t[0] == 0.0 and t[-1] == 0.7005 and np.allclose(np.diff(t)[:-1], 1e-3)
    np.testing.assert_allclose(sample_times(1.0, 1e-3), np.arange(1001) * 1e-3, atol=1e-15)
    assert sample_times(0.25, 0.1).tolist() == pytest.approx([0.0, 0.1, 0.2, 0.25])
    for name, nu in (('position', 0), ('velocity', 1), ('acceleration', 2), ('jerk', 3)):
        np.testing.assert_allclose(res[name], res.spline(t, nu), rtol=1e-12, atol=1e-12)
    # Central differences of each sampled order give the next one (O(dt^2)).
    for lo, hi in (('position', 'velocity'), ('velocity', 'acceleration'),
                   ('acceleration', 'jerk')):
        fd = (res[lo][2:-1] - res[lo][:-3]) / 2e-3
        scale = np.abs(res[hi]).max()
        np.testing.assert_allclose(fd, res[hi][1:-2], atol=2e-4 * scale)


def test_general_boundary_conditions():
    bc = dict(start_velocity=[0.2, -0.1], start_acceleration=[1.0, 0.5],
              goal_velocity=[-0.3, 0.2], goal_acceleration=[0.4, -2.0])
    T = 0.9
    res = minimum_jerk(START, GOAL, T, **bc)
    sp = res.spline
    np.testing.assert_allclose(sp(0.0), START, atol=1e-15)
    np.testing.assert_allclose(sp(T), GOAL, atol=1e-14)
    np.testing.assert_allclose(sp(0.0, 1), bc['start_velocity'], atol=1e-13)
    np.testing.assert_allclose(sp(0.0, 2), bc['start_acceleration'], atol=1e-13)
    np.testing.assert_allclose(sp(T, 1), bc['goal_velocity'], atol=1e-13)
    np.testing.assert_allclose(sp(T, 2), bc['goal_acceleration'], atol=1e-12)
    np.testing.assert_allclose(_exact_cost(sp), res.cost, rtol=1e-10)
    # Adding eps e b(t/T), b(s) = s^3 (1 - s)^3 (zero to second order at both ends), keeps the
    # boundary values; the first variation vanishes (Euler-Poisson) and the cost grows.
    bjerk = np.polynomial.Polynomial([0, 0, 0, 1, -3, 3, -1]).deriv(3)
    e = np.array([0.6, -0.8])

    def cost(eps):
        def integrand(t):
            return float(np.sum((sp(t, 3) + eps * e * bjerk(t / T) / T ** 3) ** 2))
        return 0.5 * quad(integrand, 0, T, epsabs=0, epsrel=1e-12, limit=200)[0]

    first_variation = quad(lambda t: float(sp(t, 3) @ e * bjerk(t / T) / T ** 3), 0, T,
                           epsabs=1e-12)[0]
    assert abs(first_variation) < 1e-9 * res.cost
    assert cost(1e-2) > res.cost and cost(-1e-2) > res.cost


def test_batched_coefficients_match_single_plans():
    rng = np.random.default_rng(0)
    starts, goals = rng.normal(size=(6, 2)), rng.normal(size=(6, 2))
    durations = rng.uniform(0.3, 2.0, 6)
    v0 = rng.normal(size=(6, 2))
    coef = point_to_point_coefficients(starts, goals, durations, start_velocity=v0)
    assert coef.shape == (6, 6, 2)
    for k in range(6):
        res = minimum_jerk(starts[k], goals[k], durations[k], start_velocity=v0[k], dt=None)
        np.testing.assert_allclose(coef[k], res.spline.coefficients, rtol=1e-14, atol=1e-15)


# ---------------------------------------------------------------- invariances
@pytest.mark.parametrize('via', [None, VIA, [[0.1, 0.25], [0.05, 0.5]]])
def test_translation_and_rotation_invariance(via):
    rng = np.random.default_rng(1)
    base = minimum_jerk(START, GOAL, 1.0, via=via)
    for _ in range(3):
        rot = _rotation(rng.uniform(-np.pi, np.pi))
        shift = rng.normal(size=2)
        moved_via = None if via is None else np.asarray(via) @ rot.T + shift
        moved = minimum_jerk(rot @ START + shift, rot @ GOAL + shift, 1.0, via=moved_via)
        np.testing.assert_allclose(moved.position, base.position @ rot.T + shift, atol=1e-12)
        np.testing.assert_allclose(moved.velocity, base.velocity @ rot.T, atol=1e-11)
        np.testing.assert_allclose(moved.via_times, base.via_times, atol=1e-8)
        np.testing.assert_allclose(moved.cost, base.cost, rtol=1e-9)


@pytest.mark.parametrize('via', [None, VIA, [[0.1, 0.25], [0.05, 0.5]]])
def test_time_scaling(via):
    slow = minimum_jerk(START, GOAL, 1.5, via=via, dt=None)
    fast = minimum_jerk(START, GOAL, 0.75, via=via, dt=None)
    s = np.linspace(0, 1, 41)
    np.testing.assert_allclose(fast.spline(0.75 * s), slow.spline(1.5 * s), atol=1e-12)
    np.testing.assert_allclose(fast.spline(0.75 * s, 1), 2.0 * slow.spline(1.5 * s, 1),
                               atol=1e-10)
    np.testing.assert_allclose(fast.via_times, 0.5 * slow.via_times, atol=1e-9)
    np.testing.assert_allclose(fast.cost, 32.0 * slow.cost, rtol=1e-9)


def test_mirror_image_via_points_give_mirror_image_paths():
    d = (GOAL - START) / np.linalg.norm(GOAL - START)
    # Reflection about the line through START along d.
    refl = 2.0 * np.outer(d, d) - np.eye(2)
    mirror_via = START + refl @ (VIA - START)
    a = minimum_jerk(START, GOAL, 1.2, via=VIA)
    b = minimum_jerk(START, GOAL, 1.2, via=mirror_via)
    np.testing.assert_allclose(b.position, START + (a.position - START) @ refl.T, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(b.velocity, axis=1),
                               np.linalg.norm(a.velocity, axis=1), atol=1e-11)
    np.testing.assert_allclose(b.via_times, a.via_times, atol=1e-10)


# ---------------------------------------------------------------- via points
def test_via_point_given_time_passes_and_is_c4():
    T = 1.1
    res = minimum_jerk(START, GOAL, T, via=[VIA, [0.0, 0.5]], via_times=[0.4, 0.8], dt=None)
    sp = res.spline
    np.testing.assert_allclose(sp(np.array([0.4, 0.8])), [VIA, [0.0, 0.5]], atol=1e-14)
    eps = 1e-9
    for tk, jump in zip([0.4, 0.8], sp.jumps):
        for nu in range(5):
            np.testing.assert_allclose(sp(tk + eps, nu), sp(tk - eps, nu),
                                       atol=1e-5 * (1 + np.abs(sp(tk, nu)).max()))
        np.testing.assert_allclose(sp(tk + eps, 5) - sp(tk - eps, 5), jump / T ** 5,
                                   rtol=1e-9)
    np.testing.assert_allclose(_exact_cost(sp), res.cost, rtol=1e-10)
    assert res.method == 'given_times'


def test_single_via_closed_forms():
    """Check pi = -20 r / (s(1-s))^5 and C = C_p2p + 10 |r|^2 / (s(1-s))^5 (normalised)."""
    T = 1.0
    for s in (0.2, 0.5, 0.73):
        res = minimum_jerk(START, GOAL, T, via=VIA, via_times=[s], dt=None)
        p2p = minimum_jerk(START, GOAL, T, dt=None)
        r = VIA - p2p.spline(s)
        w = (s * (1 - s)) ** 5
        np.testing.assert_allclose(res.spline.jumps[0], -20 * r / w, rtol=1e-10)
        np.testing.assert_allclose(res.cost, p2p.cost + 10 * r @ r / w, rtol=1e-12)


def test_appendix_c_matches_numerical_minimisation():
    rng = np.random.default_rng(2)
    for k in range(12):
        a, b, v = rng.normal(size=(3, 2))
        bc = {} if k % 2 else dict(start_velocity=rng.normal(size=2),
                                   goal_acceleration=rng.normal(size=2))
        res = minimum_jerk(a, b, 1.0, via=v, dt=None, **bc)

        def cost(s):
            return minimum_jerk(a, b, 1.0, via=v, via_times=[s], dt=None, **bc).cost

        grid = np.linspace(0.005, 0.995, 199)
        i = int(np.argmin([cost(s) for s in grid]))
        num = minimize_scalar(cost, bounds=(grid[max(i - 1, 0)], grid[min(i + 1, 198)]),
                              method='bounded', options={'xatol': 1e-10})
        assert abs(num.x - res.via_times[0]) < 1e-6
        assert res.cost <= num.fun * (1 + 1e-12)
        assert res.stationarity < 1e-6 * res.cost
        newton = minimum_jerk(a, b, 1.0, via=v, dt=None, method='newton', **bc)
        np.testing.assert_allclose(newton.via_times, res.via_times, atol=1e-7)
        assert newton.success and newton.status == 0


def test_passage_time_gradient_is_pi_dot_velocity():
    """dC_J/dt_k equals the stationarity value reported for given times (finite differences)."""
    T = 1.3
    times = np.array([0.35, 0.9])
    vias = np.array([VIA, [0.0, 0.55]])
    base = minimum_jerk(START, GOAL, T, via=vias, via_times=times, dt=None)
    sp = base.spline
    # dC_J/dt_k = pi_k . v(t_k) / T^5 (pi in normalised units, v in m/s).
    grad = [np.dot(sp.jumps[k], sp(times[k], 1)) / T ** 5 for k in range(2)]
    for k in range(2):
        h = 1e-6
        up, down = times.copy(), times.copy()
        up[k] += h
        down[k] -= h
        fd = (minimum_jerk(START, GOAL, T, via=vias, via_times=up, dt=None).cost
              - minimum_jerk(START, GOAL, T, via=vias, via_times=down, dt=None).cost) / (2 * h)
        np.testing.assert_allclose(fd, grad[k], rtol=1e-6)
    np.testing.assert_allclose(base.stationarity, np.max(np.abs(grad)), rtol=1e-10)


def test_multiple_via_points_optimal_times():
    rng = np.random.default_rng(3)
    for _ in range(3):
        a, b = rng.normal(size=(2, 2))
        vias = rng.normal(size=(2, 2))
        res = minimum_jerk(a, b, 1.0, via=vias, dt=None)
        assert res.success and res.method == 'newton'
        assert res.stationarity < 1e-6 * res.cost

        def cost(t):
            if not 0 < t[0] < t[1] < 1:
                return np.inf
            return minimum_jerk(a, b, 1.0, via=vias, via_times=t, dt=None).cost

        # Independent search: the best point of an ordered grid, refined by Nelder-Mead.
        grid = np.linspace(0.02, 0.98, 33)
        pairs = [(t1, t2) for t1 in grid for t2 in grid if t1 < t2]
        x0 = min(pairs, key=lambda t: cost(np.array(t)))
        best = minimize(cost, x0, method='Nelder-Mead',
                        options={'xatol': 1e-9, 'fatol': 1e-13, 'maxiter': 2000})
        assert res.cost <= best.fun * (1 + 1e-9)
        np.testing.assert_allclose(res.via_times, best.x, atol=1e-4)
        np.testing.assert_allclose(res.spline(res.via_times), vias, atol=1e-12)


def test_fig10a_via_time_curve_shape():
    """t1/(t1+t2) against d1/(d1+d2): near 0.5 over most of the range (Flash & Hogan Fig. 10A)."""
    start, goal = np.array([0.0, 0.0]), np.array([0.3, 0.0])
    fractions = np.linspace(0.05, 0.95, 19)
    ratios = np.array([optimal_via_time(start, [0.3 * f, 0.15], goal, 1.0) for f in fractions])
    assert np.all(np.diff(ratios) > 0)
    np.testing.assert_allclose(ratios + ratios[::-1], 1.0, atol=1e-9)
    middle = (fractions >= 0.1) & (fractions <= 0.9)
    assert np.all(np.abs(ratios[middle] - 0.5) < 0.08)
    # Much flatter than timing proportional to distance (slope 1) around the middle.
    centre_slope = (ratios[10] - ratios[8]) / (fractions[10] - fractions[8])
    assert 0.0 < centre_slope < 0.3
    # Only a via point very close to an end point moves the passage time far from 0.5.
    near = optimal_via_time(start, [0.3 * 0.03, 0.003], goal, 1.0)
    assert near < 0.3
    # Independent of the movement time for movements from and to rest.
    np.testing.assert_allclose(optimal_via_time(start, [0.1, 0.15], goal, 2.0) / 2.0,
                               optimal_via_time(start, [0.1, 0.15], goal, 1.0), rtol=1e-10)


# ---------------------------------------------------------------- joint space
def test_joint_trajectory_matches_kinematics_and_dynamics():
    arm = Arm(gravity=(0.0, 9.81), hand_force=Spring(70.0, (0.1, 0.2)))
    res = minimum_jerk([-0.15, 0.35], [0.2, 0.45], 0.6, via=[0.05, 0.5])
    jt = joint_trajectory(res, arm)
    np.testing.assert_allclose(arm.forward_kinematics(jt.q), res.position, atol=1e-13)
    np.testing.assert_allclose(arm.hand_velocity(jt.q, jt.qd), res.velocity, atol=1e-12)
    np.testing.assert_allclose(arm.hand_acceleration(jt.q, jt.qd, jt.qdd), res.acceleration,
                               atol=1e-10)
    np.testing.assert_allclose(jt.torque, arm.inverse_dynamics(jt.q, jt.qd, jt.qdd, jt.t))
    fd = np.gradient(jt.q, jt.t, axis=0, edge_order=2)
    np.testing.assert_allclose(fd[1:-1], jt.qd[1:-1], atol=1e-4)
    assert np.all((jt.q[:, 1] > 0) & (jt.q[:, 1] < np.pi))
    neg = joint_trajectory(res, arm, elbow='negative')
    assert np.all(neg.q[:, 1] < 0)
    np.testing.assert_allclose(arm.forward_kinematics(neg.q), res.position, atol=1e-13)


def test_joint_trajectory_keeps_theta_1_continuous_where_atan2_wraps():
    # The hand passes below-behind the shoulder: theta_1 crosses pi, where the inverse
    # kinematics wraps it to -pi.
    arm = Arm()
    res = minimum_jerk([-0.3, -0.1], [-0.05, -0.45], 0.6)
    assert np.max(np.abs(np.diff(arm.inverse_kinematics(res.position)[:, 0]))) > np.pi
    jt = joint_trajectory(res, arm)
    assert np.max(np.abs(np.diff(jt.q[:, 0]))) < 0.01
    assert jt.q[-1, 0] > np.pi
    np.testing.assert_allclose(arm.forward_kinematics(jt.q), res.position, atol=1e-13)
    np.testing.assert_allclose(jt.torque, arm.inverse_dynamics(jt.q, jt.qd, jt.qdd, jt.t))


def test_joint_trajectory_errors():
    arm = Arm()
    with pytest.raises(ValueError, match='unreachable'):
        joint_trajectory(minimum_jerk([0.1, 0.3], [0.5, 0.5], 1.0), arm)
    with pytest.raises(ValueError, match='dt=None'):
        joint_trajectory(minimum_jerk([0.1, 0.3], [0.2, 0.4], 1.0, dt=None), arm)
    with pytest.raises(ValueError, match='velocity'):
        joint_trajectory({'t': np.zeros(3), 'position': np.zeros((3, 2)),
                          'velocity': np.zeros((2, 2)), 'acceleration': np.zeros((3, 2))}, arm)


# ---------------------------------------------------------------- input validation
@pytest.mark.parametrize('kwargs, pattern', [
    (dict(duration=0.0), 'duration'),
    (dict(duration=-1.0), 'duration'),
    (dict(duration=np.nan), 'duration'),
    (dict(start=[np.nan, 0.0]), 'start'),
    (dict(goal=[0.1, 0.2, 0.3]), 'goal'),
    (dict(start_velocity=[0.0]), 'start_velocity'),
    (dict(goal_acceleration=[np.inf, 0]), 'goal_acceleration'),
    (dict(via=[[0.1, 0.2, 0.3]]), 'via'),
    (dict(via=[np.nan, 0.2]), 'via'),
    (dict(via=np.array(START)), 'via.*start'),
    (dict(via=np.array(GOAL)), 'via.*goal'),
    (dict(via=[VIA, VIA]), 'coincide'),
    (dict(via=VIA, via_times=[1.0]), 'via_times'),
    (dict(via=VIA, via_times=[0.0]), 'via_times'),
    (dict(via=[VIA, GOAL * 0], via_times=[0.6, 0.3]), 'via_times'),
    (dict(via=VIA, via_times=[0.2, 0.4]), 'via_times'),
    (dict(via=VIA, via_times=[np.nan]), 'via_times'),
    (dict(via_times=[0.5]), 'via_times'),
    (dict(dt=0.0), 'dt'),
    (dict(method='simplex', via=VIA), 'method'),
    (dict(method='appendix_c', via=[VIA, [0.0, 0.5]]), 'appendix_c'),
])
def test_minimum_jerk_validation(kwargs, pattern):
    args = dict(start=START, goal=GOAL, duration=1.0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=pattern):
        minimum_jerk(args.pop('start'), args.pop('goal'), args.pop('duration'), **args)


def test_non_convergence_warns_not_raises():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        res = minimum_jerk(START, GOAL, 1.0, via=[VIA, [0.0, 0.5]], maxiter=1, dt=None)
    assert not res.success and res.status == 1
    assert any(issubclass(w.category, RuntimeWarning) for w in caught)
