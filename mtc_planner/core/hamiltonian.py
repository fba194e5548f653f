# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The state-costate (Euler-Lagrange) system of the minimum torque-change model, integrated.

Uno, Kawato & Suzuki (1989) eq. 5.6: with X = (theta, theta_dot, z) (rad, rad/s, N m),
u = dz/dt (N m/s) and the costate psi (3n) in the paper's sign convention,

    dX/dt   = f(X, u),
    dpsi/dt = -(df/dX)^T psi,
    u       = psi_z.

This module evaluates that vector field and integrates it with fixed-step explicit Runge-Kutta
schemes (:mod:`~mtc_planner.core.tableaus`) for many initial values at once (a *batch*),
which is all that both torque-change solvers need. Two interchangeable backends compute the
same numbers: numba-compiled loops (used when numba is importable and the hand force is
linear, e.g. a :class:`~mtc_planner.core.forces.Spring`; compiled code is cached on disk) and
vectorised numpy (any hand force, including time-dependent ones).

Augmented state ``Y``, shape (6n + 1,) (named slices in :class:`idx`)::

    Y = (theta, theta_dot, z, psi_theta, psi_thetadot, psi_z, c),   dc/dt = |psi_z|^2 / 2,

so that the last component accumulates the criterion C_T of eq. 5.5 (N^2 m^2 / s).

Derivation of the costate field. In absolute link angles phi = T theta (T lower-triangular
ones, as in :mod:`~mtc_planner.core.arm`) the torque is z = T^T G + B theta_dot with
``G(phi, phid, phidd) = D(phi) phidd + S(phi) phid^2 + dV/dphi - Q_F``, where
``D_jk = c_jk cos(phi_j - phi_k)``, ``S_jk = c_jk sin(phi_j - phi_k)``, V the gravity
potential, ``Q_F,j = L_j e'(phi_j) . F`` the generalised hand force, e(a) = (cos a, sin a)
and e' its derivative. With theta_ddot = M^-1 (z - B theta_dot - T^T N), N = G - D phidd, the
adjoint products in dpsi/dt reduce, with lambda = M^-1 psi_thetadot and Lambda = T lambda, to::

    dpsi_theta/dt    =  T^T s,                s_m = Lambda . dG/dphi_m       (phidd fixed)
    dpsi_thetadot/dt = -psi_theta + B lambda + T^T sigma,   sigma_m = Lambda . dN/dphid_m
    dpsi_z/dt        = -lambda,

with the closed forms (W = sum_j Lambda_j L_j e'(phi_j); a linear hand force
F = K_p (p - p_a) + K_v v at hand position p and velocity v; beta, g as in the arm module)::

    s_m = -Lambda_m (S phidd)_m + phidd_m (S^T Lambda)_m + Lambda_m (D phid^2)_m
          - phid_m^2 (D Lambda)_m + Lambda_m beta_m g . e_m
          + Lambda_m L_m e_m . F - L_m W . (K_p e'_m - phid_m K_v e_m),
    sigma_m = 2 phid_m (S^T Lambda)_m - L_m W . (K_v e'_m).

For a general hand force the numpy backend uses the force's Jacobians dF/dp and dF/dv at each
point in place of K_p and K_v. The tests compare this field with ``-(df/dX)^T psi`` built from
:meth:`~mtc_planner.core.arm.Arm.state_jacobian`, for both backends.
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
import os
from typing import Optional

import numpy as np

from mtc_planner.core.arm import Arm
from mtc_planner.core.forces import Spring
from mtc_planner.core.tableaus import Tableau

try:  # numba is optional: the numpy backend computes the same numbers without it.
    import numba
except ImportError:  # pragma: no cover - exercised where numba is not installed
    numba = None

__all__ = ['HAVE_NUMBA', 'BACKENDS', 'KernelModel', 'Kernels', 'make_kernels', 'state_size',
           'idx', 'rhs_numpy']

# MTC_PLANNER_NO_NUMBA=1 hides numba, so the numpy fallback can be measured and tested.
HAVE_NUMBA = numba is not None and os.environ.get('MTC_PLANNER_NO_NUMBA', '') in ('', '0')
BACKENDS = ('auto', 'numba', 'numpy')


def state_size(n: int) -> int:
    """Return the length 6n + 1 of the augmented state Y for an n-joint arm."""
    return 6 * n + 1


class idx:  # noqa: N801 - a namespace of index helpers
    """Named slices into the augmented state Y (``idx.theta(n)`` and so on)."""

    @staticmethod
    def theta(n):
        """Return the slice of the joint angles theta, rad."""
        return slice(0, n)

    @staticmethod
    def theta_dot(n):
        """Return the slice of the joint velocities, rad/s."""
        return slice(n, 2 * n)

    @staticmethod
    def z(n):
        """Return the slice of the joint torques z, N m."""
        return slice(2 * n, 3 * n)

    @staticmethod
    def x(n):
        """Return the slice of the state X = (theta, theta_dot, z)."""
        return slice(0, 3 * n)

    @staticmethod
    def psi(n):
        """Return the slice of the costate (3n components)."""
        return slice(3 * n, 6 * n)

    @staticmethod
    def psi_theta(n):
        """Return the slice of psi_theta."""
        return slice(3 * n, 4 * n)

    @staticmethod
    def psi_theta_dot(n):
        """Return the slice of psi_thetadot."""
        return slice(4 * n, 5 * n)

    @staticmethod
    def psi_z(n):
        """Return the slice of the costate of z, equal to the torque rate u, N m/s."""
        return slice(5 * n, 6 * n)

    @staticmethod
    def state_costate(n):
        """Return the slice of the state and costate (everything but the cost)."""
        return slice(0, 6 * n)

    @staticmethod
    def cost(n):
        """Return the index of the accumulated cost c."""
        return 6 * n


@dataclass(frozen=True, eq=False)
class KernelModel:
    """
    Constant coefficients of the arm's dynamics in the kernels' absolute-angle form.

    Attributes
    ----------
    n : int
        Number of joints.
    c : ndarray, shape (n, n)
        Lagrangian coefficients c_jk, kg m^2 (payload folded in).
    beta : ndarray, shape (n,)
        First mass moments beta_j of links j..n about joint j, kg m.
    length : ndarray, shape (n,)
        Link lengths, m.
    visc : ndarray, shape (n,)
        Joint viscosities, N m s/rad.
    gravity : ndarray, shape (2,)
        Gravity plane vector, m/s^2.
    kp, kv : ndarray, shape (2, 2)
        Linear hand force F = kp (p - anchor) + kv v, N/m and N s/m (zero without one).
    anchor : ndarray, shape (2,)
        Anchor of the linear hand force, m.
    force : HandForce or None
        The arm's hand force when it is not a linear one (numpy backend only), else None.
    has_force : bool
        Whether any hand force acts.
    packed : ndarray
        ``(c, beta, length, visc, gravity, kp, anchor, kv)`` flattened, for the numba kernels.

    """

    n: int
    c: np.ndarray
    beta: np.ndarray
    length: np.ndarray
    visc: np.ndarray
    gravity: np.ndarray
    kp: np.ndarray
    kv: np.ndarray
    anchor: np.ndarray
    force: Optional[object]
    has_force: bool
    packed: np.ndarray

    @classmethod
    def from_arm(cls, arm: Arm) -> 'KernelModel':
        """
        Build the coefficients from an :class:`~mtc_planner.core.arm.Arm`.

        They follow the derivation in :mod:`mtc_planner.core.arm` (which keeps its own
        copies private); the tests compare the resulting dynamics with the arm's.
        """
        eff = arm.effective_params
        n = eff.n
        tail = np.concatenate([np.cumsum(eff.mass[::-1])[::-1][1:], [0.0]])
        beta = eff.mass * eff.com + eff.length * tail
        j = np.arange(n)
        lo, hi = np.minimum.outer(j, j), np.maximum.outer(j, j)
        c = eff.length[lo] * beta[hi]
        c[j, j] = eff.inertia + eff.length ** 2 * tail
        kp, kv, anchor = np.zeros((2, 2)), np.zeros((2, 2)), np.zeros(2)
        hf = arm.hand_force
        general = None
        if isinstance(hf, Spring):
            kp = -hf.stiffness * np.eye(2)
            anchor = np.array(hf.anchor, dtype=float)
        elif hf is not None:
            general = hf
        gravity = np.array(arm.gravity, dtype=float)
        length, visc = eff.length.copy(), eff.viscosity.copy()
        packed = np.concatenate([c.ravel(), beta, length, visc, gravity, kp.ravel(), anchor,
                                 kv.ravel()])
        return cls(n=n, c=c, beta=beta, length=length, visc=visc, gravity=gravity, kp=kp,
                   kv=kv, anchor=anchor, force=general, has_force=hf is not None,
                   packed=packed)

    @property
    def linear(self) -> bool:
        """Return True when the hand force is absent or a linear spring (numba runs it)."""
        return self.force is None


# ===================================================================== numpy backend
def rhs_numpy(model: KernelModel, t, y):
    """
    Return dY/dt for a batch of augmented states (numpy backend).

    The arithmetic runs on columns of shape (B,) with Python loops over the n joints: for the
    small n of arms this costs fewer numpy calls than (B, n, n) einsums.

    Parameters
    ----------
    model : KernelModel
        Arm coefficients.
    t : ndarray, shape (B,)
        Times, s (only time-dependent hand forces use them).
    y : ndarray, shape (B, 6n + 1)
        Augmented states.

    Returns
    -------
    ndarray, shape (B, 6n + 1)

    """
    n = model.n
    if n == 2 and model.force is None:
        return np.ascontiguousarray(_two_link_columns(model, np.ascontiguousarray(y.T)).T)
    rng = range(n)
    c, beta, length, visc = model.c, model.beta, model.length, model.visc
    gx, gy = model.gravity
    th = [y[:, i] for i in rng]
    phi, phid = [th[0]], [y[:, n]]
    for i in range(1, n):
        phi.append(phi[-1] + th[i])
        phid.append(phid[-1] + y[:, n + i])
    cp = [np.cos(p) for p in phi]
    sp = [np.sin(p) for p in phi]
    phid2 = [p * p for p in phid]
    # D (symmetric, D_jj = c_jj) and S (antisymmetric, S_jj = 0) as nested lists of columns.
    d = [[c[j, j] if j == k else None for k in rng] for j in rng]
    s = [[0.0] * n for _ in rng]
    for j in rng:
        for k in range(j + 1, n):
            d[j][k] = d[k][j] = c[j, k] * (cp[j] * cp[k] + sp[j] * sp[k])
            s[j][k] = c[j, k] * (sp[j] * cp[k] - cp[j] * sp[k])
            s[k][j] = -s[j][k]
    nv = [beta[j] * (gx * sp[j] - gy * cp[j]) + sum(s[j][k] * phid2[k] for k in rng if k != j)
          for j in rng]
    if model.has_force:
        p = np.stack([sum(length[i] * cp[i] for i in rng), sum(length[i] * sp[i] for i in rng)],
                     axis=1)
        v = np.stack([-sum(length[i] * phid[i] * sp[i] for i in rng),
                      sum(length[i] * phid[i] * cp[i] for i in rng)], axis=1)
        if model.force is None:
            force = (p - model.anchor) @ model.kp.T + v @ model.kv.T
            kp = np.broadcast_to(model.kp, (y.shape[0], 2, 2))
            kv = np.broadcast_to(model.kv, (y.shape[0], 2, 2))
        else:
            force = np.asarray(model.force.force(p, v, t), dtype=float)
            kp, kv = model.force.jacobians(p, v, t)
            kp, kv = np.asarray(kp, dtype=float), np.asarray(kv, dtype=float)
        fx, fy = force[:, 0], force[:, 1]
        nv = [nv[j] - length[j] * (cp[j] * fy - sp[j] * fx) for j in rng]
    # r = z - B theta_dot - T^T N and M = T^T D T (reversed cumulative sums).
    tail = [None] * n
    run = 0.0
    for i in reversed(rng):
        run = run + nv[i]
        tail[i] = run
    r = [y[:, 2 * n + i] - visc[i] * y[:, n + i] - tail[i] for i in rng]
    rows = [[None] * n for _ in rng]
    for a in rng:
        run = 0.0
        for b in reversed(rng):
            run = run + d[a][b]
            rows[a][b] = run
    m = [[None] * n for _ in rng]
    for b in rng:
        run = 0.0
        for a in reversed(rng):
            run = run + rows[a][b]
            m[a][b] = run
    pom = [y[:, 4 * n + i] for i in rng]
    if n == 2:
        det = m[0][0] * m[1][1] - m[0][1] * m[0][1]
        acc = [(m[1][1] * r[0] - m[0][1] * r[1]) / det, (m[0][0] * r[1] - m[0][1] * r[0]) / det]
        lam = [(m[1][1] * pom[0] - m[0][1] * pom[1]) / det,
               (m[0][0] * pom[1] - m[0][1] * pom[0]) / det]
    else:
        mat = np.stack([np.stack(np.broadcast_arrays(*row, r[0]), axis=-1)[..., :n]
                        for row in m], axis=-2)
        sol = np.linalg.solve(mat, np.stack([np.stack(r, axis=1), np.stack(pom, axis=1)],
                                            axis=2))
        acc = [sol[:, i, 0] for i in rng]
        lam = [sol[:, i, 1] for i in rng]
    phidd, big = [acc[0]], [lam[0]]
    for i in range(1, n):
        phidd.append(phidd[-1] + acc[i])
        big.append(big[-1] + lam[i])
    st_lam = [sum(s[j][mm] * big[j] for j in rng if j != mm) for mm in rng]
    d_lam = [sum(d[j][mm] * big[j] for j in rng) for mm in rng]
    s_phidd = [sum(s[mm][j] * phidd[j] for j in rng if j != mm) for mm in rng]
    d_phid2 = [sum(d[mm][j] * phid2[j] for j in rng) for mm in rng]
    s_term = [-big[k] * s_phidd[k] + phidd[k] * st_lam[k] + big[k] * d_phid2[k]
              - phid2[k] * d_lam[k] + big[k] * beta[k] * (gx * cp[k] + gy * sp[k]) for k in rng]
    sigma = [2.0 * phid[k] * st_lam[k] for k in rng]
    if model.has_force:
        wx = -sum(big[j] * length[j] * sp[j] for j in rng)
        wy = sum(big[j] * length[j] * cp[j] for j in rng)
        # W^T K for K = kp, kv (row vectors), then projections on e_m and e'_m.
        wkp0, wkp1 = wx * kp[:, 0, 0] + wy * kp[:, 1, 0], wx * kp[:, 0, 1] + wy * kp[:, 1, 1]
        wkv0, wkv1 = wx * kv[:, 0, 0] + wy * kv[:, 1, 0], wx * kv[:, 0, 1] + wy * kv[:, 1, 1]
        for k in rng:
            s_term[k] = (s_term[k] + big[k] * length[k] * (cp[k] * fx + sp[k] * fy)
                         - length[k] * ((cp[k] * wkp1 - sp[k] * wkp0)
                                        - phid[k] * (cp[k] * wkv0 + sp[k] * wkv1)))
            sigma[k] = sigma[k] - length[k] * (cp[k] * wkv1 - sp[k] * wkv0)
    out = np.empty_like(y)
    out[:, :n] = y[:, n:2 * n]
    out[:, 2 * n:3 * n] = y[:, 5 * n:6 * n]
    run_s, run_g = 0.0, 0.0
    for i in reversed(rng):
        run_s = run_s + s_term[i]
        run_g = run_g + sigma[i]
        out[:, n + i] = acc[i]
        out[:, 3 * n + i] = run_s
        out[:, 4 * n + i] = -y[:, 3 * n + i] + visc[i] * lam[i] + run_g
        out[:, 5 * n + i] = -lam[i]
    pz = y[:, 5 * n:6 * n]
    out[:, 6 * n] = 0.5 * np.einsum('bi,bi->b', pz, pz)
    return out


@functools.lru_cache(maxsize=64)
def _two_link_constants(model: KernelModel):
    """Return the two-link field's coefficients as Python floats (cheap numpy scalars)."""
    (c00, c01, _, c11, beta0, beta1, len0, len1, visc0, visc1, gx, gy,
     *spring) = (float(v) for v in model.packed)
    kp, anchor, kv = np.reshape(spring[:4], (2, 2)), np.array(spring[4:6]), \
        np.reshape(spring[6:], (2, 2))
    return {'c00': c00, 'c01': c01, 'c11': c11, 'csum': c00 + c11, 'visc0': visc0,
            'visc1': visc1, 'len0': len0, 'len1': len1,
            'gravity': (gx != 0.0 or gy != 0.0),
            'bgx0': beta0 * gx, 'bgy0': beta0 * gy, 'bgx1': beta1 * gx, 'bgy1': beta1 * gy,
            'kp': [[float(v) for v in r] for r in kp], 'kv': [[float(v) for v in r] for r in kv],
            'kp_cross': bool(kp[0, 1] != 0.0 or kp[1, 0] != 0.0), 'kv_any': bool(np.any(kv)),
            'offset': [float(v) for v in -(kp @ anchor)]}


def _two_link_columns(model: KernelModel, yt, out=None):
    """
    Return dY/dt of a two-link arm with a linear (or no) hand force, as rows (numpy backend).

    ``yt`` (13, B) holds the augmented states as rows (components on axis 0, so every
    operand is a contiguous row); returns (13, B), written to ``out`` if given. The same field as
    :func:`_two_link_field`, rearranged for fewer array operations, whose fixed cost
    dominates at the batch sizes of the solvers: without gravity and hand force the field
    depends on theta_2 only (rotation invariance), so dpsi_theta_1/dt = 0, and the terms in
    c_00 of dpsi_theta/dt cancel.
    """
    k = _two_link_constants(model)
    th1, th2, w1, w2, z1, z2, pth1, pth2, pw1, pw2, pz1, pz2 = yt[:12]
    c01, c11 = k['c01'], k['c11']
    c2, s2 = np.cos(th2), np.sin(th2)
    d01 = c01 * c2                 # D_01 = c_01 cos(phi_0 - phi_1)
    sc = c01 * s2                  # -S_01
    pd1 = w1 + w2
    q0, q1 = w1 * w1, pd1 * pd1
    n1 = sc * q0
    r0 = z1 - k['visc0'] * w1 + sc * (q1 - q0)
    r1 = z2 - k['visc1'] * w2 - n1
    extra = k['gravity'] or model.has_force
    if extra:
        cp0, sp0 = np.cos(th1), np.sin(th1)
        phi1 = th1 + th2
        cp1, sp1 = np.cos(phi1), np.sin(phi1)
        e0 = e1 = 0.0
        if k['gravity']:
            e0 = k['bgx0'] * sp0 - k['bgy0'] * cp0
            e1 = k['bgx1'] * sp1 - k['bgy1'] * cp1
        if model.has_force:
            len0, len1 = k['len0'], k['len1']
            lc0, ls0, lc1, ls1 = len0 * cp0, len0 * sp0, len1 * cp1, len1 * sp1
            px, py = lc0 + lc1, ls0 + ls1
            (kp00, kp01), (kp10, kp11) = k['kp']
            (kv00, kv01), (kv10, kv11) = k['kv']
            off = k['offset']
            # A spring has no damping and an isotropic stiffness: skip the zero terms.
            fx = kp00 * px + off[0]
            fy = kp11 * py + off[1]
            if k['kp_cross']:
                fx = fx + kp01 * py
                fy = fy + kp10 * px
            if k['kv_any']:
                vx = -(ls0 * w1 + ls1 * pd1)
                vy = lc0 * w1 + lc1 * pd1
                fx = fx + (kv00 * vx + kv01 * vy)
                fy = fy + (kv10 * vx + kv11 * vy)
            e0 = e0 - (lc0 * fy - ls0 * fx)
            e1 = e1 - (lc1 * fy - ls1 * fx)
        r0 = r0 - e0 - e1
        r1 = r1 - e1
    out = np.empty(yt.shape) if out is None else out
    # M^-1 = ((c11, -m01), (-m01, m00)) / det M, det M = c00 c11 - d01^2.
    inv = 1.0 / (k['c00'] * c11 - d01 * d01)
    m01 = (d01 + c11) * inv
    m00 = (k['csum'] + 2.0 * d01) * inv
    c11 = c11 * inv
    a0 = np.subtract(c11 * r0, m01 * r1, out=out[2])
    a1 = np.subtract(m00 * r1, m01 * r0, out=out[3])
    l0 = c11 * pw1 - m01 * pw2
    l1 = m00 * pw2 - m01 * pw1
    f1 = a0 + a1
    big1 = l0 + l1
    base = sc * (l0 * f1 + a0 * big1) + d01 * (l0 * q1 - q0 * big1)
    sc2 = 2.0 * sc
    g0 = sc2 * (w1 * big1)
    g1 = sc2 * (pd1 * l0)           # minus the gyroscopic term of joint 2
    out[0:2] = yt[2:4]
    out[4:6] = yt[10:12]
    if extra:
        v0 = base
        v1 = -base
        if k['gravity']:
            v0 = v0 + l0 * (k['bgx0'] * cp0 + k['bgy0'] * sp0)
            v1 = v1 + big1 * (k['bgx1'] * cp1 + k['bgy1'] * sp1)
        if model.has_force:
            wx = -(l0 * ls0 + big1 * ls1)
            wy = l0 * lc0 + big1 * lc1
            wkp0, wkp1 = wx * kp00, wy * kp11
            if k['kp_cross']:
                wkp0, wkp1 = wkp0 + wy * kp10, wkp1 + wx * kp01
            v0 = v0 + (l0 * (lc0 * fx + ls0 * fy) - (lc0 * wkp1 - ls0 * wkp0))
            v1 = v1 + (big1 * (lc1 * fx + ls1 * fy) - (lc1 * wkp1 - ls1 * wkp0))
            if k['kv_any']:
                wkv0, wkv1 = wx * kv00 + wy * kv10, wx * kv01 + wy * kv11
                v0 = v0 + w1 * (lc0 * wkv0 + ls0 * wkv1)
                v1 = v1 + pd1 * (lc1 * wkv0 + ls1 * wkv1)
                g0 = g0 - (lc0 * wkv1 - ls0 * wkv0)
                g1 = g1 + (lc1 * wkv1 - ls1 * wkv0)
        np.add(v0, v1, out=out[6])
        out[7] = v1
    else:
        out[6] = 0.0
        np.negative(base, out=out[7])
    np.add(k['visc0'] * l0 - pth1, g0 - g1, out=out[8])
    np.subtract(k['visc1'] * l1 - pth2, g1, out=out[9])
    np.negative(l0, out=out[10])
    np.negative(l1, out=out[11])
    cost = np.multiply(pz1, pz1, out=out[12])
    cost += pz2 * pz2
    cost *= 0.5
    return out


def _two_link_inverse_dynamics(model: KernelModel, q, qd, qdd):
    """
    Return the torques z (N, 2), N m, and inertia matrices M (N, 2, 2) of a two-link arm.

    ``q``, ``qd``, ``qdd`` (N, 2) in rad, rad/s, rad/s^2; a linear (or no) hand force. The
    closed form of the module docstring: z = T^T G + B theta_dot, M = T^T D T.
    """
    k = _two_link_constants(model)
    c01, c11 = k['c01'], k['c11']
    q1, w0, w1 = q[:, 1], qd[:, 0], qd[:, 0] + qd[:, 1]
    a0, a1 = qdd[:, 0], qdd[:, 0] + qdd[:, 1]
    d01, sc = c01 * np.cos(q1), c01 * np.sin(q1)
    g0 = k['c00'] * a0 + d01 * a1 - sc * (w1 * w1)
    g1 = d01 * a0 + c11 * a1 + sc * (w0 * w0)
    if k['gravity'] or model.has_force:
        phi0, phi1 = q[:, 0], q[:, 0] + q1
        cp0, sp0, cp1, sp1 = np.cos(phi0), np.sin(phi0), np.cos(phi1), np.sin(phi1)
        if k['gravity']:
            g0 = g0 + (k['bgx0'] * sp0 - k['bgy0'] * cp0)
            g1 = g1 + (k['bgx1'] * sp1 - k['bgy1'] * cp1)
        if model.has_force:
            lc0, ls0 = k['len0'] * cp0, k['len0'] * sp0
            lc1, ls1 = k['len1'] * cp1, k['len1'] * sp1
            hand = np.stack([lc0 + lc1, ls0 + ls1], axis=1) - model.anchor
            vel = np.stack([-(ls0 * w0 + ls1 * w1), lc0 * w0 + lc1 * w1], axis=1)
            force = hand @ model.kp.T + vel @ model.kv.T
            fx, fy = force[:, 0], force[:, 1]
            g0 = g0 - (lc0 * fy - ls0 * fx)
            g1 = g1 - (lc1 * fy - ls1 * fx)
    z = np.empty_like(q)
    z[:, 0] = g0 + g1 + k['visc0'] * qd[:, 0]
    z[:, 1] = g1 + k['visc1'] * qd[:, 1]
    mass = np.empty(q.shape + (2,))
    mass[:, 0, 0] = (k['csum'] + 2.0 * d01)
    mass[:, 0, 1] = mass[:, 1, 0] = d01 + c11
    mass[:, 1, 1] = c11
    return z, mass


def integrate_numpy(model: KernelModel, y0, t0, h, nsteps, tableau: Tableau, record=False):
    """
    Integrate a batch with a fixed-step explicit Runge-Kutta scheme (numpy backend).

    Parameters
    ----------
    model : KernelModel
        Arm coefficients.
    y0 : ndarray, shape (B, 6n + 1)
        Initial augmented states.
    t0, h : ndarray, shape (B,)
        Initial times and step sizes, s.
    nsteps : ndarray of int, shape (B,)
        Number of steps of each row (rows with fewer steps stop early).
    tableau : Tableau
        The scheme.
    record : bool
        Whether to return every step's state.

    Returns
    -------
    y_end : ndarray, shape (B, 6n + 1)
    trajectory : ndarray, shape (B, max(nsteps) + 1, 6n + 1), only if ``record``
        Row b is valid up to index nsteps[b].

    """
    # The stages run on the transposed batch (components on axis 0): every operand of the
    # field is then a contiguous row.
    y = np.array(np.asarray(y0, dtype=float).T, order='C')
    nsteps = np.asarray(nsteps)
    kmax = int(nsteps.max()) if nsteps.size else 0
    traj = np.empty((kmax + 1,) + y.shape) if record else None
    if record:
        traj[0] = y
    h = np.asarray(h, dtype=float)
    if h.size and h.min() == h.max():
        h = float(h.flat[0])                 # scalar steps fold into the tableau's rows
    else:
        h = np.ascontiguousarray(np.broadcast_to(h, y.shape))
    stages = tableau.stages
    ks = np.empty((stages,) + y.shape)
    flat = ks.reshape(stages, -1)
    if model.n == 2 and model.force is None:
        def field(k, i, y_stage):
            _two_link_columns(model, y_stage, out=ks[i])
    else:
        # Only a general hand force reads the time.
        t_first = np.asarray(t0, dtype=float)

        def field(k, i, y_stage):
            t = t_first + (k + tableau.c[i]) * np.broadcast_to(h, y.shape)[0]
            ks[i] = rhs_numpy(model, t, y_stage.T).T
    scalar = isinstance(h, float)
    a = [tableau.a[i, :i] * (h if scalar else 1.0) for i in range(stages)]
    b = tableau.b * (h if scalar else 1.0)
    uniform = not nsteps.size or nsteps.min() == kmax
    for k in range(kmax):
        field(k, 0, y)
        for i in range(1, stages):
            # One matrix product per stage combines the earlier stages.
            combined = (a[i] @ flat[:i]).reshape(y.shape)
            field(k, i, y + (combined if scalar else h * combined))
        step = (b @ flat).reshape(y.shape)
        if not scalar:
            step *= h
        y = y + (step if uniform else np.where(nsteps > k, step, 0.0))
        if record:
            traj[k + 1] = y
    y_end = np.ascontiguousarray(y.T)
    return (y_end, np.ascontiguousarray(traj.transpose(2, 0, 1))) if record else y_end


def _two_link_field(th1, th2, w1, w2, z1, z2, pth1, pth2, pw1, pw2, prm, has_force,
                    accel_only=False):
    """
    Return the two-link field's nontrivial parts, written out (twice as fast as n-link loops).

    The arguments are the components of Y = (theta, theta_dot, z, psi_theta, psi_thetadot,
    ...) for n = 2, scalars (numba) or columns of shape (B,) (numpy): one source for both
    backends. ``prm`` is :attr:`KernelModel.packed` (c is 2 x 2 at prm[0:4]). Returns
    (theta_ddot_1, theta_ddot_2, dpsi_theta_1, dpsi_theta_2, dpsi_thetadot_1,
    dpsi_thetadot_2, dpsi_z_1, dpsi_z_2); with ``accel_only`` the joint accelerations only
    (the costate parts zero), for the samplers' forward dynamics.
    """
    c00, c01, c11 = prm[0], prm[1], prm[3]
    beta0, beta1, len0, len1, visc0, visc1 = prm[4], prm[5], prm[6], prm[7], prm[8], prm[9]
    gx, gy = prm[10], prm[11]
    c2, s2 = np.cos(th2), np.sin(th2)
    if has_force or gx != 0.0 or gy != 0.0:
        c1, s1 = np.cos(th1), np.sin(th1)
    else:
        # Without gravity and hand force theta_1 enters only through terms multiplied by
        # zero (the field is invariant to rotating the arm): skip its cosine and sine.
        c1, s1 = 1.0, 0.0
    cp0, sp0 = c1, s1
    cp1, sp1 = c1 * c2 - s1 * s2, s1 * c2 + c1 * s2
    pd0 = w1
    pd1 = w1 + w2
    d01 = c01 * c2            # D_01 = c_01 cos(phi_0 - phi_1), phi_1 - phi_0 = theta_2
    s01 = -c01 * s2           # S_01 = -S_10
    fx = 0.0
    fy = 0.0
    if has_force:
        px = len0 * cp0 + len1 * cp1 - prm[16]
        py = len0 * sp0 + len1 * sp1 - prm[17]
        vx = -len0 * pd0 * sp0 - len1 * pd1 * sp1
        vy = len0 * pd0 * cp0 + len1 * pd1 * cp1
        fx = prm[12] * px + prm[13] * py + prm[18] * vx + prm[19] * vy
        fy = prm[14] * px + prm[15] * py + prm[20] * vx + prm[21] * vy
    n0 = s01 * pd1 * pd1 + beta0 * (gx * sp0 - gy * cp0)
    n1 = -s01 * pd0 * pd0 + beta1 * (gx * sp1 - gy * cp1)
    if has_force:
        n0 -= len0 * (cp0 * fy - sp0 * fx)
        n1 -= len1 * (cp1 * fy - sp1 * fx)
    r0 = z1 - visc0 * w1 - n0 - n1
    r1 = z2 - visc1 * w2 - n1
    m11 = c11
    m01 = d01 + c11
    m00 = c00 + 2.0 * d01 + c11
    inv = 1.0 / (m00 * m11 - m01 * m01)
    a0 = (m11 * r0 - m01 * r1) * inv
    a1 = (m00 * r1 - m01 * r0) * inv
    if accel_only:
        return a0, a1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    l0 = (m11 * pw1 - m01 * pw2) * inv
    l1 = (m00 * pw2 - m01 * pw1) * inv
    f0 = a0
    f1 = a0 + a1
    big0 = l0
    big1 = l0 + l1
    st0 = -s01 * big1
    st1 = s01 * big0
    dl0 = c00 * big0 + d01 * big1
    dl1 = d01 * big0 + c11 * big1
    q0 = pd0 * pd0
    q1 = pd1 * pd1
    v0 = (-big0 * s01 * f1 + f0 * st0 + big0 * (c00 * q0 + d01 * q1) - q0 * dl0
          + big0 * beta0 * (gx * cp0 + gy * sp0))
    v1 = (big1 * s01 * f0 + f1 * st1 + big1 * (d01 * q0 + c11 * q1) - q1 * dl1
          + big1 * beta1 * (gx * cp1 + gy * sp1))
    g0 = 2.0 * pd0 * st0
    g1 = 2.0 * pd1 * st1
    if has_force:
        wx = -big0 * len0 * sp0 - big1 * len1 * sp1
        wy = big0 * len0 * cp0 + big1 * len1 * cp1
        wkp0 = wx * prm[12] + wy * prm[14]
        wkp1 = wx * prm[13] + wy * prm[15]
        wkv0 = wx * prm[18] + wy * prm[20]
        wkv1 = wx * prm[19] + wy * prm[21]
        v0 += (big0 * len0 * (cp0 * fx + sp0 * fy)
               - len0 * ((cp0 * wkp1 - sp0 * wkp0) - pd0 * (cp0 * wkv0 + sp0 * wkv1)))
        v1 += (big1 * len1 * (cp1 * fx + sp1 * fy)
               - len1 * ((cp1 * wkp1 - sp1 * wkp0) - pd1 * (cp1 * wkv0 + sp1 * wkv1)))
        g0 -= len0 * (cp0 * wkv1 - sp0 * wkv0)
        g1 -= len1 * (cp1 * wkv1 - sp1 * wkv0)
    return (a0, a1, v0 + v1, v1, -pth1 + visc0 * l0 + g0 + g1, -pth2 + visc1 * l1 + g1,
            -l0, -l1)


def _n_link_field(y, out, oo, n, prm, has_force, ws, accel_only=False):
    """
    Write dY/dt of one n-link augmented state ``y`` (6n + 1,) to ``out[oo:oo + 6n + 1]``.

    ``prm`` is :attr:`KernelModel.packed`; ``ws`` a workspace of at least 10n + 3n^2 floats.
    Plain Python over scalars, compiled by numba three ways (any n; n = 3 as a constant,
    whose loops the compiler unrolls; inlined with n = 3 in the integrator). With
    ``accel_only`` only the joint accelerations are written (out[oo + n:oo + 2n]), for the
    samplers' forward dynamics.
    """
    # n links. Every vector and matrix lives at an offset of ws (at least 10n + 3n^2
    # floats) and every coefficient at an offset of prm (KernelModel.packed): no array
    # views, whose creation and reference counting cost more than the arithmetic at
    # these sizes (three times the time for three links).
    ob = n * n                       # prm: c (n x n), beta, length, visc, gravity, ...
    ol = ob + n
    ov = ol + n
    og = ov + n
    gx, gy = prm[og], prm[og + 1]
    okp, oan, okv = og + 2, og + 6, og + 8
    # ws: cos, sin, phid, r, acc, lam, phidd, Lambda (n each), then D, S, M (n x n).
    cp, sp, pd, wr, wa, wl, pdd, big = 0, n, 2 * n, 3 * n, 4 * n, 5 * n, 6 * n, 7 * n
    dm = 10 * n
    sm = dm + n * n
    mm = sm + n * n
    # Without gravity and hand force only differences of the absolute angles enter (the
    # field is invariant to rotating the arm): measure them from the first link's.
    rotate = not has_force and gx == 0.0 and gy == 0.0
    phi = -y[0] if rotate else 0.0
    pdv = 0.0
    for i in range(n):
        phi += y[i]
        pdv += y[n + i]
        if rotate and i == 0:
            ws[cp] = 1.0
            ws[sp] = 0.0
        else:
            ws[cp + i] = np.cos(phi)
            ws[sp + i] = np.sin(phi)
        ws[pd + i] = pdv
    for j in range(n):
        cj, sj = ws[cp + j], ws[sp + j]
        ws[dm + j * n + j] = prm[j * n + j]
        ws[sm + j * n + j] = 0.0
        for k in range(j + 1, n):
            ck, sk = ws[cp + k], ws[sp + k]
            cjk = prm[j * n + k]
            d = cjk * (cj * ck + sj * sk)
            s = cjk * (sj * ck - cj * sk)
            ws[dm + j * n + k] = d
            ws[dm + k * n + j] = d
            ws[sm + j * n + k] = s
            ws[sm + k * n + j] = -s
    fx = 0.0
    fy = 0.0
    if has_force:
        px, py, vx, vy = -prm[oan], -prm[oan + 1], 0.0, 0.0
        for i in range(n):
            li = prm[ol + i]
            px += li * ws[cp + i]
            py += li * ws[sp + i]
            vx -= li * ws[pd + i] * ws[sp + i]
            vy += li * ws[pd + i] * ws[cp + i]
        fx = prm[okp] * px + prm[okp + 1] * py + prm[okv] * vx + prm[okv + 1] * vy
        fy = prm[okp + 2] * px + prm[okp + 3] * py + prm[okv + 2] * vx + prm[okv + 3] * vy
    # r = z - B theta_dot - T^T N.
    total = 0.0
    for j in range(n - 1, -1, -1):
        nj = prm[ob + j] * (gx * ws[sp + j] - gy * ws[cp + j])
        for k in range(n):
            nj += ws[sm + j * n + k] * ws[pd + k] * ws[pd + k]
        if has_force:
            nj -= prm[ol + j] * (ws[cp + j] * fy - ws[sp + j] * fx)
        total += nj
        ws[wr + j] = y[2 * n + j] - prm[ov + j] * y[n + j] - total
    # M = T^T D T: M_ab = sum over i >= a, k >= b of D_ik (suffix sums).
    for a in range(n - 1, -1, -1):
        run = 0.0
        for b in range(n - 1, -1, -1):
            run += ws[dm + a * n + b]
            ws[mm + a * n + b] = run + (ws[mm + (a + 1) * n + b] if a + 1 < n else 0.0)
    # Cholesky factor (lower triangle of M, in place), then M acc = r and M lam = psi_w
    # together.
    for j in range(n):
        sdiag = ws[mm + j * n + j]
        for k in range(j):
            sdiag -= ws[mm + j * n + k] * ws[mm + j * n + k]
        dj = np.sqrt(sdiag)
        ws[mm + j * n + j] = dj
        for i in range(j + 1, n):
            sij = ws[mm + i * n + j]
            for k in range(j):
                sij -= ws[mm + i * n + k] * ws[mm + j * n + k]
            ws[mm + i * n + j] = sij / dj
    for i in range(n):
        va = ws[wr + i]
        vl = y[4 * n + i]
        for k in range(i):
            lik = ws[mm + i * n + k]
            va -= lik * ws[wa + k]
            vl -= lik * ws[wl + k]
        ws[wa + i] = va / ws[mm + i * n + i]
        ws[wl + i] = vl / ws[mm + i * n + i]
    for i in range(n - 1, -1, -1):
        va = ws[wa + i]
        vl = ws[wl + i]
        for k in range(i + 1, n):
            lki = ws[mm + k * n + i]
            va -= lki * ws[wa + k]
            vl -= lki * ws[wl + k]
        ws[wa + i] = va / ws[mm + i * n + i]
        ws[wl + i] = vl / ws[mm + i * n + i]
    if accel_only:
        for i in range(n):
            out[oo + n + i] = ws[wa + i]
        return
    run_a = 0.0
    run_l = 0.0
    for i in range(n):
        run_a += ws[wa + i]
        run_l += ws[wl + i]
        ws[pdd + i] = run_a
        ws[big + i] = run_l
    wkp0, wkp1, wkv0, wkv1 = 0.0, 0.0, 0.0, 0.0
    if has_force:
        wx = 0.0
        wy = 0.0
        for j in range(n):
            wx -= ws[big + j] * prm[ol + j] * ws[sp + j]
            wy += ws[big + j] * prm[ol + j] * ws[cp + j]
        wkp0 = wx * prm[okp] + wy * prm[okp + 2]
        wkp1 = wx * prm[okp + 1] + wy * prm[okp + 3]
        wkv0 = wx * prm[okv] + wy * prm[okv + 2]
        wkv1 = wx * prm[okv + 1] + wy * prm[okv + 3]
    run_s = 0.0
    run_g = 0.0
    cost = 0.0
    for k in range(n - 1, -1, -1):
        st = 0.0
        dl = 0.0
        sphi = 0.0
        dphi2 = 0.0
        for j in range(n):
            bj = ws[big + j]
            st += ws[sm + j * n + k] * bj
            dl += ws[dm + j * n + k] * bj
            sphi += ws[sm + k * n + j] * ws[pdd + j]
            dphi2 += ws[dm + k * n + j] * ws[pd + j] * ws[pd + j]
        bk, pk, ck, sk = ws[big + k], ws[pd + k], ws[cp + k], ws[sp + k]
        val = (-bk * sphi + ws[pdd + k] * st + bk * dphi2 - pk * pk * dl
               + bk * prm[ob + k] * (gx * ck + gy * sk))
        sg = 2.0 * pk * st
        if has_force:
            lk = prm[ol + k]
            val += (bk * lk * (ck * fx + sk * fy)
                    - lk * ((ck * wkp1 - sk * wkp0) - pk * (ck * wkv0 + sk * wkv1)))
            sg -= lk * (ck * wkv1 - sk * wkv0)
        run_s += val
        run_g += sg
        out[oo + k] = y[n + k]
        out[oo + n + k] = ws[wa + k]
        out[oo + 2 * n + k] = y[5 * n + k]
        out[oo + 3 * n + k] = run_s
        out[oo + 4 * n + k] = -y[3 * n + k] + prm[ov + k] * ws[wl + k] + run_g
        out[oo + 5 * n + k] = -ws[wl + k]
        cost += y[5 * n + k] * y[5 * n + k]
    out[oo + 6 * n] = 0.5 * cost


# ===================================================================== numba backend
if numba is not None:
    # error_model='numpy': no zero-division checks (the inertia matrix is positive definite).
    _njit = numba.njit(cache=True, nogil=True, error_model='numpy')
    # The two-link field is inlined where it is called (a call passes its arrays with a
    # reference-count update each, as much as the field itself costs); the n-link one only
    # in the integrator, with n = 3 a constant there (inlining it everywhere doubles the
    # compile time). Elsewhere three links call a copy compiled for n = 3: with n known
    # the compiler unrolls the joint loops, which halves the time of a three-link field.
    _njit_inline = numba.njit(cache=True, nogil=True, error_model='numpy', inline='always')

    _two_link_nb = _njit_inline(_two_link_field)
    _rhs_general = _njit(_n_link_field)
    _rhs_n_inline = _njit_inline(_n_link_field)

    @_njit
    def _rhs_three(y, out, oo, prm, has_force, ws, accel_only=False):
        _rhs_n_inline(y, out, oo, 3, prm, has_force, ws, accel_only)

    @_njit_inline
    def _rhs_two(y, out, oo, prm, has_force):
        a0, a1, pt0, pt1, pw0, pw1, pz0, pz1 = _two_link_nb(
            y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], y[8], y[9], prm, has_force)
        out[oo] = y[2]
        out[oo + 1] = y[3]
        out[oo + 2] = a0
        out[oo + 3] = a1
        out[oo + 4] = y[10]
        out[oo + 5] = y[11]
        out[oo + 6] = pt0
        out[oo + 7] = pt1
        out[oo + 8] = pw0
        out[oo + 9] = pw1
        out[oo + 10] = pz0
        out[oo + 11] = pz1
        out[oo + 12] = 0.5 * (y[10] * y[10] + y[11] * y[11])

    @_njit_inline
    def _hand_force(has_force, n, length, cp, sp, phid, anchor, kp, kv):
        # The linear hand force F = Kp (p - anchor) + Kv v from cos/sin of the absolute
        # angles and their rates; (0, 0) without a force.
        if not has_force:
            return 0.0, 0.0
        px, py, vx, vy = -anchor[0], -anchor[1], 0.0, 0.0
        for i in range(n):
            px += length[i] * cp[i]
            py += length[i] * sp[i]
            vx -= length[i] * phid[i] * sp[i]
            vy += length[i] * phid[i] * cp[i]
        return (kp[0] * px + kp[1] * py + kv[0] * vx + kv[1] * vy,
                kp[2] * px + kp[3] * py + kv[2] * vx + kv[3] * vy)

    @_njit_inline
    def _rhs_any(y, out, oo, n, prm, has_force, ws):
        if n == 2:
            _rhs_two(y, out, oo, prm, has_force)
        elif n == 3:
            _rhs_three(y, out, oo, prm, has_force, ws)
        else:
            _rhs_general(y, out, oo, n, prm, has_force, ws)

    @_njit_inline
    def _rhs_hot(y, out, oo, n, prm, has_force, ws):
        # _rhs_any with the three-link field inlined (the integrator's inner loop).
        if n == 2:
            _rhs_two(y, out, oo, prm, has_force)
        elif n == 3:
            _rhs_n_inline(y, out, oo, 3, prm, has_force, ws)
        else:
            _rhs_general(y, out, oo, n, prm, has_force, ws)

    @_njit
    def _rhs_batch_nb(y, out, n, prm, has_force):
        ws = np.empty(13 * n + 3 * n * n)
        m = y.shape[1]
        flat = out.reshape(-1)
        for b in range(y.shape[0]):
            _rhs_any(y[b], flat, b * m, n, prm, has_force, ws)

    @_njit
    def _integrate_nb(y0, h, nsteps, ta, tb, y_end, traj, record, n, prm, has_force):
        m = y0.shape[1]
        stages = tb.size
        ws = np.empty(13 * n + 3 * n * n)
        kk = np.empty(stages * m)
        yt = np.empty(m)
        y = np.empty(m)
        for b in range(y0.shape[0]):
            hb = h[b]
            for i in range(m):
                y[i] = y0[b, i]
                if record:
                    traj[b, 0, i] = y[i]
            for k in range(nsteps[b]):
                for st in range(stages):
                    for i in range(m):
                        yt[i] = y[i]
                    for j in range(st):
                        w = hb * ta[st, j]
                        if w != 0.0:
                            for i in range(m):
                                yt[i] += w * kk[j * m + i]
                    _rhs_hot(yt, kk, st * m, n, prm, has_force, ws)
                for st in range(stages):
                    w = hb * tb[st]
                    if w != 0.0:
                        for i in range(m):
                            y[i] += w * kk[st * m + i]
                if record:
                    for i in range(m):
                        traj[b, k + 1, i] = y[i]
            for i in range(m):
                y_end[b, i] = y[i]

    @_njit
    def _inverse_dynamics_nb(q, qd, qdd, n, prm, has_force, z_out, m_out):
        # z = T^T (D phidd + S phid^2 + dV/dphi - Q_F) + B qd and M = T^T D T, per row.
        c = prm[0:n * n].reshape((n, n))
        beta = prm[n * n:n * n + n]
        length = prm[n * n + n:n * n + 2 * n]
        visc = prm[n * n + 2 * n:n * n + 3 * n]
        o = n * n + 3 * n
        gx, gy = prm[o], prm[o + 1]
        kp = prm[o + 2:o + 6]
        anchor = prm[o + 6:o + 8]
        kv = prm[o + 8:o + 12]
        cp = np.empty(n)
        sp = np.empty(n)
        phid = np.empty(n)
        phidd = np.empty(n)
        g = np.empty(n)
        dm = np.empty((n, n))
        for r in range(q.shape[0]):
            phi = 0.0
            a = 0.0
            b = 0.0
            for i in range(n):
                phi += q[r, i]
                a += qd[r, i]
                b += qdd[r, i]
                cp[i] = np.cos(phi)
                sp[i] = np.sin(phi)
                phid[i] = a
                phidd[i] = b
            fx, fy = _hand_force(has_force, n, length, cp, sp, phid, anchor, kp, kv)
            for j in range(n):
                acc_j = beta[j] * (gx * sp[j] - gy * cp[j])
                for k in range(n):
                    dm[j, k] = c[j, k] * (cp[j] * cp[k] + sp[j] * sp[k])
                    acc_j += (dm[j, k] * phidd[k]
                              + c[j, k] * (sp[j] * cp[k] - cp[j] * sp[k]) * phid[k] * phid[k])
                if has_force:
                    acc_j -= length[j] * (cp[j] * fy - sp[j] * fx)
                g[j] = acc_j
            total = 0.0
            for i in range(n - 1, -1, -1):
                total += g[i]
                z_out[r, i] = total + visc[i] * qd[r, i]
            for i in range(n):
                for k in range(n):
                    total = 0.0
                    for aa in range(i, n):
                        for bb in range(k, n):
                            total += dm[aa, bb]
                    m_out[r, i, k] = total

    @_njit
    def _state_jacobian_nb(x, n, prm, has_force, step, jac):
        # Central differences of d(theta, theta_dot)/dt in (theta, theta_dot) at X = x.
        m = 2 * n
        yp = np.zeros(6 * n + 1)
        ym = np.zeros(6 * n + 1)
        fp = np.empty(6 * n + 1)
        fm = np.empty(6 * n + 1)
        ws = np.empty(13 * n + 3 * n * n)
        for j in range(m):
            for i in range(3 * n):
                yp[i] = x[i]
                ym[i] = x[i]
            yp[j] += step
            ym[j] -= step
            _rhs_any(yp, fp, 0, n, prm, has_force, ws)
            _rhs_any(ym, fm, 0, n, prm, has_force, ws)
            for i in range(m):
                jac[i, j] = (fp[i] - fm[i]) / (2.0 * step)

    @_njit
    def _flow_derivatives_nb(y, e, n, prm, has_force, dy, ddy):
        # Kernels.flow_derivatives row by row.
        m = y.shape[1]
        ws = np.empty(13 * n + 3 * n * n)
        yp = np.empty(m)
        ym = np.empty(m)
        fp = np.empty(m)
        fm = np.empty(m)
        row = np.empty(m)
        for r in range(y.shape[0]):
            for i in range(m):
                row[i] = y[r, i]
            _rhs_any(row, fp, 0, n, prm, has_force, ws)
            for i in range(m):
                dy[r, i] = fp[i]
                yp[i] = row[i] + e * fp[i]
                ym[i] = row[i] - e * fp[i]
            _rhs_any(yp, fp, 0, n, prm, has_force, ws)
            _rhs_any(ym, fm, 0, n, prm, has_force, ws)
            for i in range(m):
                ddy[r, i] = (fp[i] - fm[i]) / (2.0 * e)

    @_njit
    def _fastest_rate_nb(states, n, prm, has_force, step):
        # Kernels.fastest_rate in one call (a LAPACK call per state, no Python per state);
        # complex input because numba's real eigvals refuses complex eigenvalues.
        jac = np.empty((2 * n, 2 * n))
        rate = 0.0
        for k in range(states.shape[0]):
            _state_jacobian_nb(states[k], n, prm, has_force, step, jac)
            for ev in np.linalg.eigvals(jac.astype(np.complex128)):
                rate = max(rate, abs(ev))
        return rate

    @_njit_inline
    def _matvec_row(w, d, out, row):
        # out[row] = w @ d[:k] for a square w (k, k).
        k = w.shape[0]
        for e in range(k):
            acc = 0.0
            for j in range(k):
                acc += w[e, j] * d[j]
            out[row, e] = acc

    @_njit
    def _sample_nb(node_t, y, dy, ddy, ts, w4, w3, n, prm, has_force, q, qd, qdd, z, zd, psi,
                   hand, hand_vel, hand_acc, cost_j):
        # Septic Hermite of theta and z, quintic of psi, accelerations by forward dynamics,
        # hand position, velocity and acceleration; see NodeTrajectory.sample.
        nodes = node_t.size
        length = prm[n * n + n:n * n + 2 * n]
        m = 6 * n
        row = np.zeros(m + 1)
        der = np.empty(m + 1)
        ws = np.empty(13 * n + 3 * n * n)
        # Per interval, the polynomial coefficients in s of every interpolated column (the
        # Hermite matrices times the end data); per sample, Horner.
        coef = np.empty((2 * n, 8))
        ccoef = np.empty((3 * n, 6))
        d = np.empty(8)
        i = 0
        cur = -1
        h = 1.0
        cost_j[0] = 0.0
        for k in range(ts.size):
            t = ts[k]
            while i < nodes - 2 and node_t[i + 1] <= t:
                i += 1
            if i != cur:
                cur = i
                h = node_t[i + 1] - node_t[i]
                h2 = h * h
                h3 = h2 * h
                for col in range(2 * n):
                    src = col if col < n else n + col          # theta_i or z_i in y
                    src2 = n + col if col < n else 4 * n + col  # theta_dot_i or psi_z_i
                    for e2 in range(2):
                        r = i + e2
                        d[4 * e2] = y[r, src]
                        d[4 * e2 + 1] = h * dy[r, src]
                        d[4 * e2 + 2] = h2 * dy[r, src2]
                        d[4 * e2 + 3] = h3 * ddy[r, src2]
                    _matvec_row(w4, d, coef, col)
                for col in range(3 * n):
                    src = 3 * n + col
                    for e2 in range(2):
                        r = i + e2
                        d[3 * e2] = y[r, src]
                        d[3 * e2 + 1] = h * dy[r, src]
                        d[3 * e2 + 2] = h2 * ddy[r, src]
                    _matvec_row(w3, d, ccoef, col)
            s = (t - node_t[i]) / h
            for col in range(2 * n):
                val = coef[col, 7]
                first = 7.0 * coef[col, 7]
                for e in range(6, 0, -1):
                    val = val * s + coef[col, e]
                    first = first * s + e * coef[col, e]
                val = val * s + coef[col, 0]
                first /= h
                if col < n:
                    q[k, col] = val
                    qd[k, col] = first
                else:
                    z[k, col - n] = val
                    zd[k, col - n] = first
            for col in range(3 * n):
                val = ccoef[col, 5]
                for e in range(4, -1, -1):
                    val = val * s + ccoef[col, e]
                psi[k, col] = val
            if n == 2:
                der[n], der[n + 1] = _two_link_nb(q[k, 0], q[k, 1], qd[k, 0], qd[k, 1],
                                                  z[k, 0], z[k, 1], 0.0, 0.0, 0.0, 0.0, prm,
                                                  has_force, True)[:2]
            else:
                for j in range(n):
                    row[j] = q[k, j]
                    row[n + j] = qd[k, j]
                    row[2 * n + j] = z[k, j]
                if n == 3:
                    _rhs_three(row, der, 0, prm, has_force, ws, True)
                else:
                    _rhs_general(row, der, 0, n, prm, has_force, ws, True)
            phi = 0.0
            phid = 0.0
            phidd = 0.0
            px = 0.0
            py = 0.0
            vx = 0.0
            vy = 0.0
            ax = 0.0
            ay = 0.0
            for j in range(n):
                qdd[k, j] = der[n + j]
                phi += q[k, j]
                phid += qd[k, j]
                phidd += der[n + j]
                cj = np.cos(phi)
                sj = np.sin(phi)
                px += length[j] * cj
                py += length[j] * sj
                vx -= length[j] * sj * phid
                vy += length[j] * cj * phid
                ax += length[j] * (-sj * phidd - cj * phid * phid)
                ay += length[j] * (cj * phidd - sj * phid * phid)
            hand[k, 0] = px
            hand[k, 1] = py
            hand_vel[k, 0] = vx
            hand_vel[k, 1] = vy
            hand_acc[k, 0] = ax
            hand_acc[k, 1] = ay
            if k > 0:
                # C_J with the jerk constant on every interval, as metrics.jerk_cost does
                # from accelerations.
                dx = ax - hand_acc[k - 1, 0]
                dy_ = ay - hand_acc[k - 1, 1]
                cost_j[0] += 0.5 * (dx * dx + dy_ * dy_) / (t - ts[k - 1])


# ===================================================================== backend facade
class Kernels:
    """
    Evaluate and integrate the state-costate system of one arm model.

    Parameters
    ----------
    model : KernelModel
    backend : {'numba', 'numpy'}
        Implementation; both give the same numbers to round-off.

    Attributes
    ----------
    nrhs : int
        Right-hand-side evaluations so far (one per batch row and stage).

    """

    def __init__(self, model: KernelModel, backend: str):
        """Bind the model to a backend, or raise ValueError if the backend cannot run it."""
        if backend not in ('numba', 'numpy'):
            raise ValueError(f"backend must be 'numba' or 'numpy', got {backend!r}")
        if backend == 'numba' and not HAVE_NUMBA:
            raise ValueError('backend numba requested but numba is not available')
        if backend == 'numba' and not model.linear:
            raise ValueError('backend numba supports no hand force or a Spring; use numpy for '
                             f'{type(model.force).__name__}')
        self.model = model
        self.backend = backend
        self.nrhs = 0

    @property
    def n(self) -> int:
        """Return the number of joints."""
        return self.model.n

    def rhs(self, t, y):
        """Return dY/dt, shape (B, 6n + 1), for states ``y`` (B, 6n + 1) at times ``t`` (B,)."""
        y = np.require(y, dtype=float, requirements=('C', 'W'))
        self.nrhs += y.shape[0]
        if self.backend == 'numpy':
            t = np.broadcast_to(np.asarray(t, dtype=float), (y.shape[0],))
            return rhs_numpy(self.model, t, y)
        out = np.empty_like(y)
        _rhs_batch_nb(y, out, self.model.n, self.model.packed, self.model.has_force)
        return out

    def flow_derivatives(self, t, y, step: float):
        """
        Return dY/dt and d^2Y/dt^2 along the flow at states ``y`` (B, 6n + 1), times ``t`` (B,).

        The second derivative is a central difference of the field along the flow,
        [F(Y + e F(Y)) - F(Y - e F(Y))] / 2e with e = ``step``, s.
        """
        y = np.ascontiguousarray(y, dtype=float)
        rows = y.shape[0]
        self.nrhs += 3 * rows
        if self.backend == 'numpy':
            t = np.broadcast_to(np.asarray(t, dtype=float), (rows,))
            dy = rhs_numpy(self.model, t, y)
            both = rhs_numpy(self.model, np.concatenate([t + step, t - step]),
                             np.concatenate([y + step * dy, y - step * dy]))
            return dy, (both[:rows] - both[rows:]) / (2.0 * step)
        dy = np.empty_like(y)
        ddy = np.empty_like(y)
        _flow_derivatives_nb(y, float(step), self.model.n, self.model.packed,
                             self.model.has_force, dy, ddy)
        return dy, ddy

    def fastest_rate(self, states, step: float) -> float:
        """
        Return the largest |eigenvalue| of :meth:`state_jacobian` over ``states``, 1/s.

        Parameters
        ----------
        states : ndarray, shape (k, 3n)
            States X at which to linearise.
        step : float
            Central-difference step, rad and rad/s.

        """
        states = np.ascontiguousarray(states, dtype=float)
        if self.backend == 'numba':
            return float(_fastest_rate_nb(states, self.model.n, self.model.packed,
                                          self.model.has_force, float(step)))
        jac = self._state_jacobians_numpy(states, step)
        return float(np.max(np.abs(np.linalg.eigvals(jac))))

    def state_jacobian(self, x, step: float) -> np.ndarray:
        """
        Return d(theta, theta_dot)/dt with respect to (theta, theta_dot) at X = x, (2n, 2n).

        Central differences of the field with step ``step`` (rad, rad/s).
        """
        n = self.model.n
        m = 2 * n
        if self.backend == 'numba':
            jac = np.empty((m, m))
            _state_jacobian_nb(np.ascontiguousarray(x, dtype=float), n, self.model.packed,
                               self.model.has_force, step, jac)
            return jac
        return self._state_jacobians_numpy(np.asarray(x, dtype=float)[None], step)[0]

    def _state_jacobians_numpy(self, states, step: float) -> np.ndarray:
        """Return :meth:`state_jacobian` at every row of ``states`` (k, 3n), in one batch."""
        n = self.model.n
        m = 2 * n
        rows = np.zeros((len(states), 2, m, 6 * n + 1))
        rows[..., :3 * n] = states[:, None, None, :]
        rows[:, 0, :, :m] += step * np.eye(m)
        rows[:, 1, :, :m] -= step * np.eye(m)
        out = self.rhs(np.zeros(rows.size // rows.shape[-1]),
                       rows.reshape(-1, 6 * n + 1))[:, :m].reshape(len(states), 2, m, m)
        return (out[:, 0] - out[:, 1]).transpose(0, 2, 1) / (2.0 * step)

    def inverse_dynamics(self, arm: Arm, t, q, qd, qdd):
        """
        Return the torques z (N, n), N m, and inertia matrices M (N, n, n) along samples.

        Parameters
        ----------
        arm : Arm
            The model these kernels were built from (the numpy backend calls it).
        t : ndarray, shape (N,)
            Times, s.
        q, qd, qdd : ndarray, shape (N, n)
            Joint angles, velocities and accelerations (rad, rad/s, rad/s^2).

        """
        if self.backend == 'numpy':
            if self.model.n == 2 and self.model.linear:
                return _two_link_inverse_dynamics(self.model, *(np.asarray(a, dtype=float)
                                                                for a in (q, qd, qdd)))
            return arm.inverse_dynamics(q, qd, qdd, t), arm.inertia_matrix(q)
        q, qd, qdd = (np.require(a, dtype=float, requirements=('C', 'W')) for a in (q, qd, qdd))
        z = np.empty_like(q)
        mass = np.empty(q.shape + (q.shape[1],))
        _inverse_dynamics_nb(q, qd, qdd, self.model.n, self.model.packed, self.model.has_force,
                             z, mass)
        return z, mass

    def integrate(self, y0, t0, h, nsteps, tableau: Tableau, record=False):
        """
        Integrate a batch with a fixed-step scheme; arguments as :func:`integrate_numpy`.

        ``t0``, ``h`` and ``nsteps`` broadcast to shape (B,).
        """
        rows = len(y0)
        if self.backend == 'numpy':
            nsteps = np.broadcast_to(nsteps, (rows,))
            self.nrhs += tableau.stages * int(nsteps.sum())
            return integrate_numpy(self.model, y0, np.broadcast_to(t0, (rows,)),
                                   np.broadcast_to(h, (rows,)), nsteps, tableau, record)
        # Writable copies: broadcast_to returns a read-only view when the shape is already
        # (B,), and numba compiles the kernel once more for a read-only argument, outside
        # the cache that tools/compile_kernels.py fills.
        y0 = np.require(y0, dtype=float, requirements=('C', 'W'))
        nsteps = np.array(np.broadcast_to(nsteps, (rows,)), dtype=np.int64)
        h = np.array(np.broadcast_to(h, (rows,)), dtype=float)
        self.nrhs += tableau.stages * int(nsteps.sum())
        y_end = np.empty_like(y0)
        kmax = int(nsteps.max()) if rows else 0
        traj = np.empty((rows, kmax + 1, y0.shape[1]) if record else (1, 1, 1))
        _integrate_nb(y0, h, nsteps, tableau.a, tableau.b, y_end, traj, record,
                      self.model.n, self.model.packed, self.model.has_force)
        return (y_end, traj) if record else y_end


def resolve_backend(backend: str, model: KernelModel) -> str:
    """
    Return the concrete backend for ``backend`` in :data:`BACKENDS`.

    'auto' is numba when it is importable and the hand force is linear, numpy otherwise.
    """
    if backend not in BACKENDS:
        raise ValueError(f'backend must be one of {BACKENDS}, got {backend!r}')
    if backend == 'auto':
        return 'numba' if HAVE_NUMBA and model.linear else 'numpy'
    return backend


@functools.lru_cache(maxsize=64)
def _model_of(params, environment) -> KernelModel:
    """Return the (cached) kernel coefficients of an arm given by value."""
    return KernelModel.from_arm(Arm.from_environment(params, environment))


def make_kernels(arm: Arm, backend: str = 'auto') -> Kernels:
    """Return :class:`Kernels` for ``arm`` on ``backend`` (see :func:`resolve_backend`)."""
    model = _model_of(arm.params, arm.environment)
    return Kernels(model, resolve_backend(backend, model))
