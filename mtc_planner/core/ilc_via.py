# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The learning controller's command update through via points at free passage times.

Point-to-point, :mod:`mtc_planner.core.ilc` sets the next command to the smallest
``int |u|^2 dt`` meeting the terminal condition linearised on the measured fundamental
matrix Dx(t) (docs/ilc.md section 2.3). A via point P_v that the hand must pass at t_v
adds the linearised condition

    hand(theta(t_v)) + J(theta(t_v)) [I 0 0] Dx(t_v) int_0^t_v Q du dt = P_v,

a functional of u over ``[t0, t_v]``. The minimum-norm command under all conditions is

    u(t) = Q(t)^T (alpha + sum_v [t < t_v] L_v^T lambda_v),    L_v = G_v Dx(t_v),

with ``G_v = [J(theta(t_v)) 0 0]``: the costate jumps at t_v by ``G_v^T lambda_v`` as in
the first-order conditions of an interior-point constraint (Uno et al. 1989, the via-point
movements of Fig. 5). The multipliers solve the Gram system of the functionals, built from
prefix sums of ``Q Q^T dt``, so the command for any passage times costs a (3n + d m)-square
solve and no rollout.

Free passage times: the optimal t_v minimises the cost; here the linearised minimum cost
``b^T M^-1 b`` (its value for a given set of passage times) is minimised over the sample
times by coordinate search, one via point at a time. At the fixed point its derivative is
the true dC/dt_v, whose zero is the planner's condition (the costate jump orthogonal to
the hand velocity at t_v), so the learned passage times converge to the planner's to the
sample period.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

__all__ = ['hand_jacobian', 'ViaUpdate', 'via_update']

# Finite-difference step of the hand Jacobian, rad (kinematics only).
_JAC_STEP = 1e-6
# Coordinate-search passes over the via points.
_PASSES = 2
# Trust region of one update: a passage time moves by at most this fraction of the movement
# (the linearisation holds near the measured movement only).
_WINDOW = 0.1


def hand_jacobian(hand: Callable, theta: np.ndarray) -> np.ndarray:
    """Return d hand / d theta at the angles ``theta`` (m, n): shape (m, d, n), m/rad."""
    theta = np.atleast_2d(np.asarray(theta, dtype=float))
    n = theta.shape[1]
    cols = []
    for j in range(n):
        e = np.zeros(n)
        e[j] = _JAC_STEP
        cols.append((np.asarray(hand(theta + e), dtype=float)
                     - np.asarray(hand(theta - e), dtype=float)) / (2 * _JAC_STEP))
    return np.stack(cols, axis=-1)


class ViaUpdate:
    """
    The Gram system of one measured iteration, for any passage times.

    Parameters
    ----------
    q_mid : ndarray, shape (N - 1, 3n, n)
        Q = Dx^-1 B at the interval midpoints.
    dt : ndarray, shape (N - 1,)
        Interval lengths, s.
    dx : ndarray, shape (N, 3n, 3n)
        Measured fundamental matrix at the samples.
    u : ndarray, shape (N - 1, n)
        The command just executed (u = dz/dt on each interval), N m/s.
    c_final : ndarray, shape (3n,)
        ``Dx(t_f)^-1 E`` times gamma: the terminal correction.
    hand_path : ndarray, shape (N, d)
        Measured hand path, m.
    jac : ndarray, shape (N, d, n)
        Hand Jacobian along the measured path, m/rad.
    via : ndarray, shape (m, d)
        Via points, m.
    gamma : float
        Slowdown of the corrections.

    """

    def __init__(self, q_mid, dt, dx, u, c_final, hand_path, jac, via, gamma):
        n3 = dx.shape[1]
        n = q_mid.shape[2]
        w = (q_mid * dt[:, None, None]) @ np.transpose(q_mid, (0, 2, 1))
        # Prefix integrals over [t0, t_k]: k = 0 ... N - 1.
        self.w = np.concatenate([np.zeros((1, n3, n3)), np.cumsum(w, axis=0)])
        qu = np.einsum('kin,kn,k->ki', q_mid, u, dt)
        self.qu = np.concatenate([np.zeros((1, n3)), np.cumsum(qu, axis=0)])
        self.q_mid = q_mid
        self.dx = dx
        self.c_final = c_final
        self.hand_path = hand_path
        self.jac = jac
        self.via = via
        self.gamma = gamma
        self.n = n

    def _l(self, s: int) -> np.ndarray:
        """Return L = G Dx(t_s) at sample s, shape (d, 3n)."""
        return self.jac[s] @ self.dx[s][:self.n]

    @staticmethod
    def _terms(pos: float) -> list:
        """Return the (weight, sample) pairs of a passage at fractional sample ``pos``."""
        s = int(np.floor(pos))
        phi = pos - s
        return [(1.0 - phi, s)] if phi == 0.0 else [(1.0 - phi, s), (phi, s + 1)]

    def solve(self, pos) -> tuple:
        """
        Return (multipliers, predicted cost) for passages at fractional samples ``pos``.

        A passage between two samples is the linear interpolation of the two samples'
        conditions (hand and functional), so passage times are not tied to the grid.
        """
        n3 = self.dx.shape[1]
        d = self.via.shape[1]
        terms = [[(w, s, self._l(s)) for w, s in self._terms(p)] for p in pos]
        size = n3 + d * len(pos)
        m = np.zeros((size, size))
        b = np.zeros(size)
        m[:n3, :n3] = self.w[-1]
        b[:n3] = self.qu[-1] + self.c_final
        for v, tv in enumerate(terms):
            r = slice(n3 + d * v, n3 + d * (v + 1))
            m[:n3, r] = sum(w * self.w[s] @ lv.T for w, s, lv in tv)
            m[r, :n3] = m[:n3, r].T
            for k, tk in enumerate(terms):
                c = slice(n3 + d * k, n3 + d * (k + 1))
                m[r, c] = sum(w1 * w2 * l1 @ self.w[min(s1, s2)] @ l2.T
                              for w1, s1, l1 in tv for w2, s2, l2 in tk)
            hand = sum(w * self.hand_path[s] for w, s, _ in tv)
            b[r] = sum(w * lv @ self.qu[s] for w, s, lv in tv) + \
                self.gamma * (self.via[v] - hand)
        lam = np.linalg.solve(m, b)
        return lam, float(b @ lam)

    def command(self, pos, lam) -> np.ndarray:
        """Return u on the intervals, shape (N - 1, n), for multipliers ``lam``."""
        n3 = self.dx.shape[1]
        d = self.via.shape[1]
        k = self.q_mid.shape[0]
        coef = np.tile(lam[:n3], (k, 1))
        for v, p in enumerate(pos):
            for w, s in self._terms(p):
                # Intervals [t_k, t_k+1] before the sample: k + 1 <= s.
                coef[:s] += w * (self._l(s).T @ lam[n3 + d * v:n3 + d * (v + 1)])
        return np.einsum('kin,ki->kn', self.q_mid, coef)

    def _cost(self, pos) -> float:
        try:
            cost = self.solve(pos)[1]
        except np.linalg.LinAlgError:
            return np.inf
        # M is positive definite: a negative or non-finite cost is round-off of a
        # near-singular system, not a cheaper movement.
        return cost if np.isfinite(cost) and cost >= 0 else np.inf

    def best_times(self, pos, free: bool) -> list:
        """Return the passages (fractional samples) minimising the predicted cost."""
        pos = [float(p) for p in pos]
        if not free:
            return pos
        last = self.q_mid.shape[0]
        window = max(1, int(_WINDOW * last))
        for _ in range(_PASSES):
            for v in range(len(pos)):
                lo = max(int(np.ceil(pos[v - 1])) + 2 if v > 0 else 2,
                         int(round(pos[v])) - window)
                hi = min(int(np.floor(pos[v + 1])) - 2 if v + 1 < len(pos) else last - 2,
                         int(round(pos[v])) + window)
                grid = np.arange(lo, hi + 1)
                costs = np.array([self._cost(pos[:v] + [float(s)] + pos[v + 1:])
                                  for s in grid])
                best = int(np.argmin(costs))
                pos[v] = float(grid[best])
                if 0 < best < grid.size - 1 and np.all(np.isfinite(costs[best - 1:best + 2])):
                    # Parabola through the three costs around the best sample.
                    c0, c1, c2 = costs[best - 1:best + 2]
                    curvature = c0 - 2.0 * c1 + c2
                    if curvature > 0:
                        pos[v] += float(np.clip(0.5 * (c0 - c2) / curvature, -0.5, 0.5))
        return pos


def via_update(update: ViaUpdate, pos, free: bool) -> tuple:
    """Return (u (N - 1, n), passages as fractional samples) of the next command."""
    pos = update.best_times(pos, free)
    lam, _ = update.solve(pos)
    return update.command(pos, lam), pos
