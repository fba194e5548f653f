# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Fixed-step RK4 simulation of an arm driven by a torque profile.

This is the integrator of the arm simulator and the in-process plant of the learning
controller (:mod:`mtc_planner.core.ilc`). The actuator torque z is part of the state
X = (theta, theta_dot, z) of Uno et al. (1989) eq. 5.3; a torque profile given at sample
times is played *piecewise linearly*, so u = dz/dt is constant between samples and one RK4
step per interval piece integrates eq. 5.3 without a discontinuity inside a step. Each
interval ``[t_k, t_k+1]`` is cut into ``ceil((t_k+1 - t_k) / dt)`` equal steps, so the
states are exact RK4 samples at the profile times (1 kHz steps by default).

Guards (:class:`PlantLimits`) stop a rollout with an error status, never publishing a
state past the failure: torque beyond its limit, joint angle or velocity outside its
range, a non-finite state or one beyond the divergence bound.

Three ways in:

- :func:`simulate` plays a whole profile and returns a :class:`SimulationResult` with a
  status (for the simulator node's feed-forward profiles);
- :class:`ArmStepper` advances one step at a time towards torque setpoints (real time);
- :class:`ModelPlant` implements the learning controller's ``Plant`` interface, raising
  :class:`SimulationError` on a guard, and runs batches of rollouts vectorised.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Optional

import numpy as np
from scipy.optimize import OptimizeResult

__all__ = ['PlantLimits', 'SimulationStatus', 'SimulationError', 'SimulationResult',
           'simulate', 'ArmStepper', 'ModelPlant']

# Default divergence bound on |theta|, |theta_dot| and |z| (rad, rad/s, N m): far beyond any
# arm movement, well below overflow, so a blow-up is caught while it is still finite.
_DIVERGENCE = 1e6

# Relative tolerance for "profile's first torque equals the initial state's torque".
_Z0_RTOL = 1e-9

# Rows up to which the plant evaluates the model sample by sample: Arm evaluates a single
# two-link sample on Python floats (measured 7.6 us) far faster than a batched call (about
# 170 us for 1 to 7 rows), so small batches (the 3n perturbed rollouts) loop over rows.
_ROW_LOOP_MAX = 16

# Slack when counting RK4 steps in an interval, so that an interval of exactly k * dt
# (up to round-off) takes k steps, not k + 1.
_STEP_SLACK = 1e-9


class SimulationStatus(enum.IntEnum):
    """Why a rollout stopped (``SimulationResult.status``, ``SimulationError.status``)."""

    OK = 0
    TORQUE_LIMIT = 1
    POSITION_LIMIT = 2
    VELOCITY_LIMIT = 3
    DIVERGED = 4


class SimulationError(RuntimeError):
    """A guard stopped a rollout; ``status`` is a :class:`SimulationStatus`, ``time`` in s."""

    def __init__(self, status: SimulationStatus, message: str, time: float):
        super().__init__(message)
        self.status = SimulationStatus(status)
        self.time = float(time)


def _limit(name: str, value, n: int, lower_ok: bool = False) -> np.ndarray:
    """Return a limit as a float array of shape (n,), or raise naming ``name``."""
    arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)) if np.ndim(value) == 0 \
        else np.asarray(value, dtype=float)
    if arr.shape != (n,) or np.any(np.isnan(arr)):
        raise ValueError(f'{name} must be a scalar or shape ({n},) without NaN, got {value!r}')
    if not lower_ok and np.any(arr <= 0):
        raise ValueError(f'{name} must be positive, got {value!r}')
    return np.array(arr)


@dataclass(frozen=True)
class PlantLimits:
    """
    Guards of a rollout; ``inf`` (the default) disables a limit.

    Parameters
    ----------
    torque : float or array_like, shape (n,)
        Largest allowed |z_i|, N m.
    velocity : float or array_like, shape (n,)
        Largest allowed |theta_dot_i|, rad/s.
    position_lower, position_upper : float or array_like, shape (n,)
        Joint angle range, rad.
    divergence : float
        Bound on every |state component| beyond which the rollout has diverged.

    """

    torque: object = math.inf
    velocity: object = math.inf
    position_lower: object = -math.inf
    position_upper: object = math.inf
    divergence: float = _DIVERGENCE

    def resolved(self, n: int) -> tuple:
        """Return ``(torque, velocity, lower, upper, divergence)`` as arrays for n joints."""
        torque = _limit('torque', self.torque, n)
        velocity = _limit('velocity', self.velocity, n)
        lower = _limit('position_lower', self.position_lower, n, lower_ok=True)
        upper = _limit('position_upper', self.position_upper, n, lower_ok=True)
        if np.any(lower >= upper):
            raise ValueError('position_lower must be below position_upper, got '
                             f'{lower.tolist()} and {upper.tolist()}')
        if not (self.divergence > 0):
            raise ValueError(f'divergence must be positive, got {self.divergence!r}')
        return torque, velocity, lower, upper, float(self.divergence)


class SimulationResult(OptimizeResult):
    """
    Outcome of :func:`simulate` (a :class:`scipy.optimize.OptimizeResult`).

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times, s.
    states : ndarray, shape (N, 3n)
        States (theta rad, theta_dot rad/s, z N m) at ``t``; rows after a failure are NaN.
    success : bool
    status : SimulationStatus
    message : str
    nsteps : int
        RK4 steps taken.
    t_fail : float
        Time of the first guard violation, s (NaN on success).

    """


def _derivative(arm, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Return f(X, u) for the rows of x (m, 3n), u (m, n), row by row when that is faster."""
    if x.shape[0] <= _ROW_LOOP_MAX:
        return np.array([arm.state_derivative(t, xi, ui) for xi, ui in zip(x, u)])
    return arm.state_derivative(t, x, u)


def _rk4(arm, t: float, x: np.ndarray, u: np.ndarray, h: float) -> np.ndarray:
    """
    Take one RK4 step of eq. 5.3 with u constant over the step; x (m, 3n), u (m, n).

    A non-finite stage (a force or model blowing up inside the step) makes the whole step
    NaN, which the divergence guard then reports, instead of feeding NaN to the model.
    """
    stages = []
    for c, base in ((0.0, None), (0.5, 0), (0.5, 1), (1.0, 2)):
        arg = x if base is None else x + (c * h) * stages[base]
        if not np.all(np.isfinite(arg)):
            return np.full_like(x, np.nan)
        stages.append(_derivative(arm, t + c * h, arg, u))
    k1, k2, k3, k4 = stages
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def _violation(x: np.ndarray, n: int, limits: tuple) -> tuple:
    """Return (status, row, message) of the first violated guard in x (m, 3n), or OK."""
    torque, velocity, lower, upper, divergence = limits
    bad = ~np.all(np.isfinite(x), axis=-1) | np.any(np.abs(x) > divergence, axis=-1)
    if np.any(bad):
        row = int(np.argmax(bad))
        return SimulationStatus.DIVERGED, row, 'state diverged (non-finite or beyond ' \
            f'{divergence:g}): {x[row].tolist()}'
    q, qd, z = x[:, :n], x[:, n:2 * n], x[:, 2 * n:]
    checks = (
        (SimulationStatus.TORQUE_LIMIT, np.abs(z) > torque, 'torque', z, 'N m'),
        (SimulationStatus.POSITION_LIMIT, (q < lower) | (q > upper), 'joint angle', q, 'rad'),
        (SimulationStatus.VELOCITY_LIMIT, np.abs(qd) > velocity, 'joint velocity', qd,
         'rad/s'),
    )
    for status, mask, what, values, unit in checks:
        if np.any(mask):
            row, joint = (int(i) for i in np.argwhere(mask)[0])
            value = values[row, joint]
            return status, row, f'{what} {joint + 1} out of limits: {value:.6g} {unit}'
    return SimulationStatus.OK, -1, ''


def _check_dt(dt) -> float:
    dt = float(dt)
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f'dt must be positive, got {dt}')
    return dt


def _check_profile(n: int, x0, t, z) -> tuple:
    """Validate one or a batch of rollouts; return x0 (m, 3n), t (N,), z (m, N, n)."""
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f't must be a 1-D array of at least 2 times, got shape {t.shape}')
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ValueError('t must be finite and strictly increasing')
    x0 = np.atleast_2d(np.asarray(x0, dtype=float))
    z = np.asarray(z, dtype=float)
    z = z[None] if z.ndim == 2 else z
    if x0.ndim != 2 or x0.shape[1] != 3 * n:
        raise ValueError(f'x0 must have shape ({3 * n},) or (m, {3 * n}), got {x0.shape}')
    if z.shape != (x0.shape[0], t.size, n):
        raise ValueError(f'z must have shape ({t.size}, {n}) or ({x0.shape[0]}, {t.size}, '
                         f'{n}) to match t and x0, got {z.shape}')
    if not (np.all(np.isfinite(x0)) and np.all(np.isfinite(z))):
        raise ValueError('x0 and z must be finite')
    z0 = x0[:, 2 * n:]
    if np.any(np.abs(z[:, 0] - z0) > _Z0_RTOL * (1.0 + np.abs(z0))):
        raise ValueError('z[0] must equal the initial torque x0[2n:]')
    return x0, t, z


def _integrate(arm, x0: np.ndarray, t: np.ndarray, z: np.ndarray, dt: float,
               limits: tuple) -> tuple:
    """
    Integrate m rollouts.

    Returns
    -------
    tuple
        ``(states (m, N, 3n), status, t_fail, rollout, message, steps)``: on a guard
        violation, the time of the failing state (s) and the index of the failing rollout;
        the rows from the first sample not reached on stay NaN.

    """
    n = arm.n
    m = x0.shape[0]
    out = np.full((m, t.size, 3 * n), np.nan)
    status, row, message = _violation(x0, n, limits)
    if status != SimulationStatus.OK:
        return out, status, float(t[0]), row, message, 0
    out[:, 0] = x0
    x = x0.copy()
    steps = 0
    for k in range(t.size - 1):
        span = t[k + 1] - t[k]
        pieces = max(1, math.ceil(span / dt - _STEP_SLACK))
        h = span / pieces
        u = (z[:, k + 1] - z[:, k]) / span
        for j in range(pieces):
            x = _rk4(arm, t[k] + j * h, x, u, h)
            # Pin z to the profile so that round-off in z never accumulates.
            x[:, 2 * n:] = z[:, k + 1] if j + 1 == pieces else \
                z[:, k] + ((j + 1) / pieces) * (z[:, k + 1] - z[:, k])
            steps += 1
            status, row, message = _violation(x, n, limits)
            if status != SimulationStatus.OK:
                return out, status, float(t[k] + (j + 1) * h), row, message, steps
        out[:, k + 1] = x
    return out, SimulationStatus.OK, math.nan, -1, '', steps


def simulate(arm, x0, t, z, dt: float = 1e-3,
             limits: Optional[PlantLimits] = None) -> SimulationResult:
    """
    Play the torque profile ``z`` on ``arm`` from ``x0`` with fixed-step RK4.

    Parameters
    ----------
    arm : Arm
        The model to integrate (:class:`mtc_planner.core.arm.Arm` or anything with ``n``
        and a vectorised ``state_derivative(t, X, u)``).
    x0 : array_like, shape (3n,)
        Initial state (theta rad, theta_dot rad/s, z N m); ``x0[2n:]`` must equal ``z[0]``.
    t : array_like, shape (N,)
        Strictly increasing sample times of the profile, s.
    z : array_like, shape (N, n)
        Actuator torque at ``t``, N m, played piecewise linearly.
    dt : float
        Largest RK4 step, s (default 1 ms, the simulator's 1 kHz).
    limits : PlantLimits, optional
        Guards; default: divergence only.

    Returns
    -------
    SimulationResult
        States at ``t``; on a guard violation ``success`` is False, ``status`` says which
        guard, and the states from the failing sample on are NaN.

    """
    dt = _check_dt(dt)
    limits = (limits or PlantLimits()).resolved(arm.n)
    x0 = np.asarray(x0, dtype=float)
    if x0.ndim != 1:
        raise ValueError(f'x0 must have shape ({3 * arm.n},), got {x0.shape}')
    x0b, t, zb = _check_profile(arm.n, x0, t, z)
    states, status, t_fail, _, message, steps = _integrate(arm, x0b, t, zb, dt, limits)
    ok = status == SimulationStatus.OK
    return SimulationResult(
        t=np.array(t), states=states[0], success=ok, status=status,
        message='ok' if ok else message, nsteps=steps,
        t_fail=t_fail)


class ArmStepper:
    """
    Real-time stepping: advance the arm towards torque setpoints one step at a time.

    Parameters
    ----------
    arm : Arm
        The model to integrate.
    x0 : array_like, shape (3n,)
        Initial state (theta rad, theta_dot rad/s, z N m).
    t0 : float
        Initial time, s.
    limits : PlantLimits, optional
        Guards; a violation raises :class:`SimulationError` and leaves the state unchanged.

    """

    def __init__(self, arm, x0, t0: float = 0.0, limits: Optional[PlantLimits] = None):
        self.arm = arm
        self._limits = (limits or PlantLimits()).resolved(arm.n)
        self.reset(x0, t0)

    @property
    def state(self) -> np.ndarray:
        """Return the current state, shape (3n,) (a copy)."""
        return self._x[0].copy()

    @property
    def t(self) -> float:
        """Return the current time, s."""
        return self._t

    def reset(self, x0, t0: float = 0.0) -> None:
        """Set the state (theta, theta_dot, z) and the time, s; raises on a guarded state."""
        n = self.arm.n
        x = np.array(x0, dtype=float)
        if x.shape != (3 * n,):
            raise ValueError(f'x0 must have shape ({3 * n},), got {x.shape}')
        if not np.isfinite(t0):
            raise ValueError(f't0 must be finite, got {t0}')
        status, _, message = _violation(x[None], n, self._limits)
        if status != SimulationStatus.OK:
            raise SimulationError(status, message, t0)
        self._x = x[None]
        self._t = float(t0)

    def step(self, z_next, h: float = 1e-3) -> np.ndarray:
        """
        Advance by ``h`` s with the torque ramping linearly to the setpoint ``z_next``.

        Parameters
        ----------
        z_next : array_like, shape (n,)
            Torque at the end of the step, N m.
        h : float
            Step, s.

        Returns
        -------
        ndarray, shape (3n,)
            The new state.

        """
        n = self.arm.n
        h = _check_dt(h)
        z_next = np.asarray(z_next, dtype=float)
        if z_next.shape != (n,) or not np.all(np.isfinite(z_next)):
            raise ValueError(f'z_next must be a finite array of shape ({n},), got {z_next!r}')
        u = (z_next - self._x[0, 2 * n:]) / h
        x = _rk4(self.arm, self._t, self._x, u[None], h)
        x[0, 2 * n:] = z_next
        status, _, message = _violation(x, n, self._limits)
        if status != SimulationStatus.OK:
            raise SimulationError(status, message, self._t + h)
        self._x = x
        self._t += h
        return self.state


class ModelPlant:
    """
    The learning controller's plant over an in-process arm model (fixed-step RK4).

    Parameters
    ----------
    arm : Arm
        The plant's own model (it may differ from any planner's on purpose).
    dt : float
        Largest RK4 step, s (default 1 ms).
    limits : PlantLimits, optional
        Guards; a violation raises :class:`SimulationError`.

    Attributes
    ----------
    rollouts : int
        Rollouts run so far (a batch of m counts m).

    """

    def __init__(self, arm, dt: float = 1e-3, limits: Optional[PlantLimits] = None):
        self.arm = arm
        self.dt = _check_dt(dt)
        self._limits = (limits or PlantLimits()).resolved(arm.n)
        self.rollouts = 0

    def rollout(self, x0, t, z) -> np.ndarray:
        """Play ``z`` (N, n) from ``x0`` (3n,) at times ``t`` (N,); return states (N, 3n)."""
        x0 = np.asarray(x0, dtype=float)
        if x0.ndim != 1:
            raise ValueError(f'x0 must have shape ({3 * self.arm.n},), got {x0.shape}')
        return self.rollout_batch(x0[None], t, np.asarray(z, dtype=float)[None])[0]

    def rollout_batch(self, x0, t, z) -> np.ndarray:
        """Run m rollouts at once: ``x0`` (m, 3n), ``z`` (m, N, n) -> states (m, N, 3n)."""
        x0, t, z = _check_profile(self.arm.n, x0, t, z)
        self.rollouts += x0.shape[0]
        states, status, t_fail, rollout, message, _ = _integrate(
            self.arm, x0, t, z, self.dt, self._limits)
        if status != SimulationStatus.OK:
            raise SimulationError(status, f'rollout {rollout} of {x0.shape[0]}: {message}',
                                  t_fail)
        return states
