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

Two backends give the same results to round-off (``backend`` of :func:`simulate` and
:class:`ModelPlant`, as in :mod:`~mtc_planner.core.hamiltonian`): a numba-compiled loop over
the whole profile, for an :class:`~mtc_planner.core.arm.Arm` without a hand force or with a
:class:`~mtc_planner.core.forces.Spring` (any number of links, gravity, payload, viscosity),
and the Python loop over the arm's ``state_derivative`` (any model, any hand force). 'auto'
picks the compiled one where it applies; ``MTC_PLANNER_NO_NUMBA=1`` hides numba. The
compiled loop evaluates eq. 5.3 with the torque-change solvers' compiled field (eq. 5.6 with
the costate ``(0, 0, u)``, which stays constant and leaves the state part equal to eq. 5.3),
so the dynamics are written once. Call :func:`warmup` where a process starts so that the
compilation (or the load from numba's on-disk cache) does not land on the first rollout.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Optional

import numpy as np
from scipy.optimize import OptimizeResult

from mtc_planner.core import hamiltonian
from mtc_planner.core.arm import Arm
from mtc_planner.core.forces import Spring
from mtc_planner.core.noise import NoiseConfig, apply_torque, resolve_noise

__all__ = ['PlantLimits', 'SimulationStatus', 'SimulationError', 'SimulationResult',
           'simulate', 'ArmStepper', 'ModelPlant', 'BACKENDS', 'warmup']

# 'auto' (compiled where it applies), 'numba' (compiled or ValueError), 'numpy' (Python loop).
BACKENDS = hamiltonian.BACKENDS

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


# Resolved limits by value (see _resolve), at most _RESOLVED_MAX entries.
_RESOLVED = {}
_RESOLVED_MAX = 64


def _value_key(value):
    """Return a hashable key of a limit's value (arrays by dtype, shape and bytes)."""
    if isinstance(value, np.ndarray):
        return value.dtype.str, value.shape, value.tobytes()
    return value


def _resolve(limits: Optional[PlantLimits], n: int) -> tuple:
    """Return ``limits.resolved(n)`` (default limits for None), cached by value."""
    limits = limits or PlantLimits()
    # The simulator node passes the same limits every 20 steps, and resolving them costs
    # several times a compiled 20-step block.
    key = (n, limits.torque, limits.velocity, limits.position_lower, limits.position_upper,
           limits.divergence)
    try:
        key = tuple(_value_key(v) for v in key)
        resolved = _RESOLVED.get(key)
    except TypeError:  # a list or another unhashable value
        return limits.resolved(n)
    if resolved is None:
        resolved = limits.resolved(n)
        if len(_RESOLVED) >= _RESOLVED_MAX:
            _RESOLVED.clear()
        _RESOLVED[key] = resolved
    return resolved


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


def _valid_profile(n: int, x0, t, z) -> Optional[tuple]:
    """Return :func:`_check_profile`'s arrays, C-contiguous, if it would pass, else None."""
    # Writable as well as contiguous: numba compiles a kernel once more for each read-only
    # argument (the learning controller's problem holds read-only arrays), which is not in
    # the cache tools/compile_kernels.py fills (24 s on the first rollout in a fresh clone).
    try:
        t = np.require(t, dtype=float, requirements=('C', 'W'))
        x0 = np.require(np.atleast_2d(x0), dtype=float, requirements=('C', 'W'))
        z = np.require(z, dtype=float, requirements=('C', 'W'))
    except (TypeError, ValueError):
        return None
    z = z[None] if z.ndim == 2 else z
    if t.ndim == 1 and t.size >= 2 and x0.ndim == 2 and x0.shape[1] == 3 * n and \
            z.shape == (x0.shape[0], t.size, n) and _profile_valid_nb(x0, t, z, _Z0_RTOL):
        return x0, t, z
    return None


def _check_profile(n: int, x0, t, z, compiled: bool = False) -> tuple:
    """
    Validate one or a batch of rollouts; return x0 (m, 3n), t (N,), z (m, N, n).

    ``compiled`` checks valid input with one compiled call (a fifth of the numpy checks'
    cost on 20-step blocks) and leaves the error messages to the numpy checks.
    """
    if compiled:
        valid = _valid_profile(n, x0, t, z)
        if valid is not None:
            return valid
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f't must be a 1-D array of at least 2 times, got shape {t.shape}')
    # Strictly increasing with finite ends is all finite; a NaN fails the comparison.
    if not ((t[1:] > t[:-1]).all() and math.isfinite(t[0]) and math.isfinite(t[-1])):
        raise ValueError('t must be finite and strictly increasing')
    x0 = np.atleast_2d(np.asarray(x0, dtype=float))
    z = np.asarray(z, dtype=float)
    z = z[None] if z.ndim == 2 else z
    if x0.ndim != 2 or x0.shape[1] != 3 * n:
        raise ValueError(f'x0 must have shape ({3 * n},) or (m, {3 * n}), got {x0.shape}')
    if z.shape != (x0.shape[0], t.size, n):
        raise ValueError(f'z must have shape ({t.size}, {n}) or ({x0.shape[0]}, {t.size}, '
                         f'{n}) to match t and x0, got {z.shape}')
    if not (np.isfinite(x0).all() and np.isfinite(z).all()):
        raise ValueError('x0 and z must be finite')
    z0 = x0[:, 2 * n:]
    if (np.abs(z[:, 0] - z0) > _Z0_RTOL * (1.0 + np.abs(z0))).any():
        raise ValueError('z[0] must equal the initial torque x0[2n:]')
    return x0, t, z


# The last arm given to _compiled_model and its coefficients: the simulator node calls
# simulate every 20 steps with one arm, and make_kernels hashes the arm by value each time.
_last_compiled = (None, None)


def _compiled_model(arm, backend: str):
    """
    Return the compiled kernels' coefficients of ``arm``, or None for the Python loop.

    Raises ValueError for an unknown backend, or 'numba' where the compiled loop cannot run.
    """
    if backend not in BACKENDS:
        raise ValueError(f'backend must be one of {BACKENDS}, got {backend!r}')
    if backend == 'numpy':
        return None
    global _last_compiled
    last_arm, last_model = _last_compiled
    if arm is last_arm:
        return last_model
    # Exact types: a subclass may override the dynamics that the compiled field restates.
    fits = type(arm) is Arm and type(arm.hand_force) in (type(None), Spring)
    if hamiltonian.HAVE_NUMBA and fits:
        model = hamiltonian.make_kernels(arm, 'numba').model
        _last_compiled = (arm, model)
        return model
    if backend == 'numba':
        raise ValueError('backend numba needs numba and an Arm without a hand force or with a '
                         f'Spring, got {type(arm).__name__} with '
                         f'{type(getattr(arm, "hand_force", None)).__name__}')
    return None


if hamiltonian.HAVE_NUMBA:
    _rhs_any = hamiltonian._rhs_any  # noqa: SLF001 - the one compiled copy of the dynamics
    _njit = hamiltonian.numba.njit(cache=True, nogil=True, error_model='numpy')

    @_njit
    def _guarded_nb(x, n, torque, velocity, lower, upper, divergence):
        # _violation's predicates on the states x (m, >= 3n): whether any guard trips.
        for b in range(x.shape[0]):
            for i in range(3 * n):
                if not np.isfinite(x[b, i]) or abs(x[b, i]) > divergence:
                    return True
            for i in range(n):
                q, qd = x[b, i], x[b, n + i]
                if abs(x[b, 2 * n + i]) > torque[i] or abs(qd) > velocity[i] or \
                        q < lower[i] or q > upper[i]:
                    return True
        return False

    @_njit
    def _profile_valid_nb(x0, t, z, rtol):
        # The value checks of _check_profile (shapes already checked): True when all pass.
        for k in range(t.size):
            if not np.isfinite(t[k]) or (k > 0 and not t[k] > t[k - 1]):
                return False
        for v in x0.ravel():
            if not np.isfinite(v):
                return False
        for v in z.ravel():
            if not np.isfinite(v):
                return False
        n = z.shape[2]
        for b in range(x0.shape[0]):
            for i in range(n):
                z0 = x0[b, 2 * n + i]
                if abs(z[b, 0, i] - z0) > rtol * (1.0 + abs(z0)):
                    return False
        return True

    @_njit
    def _integrate_nb(x0, t, z, dt, slack, n, prm, has_force, torque, velocity, lower, upper,
                      divergence, out, x):
        # The Python loop of _integrate, _rk4 and _violation, step for step. Each row is an
        # augmented state (theta, theta_dot, z, psi = (0, 0, u), c) of hamiltonian's field;
        # only its first 3n entries are stepped. Returns (steps, failing interval, failure
        # time), the interval -1 on success and -2 for a guarded x0; x receives the last
        # states reached (at a failure: every row's state after the failing step); the rows
        # of out not reached are NaN.
        m = x0.shape[0]
        nx = 3 * n
        w = 6 * n + 1
        x[:, :] = x0
        if _guarded_nb(x0, n, torque, velocity, lower, upper, divergence):
            out[:, :, :] = np.nan
            return 0, -2, t[0]
        out[:, 0, :] = x0
        y = np.zeros((m, w))
        y[:, :nx] = x0
        kk = np.empty(4 * w)
        arg = np.empty(w)
        ws = np.empty(13 * n + 3 * n * n)
        steps = 0
        for k in range(t.size - 1):
            span = t[k + 1] - t[k]
            pieces = max(1, int(np.ceil(span / dt - slack)))
            h = span / pieces
            for b in range(m):
                for i in range(n):
                    y[b, 5 * n + i] = (z[b, k + 1, i] - z[b, k, i]) / span
            for j in range(pieces):
                nonfinite = False
                for b in range(m):
                    yb = y[b]
                    _rhs_any(yb, kk, 0, n, prm, has_force, ws)
                    for st in range(1, 4):
                        c = 1.0 if st == 3 else 0.5
                        arg[nx:] = yb[nx:]
                        for i in range(nx):
                            arg[i] = yb[i] + (c * h) * kk[(st - 1) * w + i]
                            if not np.isfinite(arg[i]):
                                nonfinite = True
                        if nonfinite:
                            break
                        _rhs_any(arg, kk, st * w, n, prm, has_force, ws)
                    if nonfinite:
                        break
                    for i in range(nx):
                        yb[i] = yb[i] + (h / 6.0) * (kk[i] + 2.0 * kk[w + i]
                                                     + 2.0 * kk[2 * w + i] + kk[3 * w + i])
                # As in _rk4: a non-finite stage in any row makes the whole batch NaN.
                if nonfinite:
                    y[:, :nx] = np.nan
                for b in range(m):
                    for i in range(n):
                        y[b, 2 * n + i] = z[b, k + 1, i] if j + 1 == pieces else \
                            z[b, k, i] + ((j + 1) / pieces) * (z[b, k + 1, i] - z[b, k, i])
                steps += 1
                if _guarded_nb(y, n, torque, velocity, lower, upper, divergence):
                    x[:, :] = y[:, :nx]
                    out[:, k + 1:, :] = np.nan
                    return steps, k, t[k] + (j + 1) * h
            out[:, k + 1, :] = y[:, :nx]
        x[:, :] = y[:, :nx]
        return steps, -1, np.nan


def _integrate_compiled(model, out: np.ndarray, x0: np.ndarray, t: np.ndarray,
                        z: np.ndarray, dt: float, limits: tuple) -> tuple:
    """Run :func:`_integrate` compiled, with the same results to round-off."""
    n = model.n
    x = np.empty_like(x0)
    steps, k, t_fail = _integrate_nb(x0, t, z, dt, _STEP_SLACK, n, model.packed,
                                     model.has_force, *limits, out, x)
    if k == -1:
        return out, SimulationStatus.OK, math.nan, -1, '', int(steps)
    # The kernel's guards are _violation's, so this names the same guard, row and value.
    status, row, message = _violation(x, n, limits)
    return out, status, float(t_fail), row, message, int(steps)


def warmup() -> None:
    """
    Compile the compiled RK4 loop (or load it from numba's on-disk cache) now.

    Call it where a process starts (a node's configure), so that the first rollout does not
    pay for it (11 s cold here, 0.5 s from the cache under load). Without numba it does
    nothing.
    """
    if not hamiltonian.HAVE_NUMBA:
        return
    arm = Arm(hand_force=Spring(1.0, (0.0, 0.0)))
    simulate(arm, np.r_[0.3, 1.6, 0.0, 0.0, 0.0, 0.0], np.array([0.0, 1e-3]),
             np.zeros((2, 2)), backend='numba')


def _integrate(arm, x0: np.ndarray, t: np.ndarray, z: np.ndarray, dt: float,
               limits: tuple, model=None) -> tuple:
    """
    Integrate m rollouts, compiled when ``model`` (from :func:`_compiled_model`) is given.

    Returns
    -------
    tuple
        ``(states (m, N, 3n), status, t_fail, rollout, message, steps)``: on a guard
        violation, the time of the failing state (s) and the index of the failing rollout;
        the rows from the first sample not reached on stay NaN.

    """
    n = arm.n
    m = x0.shape[0]
    if model is not None:
        return _integrate_compiled(model, np.empty((m, t.size, 3 * n)), x0, t, z, dt, limits)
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


def simulate(arm, x0, t, z, dt: float = 1e-3, limits: Optional[PlantLimits] = None, *,
             backend: str = 'auto') -> SimulationResult:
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
    backend : {'auto', 'numba', 'numpy'}
        Compiled or Python loop (see the module docstring); the same results to round-off.

    Returns
    -------
    SimulationResult
        States at ``t``; on a guard violation ``success`` is False, ``status`` says which
        guard, and the states from the failing sample on are NaN.

    """
    dt = _check_dt(dt)
    model = _compiled_model(arm, backend)
    limits = _resolve(limits, arm.n)
    x0 = np.asarray(x0, dtype=float)
    if x0.ndim != 1:
        raise ValueError(f'x0 must have shape ({3 * arm.n},), got {x0.shape}')
    x0b, t, zb = _check_profile(arm.n, x0, t, z, compiled=model is not None)
    states, status, t_fail, _, message, steps = _integrate(arm, x0b, t, zb, dt, limits,
                                                           model)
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
        self._limits = _resolve(limits, arm.n)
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
    backend : {'auto', 'numba', 'numpy'}
        Compiled or Python loop, as in :func:`simulate`.
    noise : NoiseConfig, optional
        Sensor noise, motor noise and command delay (:mod:`mtc_planner.core.noise`); default
        none. The returned states are the measurement: noisy angles and velocities, and the
        torque actually applied. The delay counts profile samples (the plant's steps on the
        usual 1 ms grid).
    seed : int or numpy.random.Generator, optional
        Seed of the noise (``np.random.default_rng(seed)``); every rollout draws fresh noise
        from it, so rollouts are independent and a seed repeats a sequence of rollouts.

    Attributes
    ----------
    rollouts : int
        Rollouts run so far (a batch of m counts m).
    noise : NoiseModel or None
        The checked noise, None for a perfect arm.

    """

    def __init__(self, arm, dt: float = 1e-3, limits: Optional[PlantLimits] = None, *,
                 backend: str = 'auto', noise: Optional[NoiseConfig] = None, seed=None):
        self.arm = arm
        self.dt = _check_dt(dt)
        self._limits = _resolve(limits, arm.n)
        self._model = _compiled_model(arm, backend)
        self.noise = resolve_noise(noise, arm.n)
        self._rng = np.random.default_rng(seed)
        self.rollouts = 0

    def rollout(self, x0, t, z) -> np.ndarray:
        """Play ``z`` (N, n) from ``x0`` (3n,) at times ``t`` (N,); return states (N, 3n)."""
        x0 = np.asarray(x0, dtype=float)
        if x0.ndim != 1:
            raise ValueError(f'x0 must have shape ({3 * self.arm.n},), got {x0.shape}')
        return self.rollout_batch(x0[None], t, np.asarray(z, dtype=float)[None])[0]

    def rollout_batch(self, x0, t, z) -> np.ndarray:
        """Run m rollouts at once: ``x0`` (m, 3n), ``z`` (m, N, n) -> states (m, N, 3n)."""
        x0, t, z = _check_profile(self.arm.n, x0, t, z, compiled=self._model is not None)
        self.rollouts += x0.shape[0]
        if self.noise is not None:
            z = np.ascontiguousarray(apply_torque(self.noise, z, self._rng))
        states, status, t_fail, rollout, message, _ = _integrate(
            self.arm, x0, t, z, self.dt, self._limits, self._model)
        if status != SimulationStatus.OK:
            raise SimulationError(status, f'rollout {rollout} of {x0.shape[0]}: {message}',
                                  t_fail)
        if self.noise is not None:
            states = self.noise.measure(states, self._rng)
        return states
