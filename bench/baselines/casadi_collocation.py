# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Baseline: the minimum torque-change movement by direct collocation with CasADi and IPOPT.

What a user without this project would write: the optimal control problem of Uno, Kawato &
Suzuki (1989) eqs. 2.3 and 5.1 to 5.4 transcribed by Hermite-Simpson collocation (compressed
form: the midpoint state is an expression of the node values, Simpson quadrature of the cost)
and solved by IPOPT with exact Hessians through CasADi.

* State X = (theta, theta_dot, z) (rad, rad/s, N m), control u = dz/dt (N m/s), cost
  C_T = 1/2 int |u|^2 dt (N^2 m^2 / s).
* Dynamics written here from the Lagrangian in absolute link angles phi = T theta, with the
  arm's constant coefficients (c_jk, beta_j, L_j, b_j, gravity, linear hand force) taken from
  :class:`~mtc_planner.core.hamiltonian.KernelModel`; the smoke test compares them with
  :meth:`~mtc_planner.core.arm.Arm.forward_dynamics`::

      M(theta) theta_ddot = z - T^T (S(phi) phid^2 + dV/dphi - Q_F) - B theta_dot,
      M = T^T D(phi) T,  D_jk = c_jk cos(phi_j - phi_k),  S_jk = c_jk sin(phi_j - phi_k),
      dV/dphi_j = beta_j (g_x sin phi_j - g_y cos phi_j),  Q_F,j = L_j e'(phi_j) . F.

* Via points: one phase per segment between via points, each with its share of the
  intervals (by the minimum-jerk passage times); the passage times are decision variables
  (free, as in the project's solver), the hand is constrained to the via point at each.
* Boundary conditions of the problem (X_0, X_f: at rest, holding torque). With a free final
  posture (a hand goal on a redundant arm, ``problem.free_goal``) the final posture is a
  decision variable like any other: the hand on the goal, at rest, the torque the holding
  torque of whatever posture the NLP picks (no transversality condition: it is what IPOPT's
  optimality conditions imply).
* Initial guess: the project's minimum-jerk joint-space reference
  (:func:`~mtc_planner.core.initial_guess.reference_trajectory`), its torques by inverse
  dynamics and their rates, i.e. the same start as the project's fast solver.

``HermiteSimpson(problem)`` builds the NLP and the IPOPT solver (``build_time``); ``solve()``
runs IPOPT (``solve_time``, the solve alone). Point-to-point and via-point movements, any
number of links, gravity, payload and a linear hand spring.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np
from scipy.optimize import OptimizeResult

from mtc_planner.core.hamiltonian import KernelModel
from mtc_planner.core.initial_guess import reference_trajectory
from mtc_planner.core.problem import MovementProblem

__all__ = ['HermiteSimpson', 'arm_dynamics', 'DEFAULT_INTERVALS']

# Collocation intervals over the whole movement (issue 9: about 250).
DEFAULT_INTERVALS = 250
# IPOPT's convergence tolerance (scaled NLP error).
DEFAULT_TOL = 1e-9
# Smallest phase duration when via times are free, as a fraction of the movement time.
_MIN_PHASE = 0.02


def arm_dynamics(model: KernelModel):
    """
    Return a CasADi function ``f(X, u) -> dX/dt`` of the arm (eq. 5.1 with dz/dt = u).

    Parameters
    ----------
    model : KernelModel
        Constant coefficients of the arm (payload folded in).

    Returns
    -------
    casadi.Function
        ``f(X (3n), u (n)) -> dX/dt (3n)``.

    """
    n = model.n
    x = ca.SX.sym('X', 3 * n)
    u = ca.SX.sym('u', n)
    theta, theta_dot, z = x[:n], x[n:2 * n], x[2 * n:]
    tri = ca.DM(np.tril(np.ones((n, n))))          # phi = T theta
    phi = ca.mtimes(tri, theta)
    phid = ca.mtimes(tri, theta_dot)
    d_mat = ca.SX(n, n)
    s_mat = ca.SX(n, n)
    for j in range(n):
        for k in range(n):
            d_mat[j, k] = model.c[j, k] * ca.cos(phi[j] - phi[k])
            s_mat[j, k] = model.c[j, k] * ca.sin(phi[j] - phi[k])
    gx, gy = float(model.gravity[0]), float(model.gravity[1])
    dv = ca.vertcat(*[model.beta[j] * (gx * ca.sin(phi[j]) - gy * ca.cos(phi[j]))
                      for j in range(n)])
    w = ca.mtimes(s_mat, phid ** 2) + dv
    if model.has_force:
        hand = ca.vertcat(sum(model.length[j] * ca.cos(phi[j]) for j in range(n)),
                          sum(model.length[j] * ca.sin(phi[j]) for j in range(n)))
        hand_vel = ca.vertcat(sum(-model.length[j] * ca.sin(phi[j]) * phid[j] for j in range(n)),
                              sum(model.length[j] * ca.cos(phi[j]) * phid[j] for j in range(n)))
        force = (ca.mtimes(ca.DM(model.kp), hand - ca.DM(model.anchor))
                 + ca.mtimes(ca.DM(model.kv), hand_vel))
        q_f = ca.vertcat(*[model.length[j] * (-ca.sin(phi[j]) * force[0]
                                              + ca.cos(phi[j]) * force[1]) for j in range(n)])
        w = w - q_f
    mass = ca.mtimes([tri.T, d_mat, tri])
    bias = ca.mtimes(tri.T, w) + ca.DM(model.visc) * theta_dot
    theta_ddot = ca.solve(mass, z - bias)
    return ca.Function('f', [x, u], [ca.vertcat(theta_dot, theta_ddot, u)], ['X', 'u'],
                       ['Xdot'])


def _holding(model: KernelModel):
    """Return a CasADi function ``g(theta) -> holding torque (n)``, N m (at rest)."""
    n = model.n
    theta = ca.SX.sym('theta', n)
    tri = ca.DM(np.tril(np.ones((n, n))))
    phi = ca.mtimes(tri, theta)
    gx, gy = float(model.gravity[0]), float(model.gravity[1])
    w = ca.vertcat(*[model.beta[j] * (gx * ca.sin(phi[j]) - gy * ca.cos(phi[j]))
                     for j in range(n)])
    if model.has_force:
        hand = ca.vertcat(sum(model.length[j] * ca.cos(phi[j]) for j in range(n)),
                          sum(model.length[j] * ca.sin(phi[j]) for j in range(n)))
        force = ca.mtimes(ca.DM(model.kp), hand - ca.DM(model.anchor))
        w = w - ca.vertcat(*[model.length[j] * (-ca.sin(phi[j]) * force[0]
                                                + ca.cos(phi[j]) * force[1]) for j in range(n)])
    return ca.Function('g', [theta], [ca.mtimes(tri.T, w)])


def _hand(model: KernelModel):
    """Return a CasADi function ``p(theta) -> hand position (2)``, m."""
    n = model.n
    theta = ca.SX.sym('theta', n)
    phi = ca.cumsum(theta)
    p = ca.vertcat(sum(model.length[j] * ca.cos(phi[j]) for j in range(n)),
                   sum(model.length[j] * ca.sin(phi[j]) for j in range(n)))
    return ca.Function('p', [theta], [p])


class HermiteSimpson:
    """
    Direct collocation (Hermite-Simpson) of the minimum torque-change problem, with IPOPT.

    Parameters
    ----------
    problem : MovementProblem
        The movement (boundary conditions, via points, arm and environment).
    intervals : int
        Collocation intervals over the whole movement (split among the phases).
    tol : float
        IPOPT tolerance.

    Attributes
    ----------
    build_time : float
        Wall time of building the NLP and the solver, s.

    """

    def __init__(self, problem: MovementProblem, intervals: int = DEFAULT_INTERVALS,
                 tol: float = DEFAULT_TOL, expand: bool = True):
        """Build the NLP (variables, objective, dynamics, boundary conditions) and IPOPT."""
        if not isinstance(problem, MovementProblem):
            raise ValueError(f'problem must be a MovementProblem, got {type(problem).__name__}')
        if int(intervals) != intervals or intervals < problem.n_via + 1:
            raise ValueError(f'intervals must be an integer >= {problem.n_via + 1}, got '
                             f'{intervals!r}')
        if not (np.isfinite(tol) and tol > 0):
            raise ValueError(f'tol must be positive, got {tol!r}')
        t0 = time.perf_counter()
        self.problem = problem
        self.expand = bool(expand)
        model = KernelModel.from_arm(problem.arm)
        if model.force is not None:
            raise ValueError('the collocation baseline supports no hand force or a Spring')
        n, T = problem.n, problem.duration
        nx = 3 * n
        self.reference = reference_trajectory(problem)
        guess_tv = np.asarray(self.reference.via_times, dtype=float)
        bounds = np.concatenate([[0.0], guess_tv, [T]])
        phases = problem.n_via + 1
        share = np.diff(bounds) / T * intervals
        counts = np.maximum(1, np.round(share).astype(int))
        counts[np.argmax(counts)] += intervals - counts.sum()
        self.counts = counts
        f = arm_dynamics(model)
        hand = _hand(model)

        # ---------------------------------------------------------------- variables
        # Node states and controls of every phase (the last node of a phase is the first of
        # the next), midpoint controls of every interval, free passage times.
        total = int(counts.sum())
        xs = ca.MX.sym('X', nx, total + 1)
        us = ca.MX.sym('u', n, total + 1)
        ums = ca.MX.sym('um', n, total)
        tv = ca.MX.sym('tv', problem.n_via)
        w = ca.vertcat(ca.vec(xs), ca.vec(us), ca.vec(ums), tv)
        self._unpack = ca.Function('unpack', [w], [xs, us, ums, tv])
        times = ca.vertcat(0.0, tv, T)

        # ---------------------------------------------------------------- objective, dynamics
        # One mapped call of the dynamics per phase keeps the expression graph (and IPOPT's
        # exact Hessian) small: building scalar expressions for every interval takes seconds.
        cost = 0
        defects = []
        first = np.concatenate([[0], np.cumsum(counts)])
        for p in range(phases):
            m = int(counts[p])
            a, b = int(first[p]), int(first[p + 1])
            h = (times[p + 1] - times[p]) / m
            xk = xs[:, a:b + 1]
            uk = us[:, a:b + 1]
            fk = f.map(m + 1)(xk, uk)
            xm = 0.5 * (xk[:, :-1] + xk[:, 1:]) + h / 8.0 * (fk[:, :-1] - fk[:, 1:])
            fm = f.map(m)(xm, ums[:, a:b])
            defects.append(ca.vec(xk[:, 1:] - xk[:, :-1]
                                  - h / 6.0 * (fk[:, :-1] + 4.0 * fm + fk[:, 1:])))
            cost += h / 12.0 * (ca.sumsqr(uk[:, :-1]) + 4.0 * ca.sumsqr(ums[:, a:b])
                                + ca.sumsqr(uk[:, 1:]))

        # ---------------------------------------------------------------- boundary conditions
        via_rows = [hand(xs[:n, first[p]]) - ca.DM(problem.via[p - 1])
                    for p in range(1, phases)]
        if problem.free_goal:
            xf = xs[:, total]
            ends = [xs[:, 0] - ca.DM(problem.x0), hand(xf[:n]) - ca.DM(problem.hand_goal),
                    xf[n:2 * n], xf[2 * n:] - _holding(model)(xf[:n])]
        else:
            ends = [xs[:, 0] - ca.DM(problem.x0), xs[:, total] - ca.DM(problem.xf)]
        order = [times[p + 1] - times[p] for p in range(phases)] if problem.n_via else []
        g = ca.vertcat(*defects, *ends, *via_rows, *order)
        n_eq = g.numel() - len(order)
        self._lbg = np.concatenate([np.zeros(n_eq), np.full(len(order), _MIN_PHASE * T)])
        self._ubg = np.concatenate([np.zeros(n_eq), np.full(len(order), np.inf)])

        # ---------------------------------------------------------------- initial guess
        node_t = np.concatenate([np.linspace(bounds[p], bounds[p + 1], counts[p] + 1)[:-1]
                                 for p in range(phases)] + [[T]])
        mid_t = 0.5 * (node_t[:-1] + node_t[1:])
        self.guess = np.concatenate([self._guess_x(node_t).ravel(order='C'),
                                     self._guess_u(node_t).ravel(order='C'),
                                     self._guess_u(mid_t).ravel(order='C'), guess_tv])

        # ---------------------------------------------------------------- solver
        opts = {'expand': self.expand, 'ipopt.print_level': 0, 'print_time': False,
                'ipopt.sb': 'yes', 'ipopt.tol': float(tol), 'ipopt.max_iter': 500}
        self._solver = ca.nlpsol('hs', 'ipopt', {'x': w, 'f': cost, 'g': g}, opts)
        self._first = first
        self.build_time = time.perf_counter() - t0

    def _guess_x(self, t):
        """Return the reference states, in the column-major layout of ``vec(X)``."""
        q, qd, qdd = self.reference(t)
        z = self.problem.arm.inverse_dynamics(q, qd, qdd, t)
        return np.hstack([q, qd, z])

    def _guess_u(self, t):
        """Return the reference torque rates (central differences of z), ``vec(u)`` layout."""
        e = 1e-5 * self.problem.duration
        tp = np.clip(t + e, 0.0, self.problem.duration)
        tm = np.clip(t - e, 0.0, self.problem.duration)
        return (self._guess_x(tp)[:, 2 * self.problem.n:]
                - self._guess_x(tm)[:, 2 * self.problem.n:]) / (tp - tm)[:, None]

    def solve(self) -> OptimizeResult:
        """
        Run IPOPT from the minimum-jerk guess.

        Returns
        -------
        OptimizeResult
            ``t`` (M,) node times s; ``joint_positions``, ``joint_velocities``, ``torques``,
            ``torque_rates`` (M, n); ``hand`` (M, 2) m; ``cost_torque_change``;
            ``via_times`` (m,) s; ``success``, ``status`` (IPOPT's return status), ``nit``,
            ``solve_time`` (IPOPT alone, s) and ``build_time`` (s).

        """
        t0 = time.perf_counter()
        sol = self._solver(x0=self.guess, lbg=self._lbg, ubg=self._ubg)
        solve_time = time.perf_counter() - t0
        stats = self._solver.stats()
        xs, us, _, tv = (np.array(a) for a in self._unpack(sol['x']))
        prob, n = self.problem, self.problem.n
        tv = tv.ravel()
        bounds = np.concatenate([[0.0], tv, [prob.duration]])
        node_t = np.concatenate([np.linspace(bounds[p], bounds[p + 1], self.counts[p] + 1)[:-1]
                                 for p in range(prob.n_via + 1)] + [[prob.duration]])
        q = xs[:n].T
        return OptimizeResult(
            method='casadi-hs', t=node_t, joint_positions=q, joint_velocities=xs[n:2 * n].T,
            torques=xs[2 * n:].T, torque_rates=us.T, hand=prob.arm.forward_kinematics(q),
            cost_torque_change=float(sol['f']),
            via_times=tv, success=bool(stats['success']), status=stats['return_status'],
            nit=int(stats['iter_count']), solve_time=solve_time, build_time=self.build_time)
