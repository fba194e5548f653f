# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The Newton-like shooting scheme of Uno, Kawato & Suzuki (1989), section 5, as published.

Guess the initial costate alpha = psi(t_0) (eq. 5.8), integrate the state and the costate
forward from X(t_0) = X_0 (eq. 5.6; X_0 may be a moving state), and measure the residual
E = X_f - X(t_f) (eq. 5.7).
The matrix S(alpha, eps) of eq. 5.10 is built column by column from E(alpha + eps e_j) for
j = 1..3n, and alpha is updated by the slowed-down Newton step (eq. 5.11 with the slowdown
factor of Fig. 9)::

    alpha^(k+1) = alpha^k - gamma S(alpha^k, eps)^-1 E(alpha^k),     0 < gamma <= 1,

starting from alpha^1 = 0, with gamma = 0.4 as in Fig. 9. Every iteration is recorded
(alpha, E, |E|, C_T and the hand path and speed), so that Fig. 9 can be redrawn.

The integration is classical RK4 at the sampling period (1 ms by default), so that every
step is an output sample; eps is the paper's single positive perturbation of every
component of alpha. Point-to-point movements only: the paper computes its via-point
movements (Fig. 5) without describing the extension; use the 'msn' method for them.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from mtc_planner.core.hamiltonian import idx, make_kernels, state_size
from mtc_planner.core.problem import MovementProblem
from mtc_planner.core.result import NodeTrajectory, Status, TorqueChangeResult
from mtc_planner.core.tableaus import TABLEAUS

__all__ = ['PaperShooting']

# |E| beyond which the iteration counts as diverged (scaled units, see ``tol``).
_DIVERGED = 1e8


class PaperShooting:
    """
    The paper's shooting scheme (``method='shooting'``), eqs. 5.7 to 5.11.

    Parameters
    ----------
    problem : MovementProblem
        A point-to-point movement (no via points).
    gamma : float
        Slowdown factor, 0 < gamma <= 1 (gamma = 1 is the plain Newton scheme of eq. 5.11).
    epsilon : float
        Perturbation parameter eps of eq. 5.10 (in the units of alpha).
    alpha0 : array_like, shape (3n,), optional
        Starting costate alpha^1; zero by default, as in the paper.
    integrator : {'rk4', 'dop853'}
        Fixed-step scheme.
    max_step : float, optional
        Integration step, s; the problem's sampling period by default.
    backend : {'auto', 'numba', 'numpy'}
        Kernel implementation.
    tol : float
        Convergence threshold on the largest component of E scaled by the movement's
        natural units (rad; |q_f - q_0| / t_f for velocities; the largest torque of the
        first-order guess M |q_f - q_0| / t_f^2 or the holding torques for z).
    maxiter : int
        Iteration limit.
    record_paths : bool
        Keep each iteration's hand path in the history (needed for Fig. 9).

    """

    method = 'shooting'

    def __init__(self, problem: MovementProblem, *, gamma: float = 0.4, epsilon: float = 1e-6,
                 alpha0=None, integrator: str = 'rk4', max_step=None, backend: str = 'auto',
                 tol: float = 1e-9, maxiter: int = 300, record_paths: bool = True):
        """Validate the options."""
        if not isinstance(problem, MovementProblem):
            raise ValueError(f'problem must be a MovementProblem, got {type(problem).__name__}')
        if problem.n_via:
            raise ValueError("method 'shooting' (the paper's scheme) plans point-to-point "
                             "movements; use method 'msn' for via points")
        if not (np.isfinite(gamma) and 0.0 < gamma <= 1.0):
            raise ValueError(f'gamma must satisfy 0 < gamma <= 1, got {gamma!r}')
        if not (np.isfinite(epsilon) and epsilon > 0.0):
            raise ValueError(f'epsilon must be positive, got {epsilon!r}')
        if integrator not in TABLEAUS:
            raise ValueError(f'integrator must be one of {sorted(TABLEAUS)}, got {integrator!r}')
        step = problem.dt if max_step is None else max_step
        if not (np.isfinite(step) and step > 0.0):
            raise ValueError(f'max_step must be positive, got {max_step!r}')
        if not (np.isfinite(tol) and tol > 0.0):
            raise ValueError(f'tol must be positive, got {tol!r}')
        if int(maxiter) != maxiter or maxiter < 1:
            raise ValueError(f'maxiter must be a positive integer, got {maxiter!r}')
        n = problem.n
        if alpha0 is None:
            alpha = np.zeros(3 * n)
        else:
            alpha = np.array(alpha0, dtype=float)
            if alpha.shape != (3 * n,) or not np.all(np.isfinite(alpha)):
                raise ValueError(f'alpha0 must be a finite array of shape ({3 * n},), got '
                                 f'{np.shape(alpha0)}')
        self.problem = problem
        self.gamma = float(gamma)
        self.epsilon = float(epsilon)
        self.alpha0 = alpha
        self.tableau = TABLEAUS[integrator]
        self.kernels = make_kernels(problem.arm, backend)
        self.tol = float(tol)
        self.maxiter = int(maxiter)
        self.record_paths = bool(record_paths)
        self.steps = max(1, int(np.ceil(problem.duration / step - 1e-9)))

    def _scale(self) -> np.ndarray:
        """Return the natural units of the components of E, shape (3n,)."""
        prob, n = self.problem, self.problem.n
        # A moving start adds its velocity's reach over the movement (zero at rest).
        dq = max(float(np.max(np.abs(prob.qf - prob.q0))),
                 float(np.max(np.abs(prob.qd0))) * prob.duration, 1e-3)
        mass = np.linalg.norm(prob.arm.inertia_matrix(prob.q0), 2)
        torque = max(mass * dq / prob.duration ** 2, float(np.max(np.abs(prob.x0[idx.z(n)]))),
                     float(np.max(np.abs(prob.xf[idx.z(n)]))))
        return np.concatenate([np.ones(n), np.full(n, dq / prob.duration), np.full(n, torque)])

    def _shoot(self, alphas, record=False):
        """Integrate from X_0 with each initial costate in ``alphas`` (B, 3n)."""
        prob, n = self.problem, self.problem.n
        y0 = np.zeros((alphas.shape[0], state_size(n)))
        y0[:, idx.x(n)] = prob.x0
        y0[:, idx.psi(n)] = alphas
        return self.kernels.integrate(y0, 0.0, prob.duration / self.steps, self.steps,
                                      self.tableau, record=record)

    def solve(self) -> TorqueChangeResult:
        """Iterate eq. 5.11 and return a :class:`~mtc_planner.core.result.TorqueChangeResult`."""
        t_start = time.perf_counter()
        prob, n = self.problem, self.problem.n
        self.kernels.nrhs = 0
        scale = self._scale()
        alpha = self.alpha0.copy()
        eye = self.epsilon * np.eye(3 * n)
        history = []
        status, message, nit = Status.MAXITER, f'iteration limit {self.maxiter} reached', 0
        while True:
            # E(alpha) and E(alpha + eps e_j), j = 1..3n, in one batch (eq. 5.10).
            batch = np.vstack([alpha, alpha + eye])
            if self.record_paths:
                ends, traj = self._shoot(batch[:1], record=True)
                ends = np.vstack([ends, self._shoot(batch[1:])])
            else:
                ends = self._shoot(batch)
            err = prob.xf - ends[:, idx.x(n)]
            e_alpha = err[0]
            scaled = float(np.max(np.abs(e_alpha) / scale)) if np.all(np.isfinite(e_alpha)) \
                else np.inf
            entry = {'alpha': alpha.copy(), 'error': e_alpha.copy(),
                     'error_norm': float(np.linalg.norm(e_alpha)), 'scaled_error': scaled,
                     'cost': float(ends[0, idx.cost(n)])}
            if self.record_paths and np.isfinite(scaled):
                q = traj[0, :, idx.theta(n)]
                qd = traj[0, :, idx.theta_dot(n)]
                entry['t'] = np.linspace(0.0, prob.duration, self.steps + 1)
                entry['hand'] = prob.arm.forward_kinematics(q)
                entry['speed'] = np.linalg.norm(prob.arm.hand_velocity(q, qd), axis=1)
            history.append(entry)
            if scaled <= self.tol:
                status = Status.CONVERGED
                message = f'converged: largest scaled |E| {scaled:.2e} <= tol {self.tol:.1e}'
                break
            if not np.isfinite(scaled) or scaled > _DIVERGED:
                status, message = Status.DIVERGED, f'diverged at iteration {nit}'
                break
            if nit >= self.maxiter:
                break
            sens = (err[1:] - e_alpha).T / self.epsilon            # S(alpha, eps), eq. 5.10
            try:
                alpha = alpha - self.gamma * np.linalg.solve(sens, e_alpha)   # eq. 5.11
            except np.linalg.LinAlgError:
                status, message = Status.SINGULAR, f'S is singular at iteration {nit}'
                break
            nit += 1
        nodes = self._final_nodes(history, alpha, status)
        result = TorqueChangeResult.from_nodes(
            prob, nodes, method=self.method, status=status, message=message, nit=nit,
            nfev=self.kernels.nrhs, solve_time=time.perf_counter() - t_start, history=history,
            backend=self.kernels.backend)
        if status != Status.CONVERGED:
            warnings.warn(f'shooting: {message}', RuntimeWarning, stacklevel=2)
        return result

    def _final_nodes(self, history, alpha, status) -> NodeTrajectory:
        """Integrate the last alpha once more, recording every step."""
        if status != Status.CONVERGED:
            alpha = history[-1]['alpha']
        _, traj = self._shoot(alpha[None, :], record=True)
        t = np.linspace(0.0, self.problem.duration, self.steps + 1)
        return NodeTrajectory.from_phases(self.kernels, [t], [traj[0]], np.zeros(0))
