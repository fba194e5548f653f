# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Minimum-jerk hand trajectories (Flash & Hogan 1985), with and without via points.

The criterion is C_J = 1/2 int_0^T (x'''^2 + y'''^2) dt (Uno et al. 1989, eq. 2.1). Its
minimiser is a quintic between end points (Flash & Hogan eq. 2, Appendix A) and, with via
points, a quintic spline whose first four derivatives are continuous and whose fifth derivative
jumps at every via point (Appendix C, eq. C13). This module works in normalised time
s = t / T on [0, 1]; the coefficients are in metres and the physical derivatives follow by
dividing the s-derivatives by T^nu.

Derivation (done here because the printed Appendix C coefficients are garbled by OCR).

* Point to point. With D = x_1 - x_0, V_i = v_i T and A_i = a_i T^2, the quintic
  x_p(s) = sum_j c_j s^j meeting position, velocity and acceleration at both ends has
  c_0 = x_0, c_1 = V_0, c_2 = A_0 / 2 and::

      c_3 =  10 D - 6 V_0 - 4 V_1 - 3/2 A_0 + 1/2 A_1
      c_4 = -15 D + 8 V_0 + 7 V_1 + 3/2 A_0 -     A_1
      c_5 =   6 D - 3 V_0 - 3 V_1 - 1/2 A_0 + 1/2 A_1

  At rest at both ends this is eq. 2, x_p = x_0 + D (10 s^3 - 15 s^4 + 6 s^5), with
  C_J = 360 |D|^2 / T^5, peak speed 15/8 |D| / T and peak acceleration (10 / sqrt 3) |D| / T^2.

* Via points at given times s_k. Write x = x_p + g, where g is zero with its first two
  derivatives at both ends and g(s_k) = r_k := x_via,k - x_p(s_k). Then
  g = c_3' s^3 + c_4' s^4 + c_5' s^5 + sum_k pi_k (s - s_k)_+^5 / 120, a (3 + m)-square linear
  system per axis (one matrix, two right-hand sides), reduced to m x m by eliminating the
  constant end-condition block. Integrating by parts three times, the
  cross term int x_p''' g''' vanishes (x_p^(6) = 0 and g, g', g'' vanish at the ends), and
  int g'''^2 = -sum_k pi_k . r_k, so the normalised cost is::

      C(s_1..s_m) = C_p2p - 1/2 sum_k pi_k . r_k,        C_J = C / T^5.

  The same integration by parts gives dC/dx_via,k = -pi_k; moving a passage time along the
  optimal path (x_via fixed) gives the exact gradient::

      dC/ds_k = pi_k . x'(s_k),

  whose vanishing is Flash & Hogan's Hamiltonian-continuity condition (eq. C15).

* One via point, optimal passage time (Appendix C). For m = 1 the system solves in closed
  form: pi = -20 r / (s_1 (1 - s_1))^5, so::

      C(s_1) = C_p2p + 10 |x_via - x_p(s_1)|^2 / (s_1 (1 - s_1))^5.

  Setting dC/ds_1 = 0 and multiplying by (s_1 (1 - s_1))^6 / 10 gives the degree-11 polynomial
  (eq. C15 made explicit, for any boundary velocities and accelerations)::

      2 s (1 - s) x_p'(s) . P(s) + 5 (1 - 2 s) |P(s)|^2 = 0,     P(s) = x_via - x_p(s).

  Its real roots in (0, 1) are the candidate passage times; the one with the least cost is
  taken. At rest at both ends, x_p'(s) = 30 s^2 (1 - s)^2 D, which is the form Flash & Hogan
  reduce to a polynomial in tau_1.

* Several via points, optimal passage times: C is minimised over the segment durations
  (a softmax parametrisation keeps them positive and summing to T) by a trust-region Newton
  method with the exact gradient above; the result reports max_k |dC_J/dt_k| as the
  stationarity residual.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional
import warnings

import numpy as np
from scipy.optimize import OptimizeResult

__all__ = ['MinJerkSpline', 'MinJerkResult', 'JointTrajectory', 'point_to_point_coefficients',
           'minimum_jerk', 'optimal_via_time', 'joint_trajectory', 'sample_times']

# Default sampling period of planned trajectories, s (the project's 1 kHz control rate).
DEFAULT_DT = 1e-3
# Derivative orders stored in sampled trajectories: position, velocity, acceleration, jerk.
_SAMPLED_ORDERS = (0, 1, 2, 3)
# Shared read-only placeholders of point-to-point plans (no via points, no samples).
_NO_VIA = np.zeros((0, 2))
_NO_VIA.setflags(write=False)
_NO_KNOT = np.zeros(0)
_NO_KNOT.setflags(write=False)
_UNSAMPLED = dict.fromkeys(('t', 'position', 'velocity', 'acceleration', 'jerk'))
# Step of the central-difference Hessian in the passage-time search (log-duration units).
_HESS_STEP = 1e-5
# Via points closer than this to an end point or to each other (relative to the movement's
# extent, plus 1 um) make an optimal passage time degenerate and are rejected.
_COINCIDENT_RTOL = 1e-9
_COINCIDENT_ATOL = 1e-6

# Factorials k! for k = 0..5, used by derivative coefficients and truncated powers.
_FACT = np.array([1.0, 1.0, 2.0, 6.0, 24.0, 120.0])
# _DIFF[nu] maps quintic coefficients to those of the nu-th s-derivative (zero-padded):
# d^nu/ds^nu sum_j c_j s^j = sum_j c_{j+nu} (j+nu)!/j! s^j.
_DIFF = np.zeros((6, 6, 6))
for _nu in range(6):
    for _j in range(6 - _nu):
        _DIFF[_nu, _j, _j + _nu] = _FACT[_j + _nu] / _FACT[_j]
del _nu, _j
# Point-to-point quintic: (c_0..c_5) = _P2P @ (x_0, V_0, A_0, x_1, V_1, A_1), V = v T, A = a T^2
# (the formulas of the module docstring).
_P2P = np.array([[1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                 [0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
                 [0.0, 0.0, 0.5, 0.0, 0.0, 0.0],
                 [-10.0, -6.0, -1.5, 10.0, -4.0, 0.5],
                 [15.0, 8.0, 1.5, -15.0, 7.0, -1.0],
                 [-6.0, -3.0, -0.5, 6.0, -3.0, 0.5]])
# End conditions (position, velocity, acceleration at s = 1) on the coefficients of s^3..s^5,
# and its inverse.
_END = np.array([[1.0, 1.0, 1.0], [3.0, 4.0, 5.0], [6.0, 12.0, 20.0]])
_END_INV = np.linalg.inv(_END)
# The rest-to-rest profile 10 s^3 - 15 s^4 + 6 s^5 (Flash & Hogan eq. 2).
_REST = np.array([0.0, 0.0, 0.0, 10.0, -15.0, 6.0])
# Factors of the Appendix C polynomial, ascending powers: 1..5 (derivative of s^1..s^5),
# 2 s (1 - s) and 5 (1 - 2 s).
_ONE_TO_FIVE = np.arange(1.0, 6.0)
_TWO_S_ONE_MINUS_S = np.array([0.0, 2.0, -2.0])
_FIVE_ONE_MINUS_TWO_S = np.array([5.0, -10.0])
_POW_0_TO_11 = np.arange(12.0)
_ONE_TO_ELEVEN = np.arange(1.0, 12.0)
# Gram matrix of (6, 24 s, 60 s^2), the jerks of (s^3, s^4, s^5), on [0, 1]: per axis,
# int_0^1 (d^3 x/ds^3)^2 ds = c[3:]^T _JERK_GRAM c[3:].
_JERK_GRAM = np.array([[36.0, 72.0, 120.0], [72.0, 192.0, 360.0], [120.0, 360.0, 720.0]])


# --------------------------------------------------------------------------- input checks
def _point(name: str, value) -> np.ndarray:
    """Return a finite float array of shape (2,), or raise naming ``name``."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != (2,):
        raise ValueError(f'{name} must have shape (2,), got {arr.shape}')
    if not (math.isfinite(arr[0]) and math.isfinite(arr[1])):
        raise ValueError(f'{name} must be finite, got {arr.tolist()}')
    return arr


def _optional_point(name: str, value) -> np.ndarray:
    """Return ``value`` as for :func:`_point`, or zeros when it is None."""
    return np.zeros(2) if value is None else _point(name, value)


def _positive(name: str, value) -> float:
    """Return ``value`` as a finite positive float, or raise naming ``name``."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be a positive number, got {value!r}') from None
    if not (np.isfinite(out) and out > 0.0):
        raise ValueError(f'{name} must be positive and finite, got {value!r}')
    return out


def _via_array(via) -> np.ndarray:
    """Return via points as a finite array of shape (m, 2) (a single (2,) point is allowed)."""
    arr = np.asarray(via, dtype=float)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] == 0:
        raise ValueError(f'via must have shape (2,) or (m, 2) with m >= 1, got '
                         f'{np.shape(via)}')
    if not np.isfinite(arr).all():
        raise ValueError('via must be finite')
    return arr


# --------------------------------------------------------------------------- the spline
@dataclass(frozen=True, eq=False)
class MinJerkSpline:
    """
    Quintic spline in normalised time: x(s) = sum_j c_j s^j + sum_k pi_k (s - s_k)_+^5 / 120.

    Parameters
    ----------
    duration : float
        Movement time T, s.
    coefficients : ndarray, shape (6, 2)
        Coefficients c_0..c_5 of the global quintic, m (s = t / T).
    knots : ndarray, shape (m,)
        Normalised passage times s_k = t_k / T of the via points, strictly increasing in (0, 1).
    jumps : ndarray, shape (m, 2)
        Jumps pi_k of d^5 x / ds^5 at the knots, m.

    """

    duration: float
    coefficients: np.ndarray
    knots: np.ndarray
    jumps: np.ndarray

    def __post_init__(self):
        """Make the arrays read-only (the spline is immutable)."""
        for name in ('coefficients', 'knots', 'jumps'):
            getattr(self, name).setflags(write=False)

    @property
    def via_times(self) -> np.ndarray:
        """Return the via-point passage times t_k, s, shape (m,)."""
        return self.knots * self.duration

    def _eval(self, s: np.ndarray, orders) -> np.ndarray:
        """Return the time derivatives ``orders`` at normalised times s (N,), shape (N, k, 2)."""
        orders = np.asarray(orders)
        k = orders.size
        # One (N, 6) @ (6, 2k) product evaluates every order at once; the 1/T^nu of the
        # chain rule is folded into the coefficients.
        scale = self.duration ** -orders.astype(float)
        coef = (_DIFF[orders] @ self.coefficients) * scale[:, None, None]
        out = (_powers(s) @ coef.transpose(1, 0, 2).reshape(6, 2 * k)).reshape(s.size, k, 2)
        if self.knots.size:
            w = np.maximum(s[:, None] - self.knots, 0.0)
            for i, nu in enumerate(orders):
                # (s - s_k)_+^0 is the step function, not w ** 0 (which is 1 before the knot).
                trunc = (w > 0.0) * 1.0 if nu == 5 else w ** (5 - nu)
                out[:, i] += (trunc * (scale[i] / _FACT[5 - nu])) @ self.jumps
        return out

    def __call__(self, t, nu: int = 0) -> np.ndarray:
        """
        Evaluate the nu-th time derivative (nu = 0..5) at times ``t`` (s).

        Parameters
        ----------
        t : float or array_like, shape (N,)
            Times in [0, T], s (values outside are extrapolated polynomially).
        nu : int
            Derivative order: 0 position (m), 1 velocity (m/s), 2 acceleration (m/s^2),
            3 jerk (m/s^3), 4 and 5.

        Returns
        -------
        ndarray, shape (2,) or (N, 2)

        """
        if nu not in range(6):
            raise ValueError(f'nu must be an integer in 0..5, got {nu!r}')
        t = np.asarray(t, dtype=float)
        out = self._eval(np.atleast_1d(t).ravel() / self.duration, [nu])[:, 0]
        return out.reshape(t.shape + (2,))

    def sample(self, dt: float = DEFAULT_DT) -> dict:
        """
        Sample position, velocity, acceleration and jerk every ``dt`` seconds.

        The samples are t_i = i dt for i dt < T, plus a last sample at exactly T (so the final
        interval is shorter when T is not a multiple of dt).

        Returns
        -------
        dict
            ``t`` (N,) s; ``position`` (N, 2) m; ``velocity`` (N, 2) m/s; ``acceleration``
            (N, 2) m/s^2; ``jerk`` (N, 2) m/s^3.

        """
        t = sample_times(self.duration, dt)
        out = self._eval(t / self.duration, _SAMPLED_ORDERS)
        pos, vel, acc, jerk = (np.ascontiguousarray(out[:, i]) for i in range(4))
        return {'t': t, 'position': pos, 'velocity': vel, 'acceleration': acc, 'jerk': jerk}


def _powers(s: np.ndarray) -> np.ndarray:
    """Return s^0..s^5 as columns, shape (N, 6) (cheaper than np.vander for long s)."""
    p = np.empty((s.size, 6))
    p[:, 0] = 1.0
    p[:, 1] = s
    for k in range(2, 6):
        np.multiply(p[:, k - 1], s, out=p[:, k])
    return p


def sample_times(duration: float, dt: float = DEFAULT_DT) -> np.ndarray:
    """
    Return the sample grid 0, dt, 2 dt, ... with a last sample at exactly ``duration``.

    Parameters
    ----------
    duration : float
        Movement time T, s (> 0).
    dt : float
        Sampling period, s (> 0).

    Returns
    -------
    ndarray, shape (N,)
        N = ceil(T / dt) + 1 (a grid point within 1e-9 dt of T is moved onto T).

    """
    T = _positive('duration', duration)
    dt = _positive('dt', dt)
    n = int(np.floor(T / dt * (1.0 + 1e-12))) + 1
    t = np.arange(n) * dt
    if T - t[-1] > 1e-9 * dt:
        return np.append(t, T)
    t[-1] = T
    return t


def point_to_point_coefficients(start, goal, duration, start_velocity=0.0,
                                start_acceleration=0.0, goal_velocity=0.0,
                                goal_acceleration=0.0) -> np.ndarray:
    """
    Return the normalised-time coefficients of the minimum-jerk quintic (Flash & Hogan eq. 2).

    A vectorised kernel without input validation, for planning many movements at once (use
    :func:`minimum_jerk` for checked input). All arguments broadcast against each other.

    Parameters
    ----------
    start, goal : array_like, shape (..., d)
        Start and end positions, m.
    duration : float or array_like, shape (...)
        Movement time T, s.
    start_velocity, goal_velocity : array_like, shape (..., d)
        Boundary velocities, m/s.
    start_acceleration, goal_acceleration : array_like, shape (..., d)
        Boundary accelerations, m/s^2.

    Returns
    -------
    ndarray, shape (..., 6, d)
        c_0..c_5 with x(t) = sum_j c_j (t / T)^j, m.

    """
    T = np.asarray(duration, dtype=float)[..., None]
    data = np.broadcast_arrays(np.asarray(start, dtype=float),
                               np.asarray(start_velocity, dtype=float) * T,
                               np.asarray(start_acceleration, dtype=float) * (T * T),
                               np.asarray(goal, dtype=float),
                               np.asarray(goal_velocity, dtype=float) * T,
                               np.asarray(goal_acceleration, dtype=float) * (T * T))
    return _P2P @ np.stack(data, axis=-2)


def _quintic_cost(c: np.ndarray) -> float:
    """Return 1/2 int_0^1 |d^3 x/ds^3|^2 ds for quintic coefficients c (6, d)."""
    top = c[3:]
    return 0.5 * float((top * (_JERK_GRAM @ top)).sum())


def _polyval_derivative(c: np.ndarray, s, nu: int) -> np.ndarray:
    """Evaluate the nu-th s-derivative of the quintic c (6, d) at s (m,); returns (m, d)."""
    return _powers(np.asarray(s, dtype=float)) @ (_DIFF[nu] @ c)


def _spline_for_knots(c: np.ndarray, knots: np.ndarray, via: np.ndarray):
    """
    Solve the via-point problem at given normalised knots (see the module docstring).

    The end conditions of the correction g form the constant block ``_END`` acting on
    (c_3', c_4', c_5'), so c' = -_END^-1 B pi and the jumps solve the m x m system
    (W - V _END^-1 B) pi = r, where B holds the truncated powers at s = 1, V the powers s_k^3..5
    and W the truncated powers between knots. (W - V _END^-1 B) is minus the Gram kernel of the
    clamped quintic problem; for m = 1 it is -(s (1 - s))^5 / 20.

    ``knots`` is (m,), or (B, m) for a batch of knot sets solved at once (then every result
    gains the leading axis B).

    Returns
    -------
    total : ndarray, shape (6, 2)
        Spline's global quintic coefficients.
    jumps : ndarray, shape (m, 2)
        Fifth-derivative jumps pi_k.
    cost : float
        Normalised cost 1/2 int |d^3 x/ds^3|^2 ds.
    grad : ndarray, shape (m,)
        Exact gradient dC/ds_k = pi_k . x'(s_k) of the normalised cost.

    """
    single = knots.ndim == 1
    knots = np.atleast_2d(knots)                                                # (B, m)
    powers = knots[..., None] ** np.arange(6)                                   # (B, m, 6)
    resid = via - powers @ c                                                    # (B, m, 2)
    tail = 1.0 - knots
    b = np.stack([tail ** 5 / 120.0, tail ** 4 / 24.0, tail ** 3 / 6.0], axis=1)  # (B, 3, m)
    v = powers[..., 3:]                                                         # (B, m, 3)
    diff = np.maximum(knots[:, :, None] - knots[:, None, :], 0.0)               # (B, m, m)
    end_b = _END_INV @ b
    jumps = np.linalg.solve(diff ** 5 / 120.0 - v @ end_b, resid)               # (B, m, 2)
    total = np.repeat(c[None], knots.shape[0], axis=0)
    total[:, 3:] -= end_b @ jumps
    cost = _quintic_cost(c) - 0.5 * (jumps * resid).sum(axis=(1, 2))
    vel = powers @ (_DIFF[1] @ total) + (diff ** 4 / 24.0) @ jumps
    grad = (jumps * vel).sum(axis=2)
    if single:
        return total[0], jumps[0], float(cost[0]), grad[0]
    return total, jumps, cost, grad


# --------------------------------------------------------------------------- Appendix C
def _appendix_c_polynomial(c: np.ndarray, via: np.ndarray) -> np.ndarray:
    """
    Return the coefficients of 2 s (1-s) x_p'(s).P(s) + 5 (1-2s) |P(s)|^2, degree 11.

    ``c`` (6, 2) are the point-to-point coefficients and ``via`` (2,) the via point; the
    result is in ascending powers of s, shape (12,).
    """
    p = -c.T                           # P(s) = via - x_p(s), one row per axis
    p0 = p[0].copy()
    p1 = p[1].copy()
    p0[0] += via[0]
    p1[0] += via[1]
    dxp = c[1:].T * _ONE_TO_FIVE       # x_p'(s)
    dot = np.convolve(dxp[0], p0) + np.convolve(dxp[1], p1)
    sq = np.convolve(p0, p0) + np.convolve(p1, p1)
    return np.convolve(_TWO_S_ONE_MINUS_S, dot) + np.convolve(_FIVE_ONE_MINUS_TWO_S, sq)


def _via_excess(c: np.ndarray, via: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Return 10 |via - x_p(s)|^2 / (s (1 - s))^5 for s (k,), the cost added by the via."""
    r = via - _polyval_derivative(c, s, 0)
    return 10.0 * np.sum(r * r, axis=1) / (s * (1.0 - s)) ** 5


def _appendix_c_time(c: np.ndarray, via: np.ndarray) -> float:
    """Return the optimal normalised passage time of a single via point (see module doc)."""
    poly = _appendix_c_polynomial(c, via)                # ascending powers, shape (12,)
    dpoly = poly[1:] * _ONE_TO_ELEVEN
    roots = np.roots(poly[::-1])
    # The excess cost tends to +infinity at both ends (via points at the end points are
    # rejected), so the minimiser is a real root inside (0, 1). Every root with its real part
    # there is polished by Newton steps on the real polynomial and the cheapest one is taken,
    # which needs no threshold on imaginary parts.
    cand = roots.real[(roots.real > 0.0) & (roots.real < 1.0)]
    for _ in range(3):
        powers = cand[:, None] ** _POW_0_TO_11
        slope = powers[:, :11] @ dpoly
        step = (powers @ poly) / np.where(slope == 0.0, np.inf, slope)
        cand = np.clip(cand - step, 1e-9, 1.0 - 1e-9)
    return float(cand[np.argmin(_via_excess(c, via, cand))])


def optimal_via_time(start, via, goal, duration=1.0, **boundary) -> float:
    """
    Return the optimal passage time t_1 (s) of a single via point (Flash & Hogan App. C).

    Parameters
    ----------
    start, via, goal : array_like, shape (2,)
        Start, via and end positions, m.
    duration : float
        Movement time T, s; t_1 / T does not depend on it for movements from and to rest.
    **boundary
        ``start_velocity``, ``start_acceleration``, ``goal_velocity``, ``goal_acceleration``
        (shape (2,), SI units); zero by default.

    Returns
    -------
    float
        t_1 in (0, T), s.

    """
    res = minimum_jerk(start, goal, duration, via=via, dt=None, **boundary)
    return float(res.via_times[0])


# --------------------------------------------------------------------------- results
class MinJerkResult(OptimizeResult):
    """
    Minimum-jerk plan (a :class:`scipy.optimize.OptimizeResult`).

    Attributes
    ----------
    spline : MinJerkSpline
        The trajectory, evaluable at any time.
    t : ndarray, shape (N,)
        Sample times, s (None if planned with ``dt=None``).
    position, velocity, acceleration, jerk : ndarray, shape (N, 2)
        Hand samples in m, m/s, m/s^2, m/s^3 (None if planned with ``dt=None``).
    duration : float
        Movement time T, s.
    via_points : ndarray, shape (m, 2)
        Via points, m (m = 0 for point-to-point).
    via_times : ndarray, shape (m,)
        Passage times, s.
    cost : float
        C_J (eq. 2.1), exact for the spline, m^2/s^5.
    stationarity : float
        max_k |dC_J/dt_k| (m^2/s^6) at the passage times, ~0 when they are optimal.
    success : bool
        Whether the passage-time search converged (always True without a search).
    status : int
        0 converged, 1 iteration limit, 2 other solver failure.
    message : str
        Description of the outcome.
    nit, nfev : int
        Iterations and cost evaluations of the passage-time search (0 without one).
    method : str
        'closed_form', 'given_times', 'appendix_c' or 'newton'.

    """


@dataclass(frozen=True, eq=False)
class JointTrajectory:
    """
    Joint-space samples of a planned hand trajectory.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times, s.
    q, qd, qdd : ndarray, shape (N, n)
        Joint angles (rad), velocities (rad/s), accelerations (rad/s^2).
    torque : ndarray, shape (N, n)
        Actuator torque z from the arm's inverse dynamics, N m.

    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    torque: np.ndarray


# --------------------------------------------------------------------------- planning
def _check_coincident(start, goal, via):
    """Reject via points that coincide with an end point or with the next via point."""
    pts = np.vstack([start, via, goal])
    tol = _COINCIDENT_ATOL + _COINCIDENT_RTOL * float(np.ptp(pts, axis=0).max())
    for k, v in enumerate(via):
        for name, end in (('start', start), ('goal', goal)):
            if np.linalg.norm(v - end) <= tol:
                raise ValueError(f'via[{k}] coincides with the {name} point {end.tolist()}; '
                                 'its optimal passage time is degenerate')
        if k + 1 < len(via) and np.linalg.norm(v - via[k + 1]) <= tol:
            raise ValueError(f'via[{k}] and via[{k + 1}] coincide; their optimal passage '
                             'times are degenerate')


def _newton_times(c, via, tol, maxiter):
    """
    Minimise the normalised cost over the knots by a damped Newton method.

    The variables are w (m,), segment durations h = softmax(0, w) (so they stay positive and
    sum to 1). The gradient is exact, the Hessian its central difference; steps use the
    Hessian with its eigenvalues replaced by their absolute values (always a descent
    direction) and backtrack until the cost decreases (Armijo), or, once the decrease is
    below round-off, until the gradient shrinks. Converged when max |dC/dw| <= tol, with C
    normalised by its first-guess value.

    Returns
    -------
    knots : ndarray, shape (m,)
    info : dict
        ``success``, ``status`` (0 converged, 1 iteration limit, 2 line search failed),
        ``message``, ``nit``, ``nfev``.

    """
    m = len(via)
    pts = np.vstack([c[0], via, c.sum(axis=0)])
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    # Chained rest-to-rest segments cost 360 d_i^2 / h_i^5; minimising their sum at fixed
    # total time gives h_i proportional to d_i^(1/3), the first guess.
    h0 = np.maximum(seg, 1e-3 * seg.max()) ** (1.0 / 3.0)
    w = np.log(h0[1:] / h0[0])

    def knots_of(w):
        # w (..., m) -> segment durations (..., m + 1) and knots (..., m).
        full = np.concatenate([np.zeros(w.shape[:-1] + (1,)), w], axis=-1)
        e = np.exp(full - np.maximum(0.0, w.max(axis=-1, keepdims=True)))
        h = e / e.sum(axis=-1, keepdims=True)
        return h, np.cumsum(h, axis=-1)[..., :m]

    def cost_grad(w):
        # For one w (m,) or a batch (B, m), in one solve of the batch.
        h, knots = knots_of(w)
        _, _, cost, grad = _spline_for_knots(c, np.atleast_2d(knots), via)
        h = np.atleast_2d(h)
        # Segments j = 0..m; knot k = 1..m sits at s_k = sum_{i<k} h_i, so
        # ds_k/dw_j = h_j [j < k] - h_j s_k and dC/dw_j = h_j (sum_{k>j} g_k - sum_k g_k s_k).
        later = np.cumsum(grad[:, ::-1], axis=1)[:, ::-1]
        later = np.concatenate([later[:, 1:], np.zeros((later.shape[0], 1))], axis=1)
        dots = (grad * np.atleast_2d(knots)).sum(axis=1, keepdims=True)
        g = h[:, 1:] * (later - dots) / scale
        if w.ndim == 1:
            return float(cost[0]) / scale, g[0]
        return cost / scale, g

    # Normalising by the first-guess cost makes ``tol`` relative.
    scale = max(_spline_for_knots(c, knots_of(w)[1], via)[2], np.finfo(float).tiny)
    f, g = cost_grad(w)
    nfev, nit = 2, 0
    status, message = 1, f'iteration limit ({maxiter}) reached'
    while True:
        if np.max(np.abs(g)) <= tol:
            status, message = 0, 'converged: gradient below tol'
            break
        if nit >= maxiter:
            break
        nit += 1
        # The 2m stencil points of the central-difference Hessian in one batch.
        eye = _HESS_STEP * np.eye(m)
        grads = cost_grad(np.concatenate([w + eye, w - eye]))[1]
        nfev += 2 * m
        hmat = (grads[:m] - grads[m:]) / (2.0 * _HESS_STEP)
        evals, evecs = np.linalg.eigh(0.5 * (hmat + hmat.T))
        floor = 1e-8 * max(1.0, float(np.abs(evals).max()))
        step = -evecs @ ((evecs.T @ g) / np.maximum(np.abs(evals), floor))
        alpha, accepted = 1.0, False
        while alpha >= 1e-10:
            f_new, g_new = cost_grad(w + alpha * step)
            nfev += 1
            if (f_new <= f + 1e-4 * alpha * float(g @ step)
                    or (abs(f_new - f) <= 1e-13 * abs(f)
                        and np.max(np.abs(g_new)) < np.max(np.abs(g)))):
                accepted = True
                break
            alpha *= 0.5
        if not accepted:
            status, message = 2, 'line search failed to reduce the cost'
            break
        w, f, g = w + alpha * step, f_new, g_new
    info = {'success': status == 0, 'status': status, 'nit': nit, 'nfev': nfev,
            'message': f'passage-time search: {message}'}
    return knots_of(w)[1], info


def minimum_jerk(start, goal, duration, via=None, via_times=None, *, start_velocity=None,
                 start_acceleration=None, goal_velocity=None, goal_acceleration=None,
                 dt: Optional[float] = DEFAULT_DT, method: str = 'auto', tol: float = 1e-10,
                 maxiter: int = 100) -> MinJerkResult:
    """
    Plan the minimum-jerk hand trajectory, optionally through via points.

    Parameters
    ----------
    start, goal : array_like, shape (2,)
        Start and end hand positions, m.
    duration : float
        Movement time T, s (> 0).
    via : array_like, shape (2,) or (m, 2), optional
        Via points, m, passed in order.
    via_times : array_like, shape (m,), optional
        Passage times, s, strictly increasing in (0, T). When omitted they are optimised
        (Flash & Hogan Appendix C for one via point, Newton on the exact gradient for more).
    start_velocity, goal_velocity : array_like, shape (2,), optional
        Boundary hand velocities, m/s (zero by default).
    start_acceleration, goal_acceleration : array_like, shape (2,), optional
        Boundary hand accelerations, m/s^2 (zero by default).
    dt : float or None
        Sampling period, s; None skips sampling (the result then holds the spline only,
        the fastest way to plan).
    method : {'auto', 'appendix_c', 'newton'}
        Passage-time optimiser; 'auto' uses 'appendix_c' for one via point, 'newton' for more.
    tol : float
        Gradient tolerance of the Newton search (cost normalised by its first-guess value,
        gradient with respect to the log segment durations).
    maxiter : int
        Iteration limit of the Newton search.

    Returns
    -------
    MinJerkResult

    Raises
    ------
    ValueError
        For non-finite or mis-shaped points, a non-positive duration or dt, via times not
        strictly inside (0, T) and increasing, via points coinciding with an end point or
        each other when their times are optimised, or an unknown ``method``.

    """
    start, goal = _point('start', start), _point('goal', goal)
    T = _positive('duration', duration)
    if method not in ('auto', 'appendix_c', 'newton'):
        raise ValueError(f"method must be 'auto', 'appendix_c' or 'newton', got {method!r}")
    boundary = (start_velocity, start_acceleration, goal_velocity, goal_acceleration)
    at_rest = all(b is None for b in boundary)
    if at_rest:
        c = np.zeros((6, 2))
        c[0] = start
        d = goal - start
        c[3:] = _REST[3:, None] * d
    else:
        names = ('start_velocity', 'start_acceleration', 'goal_velocity', 'goal_acceleration')
        bc = dict(zip(names, (_optional_point(n, b) for n, b in zip(names, boundary))))
        c = point_to_point_coefficients(start, goal, T, **bc)
    info = {'success': True, 'status': 0, 'nit': 0, 'nfev': 0, 'stationarity': 0.0}
    if via is None:
        if via_times is not None:
            raise ValueError('via_times given without via points')
        vias, knots, jumps, total = _NO_VIA, _NO_KNOT, _NO_VIA, c
        # 360 |D|^2 in normalised time (module docstring) when at rest at both ends.
        cost = 360.0 * float(d @ d) if at_rest else _quintic_cost(c)
        info.update(method='closed_form', message='closed-form point-to-point solution')
    else:
        vias = _via_array(via)
        m = len(vias)
        if via_times is not None:
            times = np.asarray(via_times, dtype=float)
            if times.shape != (m,):
                raise ValueError(f'via_times must have shape ({m},) like via, got {times.shape}')
            if not np.isfinite(times).all():
                raise ValueError('via_times must be finite')
            if np.any(times <= 0.0) or np.any(times >= T) or np.any(np.diff(times) <= 0.0):
                raise ValueError(f'via_times must increase strictly inside (0, duration={T}), '
                                 f'got {times.tolist()}')
            knots = times / T
            info.update(method='given_times', message='passage times given')
        else:
            _check_coincident(start, goal, vias)
            if method == 'appendix_c' and m != 1:
                raise ValueError(f"method='appendix_c' needs exactly one via point, got {m}")
            if method == 'appendix_c' or (method == 'auto' and m == 1):
                knots = np.array([_appendix_c_time(c, vias[0])])
                info.update(method='appendix_c',
                            message='optimal passage time from the Appendix C polynomial')
            else:
                knots, search = _newton_times(c, vias, tol, maxiter)
                info.update(method='newton', **search)
                if not search['success']:
                    warnings.warn(f'minimum_jerk: {search["message"]}', RuntimeWarning,
                                  stacklevel=2)
        total, jumps, cost, grad = _spline_for_knots(c, knots, vias)
        info['stationarity'] = float(np.max(np.abs(grad))) / T ** 6
    spline = MinJerkSpline(T, total, knots, jumps)
    samples = spline.sample(dt) if dt is not None else _UNSAMPLED
    return MinJerkResult(spline=spline, duration=T, via_points=vias,
                         via_times=knots * T, cost=cost / T ** 5, **samples, **info)


def joint_trajectory(trajectory, arm, elbow: str = 'positive',
                     inverse_dynamics=None) -> JointTrajectory:
    """
    Map a sampled hand trajectory to joint space and compute its torques.

    Joint angles come from the arm's inverse kinematics (two-link arms), velocities from
    qd = J^-1 v and accelerations from qdd = J^-1 (a - Jdot qd); the torque is the arm's
    inverse dynamics, so it includes viscosity, gravity, payload and hand force.

    Parameters
    ----------
    trajectory : MinJerkResult or mapping
        Anything with ``t`` (N,), ``position``, ``velocity``, ``acceleration`` (N, 2) in SI
        units (e.g. the result of :func:`minimum_jerk` with a sampling period).
    arm : mtc_planner.core.arm.Arm
        The arm model.
    elbow : {'positive', 'negative'}
        Elbow branch of the inverse kinematics.
    inverse_dynamics : callable, optional
        ``(q, qd, qdd, t) -> z`` (N, n) N m, the torque of the same arm computed another
        way (the planner passes its compiled kernels'); ``arm.inverse_dynamics`` by default.

    Returns
    -------
    JointTrajectory

    Raises
    ------
    ValueError
        If the trajectory was not sampled, the arrays are mis-shaped, or a sample is
        unreachable or at a kinematic singularity (det J = 0).

    """
    t = trajectory['t']
    if t is None:
        raise ValueError('trajectory has no samples (planned with dt=None)')
    t = np.asarray(t, dtype=float)
    arrays = {}
    for name in ('position', 'velocity', 'acceleration'):
        arr = np.asarray(trajectory[name], dtype=float)
        if arr.shape != (t.size, 2):
            raise ValueError(f'trajectory {name} must have shape ({t.size}, 2), got {arr.shape}')
        arrays[name] = arr
    q = arm.inverse_kinematics(arrays['position'], elbow=elbow)
    # atan2 wraps theta_1 at +-pi; a continuous angle keeps the joint path smooth (unwrap
    # only where it wraps: it cost a sixth of a request's time on paths that never do).
    if np.any(np.abs(np.diff(q[:, 0])) > np.pi):
        q[:, 0] = np.unwrap(q[:, 0])
    qd, qdd = _two_link_rates(arm.effective_params.length, t, q, arrays['velocity'],
                              arrays['acceleration'])
    torque = (arm.inverse_dynamics if inverse_dynamics is None else inverse_dynamics)(
        q, qd, qdd, t)
    return JointTrajectory(t=t, q=q, qd=qd, qdd=qdd, torque=torque)


def _two_link_rates(length, t, q, velocity, acceleration) -> tuple:
    """
    Return qd = J^-1 v and qdd = J^-1 (a - Jdot qd) of a two-link arm, each (N, 2).

    The 2 x 2 Jacobian and the hand's centripetal term Jdot qd written out: a batched
    ``np.linalg.solve`` and the arm's general n-link Jacobians took 0.4 ms of a 0.6 s
    request's 1.2 ms (the planner answers mostly minimum-jerk requests);
    test_core_minjerk checks the result against the arm's own kinematics.
    """
    l1, l2 = float(length[0]), float(length[1])
    phi2 = q[:, 0] + q[:, 1]
    c1, s1, c2, s2 = np.cos(q[:, 0]), np.sin(q[:, 0]), np.cos(phi2), np.sin(phi2)
    # J = [[a, b], [c, d]] = [[-l1 s1 - l2 s12, -l2 s12], [l1 c1 + l2 c12, l2 c12]].
    b, d = -l2 * s2, l2 * c2
    a, c = b - l1 * s1, d + l1 * c1
    det = a * d - b * c
    if np.any(det == 0.0):
        k = int(np.flatnonzero(det == 0.0)[0])
        raise ValueError(f'trajectory passes a kinematic singularity at t={t[k]:.6g} s')
    qd = np.empty_like(q)
    qd[:, 0] = (d * velocity[:, 0] - b * velocity[:, 1]) / det
    qd[:, 1] = (a * velocity[:, 1] - c * velocity[:, 0]) / det
    w1 = qd[:, 0] * qd[:, 0]
    w2 = (qd[:, 0] + qd[:, 1]) ** 2
    ax = acceleration[:, 0] + l1 * c1 * w1 + l2 * c2 * w2
    ay = acceleration[:, 1] + l1 * s1 * w1 + l2 * s2 * w2
    qdd = np.empty_like(q)
    qdd[:, 0] = (d * ax - b * ay) / det
    qdd[:, 1] = (a * ay - c * ax) / det
    return qd, qdd
