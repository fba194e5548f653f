# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Baseline: the minimum torque-change movement as a boundary-value problem for scipy's solve_bvp.

The indirect route a user would take with scipy alone: the state-costate system of Uno, Kawato
& Suzuki (1989) eq. 5.6, dY/dt = F(Y) with Y = (X, psi, c) (the project's field,
:meth:`~mtc_planner.core.hamiltonian.Kernels.rhs`, numpy backend; c accumulates C_T), handed
to :func:`scipy.integrate.solve_bvp` (collocation with residual control) with the boundary
conditions of eq. 5.4 and c(0) = 0.

Via points with free passage times are a multipoint problem, which solve_bvp does not take
directly: every phase between via points is mapped to s in [0, 1] (t = t_p + s (t_{p+1} - t_p)),
the phases' states are stacked into one system, and the passage times t_v and the interior
multipliers nu_v (2 each) are unknown parameters. The interior-point conditions are those of
the project's solver (:mod:`~mtc_planner.core.multiple_shooting`): X and psi continuous
except psi_theta(t_v+) = psi_theta(t_v-) + J(q)^T nu, the hand at the via point, and
nu . (J(q) theta_dot) = 0 (optimal passage time).

Initial guess: the project's minimum-jerk reference and its costate
(:func:`~mtc_planner.core.initial_guess.costate_along`) on a uniform mesh, the same start as
the project's fast solver.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
from scipy.integrate import solve_bvp
from scipy.optimize import OptimizeResult

from mtc_planner.core.hamiltonian import idx, make_kernels, state_size
from mtc_planner.core.initial_guess import (costate_along, reference_trajectory, SIDES,
                                            via_jump_multiplier)
from mtc_planner.core.problem import MovementProblem

__all__ = ['solve_state_costate_bvp', 'DEFAULT_NODES', 'DEFAULT_TOL']

# Initial mesh nodes per phase, and solve_bvp's relative tolerance on the collocation residual.
DEFAULT_NODES = 51
DEFAULT_TOL = 1e-6
# Largest mesh solve_bvp may grow to.
_MAX_NODES = 20_000


def solve_state_costate_bvp(problem: MovementProblem, tol: float = DEFAULT_TOL,
                            nodes: int = DEFAULT_NODES) -> OptimizeResult:
    """
    Solve the state-costate BVP of ``problem`` with :func:`scipy.integrate.solve_bvp`.

    Parameters
    ----------
    problem : MovementProblem
        The movement.
    tol : float
        ``tol`` of solve_bvp (relative collocation residual).
    nodes : int
        Initial mesh nodes per phase.

    Returns
    -------
    OptimizeResult
        ``t`` (M,) s, the final mesh (a via time appears twice, as the end of one phase and
        the start of the next); ``joint_positions``, ``joint_velocities``, ``torques``
        (M, n) rad, rad/s, N m; ``hand`` (M, 2) m;
        ``cost_torque_change``; ``via_times`` (m,) s; ``success``, ``status``, ``message``,
        ``nodes`` (final mesh size per phase); ``solve_time`` (s, guess included),
        ``sol`` (solve_bvp's result) and ``joint_positions_at(t)``, its interpolant: joint
        angles (M, n) at times t (M,).

    """
    if not isinstance(problem, MovementProblem):
        raise ValueError(f'problem must be a MovementProblem, got {type(problem).__name__}')
    t_start = time.perf_counter()
    n, T, P = problem.n, problem.duration, problem.n_via
    arm = problem.arm
    d = state_size(n)
    kernels = make_kernels(arm, 'numpy')
    phases = P + 1
    ref = reference_trajectory(problem)
    bounds0 = np.concatenate([[0.0], ref.via_times, [T]])
    s = np.linspace(0.0, 1.0, nodes)

    # ---------------------------------------------------------------- initial guess
    y_guess = np.zeros((phases * d, nodes))
    p_guess = np.zeros(3 * P)
    for p in range(phases):
        t = bounds0[p] + s * (bounds0[p + 1] - bounds0[p])
        sides = np.array([SIDES['forward']] + [SIDES['central']] * (nodes - 2)
                         + [SIDES['backward']])
        y = costate_along(problem, ref, kernels, t, sides)
        y[:, idx.cost(n)] = 0.0
        y_guess[p * d:(p + 1) * d] = y.T
        if p:
            left = y_guess[(p - 1) * d:p * d, -1]
            jump = y[0, idx.psi_theta(n)] - left[idx.psi_theta(n)]
            p_guess[3 * (p - 1):3 * (p - 1) + 2] = via_jump_multiplier(
                arm, y[0, idx.theta(n)], jump)
            p_guess[3 * (p - 1) + 2] = bounds0[p]

    def phase_bounds(params):
        return np.concatenate([[0.0], params[2::3][:P] if P else [], [T]])

    # ---------------------------------------------------------------- dynamics
    def fun(s_mesh, y, params=None):
        bounds = phase_bounds(params) if P else bounds0
        out = np.empty_like(y)
        for p in range(phases):
            dur = bounds[p + 1] - bounds[p]
            t = bounds[p] + s_mesh * dur
            block = y[p * d:(p + 1) * d].T
            out[p * d:(p + 1) * d] = dur * kernels.rhs(t, block).T
        return out

    # ---------------------------------------------------------------- boundary conditions
    def bc(ya, yb, params=None):
        rows = [ya[idx.x(n)] - problem.x0, [ya[idx.cost(n)]]]
        for v in range(P):
            left, right = yb[v * d:(v + 1) * d], ya[(v + 1) * d:(v + 2) * d]
            nu = params[3 * v:3 * v + 2]
            q, qd = left[idx.theta(n)], left[idx.theta_dot(n)]
            jac = arm.jacobian(q)
            jump = right - left
            jump[idx.psi_theta(n)] -= jac.T @ nu
            rows += [jump, arm.forward_kinematics(q) - problem.via[v], [nu @ (jac @ qd)]]
        last = yb[P * d:(P + 1) * d]
        rows.append(last[idx.x(n)] - problem.xf)
        return np.concatenate(rows)

    # ---------------------------------------------------------------- solve
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)
        sol = solve_bvp(fun, bc, s, y_guess, p=p_guess if P else None, tol=tol,
                        max_nodes=_MAX_NODES)
    solve_time = time.perf_counter() - t_start
    bounds = phase_bounds(sol.p) if P else bounds0
    ts, xs = [], []
    for p in range(phases):
        block = sol.y[p * d:(p + 1) * d]
        ts.append(bounds[p] + sol.x * (bounds[p + 1] - bounds[p]))
        xs.append(block[idx.x(n)].T)
    # c is continuous across via points: its value at the end of the last phase is C_T.
    cost = float(sol.y[P * d + idx.cost(n), -1])
    x = np.concatenate(xs)
    q = x[:, idx.theta(n)]

    def joint_positions_at(t):
        # solve_bvp's C1 cubic interpolant of the phase holding each time.
        t = np.asarray(t, dtype=float)
        p = np.clip(np.searchsorted(bounds, t, side='right') - 1, 0, P)
        out = np.empty((t.size, n))
        for k in np.unique(p):
            rows = p == k
            s_k = (t[rows] - bounds[k]) / (bounds[k + 1] - bounds[k])
            out[rows] = sol.sol(s_k)[k * d + idx.theta(n).start:k * d + idx.theta(n).stop].T
        return out

    return OptimizeResult(
        method='solve_bvp', t=np.concatenate(ts), joint_positions=q,
        joint_velocities=x[:, idx.theta_dot(n)], torques=x[:, idx.z(n)],
        hand=arm.forward_kinematics(q), cost_torque_change=cost, via_times=bounds[1:-1],
        success=bool(sol.success), status=int(sol.status), message=sol.message,
        nodes=int(sol.x.size), solve_time=solve_time, sol=sol,
        joint_positions_at=joint_positions_at)
