# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The free final posture of a redundant arm: its terminal conditions, guess and check.

When a hand goal is given to an arm with more joints than the hand needs (n > 2), the final
posture is not fixed: the minimum torque-change movement ends in whichever posture on the
goal's posture manifold {q : p(q) = p_goal} gives the least C_T. With the state X = (theta,
theta_dot, z) and costate psi of Uno et al. (1989) eq. 5.6, the terminal conditions at t_f
are (derivation in ``docs/redundant_arm.md``)::

    p(theta) - p_goal                                   = 0   (2)   the hand on the goal
    theta_dot                                           = 0   (n)   at rest
    z - g(theta)                                        = 0   (n)   holding torque
    psi_theta + G(theta)^T psi_z - J(theta)^T mu        = 0   (n)   transversality

with g the holding torque (gravity and hand spring; zero in the free horizontal plane),
G = dg/dtheta, J the hand Jacobian and mu (2) a free multiplier: 3n + 2 conditions for the
3n + 2 unknowns psi(0) and mu. The last line says that psi_theta + G^T psi_z, the final joint
costate including what the posture does to the holding torque, has no part along the
tangent of the posture manifold (the null space of J).

The residual function here is plain Python over arrays (the kernels' packed model,
:attr:`~mtc_planner.core.hamiltonian.KernelModel.packed`), compiled with numba when numba
is available, so both solver backends call the same code. The posture guess and the
independent check (:func:`transversality`) use :class:`~mtc_planner.core.arm.Arm`.
"""

from __future__ import annotations

import numpy as np

from mtc_planner.core import hamiltonian
from mtc_planner.core.arm import Arm

__all__ = ['posture_candidates', 'last_link_postures', 'posture_guess', 'terminal_residual',
           'tangent_basis', 'transversality', 'manifold_gradient', 'onto_goal']

# Relative central-difference step of the transversality row's derivative in theta (rad).
_FD_STEP = 1e-6
# Gauss-Newton iterations and hand tolerance of the posture guess (m).
_GUESS_ITER = 100
_GUESS_TOL = 1e-13
# Orientations of the last link tried for the guess, and samples of the proxy movement.
_CANDIDATES = 24
_PROXY_SAMPLES = 21


def _holding(q, n, prm, has_force, g, gmat):
    # Holding torque g(q) (n,) and its Jacobian G = dg/dq (n, n) of the kernels' model:
    # G_phi,j = beta_j g x e_j - L_j e'_j . F in absolute angles, g = T^T G_phi, and
    # G = T^T H T with H = dG_phi/dphi (module docstring of hamiltonian for the symbols).
    length = prm[n * n + n:n * n + 2 * n]
    beta = prm[n * n:n * n + n]
    o = n * n + 3 * n
    gx, gy = prm[o], prm[o + 1]
    kp = prm[o + 2:o + 6]
    anchor = prm[o + 6:o + 8]
    cp = np.empty(n)
    sp = np.empty(n)
    phi = 0.0
    px = 0.0
    py = 0.0
    for i in range(n):
        phi += q[i]
        cp[i] = np.cos(phi)
        sp[i] = np.sin(phi)
        px += length[i] * cp[i]
        py += length[i] * sp[i]
    fx = 0.0
    fy = 0.0
    if has_force:
        fx = kp[0] * (px - anchor[0]) + kp[1] * (py - anchor[1])
        fy = kp[2] * (px - anchor[0]) + kp[3] * (py - anchor[1])
    gphi = np.empty(n)
    hmat = np.empty((n, n))
    for j in range(n):
        gphi[j] = (beta[j] * (gx * sp[j] - gy * cp[j])
                   - length[j] * (-sp[j] * fx + cp[j] * fy))
        for k in range(n):
            hmat[j, k] = 0.0
            if has_force:
                # -L_j L_k e'_j . kp e'_k
                ax = kp[0] * -sp[k] + kp[1] * cp[k]
                ay = kp[2] * -sp[k] + kp[3] * cp[k]
                hmat[j, k] = -length[j] * length[k] * (-sp[j] * ax + cp[j] * ay)
        hmat[j, j] += (beta[j] * (gx * cp[j] + gy * sp[j])
                       + length[j] * (cp[j] * fx + sp[j] * fy))
    total = 0.0
    for i in range(n - 1, -1, -1):
        total += gphi[i]
        g[i] = total
    # Suffix sums over both indices: G_im = sum_{j >= i, k >= m} H_jk.
    for i in range(n - 1, -1, -1):
        for m in range(n - 1, -1, -1):
            acc = hmat[i, m]
            if i + 1 < n:
                acc += gmat[i + 1, m]
            if m + 1 < n:
                acc += gmat[i, m + 1]
            if i + 1 < n and m + 1 < n:
                acc -= gmat[i + 1, m + 1]
            gmat[i, m] = acc


def _transversal(q, psi_z, mu, n, prm, has_force, length, out):
    # out = G(q)^T psi_z - J(q)^T mu (n,).
    g = np.empty(n)
    gmat = np.empty((n, n))
    _holding(q, n, prm, has_force, g, gmat)
    phi = 0.0
    jx = np.empty(n)
    jy = np.empty(n)
    for i in range(n):
        phi += q[i]
        jx[i] = -length[i] * np.sin(phi)
        jy[i] = length[i] * np.cos(phi)
    for i in range(n - 2, -1, -1):
        jx[i] += jx[i + 1]
        jy[i] += jy[i + 1]
    for m in range(n):
        acc = -(jx[m] * mu[0] + jy[m] * mu[1])
        for i in range(n):
            acc += gmat[i, m] * psi_z[i]
        out[m] = acc


def terminal_residual(y, mu, hand, n, prm, has_force, jac_wanted, res, jac):
    """
    Evaluate the free-posture terminal conditions at a final augmented state.

    Parameters
    ----------
    y : ndarray, shape (6n + 1,) or longer
        Augmented state at t_f (:mod:`~mtc_planner.core.hamiltonian` layout).
    mu : ndarray, shape (2,)
        Hand multiplier of the transversality condition, (N m s) / m.
    hand : ndarray, shape (2,)
        Hand goal, m.
    n : int
        Number of joints.
    prm : ndarray
        The kernels' packed model.
    has_force : bool
        Whether the model has a (linear) hand force.
    jac_wanted : bool
        Whether to fill ``jac``.
    res : ndarray, shape (3n + 2,)
        Out: the residuals in the order of the module docstring.
    jac : ndarray, shape (3n + 2, 6n + 2)
        Out (if ``jac_wanted``): derivatives with respect to (Y[:6n], mu).

    """
    length = prm[n * n + n:n * n + 2 * n]
    q = y[0:n].copy()
    psi_z = y[5 * n:6 * n].copy()
    g = np.empty(n)
    gmat = np.empty((n, n))
    _holding(q, n, prm, has_force, g, gmat)
    phi = 0.0
    px = 0.0
    py = 0.0
    jx = np.empty(n)
    jy = np.empty(n)
    for i in range(n):
        phi += q[i]
        px += length[i] * np.cos(phi)
        py += length[i] * np.sin(phi)
        jx[i] = -length[i] * np.sin(phi)
        jy[i] = length[i] * np.cos(phi)
    for i in range(n - 2, -1, -1):
        jx[i] += jx[i + 1]
        jy[i] += jy[i + 1]
    res[0] = px - hand[0]
    res[1] = py - hand[1]
    trans = np.empty(n)
    _transversal(q, psi_z, mu, n, prm, has_force, length, trans)
    for i in range(n):
        res[2 + i] = y[n + i]
        res[2 + n + i] = y[2 * n + i] - g[i]
        res[2 + 2 * n + i] = y[3 * n + i] + trans[i]
    if not jac_wanted:
        return
    for r in range(3 * n + 2):
        for c in range(6 * n + 2):
            jac[r, c] = 0.0
    for i in range(n):
        jac[0, i] = jx[i]
        jac[1, i] = jy[i]
        jac[2 + i, n + i] = 1.0
        jac[2 + n + i, 2 * n + i] = 1.0
        jac[2 + 2 * n + i, 3 * n + i] = 1.0
        for m in range(n):
            jac[2 + n + i, m] = -gmat[i, m]
            jac[2 + 2 * n + i, 5 * n + m] = gmat[m, i]
        jac[2 + 2 * n + i, 6 * n] = -jx[i]
        jac[2 + 2 * n + i, 6 * n + 1] = -jy[i]
    # d(G^T psi_z - J^T mu)/dq by central differences (the third derivatives of g).
    tp = np.empty(n)
    tm = np.empty(n)
    for m in range(n):
        e = _FD_STEP * max(1.0, abs(q[m]))
        q[m] += e
        _transversal(q, psi_z, mu, n, prm, has_force, length, tp)
        q[m] -= 2.0 * e
        _transversal(q, psi_z, mu, n, prm, has_force, length, tm)
        q[m] += e
        for i in range(n):
            jac[2 + 2 * n + i, m] = (tp[i] - tm[i]) / (2.0 * e)


if hamiltonian.numba is not None:
    _njit = hamiltonian.numba.njit(cache=True, nogil=True, error_model='numpy')
    _holding = _njit(_holding)
    _transversal = _njit(_transversal)
    terminal_residual = _njit(terminal_residual)


def posture_candidates(arm: Arm, q0, hand, count: int = _CANDIDATES) -> np.ndarray:
    """
    Return postures that put the hand at ``hand``, over the last link's orientation.

    The last link's absolute angle runs over ``count`` values around the circle; the rest of
    the arm reaches the wrist point that leaves (by closed-form inverse kinematics with both
    elbow branches for three links, by :func:`_reach_newton` from ``q0`` for more). Angles
    are unwrapped to the nearest of ``q0``.

    Parameters
    ----------
    arm : Arm
        With n >= 3 joints.
    q0 : array_like, shape (n,)
        Start posture, rad.
    hand : array_like, shape (2,)
        Hand goal, m.
    count : int
        Orientations tried.

    Returns
    -------
    ndarray, shape (M, n)
        Joint angles, rad (M <= 2 count; unreachable wrist points are left out).

    """
    out = [q for phi in 2.0 * np.pi * np.arange(count) / count
           for q in last_link_postures(arm, q0, hand, phi)]
    return np.array(out).reshape(-1, arm.n)


def last_link_postures(arm: Arm, q0, hand, phi: float) -> list:
    """
    Return the postures (each (n,), rad) with the hand at ``hand`` and the last link at phi.

    phi is the last link's absolute angle, rad; the first n - 1 links reach the wrist point
    (both elbow branches for three links); angles unwrapped to the nearest of ``q0``.
    """
    q0 = np.asarray(q0, dtype=float)
    hand = np.asarray(hand, dtype=float)
    length = arm.effective_params.length
    wrist = hand - length[-1] * np.array([np.cos(phi), np.sin(phi)])
    out = []
    for q in _reach_proximal(arm, q0, wrist):
        q = np.append(q, phi - float(np.sum(q)))
        out.append(q0 + np.angle(np.exp(1j * (q - q0))))
    return out


def _reach_proximal(arm: Arm, q0, wrist):
    """Return postures (list of (n - 1,)) of the first n - 1 links reaching ``wrist``."""
    n = arm.n
    eff = arm.effective_params
    if n == 3:
        l1, l2 = eff.length[:2]
        r2 = float(wrist @ wrist)
        cos2 = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        if abs(cos2) >= 1.0:
            return []
        out = []
        for q2 in (np.arccos(cos2), -np.arccos(cos2)):
            q1 = (np.arctan2(wrist[1], wrist[0])
                  - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2)))
            out.append(np.array([q1, q2]))
        return out
    sub = Arm(type(eff)(mass=eff.mass[:-1], length=eff.length[:-1], com=eff.com[:-1],
                        inertia=eff.inertia[:-1], viscosity=eff.viscosity[:-1]))
    rmin, rmax = sub.reach
    if not rmin < float(np.hypot(*wrist)) < rmax:
        return []
    try:
        return [_reach_newton(sub, np.asarray(q0)[:-1], wrist)]
    except ValueError:
        return []


def _proxy_cost(arm: Arm, q0, postures, duration: float) -> np.ndarray:
    """
    Return C_T of the joint-space minimum-jerk movement from q0 to each posture (M,).

    The torques are the arm's inverse dynamics along the quintic; their rate by central
    differences on a coarse grid: a cheap ranking of the candidates, not the optimum.
    """
    s = np.linspace(0.0, 1.0, _PROXY_SAMPLES)
    shape = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
    dshape = (30 * s ** 2 - 60 * s ** 3 + 30 * s ** 4) / duration
    ddshape = (60 * s - 180 * s ** 2 + 120 * s ** 3) / duration ** 2
    d = postures - q0                                               # (M, n)
    q = q0 + shape[None, :, None] * d[:, None, :]
    qd = dshape[None, :, None] * d[:, None, :]
    qdd = ddshape[None, :, None] * d[:, None, :]
    m, k, n = q.shape
    z = arm.inverse_dynamics(q.reshape(-1, n), qd.reshape(-1, n), qdd.reshape(-1, n),
                             0.0).reshape(m, k, n)
    rate = np.gradient(z, duration * s, axis=1)
    return 0.5 * np.trapezoid(np.sum(rate * rate, axis=2), duration * s, axis=1)


def posture_guess(arm: Arm, q0, hand, duration: float = 1.0) -> np.ndarray:
    """
    Return a starting guess of the free final posture for a hand goal.

    Among :func:`posture_candidates`, the one whose joint-space minimum-jerk movement from
    ``q0`` in ``duration`` has the least torque change (:func:`_proxy_cost`); the free
    posture's C_T has several local minima (the wrist swung either way round), and this picks
    the basin. Without candidates, :func:`_reach_newton` from ``q0``.

    Parameters
    ----------
    arm : Arm
        The arm (n >= 3).
    q0 : array_like, shape (n,)
        Start posture, rad.
    hand : array_like, shape (2,)
        Hand goal, m.
    duration : float
        Movement time, s.

    Returns
    -------
    ndarray, shape (n,)
        Joint angles, rad.

    Raises
    ------
    ValueError
        When no posture puts the hand on ``hand``.

    """
    q0 = np.asarray(q0, dtype=float)
    cand = posture_candidates(arm, q0, hand)
    if not len(cand):
        return _reach_newton(arm, q0, hand)
    return cand[int(np.argmin(_proxy_cost(arm, q0, cand, duration)))]


def onto_goal(arm: Arm, q, hand) -> np.ndarray:
    """Return a posture near ``q`` (shape (n,), rad) with the hand at ``hand`` (m)."""
    return _reach_newton(arm, q, hand)


def _reach_newton(arm: Arm, q0, hand) -> np.ndarray:
    """
    Return a posture near ``q0`` that puts the hand at ``hand``.

    Newton steps on the hand position from ``q0``, each the smallest joint change in the
    inertia metric M(q0) (so the heavy proximal joints move least), bounded to 0.5 rad.
    Raises ValueError when the hand does not reach ``hand``.
    """
    q0 = np.asarray(q0, dtype=float)
    hand = np.asarray(hand, dtype=float)
    w_inv = np.linalg.inv(arm.inertia_matrix(q0))
    q = q0.copy()
    for _ in range(_GUESS_ITER):
        err = hand - arm.forward_kinematics(q)
        if np.max(np.abs(err)) < _GUESS_TOL:
            return q
        jac = arm.jacobian(q)
        step = w_inv @ jac.T @ np.linalg.solve(jac @ w_inv @ jac.T, err)
        q = q + min(1.0, 0.5 / max(float(np.max(np.abs(step))), 1e-300)) * step
    err = float(np.linalg.norm(hand - arm.forward_kinematics(q)))
    if err > 1e-9:
        raise ValueError(f'no posture found that reaches it (hand {err:.3g} m away after '
                         f'{_GUESS_ITER} steps)')
    return q


def tangent_basis(arm: Arm, q) -> np.ndarray:
    """Return an orthonormal basis (n, n - 2) of the null space of the hand Jacobian at q."""
    _, _, vt = np.linalg.svd(arm.jacobian(np.asarray(q, dtype=float)))
    return vt[2:].T


def transversality(arm: Arm, y_final, t_final: float = 0.0, step: float = 1e-6) -> np.ndarray:
    """
    Return the final joint costate's part along the posture manifold's tangent.

    An independent check of the solver's terminal condition: N^T (psi_theta + G^T psi_z)
    with N = :func:`tangent_basis` and G = dg/dtheta by central differences of
    :meth:`Arm.holding_torque`.

    Parameters
    ----------
    arm : Arm
        The arm of the solution.
    y_final : array_like, shape (6n + 1,)
        Augmented state at t_f (e.g. ``result.nodes.y[-1]``).
    t_final : float
        t_f, s (for a time-dependent hand force).
    step : float
        Difference step, rad.

    Returns
    -------
    ndarray, shape (n - 2,)
        In the costate's units (N m s / rad).

    """
    y = np.asarray(y_final, dtype=float)
    n = arm.n
    q, psi_theta, psi_z = y[:n], y[3 * n:4 * n], y[5 * n:6 * n]
    gmat = np.empty((n, n))
    for m in range(n):
        dq = np.zeros(n)
        dq[m] = step
        gmat[:, m] = (arm.holding_torque(q + dq, t_final)
                      - arm.holding_torque(q - dq, t_final)) / (2.0 * step)
    return tangent_basis(arm, q).T @ (psi_theta + gmat.T @ psi_z)


def manifold_gradient(arm: Arm, y_final, t_final: float = 0.0) -> np.ndarray:
    """
    Return the gradient of the fixed-posture C_T over the goal's posture manifold, (n,).

    With the final posture held fixed, the costate at t_f is the sensitivity of the optimal
    C_T to the final state, so along the manifold (dtheta = N a, dz = G dtheta) the C_T of
    the fixed-posture optimum changes at N N^T (psi_theta + G^T psi_z) per radian
    (:func:`transversality` in joint space; checked by finite differences in the tests).
    """
    y = np.asarray(y_final, dtype=float)
    return tangent_basis(arm, y[:arm.n]) @ transversality(arm, y, t_final)
