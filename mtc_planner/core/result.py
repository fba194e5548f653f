# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Results of the torque-change solvers: the solution's integration nodes and the sampled plan.

A solver ends with the state-costate trajectory at its integration steps
(:class:`NodeTrajectory`); :meth:`TorqueChangeResult.from_nodes` samples it at the problem's
period (1 ms by default) by septic Hermite interpolation: the joint angles from
(theta, theta_dot, theta_ddot, d3theta/dt3) at the nodes and the torque from (z, dz/dt = psi_z,
d2z/dt2 = -lambda, d3z/dt3); all but the third derivatives are exact values of eq. 5.6, the
third derivatives are central differences of the field along the flow. The interpolation
error is of eighth order in the step, below the integration error of the solvers' steps.
"""

from __future__ import annotations

from dataclasses import dataclass
import enum
import time

import numpy as np
from scipy.optimize import OptimizeResult

from mtc_planner.core.hamiltonian import idx, Kernels, numba

if numba is not None:
    from mtc_planner.core.hamiltonian import _sample_nb
from mtc_planner.core.problem import MovementProblem

__all__ = ['Status', 'NodeTrajectory', 'TorqueChangeResult']


# Step of the central difference along the flow, relative to the movement time.
_FLOW_STEP = 6e-6


class Status(enum.IntEnum):
    """Outcome of a torque-change solve (``TorqueChangeResult.status``)."""

    CONVERGED = 0
    MAXITER = 1
    LINE_SEARCH = 2
    SINGULAR = 3
    DIVERGED = 4


def _hermite_matrix(k: int) -> np.ndarray:
    """
    Return W (2k, 2k) such that p(s) = s^[0..2k-1] @ W @ data is the Hermite interpolant.

    ``data`` is (y0, h y0', ..., h^(k-1) y0^(k-1), y1, h y1', ...): values and normalised
    derivatives up to order k - 1 at s = 0 and s = 1.
    """
    deg = 2 * k
    v = np.zeros((deg, deg))
    fact = [float(np.prod(np.arange(1, r + 1))) for r in range(deg)]
    for r in range(k):
        v[r, r] = fact[r]
        for j in range(r, deg):
            v[k + r, j] = fact[j] / fact[j - r]
    return np.linalg.inv(v)


# Septic (k = 4) for joint angles and torques, quintic (k = 3) for the costate.
_HERMITE = {k: _hermite_matrix(k) for k in (3, 4)}


@dataclass(frozen=True, eq=False)
class NodeTrajectory:
    """
    The augmented state at a solver's integration steps.

    Attributes
    ----------
    t : ndarray, shape (M,)
        Node times, s, non-decreasing; a via time appears twice (left and right limits,
        which differ in psi_theta only).
    y : ndarray, shape (M, 6n + 1)
        Augmented states (see :mod:`~mtc_planner.core.hamiltonian`), the last column the
        cost accumulated since t = 0.
    dy, ddy : ndarray, shape (M, 6n + 1)
        First time derivatives from eq. 5.6, and second ones by a central difference of the
        field along the flow, d(dY/dt)/dt = [F(Y + e dY) - F(Y - e dY)] / 2e.
    via_times : ndarray, shape (m,)
        Passage times of the via points, s.
    kernels : Kernels
        The state-costate field of the arm (used for the accelerations of samples).

    """

    t: np.ndarray
    y: np.ndarray
    dy: np.ndarray
    ddy: np.ndarray
    via_times: np.ndarray
    kernels: Kernels

    @staticmethod
    def flow_step(duration: float) -> float:
        """Return the step of the second-derivative difference for a movement, s."""
        # About cbrt(machine eps) times the movement time: balances truncation and round-off.
        return _FLOW_STEP * duration

    @classmethod
    def from_phases(cls, kernels: Kernels, phase_t, phase_y, via_times) -> 'NodeTrajectory':
        """Concatenate per-phase nodes and evaluate their derivatives with ``kernels``."""
        t = np.concatenate(phase_t)
        y = np.concatenate(phase_y)
        dy, ddy = kernels.flow_derivatives(t, y, cls.flow_step(t[-1] - t[0]))
        return cls(t=t, y=y, dy=dy, ddy=ddy, via_times=np.asarray(via_times, dtype=float),
                   kernels=kernels)

    @property
    def n(self) -> int:
        """Return the number of joints."""
        return (self.y.shape[1] - 1) // 6

    @property
    def cost(self) -> float:
        """Return C_T of the whole movement (eq. 5.5), N^2 m^2 / s."""
        return float(self.y[-1, idx.cost(self.n)])

    def sample(self, t):
        """
        Interpolate the nodes at times ``t``.

        Parameters
        ----------
        t : array_like, shape (N,)
            Times in [t_0, t_f], s.

        Returns
        -------
        dict
            ``q``, ``qd`` (N, n) rad, rad/s and ``z``, ``zd`` (N, n) N m, N m/s from septic
            Hermite interpolation (values and three time derivatives at the nodes); ``qdd``
            (N, n) rad/s^2 from the arm's forward dynamics at (q, qd, z), so that the inverse
            dynamics of the samples returns z; ``psi`` (N, 3n) costate (quintic; at a via time
            its right limit); ``hand``, ``hand_velocity``, ``hand_acceleration`` (N, 2) m,
            m/s, m/s^2 and ``cost_jerk`` (C_J of those accelerations, m^2/s^5, as
            :func:`~mtc_planner.core.metrics.jerk_cost` computes it).

        """
        t = np.asarray(t, dtype=float)
        n = self.n
        if self.kernels.backend == 'numba':
            return self._sample_compiled(t)
        i = np.clip(np.searchsorted(self.t, t, side='right') - 1, 0, self.t.size - 2)
        # A sample at a via time lies on the zero-length interval between the two limits:
        # move it to the next (proper) interval.
        i = np.where(self.t[i + 1] > self.t[i], i, np.minimum(i + 1, self.t.size - 2))
        coef = self._interval_coefficients()
        h = np.diff(self.t)[i]
        s = (t - self.t[i]) / h
        powers = np.vander(s, 8, increasing=True)[:, None, :]     # (N, 1, 8)
        local = coef[i]                                         # (N, 8, 5n)
        val = (powers @ local)[:, 0]
        first = ((powers[:, :, :7] * np.arange(1, 8)) @ local[:, 1:, :2 * n])[:, 0]
        first /= h[:, None]
        q, z, psi = val[:, :n], val[:, n:2 * n], val[:, 2 * n:]
        qd, zd = first[:, :n], first[:, n:]
        states = np.zeros((t.size, 6 * n + 1))
        states[:, idx.theta(n)] = q
        states[:, idx.theta_dot(n)] = qd
        states[:, idx.z(n)] = z
        qdd = self.kernels.rhs(t, states)[:, idx.theta_dot(n)]
        # The hand from the kernels' link lengths, as the compiled sampler does.
        length = self.kernels.model.length
        phi, phid, phidd = (np.cumsum(a, axis=1) for a in (q, qd, qdd))
        cp, sp = np.cos(phi), np.sin(phi)
        hand = np.stack([cp @ length, sp @ length], axis=1)
        hand_vel = np.stack([-(sp * phid) @ length, (cp * phid) @ length], axis=1)
        centripetal = phid * phid
        hand_acc = np.stack([-(sp * phidd + cp * centripetal) @ length,
                             (cp * phidd - sp * centripetal) @ length], axis=1)
        # C_J as jerk_cost computes it from accelerations, without its finiteness check (a
        # diverged iterate is reported, not raised).
        dv = np.diff(hand_acc, axis=0)
        cost_jerk = 0.5 * float(np.sum(np.sum(dv * dv, axis=1) / np.diff(t)))
        return {'q': q, 'qd': qd, 'qdd': qdd, 'z': z, 'zd': zd, 'psi': psi, 'hand': hand,
                'hand_velocity': hand_vel, 'hand_acceleration': hand_acc,
                'cost_jerk': cost_jerk}

    def _interval_coefficients(self):
        """
        Return the Hermite polynomial coefficients in s of every node interval, (M-1, 8, 5n).

        Columns (theta, z) septic, then psi quintic (coefficients 6 and 7 zero); see
        :meth:`sample`. Zero-length intervals (via times) get finite, unused coefficients.
        """
        n = self.n
        h = np.diff(self.t)[:, None]
        th, w, z, pz, ps = idx.theta(n), idx.theta_dot(n), idx.z(n), idx.psi_z(n), idx.psi(n)
        cols = np.r_[np.arange(th.start, th.stop), np.arange(z.start, z.stop)]
        cols2 = np.r_[np.arange(w.start, w.stop), np.arange(pz.start, pz.stop)]
        h_pow = np.vander(h[:, 0], 4, increasing=True)[:, :, None]   # (M-1, 4, 1)
        # Values and derivatives (M, k, d), scaled by powers of the interval length at both
        # ends of every interval, then mapped to coefficients by the Hermite matrices.
        coef = np.zeros((h.shape[0], 8, 5 * n))
        derivs = np.stack([self.y[:, cols], self.dy[:, cols], self.dy[:, cols2],
                           self.ddy[:, cols2]], axis=1)
        data = np.concatenate([derivs[:-1] * h_pow, derivs[1:] * h_pow], axis=1)
        coef[:, :, :2 * n] = _HERMITE[4] @ data
        derivs = np.stack([self.y[:, ps], self.dy[:, ps], self.ddy[:, ps]], axis=1)
        data = np.concatenate([derivs[:-1] * h_pow[:, :3], derivs[1:] * h_pow[:, :3]], axis=1)
        coef[:, :6, 2 * n:] = _HERMITE[3] @ data
        return coef

    def _sample_compiled(self, t):
        """Return :meth:`sample`'s dict, computed by the numba kernel."""
        n, count = self.n, t.size
        out = {name: np.empty((count, n)) for name in ('q', 'qd', 'qdd', 'z', 'zd')}
        out['psi'] = np.empty((count, 3 * n))
        for name in ('hand', 'hand_velocity', 'hand_acceleration'):
            out[name] = np.empty((count, 2))
        cost_j = np.zeros(1)
        model = self.kernels.model
        _sample_nb(self.t, self.y, self.dy, self.ddy, t, _HERMITE[4], _HERMITE[3], n,
                   model.packed, model.has_force, out['q'], out['qd'], out['qdd'], out['z'],
                   out['zd'], out['psi'], out['hand'], out['hand_velocity'],
                   out['hand_acceleration'], cost_j)
        out['cost_jerk'] = float(cost_j[0])
        return out


class TorqueChangeResult(OptimizeResult):
    """
    A planned minimum torque-change movement (a :class:`scipy.optimize.OptimizeResult`).

    Sampled arrays have time on axis 0 (N samples, the problem's period).

    Attributes
    ----------
    model : str
        'min-torque-change'.
    method : str
        Solver ('msn' or 'shooting').
    backend : str
        Kernel backend that ran ('numba' or 'numpy').
    t : ndarray, shape (N,)
        Sample times, s.
    joint_positions, joint_velocities, joint_accelerations : ndarray, shape (N, n)
        rad, rad/s, rad/s^2.
    torques : ndarray, shape (N, n)
        Actuator torques z, N m.
    torque_rates : ndarray, shape (N, n)
        dz/dt = u = psi_z, N m/s.
    costate : ndarray, shape (N, 3n)
        psi = (psi_theta, psi_thetadot, psi_z), the paper's sign convention (u = psi_z).
    hand, hand_velocity : ndarray, shape (N, 2)
        Hand position (m) and velocity (m/s).
    cost_torque_change : float
        C_T (eq. 2.3) integrated by the solver's scheme, N^2 m^2 / s.
    cost_jerk : float
        C_J (eq. 2.1) of the sampled hand acceleration
        (:func:`~mtc_planner.core.metrics.jerk_cost`), m^2 / s^5.
    via_times : ndarray, shape (m,)
        Optimal passage times of the via points, s.
    success, converged : bool
        Whether the solver converged (the two are the same).
    status : Status
        Outcome code.
    message : str
        Description of the outcome.
    nit : int
        Iterations.
    nfev : int
        Evaluations of the state-costate right-hand side (per state, per stage).
    solve_time : float
        Wall time of the solve including sampling, s.
    history : list of dict
        Per-iteration record (solver-specific keys, see the solver).
    nodes : NodeTrajectory
        The solution at the integration steps.
    problem : MovementProblem
        The problem solved.

    """

    @classmethod
    def from_nodes(cls, problem: MovementProblem, nodes: NodeTrajectory, *, method: str,
                   status: Status, message: str, nit: int, nfev: int, solve_time: float,
                   history, backend: str) -> 'TorqueChangeResult':
        """
        Sample ``nodes`` at the problem's period and assemble the result.

        ``solve_time`` is the solver's time so far; the sampling time is added to it.
        """
        t_samp = time.perf_counter()
        t = problem.sample_times()
        smp = nodes.sample(t)
        q, qd, qdd = smp['q'], smp['qd'], smp['qdd']
        status = Status(status)
        if np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.all(np.isfinite(qdd)):
            hand, hand_vel, c_j = smp['hand'], smp['hand_velocity'], smp['cost_jerk']
        else:
            # A diverged iterate: keep its numbers, do not feed NaN to the arm's checks.
            hand = hand_vel = np.full((t.size, 2), np.nan)
            c_j = np.nan
            if status == Status.CONVERGED:
                status = Status.DIVERGED
        converged = status == Status.CONVERGED
        solve_time = float(solve_time) + (time.perf_counter() - t_samp)
        return cls(model='min-torque-change', method=method, backend=backend, t=t,
                   joint_positions=q, joint_velocities=qd, joint_accelerations=qdd,
                   torques=smp['z'], torque_rates=smp['zd'], costate=smp['psi'], hand=hand,
                   hand_velocity=hand_vel, cost_torque_change=nodes.cost,
                   cost_jerk=c_j, via_times=nodes.via_times.copy(),
                   success=converged, converged=converged, status=status, message=message,
                   nit=int(nit), nfev=int(nfev), solve_time=solve_time, history=history,
                   nodes=nodes, problem=problem)
