# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Initial guesses for the torque-change solvers, derived from the minimum-jerk movement.

No hand tuning: the guess is the minimum-jerk trajectory of the same movement (Flash & Hogan
1985, via :mod:`~mtc_planner.core.minjerk`) and the costate that would make it optimal.

* Reference joint trajectory. ``'joint'`` (the default): a minimum-jerk quintic spline in
  joint space through the via postures (any n). ``'hand'``: the minimum-jerk hand path mapped
  to joint space by inverse kinematics (two-link arms; qd = J^-1 v, qdd = J^-1 (a - Jdot qd)),
  which fails where the hand path leaves the workspace and has unbounded joint accelerations
  near the stretched arm; on the paper's movements it needs about as many Newton iterations
  as 'joint', and more in the vertical plane. Via passage times are the minimum-jerk optimal
  times in both.
* Costate. Along any trajectory, the optimality conditions of eq. 5.6 other than the last one
  determine the costate from the torque z(t) = inverse dynamics of the trajectory::

      psi_z = dz/dt,   psi_thetadot = -M d2z/dt2,
      psi_theta = -d(psi_thetadot)/dt + B lambda + T^T sigma(lambda),   lambda = -d2z/dt2,

  (the second from dpsi_z/dt = -M^-1 psi_thetadot, the third from the psi_thetadot equation;
  see :mod:`~mtc_planner.core.hamiltonian`). The time derivatives are taken by seven-point
  finite-difference stencils (one-sided at the ends of each phase, so that the jump of
  psi_theta at a via point is kept: its size gives the guess of the via multiplier nu from
  J^T nu = psi_theta(t_v+) - psi_theta(t_v-)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mtc_planner.core import hamiltonian
from mtc_planner.core.hamiltonian import idx, Kernels
from mtc_planner.core.minjerk import minimum_jerk, point_to_point_coefficients
from mtc_planner.core.problem import MovementProblem

__all__ = ['REFERENCES', 'SIDES', 'Reference', 'reference_trajectory', 'costate_along',
           'costate_on_mesh', 'via_jump_multiplier']

REFERENCES = ('joint', 'hand')

# Stencil spacing as a fraction of the movement time, s / s: small against the time scale of
# the movement, large enough that the third derivative is not swamped by round-off.
_STENCIL_FRACTION = 2e-3


def _fd_weights(offsets: np.ndarray, orders=(1, 2, 3)) -> np.ndarray:
    """Return finite-difference weights (len(orders), len(offsets)) for unit spacing."""
    k = offsets.size
    vander = offsets[None, :] ** np.arange(k)[:, None]
    out = []
    fact = 1.0
    for order in range(max(orders) + 1):
        if order:
            fact *= order
        if order in orders:
            rhs = np.zeros(k)
            rhs[order] = fact
            out.append(np.linalg.solve(vander, rhs))
    return np.array(out)


# Stencils by side code: 0 central, 1 forward (start of a phase), 2 backward (its end).
SIDES = {'central': 0, 'forward': 1, 'backward': 2}
_OFFSETS = np.stack([np.arange(-3.0, 4.0), np.arange(0.0, 7.0), np.arange(-6.0, 1.0)])
_WEIGHTS = np.stack([_fd_weights(off) for off in _OFFSETS])
_CENTRES = np.argmin(np.abs(_OFFSETS), axis=1)


@dataclass(frozen=True, eq=False)
class Reference:
    """
    A reference joint trajectory evaluable at any time, and its via passage times.

    Attributes
    ----------
    kind : str
        'hand' or 'joint' (see the module docstring).
    via_times : ndarray, shape (m,)
        Passage times of the via points, s.

    """

    kind: str
    via_times: np.ndarray
    _problem: MovementProblem
    _spline: object

    def __call__(self, t):
        """
        Return joint angles, velocities and accelerations at times ``t``.

        Parameters
        ----------
        t : ndarray, shape (N,)
            Times, s.

        Returns
        -------
        q, qd, qdd : ndarray, shape (N, n)
            rad, rad/s, rad/s^2.

        """
        t = np.asarray(t, dtype=float)
        if self.kind == 'joint':
            return tuple(_spline_eval(self._spline, t, nu) for nu in range(3))
        arm = self._problem.arm
        pos, vel, acc = (self._spline(t, nu) for nu in range(3))
        q = arm.inverse_kinematics(pos, elbow=self._problem.elbow)
        # IK returns theta_1 in (-pi, pi]; keep it on the start's branch.
        q0 = self._problem.q0[0]
        q[:, 0] = q0 + np.angle(np.exp(1j * (q[:, 0] - q0)))
        jac = arm.jacobian(q)
        qd = np.linalg.solve(jac, vel[..., None])[..., 0]
        bias = np.einsum('nij,nj->ni', arm.jacobian_dot(q, qd), qd)
        qdd = np.linalg.solve(jac, (acc - bias)[..., None])[..., 0]
        return q, qd, qdd


def _joint_spline(c: np.ndarray, knots: np.ndarray, via: np.ndarray, duration: float):
    """
    Return the joint-space minimum-jerk spline through via postures at given knots.

    Same construction as :mod:`~mtc_planner.core.minjerk` (quintic plus truncated fifth
    powers), in any dimension d: ``c`` (6, d) point-to-point coefficients, ``knots`` (m,)
    normalised passage times, ``via`` (m, d) postures.
    """
    m = knots.size
    if m == 0:
        return c, knots, np.zeros((0, c.shape[1])), duration
    s = knots[:, None] ** np.arange(6)
    resid = via - s @ c
    tail = 1.0 - knots
    a = np.zeros((3 + m, 3 + m))
    a[0, :3] = (1.0, 1.0, 1.0)
    a[1, :3] = (3.0, 4.0, 5.0)
    a[2, :3] = (6.0, 12.0, 20.0)
    a[0, 3:] = tail ** 5 / 120.0
    a[1, 3:] = tail ** 4 / 24.0
    a[2, 3:] = tail ** 3 / 6.0
    a[3:, 0] = knots ** 3
    a[3:, 1] = knots ** 4
    a[3:, 2] = knots ** 5
    a[3:, 3:] = np.maximum(knots[:, None] - knots[None, :], 0.0) ** 5 / 120.0
    rhs = np.zeros((3 + m, c.shape[1]))
    rhs[3:] = resid
    sol = np.linalg.solve(a, rhs)
    total = c.copy()
    total[3:] += sol[:3]
    return total, knots, sol[3:], duration


_FACT = np.array([1.0, 1.0, 2.0, 6.0, 24.0, 120.0])


def _spline_eval(spline, t: np.ndarray, nu: int) -> np.ndarray:
    """Evaluate the nu-th time derivative of a :func:`_joint_spline` at ``t`` (N,)."""
    coeff, knots, jumps, duration = spline
    s = t / duration
    j = np.arange(nu, 6)
    cn = coeff[nu:] * (_FACT[j] / _FACT[j - nu])[:, None]
    out = (s[:, None] ** (j - nu)) @ cn
    if knots.size:
        out = out + (np.maximum(s[:, None] - knots, 0.0) ** (5 - nu) / _FACT[5 - nu]) @ jumps
    return out / duration ** nu


def _via_postures(problem: MovementProblem, via_times: np.ndarray) -> np.ndarray:
    """Return joint postures at the via points, shape (m, n)."""
    arm = problem.arm
    if problem.n_via == 0:
        return np.zeros((0, problem.n))
    if problem.n == 2:
        q = arm.inverse_kinematics(problem.via, elbow=problem.elbow)
        q[:, 0] = problem.q0[0] + np.angle(np.exp(1j * (q[:, 0] - problem.q0[0])))
        return q
    # Redundant arm: Gauss-Newton on the hand position from the posture interpolated in
    # time, minimum-norm steps (the IK has no closed form).
    s = (via_times / problem.duration)[:, None]
    q = problem.q0 + (problem.qf - problem.q0) * (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5)
    for _ in range(50):
        err = problem.via - arm.forward_kinematics(q)
        if np.max(np.abs(err)) < 1e-12:
            break
        q = q + np.einsum('kij,kj->ki', np.linalg.pinv(arm.jacobian(q)), err)
    return q


def reference_trajectory(problem: MovementProblem, kind: str = 'joint') -> Reference:
    """
    Return the minimum-jerk reference of ``problem`` in joint space.

    Parameters
    ----------
    problem : MovementProblem
        The movement.
    kind : {'joint', 'hand'}
        See the module docstring.

    Returns
    -------
    Reference

    """
    if kind not in REFERENCES:
        raise ValueError(f'reference must be one of {REFERENCES}, got {kind!r}')
    T = problem.duration
    # From a moving start the references leave with the start's velocity and acceleration
    # (hand: J qd_0 and J qdd_0 + Jdot qd_0), so that their torque at t = 0 is z_0.
    moving = {} if problem.at_rest else {
        'start_velocity': problem.hand_start_velocity,
        'start_acceleration': problem.hand_start_acceleration}
    if kind == 'hand' or problem.n_via:
        hand = minimum_jerk(problem.hand_start, problem.hand_goal, T,
                            via=problem.via if problem.n_via else None, dt=None, **moving)
        via_times = np.array(hand.via_times, dtype=float)
    else:
        via_times = np.zeros(0)
    if kind == 'hand':
        if problem.n != 2:
            raise ValueError(f"reference 'hand' needs a two-link arm, this one has n={problem.n}")
        return Reference('hand', via_times, problem, hand.spline)
    # The rest-to-rest quintic (Flash & Hogan eq. 2) in joint space, or from a moving start
    # the quintic leaving with its velocity and acceleration.
    if problem.at_rest:
        c = np.zeros((6, problem.n))
        d = problem.qf - problem.q0
        c[0], c[3], c[4], c[5] = problem.q0, 10.0 * d, -15.0 * d, 6.0 * d
    else:
        c = point_to_point_coefficients(problem.q0, problem.qf, T, problem.qd0, problem.qdd0)
    spline = _joint_spline(c, via_times / T, _via_postures(problem, via_times), T)
    return Reference('joint', via_times, problem, spline)


def costate_along(problem: MovementProblem, reference: Reference, kernels: Kernels,
                  times: np.ndarray, sides: np.ndarray) -> np.ndarray:
    """
    Return augmented states Y = (X, psi, 0) consistent with the reference at ``times``.

    Parameters
    ----------
    problem : MovementProblem
        The movement.
    reference : Reference
        Its reference trajectory.
    kernels : Kernels
        Evaluates the costate field (for the B lambda + T^T sigma term).
    times : ndarray, shape (K,)
        Times, s.
    sides : ndarray of int, shape (K,)
        Side of each finite-difference stencil, :data:`SIDES` codes: central, forward (first
        node of a phase) or backward (last node of a phase).

    Returns
    -------
    ndarray, shape (K, 6n + 1)

    """
    arm, n = problem.arm, problem.n
    delta = _STENCIL_FRACTION * problem.duration
    sides = np.asarray(sides, dtype=int)
    offsets = _OFFSETS[sides]                                       # (K, 7)
    weights = _WEIGHTS[sides]                                       # (K, 3, 7)
    tt = (np.asarray(times, dtype=float)[:, None] + delta * offsets).ravel()
    centre = _CENTRES[sides]
    if kernels.backend == 'numba' and reference.kind == 'joint':
        coeff, knots, jumps, duration = reference._spline
        q, qd, qdd = (np.empty((tt.size, n)) for _ in range(3))
        _spline_nb(coeff, knots, jumps, duration, tt, q, qd, qdd)
    else:
        q, qd, qdd = reference(tt)
    if kernels.backend == 'numba':
        y = np.zeros((len(times), 6 * n + 1))
        _costate_nb(np.ascontiguousarray(q), np.ascontiguousarray(qd),
                    np.ascontiguousarray(qdd), np.ascontiguousarray(weights), centre, delta, n,
                    kernels.model.packed, kernels.model.has_force, y)
        return y
    z, mass = kernels.inverse_dynamics(arm, tt, q, qd, qdd)
    z = z.reshape(len(times), 7, n)
    mass = mass.reshape(len(times), 7, n, n)
    dz = np.einsum('kdj,kjn->kdn', weights, z) / (delta ** np.arange(1, 4))[None, :, None]
    dmass = np.einsum('kj,kjab->kab', weights[:, 0], mass) / delta
    pick = np.arange(len(times))
    m0 = mass[pick, centre]
    y = np.zeros((len(times), 6 * n + 1))
    y[:, idx.theta(n)] = q.reshape(len(times), 7, n)[pick, centre]
    y[:, idx.theta_dot(n)] = qd.reshape(len(times), 7, n)[pick, centre]
    y[:, idx.z(n)] = z[pick, centre]
    y[:, idx.psi_z(n)] = dz[:, 0]
    y[:, idx.psi_theta_dot(n)] = -np.einsum('kab,kb->ka', m0, dz[:, 1])
    dpsi_w = -(np.einsum('kab,kb->ka', dmass, dz[:, 1]) + np.einsum('kab,kb->ka', m0, dz[:, 2]))
    field = kernels.rhs(np.asarray(times, dtype=float), y)[:, idx.psi_theta_dot(n)]
    y[:, idx.psi_theta(n)] = -dpsi_w + field
    return y


def costate_on_mesh(problem: MovementProblem, reference: Reference, kernels: Kernels,
                    bounds: np.ndarray, phase_steps: np.ndarray):
    """
    Return :func:`costate_along` at every step node of a phase mesh, and each phase's first row.

    Parameters
    ----------
    problem, reference, kernels
        As :func:`costate_along`.
    bounds : ndarray, shape (m + 2,)
        Phase boundaries (0, via times, t_f), s.
    phase_steps : ndarray of int, shape (m + 1,)
        Steps per phase; a phase of k steps has k + 1 nodes, the first with a forward and
        the last with a backward stencil.

    Returns
    -------
    y : ndarray, shape (sum(phase_steps + 1), 6n + 1)
    first : ndarray of int, shape (m + 1,)

    """
    phase_steps = np.asarray(phase_steps, dtype=np.int64)
    count = phase_steps + 1
    first = np.cumsum(count) - count
    if kernels.backend == 'numba' and reference.kind == 'joint':
        # One compiled call: this runs on every request.
        coeff, knots, jumps, duration = reference._spline
        y = np.empty((int(count.sum()), 6 * problem.n + 1))
        _mesh_costate_nb(coeff, knots, jumps, duration, np.ascontiguousarray(bounds, float),
                         phase_steps, _STENCIL_FRACTION * problem.duration, _OFFSETS,
                         _WEIGHTS, _CENTRES, problem.n, kernels.model.packed,
                         kernels.model.has_force, y)
        return y, first
    phase = np.repeat(np.arange(phase_steps.size), count)
    frac = (np.arange(phase.size) - first[phase]) / phase_steps[phase]
    times = bounds[phase] + (bounds[phase + 1] - bounds[phase]) * frac
    sides = np.full(phase.size, SIDES['central'])
    sides[first] = SIDES['forward']
    sides[first + phase_steps] = SIDES['backward']
    return costate_along(problem, reference, kernels, times, sides), first


def via_jump_multiplier(arm, q: np.ndarray, jump: np.ndarray) -> np.ndarray:
    """
    Return the least-squares nu with J(q)^T nu = jump (the via multiplier guess), shape (2,).

    Parameters
    ----------
    arm : Arm
        The arm model.
    q : ndarray, shape (n,)
        Posture at the via point, rad.
    jump : ndarray, shape (n,)
        psi_theta(t_v+) - psi_theta(t_v-).

    """
    return np.linalg.lstsq(arm.jacobian(q).T, jump, rcond=None)[0]


if hamiltonian.numba is not None:
    @hamiltonian.numba.njit(cache=True, nogil=True, error_model='numpy')
    def _costate_nb(q, qd, qdd, weights, centre, delta, n, prm, has_force, y):
        # costate_along for the numba backend: the same formulas, one stencil at a time.
        rows = weights.shape[0]
        pts = weights.shape[2]
        z = np.empty((pts, n))
        mass = np.empty((pts, n, n))
        der = np.empty(6 * n + 1)
        ws = np.empty(13 * n + 3 * n * n)
        for k in range(rows):
            base = k * pts
            hamiltonian._inverse_dynamics_nb(q[base:base + pts], qd[base:base + pts],
                                             qdd[base:base + pts], n, prm, has_force, z, mass)
            c = base + centre[k]
            for i in range(6 * n + 1):
                y[k, i] = 0.0
            dz1 = np.zeros(n)
            dz2 = np.zeros(n)
            dz3 = np.zeros(n)
            dm = np.zeros((n, n))
            for j in range(pts):
                for i in range(n):
                    dz1[i] += weights[k, 0, j] * z[j, i]
                    dz2[i] += weights[k, 1, j] * z[j, i]
                    dz3[i] += weights[k, 2, j] * z[j, i]
                    for c2 in range(n):
                        dm[i, c2] += weights[k, 0, j] * mass[j, i, c2]
            m0 = mass[centre[k]]
            for i in range(n):
                dz1[i] /= delta
                dz2[i] /= delta * delta
                dz3[i] /= delta * delta * delta
                y[k, i] = q[c, i]
                y[k, n + i] = qd[c, i]
                y[k, 2 * n + i] = z[centre[k], i]
                y[k, 5 * n + i] = dz1[i]
            dpsi_w = np.zeros(n)
            for i in range(n):
                acc = 0.0
                for c2 in range(n):
                    acc += m0[i, c2] * dz2[c2]
                    dpsi_w[i] -= dm[i, c2] / delta * dz2[c2] + m0[i, c2] * dz3[c2]
                y[k, 4 * n + i] = -acc
            hamiltonian._rhs_any(y[k], der, 0, n, prm, has_force, ws)
            for i in range(n):
                y[k, 3 * n + i] = -dpsi_w[i] + der[4 * n + i]

    @hamiltonian.numba.njit(cache=True, nogil=True, error_model='numpy')
    def _spline_nb(coeff, knots, jumps, duration, t, q, qd, qdd):
        # _spline_eval for nu = 0, 1, 2 at once.
        n = coeff.shape[1]
        for r in range(t.size):
            s = t[r] / duration
            for i in range(n):
                v0 = 0.0
                v1 = 0.0
                v2 = 0.0
                p = 1.0
                for j in range(6):
                    v0 += coeff[j, i] * p
                    if j + 1 < 6:
                        v1 += (j + 1) * coeff[j + 1, i] * p
                    if j + 2 < 6:
                        v2 += (j + 2) * (j + 1) * coeff[j + 2, i] * p
                    p *= s
                for k in range(knots.size):
                    x = s - knots[k]
                    if x > 0.0:
                        x2 = x * x
                        v0 += jumps[k, i] * x2 * x2 * x / 120.0
                        v1 += jumps[k, i] * x2 * x2 / 24.0
                        v2 += jumps[k, i] * x2 * x / 6.0
                q[r, i] = v0
                qd[r, i] = v1 / duration
                qdd[r, i] = v2 / (duration * duration)

    @hamiltonian.numba.njit(cache=True, nogil=True, error_model='numpy')
    def _mesh_costate_nb(coeff, knots, jumps, duration, bounds, phase_steps, delta, offsets,
                         weights, centres, n, prm, has_force, y):
        # costate_on_mesh: the node times and stencil sides of every phase, the spline at
        # the stencil points, then _costate_nb.
        rows = y.shape[0]
        pts = offsets.shape[1]
        tt = np.empty(rows * pts)
        side = np.empty(rows, dtype=np.int64)
        r = 0
        for p in range(phase_steps.size):
            m = phase_steps[p]
            for j in range(m + 1):
                t = bounds[p] + (bounds[p + 1] - bounds[p]) * j / m
                sd = 1 if j == 0 else (2 if j == m else 0)
                side[r] = sd
                for e in range(pts):
                    tt[r * pts + e] = t + delta * offsets[sd, e]
                r += 1
        q = np.empty((tt.size, n))
        qd = np.empty((tt.size, n))
        qdd = np.empty((tt.size, n))
        _spline_nb(coeff, knots, jumps, duration, tt, q, qd, qdd)
        w = np.empty((rows, weights.shape[1], pts))
        centre = np.empty(rows, dtype=np.int64)
        for k in range(rows):
            centre[k] = centres[side[k]]
            for a in range(weights.shape[1]):
                for e in range(pts):
                    w[k, a, e] = weights[side[k], a, e]
        _costate_nb(q, qd, qdd, w, centre, delta, n, prm, has_force, y)
