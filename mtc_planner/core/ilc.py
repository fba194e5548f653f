# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Iterative learning of the minimum torque-change command on a plant (Uno et al. 1989).

The scheme of Uno, Kawato & Suzuki (1989), section 5 and Appendix (eqs. A.1 to A.10),
in a form that converges (derivation and measurements: ``docs/ilc.md``). It never
evaluates a dynamics model: everything it knows about the arm comes from measured
rollouts of a :class:`Plant`. Per iteration it moves the plant once with the current
torque profile and 3n times from the perturbed initial states ``x0 + eps_j e_j``
(eq. A.7), forms the fundamental matrix ``Dx(t)`` of the variational equation (eq. A.8),
and sets the next command from the costate ``psi(t) = Dx(t)^-T alpha`` (eq. A.10),
``u = psi_z`` (eq. A.3), with

    Q(t)  = Dx(t)^-1 B,          B = [0; 0; I]  (u = dz/dt drives only z)
    W     = int Q Q^T dt          (Gramian of the measured fundamental matrix)
    alpha = W^-1 int Q u dt  +  gamma W^-1 Dx(t_f)^-1 E,     E = X_f - X(t_f),

that is, the least-squares costate of the command just executed plus the slowed-down
Newton correction of the terminal error (eqs. 5.9 to 5.11 with ``dE/dalpha = -Dx(t_f) W``).

Plant interface
---------------
State ``X = (theta, theta_dot, z)``, shape (3n,), rad, rad/s, N m. A command is a torque
profile ``z`` sampled at the times ``t`` (shape (N, n), N m), which the plant plays
*piecewise linearly* between samples, so that ``u = dz/dt`` is constant on each interval
``[t_k, t_k+1]``. The plant starts from ``x0`` (its actuator torque is ``x0[2n:]``, equal
to ``z[0]``) at ``t[0]`` and returns the measured state at the same times, shape (N, 3n),
whose last n columns are the torque actually applied (the ``effort`` of ROS
``joint_states``). A plant over a ROS simulator implements :meth:`Plant.rollout` as:
reset the simulator to ``x0``, send ``z`` as a feed-forward torque profile, collect the
``joint_states`` samples at ``t`` (1 kHz); it must raise (for example ``TimeoutError``)
rather than block forever when the simulator stops answering.

"""

from __future__ import annotations

import enum
import time
import warnings
from dataclasses import dataclass, field
from typing import Callable, Iterator, Optional, Protocol, runtime_checkable

import numpy as np
from scipy.linalg import solve_triangular
from scipy.optimize import OptimizeResult

from mtc_planner.core.ilc_via import ViaUpdate, hand_jacobian, via_update

__all__ = [
    'Plant', 'BatchPlant', 'IlcStatus', 'IlcProblem', 'IlcIteration', 'IlcResult',
    'IlcLearner', 'learn', 'torque_change_cost',
]

# Reciprocal condition number of Dx(t) or of the Gramian factor below which the measured
# linearisation is treated as singular (the update would amplify measurement error by
# more than 1e12).
_RCOND_MIN = 1e-12

# Relative tolerance for "z[0] equals the initial torque x0[2n:]".
_Z0_RTOL = 1e-9

# Noise-free defaults: perturbation (rad, rad/s, N m) and iteration limit.
_EPS_NOISE_FREE = 1e-6
_MAX_ITER = 20

# Learning under measurement noise (docs/ilc.md section 6). The perturbation of each state
# component is _EPS_GAIN * sigma^(1/3) in its units (the step that balances the O(eps^2)
# bias of central differences against the noise sigma / eps), at least _EPS_MIN_RATIO *
# sigma and at most _EPS_MAX; the torque components, measured without noise, get the angles'
# perturbation times _EPS_TORQUE (N m per rad).
_EPS_GAIN = 1.4
_EPS_MIN_RATIO = 30.0
_EPS_MAX = 0.3
_EPS_TORQUE = 0.1
# The measured Dx(t) is projected onto polynomials in time (per entry, with Dx(t0) = I
# held): Dx is smooth, the noise white from sample to sample. The degree among these is
# chosen per measurement by Mallows' C_p.
_SMOOTH_DEGREES = (4, 6, 8, 10, 12, 14, 16, 20, 24, 32)
# Iterations and rollouts under noise: the run stops after _AVERAGE commands have been
# averaged (Polyak averaging of the iterates, which leaves the noise of each command / sqrt)
# or at the rollout budget, and the averaged command is measured _VERIFY times.
_MAX_ITER_NOISY = 60
_MAX_ROLLOUTS_NOISY = 300
_AVERAGE = 40
_VERIFY = 8
# The descent phase ends once the command change is above this fraction of the smaller of
# the two before (it has reached the noise floor), after at least _MIN_DESCENT updates.
_PLATEAU = 0.8
_MIN_DESCENT = 3
# Confidence multiple of the standard error of the verified terminal hand position.
_CONFIDENCE = 2.0


def measurement_std(value, n: int) -> np.ndarray:
    """
    Return the measurement noise of a state X = (theta, theta_dot, z), shape (3n,).

    Parameters
    ----------
    value : None, float or array_like, shape (2n,) or (3n,)
        Standard deviation: one value for angles (rad) and velocities (rad/s), or one per
        angle then velocity (2n), or also per torque (3n, N m; the effort of a torque
        sensor). None: no noise.
    n : int
        Number of joints.

    Raises
    ------
    ValueError
        Naming ``measurement_noise``: negative, not finite or of another length.

    """
    if value is None:
        return np.zeros(3 * n)
    arr = np.array(value, dtype=float).reshape(-1) if np.ndim(value) else \
        np.array([float(value)])
    if arr.size == 1:
        arr = np.r_[np.full(2 * n, arr[0]), np.zeros(n)]
    elif arr.size == 2 * n:
        arr = np.r_[arr, np.zeros(n)]
    elif arr.size != 3 * n:
        raise ValueError(f'measurement_noise must have 1, {2 * n} or {3 * n} entries, got '
                         f'{arr.size}')
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ValueError(f'measurement_noise must be finite and >= 0, got {arr.tolist()}')
    return arr


class _NoisePlan:
    """What the learner derives from the stated noise: perturbations, smoother, floors."""

    def __init__(self, sigma: np.ndarray, problem: 'IlcProblem'):
        n = problem.n
        self.sigma = sigma
        level = np.r_[sigma[:2 * n], np.full(n, np.max(sigma[:2 * n]) * _EPS_TORQUE)]
        level = np.maximum(level, sigma)
        eps = np.minimum(np.maximum(_EPS_GAIN * np.cbrt(level), _EPS_MIN_RATIO * level),
                         _EPS_MAX)
        # A component without noise of its own gets the perturbation of the noisiest angle.
        fill = eps[:n].max() if np.any(level[:n] > 0) else eps.max()
        self.eps = np.where(level > 0, eps, fill)
        t = problem.t
        s = (t - t[0]) / (t[-1] - t[0])
        # Orthonormal polynomial bases vanishing at t0 (Dx(t0) = I is exact), one per degree.
        self.bases = []
        for degree in _SMOOTH_DEGREES:
            if degree <= t.size - 2:
                basis = s[:, None] * np.polynomial.legendre.legvander(2.0 * s - 1.0, degree - 1)
                self.bases.append(np.linalg.qr(basis)[0])
        # Variance of the noise in the measured rows of Dx (central differences of two
        # independent measurements): sigma_i^2 / (2 eps_j^2), shape (2n, 3n).
        self.dx_var = sigma[:2 * n, None] ** 2 / (2.0 * self.eps[None, :] ** 2)
        self.degree = None
        # Standard deviation of the measured terminal hand position, m (kinematics only).
        qf = problem.xf[:n]
        step = 1e-6
        jac = np.stack([(np.asarray(problem.hand((qf + step * e)[None]), dtype=float)[0]
                         - np.asarray(problem.hand((qf - step * e)[None]), dtype=float)[0])
                        / (2 * step) for e in np.eye(n)], axis=1)
        self.hand_std = float(np.sqrt(np.sum((jac * sigma[:n]) ** 2)))

    def smooth(self, dx: np.ndarray) -> np.ndarray:
        """
        Return Dx(t) (N, 3n, 3n) with Dx - I projected onto the smooth basis.

        The degree minimises Mallows' C_p over the measured rows with the noise the stated
        sigma implies: the expected error of bias (too low a degree) and of noise passed
        through (too high), so that a movement with fast changes of Dx keeps them while the
        white noise goes.
        """
        n2 = self.dx_var.shape[0]
        eye = np.eye(dx.shape[1])
        dev = (dx - eye).reshape(dx.shape[0], -1)
        measured = np.zeros(dx.shape[1:], dtype=bool)
        measured[:n2] = self.dx_var > 0
        weight = np.zeros(dx.shape[1:])
        weight[measured] = 1.0 / self.dx_var[measured[:n2]]
        weight = weight.reshape(-1)
        count = np.count_nonzero(weight)
        best, fit = np.inf, dev
        for basis in self.bases:
            trial = basis @ (basis.T @ dev)
            # Mallows' C_p: the expected squared error of the fit, in units of the noise.
            score = float(np.sum((dev - trial) ** 2 * weight)) + 2.0 * basis.shape[1] * count
            if score < best:
                best, fit, self.degree = score, trial, basis.shape[1]
        return eye + fit.reshape(dx.shape)


@runtime_checkable
class Plant(Protocol):
    """Something that moves: initial state and torque profile in, measured states out."""

    def rollout(self, x0: np.ndarray, t: np.ndarray, z: np.ndarray) -> np.ndarray:
        """
        Move from ``x0`` under the torque profile ``z`` and return the measured states.

        Parameters
        ----------
        x0 : ndarray, shape (3n,)
            Initial state (theta rad, theta_dot rad/s, z N m); ``x0[2n:] == z[0]``.
        t : ndarray, shape (N,)
            Strictly increasing sample times, s.
        z : ndarray, shape (N, n)
            Actuator torque at ``t``, N m, played piecewise linearly between samples.

        Returns
        -------
        ndarray, shape (N, 3n)
            Measured state at ``t``. Raises any exception on failure.

        """


@runtime_checkable
class BatchPlant(Plant, Protocol):
    """A plant that can run several independent rollouts at once (in-process models)."""

    def rollout_batch(self, x0: np.ndarray, t: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Run ``m`` rollouts: ``x0`` (m, 3n), ``z`` (m, N, n) -> states (m, N, 3n)."""


class IlcStatus(enum.IntEnum):
    """Termination status of a learning run (``IlcResult.status``)."""

    CONVERGED = 0
    MAX_ITERATIONS = 1
    ROLLOUT_FAILED = 2
    TIMEOUT = 3
    NUMERICAL_FAILURE = 4
    ABORTED = 5
    NOISE_LIMITED = 6


_MESSAGES = {
    IlcStatus.CONVERGED: 'terminal error and command change within tolerances',
    IlcStatus.MAX_ITERATIONS: 'maximum number of iterations reached',
    IlcStatus.ROLLOUT_FAILED: 'a rollout failed',
    IlcStatus.TIMEOUT: 'wall-time limit reached',
    IlcStatus.NUMERICAL_FAILURE: 'measured linearisation is singular or not finite',
    IlcStatus.ABORTED: 'aborted by the caller',
    IlcStatus.NOISE_LIMITED: 'the terminal error measured under the stated noise does not '
                             'meet the tolerance',
}


def torque_change_cost(t: np.ndarray, z: np.ndarray) -> float:
    """
    Return C_T (eq. 2.3) of a torque profile played piecewise linearly, N^2 m^2 s^-1.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Sample times, s.
    z : ndarray, shape (N, n)
        Torque at ``t``, N m.

    Returns
    -------
    float
        ``0.5 * sum_k |z[k+1] - z[k]|^2 / (t[k+1] - t[k])``, exact for the linear pieces.

    """
    dt = np.diff(t)
    return float(0.5 * np.sum(np.diff(z, axis=0) ** 2 / dt[:, None]))


def _as_array(name: str, value, shape: tuple) -> np.ndarray:
    """Return ``value`` as a finite float array of ``shape``, or raise naming ``name``."""
    arr = np.array(value, dtype=float)
    if arr.shape != shape:
        raise ValueError(f'{name} must have shape {shape}, got {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise ValueError(f'{name} must be finite')
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class IlcProblem:
    """
    A movement to learn: from ``x0`` to ``xf`` over the sample times ``t``.

    Parameters
    ----------
    t : array_like, shape (N,)
        Strictly increasing sample times of the command and the measurements, s
        (N >= 2; the simulator's rate is 1 kHz, so typically a 1 ms grid).
    x0 : array_like, shape (3n,)
        Initial state (theta rad, theta_dot rad/s, z N m).
    xf : array_like, shape (3n,)
        Target terminal state X_f (eq. 5.4); its torque part is the holding torque at the
        goal (zero in a free horizontal plane), which the caller supplies.
    hand : callable
        ``hand(theta)`` with theta of shape (M, n) returns hand positions, shape (M, d), m.
        Kinematics only, used to report the terminal position error and the hand path.
    initial_torque : array_like, shape (N, n), optional
        First command (for example minimum-jerk inverse dynamics, or a planner's plan);
        ``initial_torque[0]`` must equal ``x0[2n:]``. Default: ``alpha = 0``, i.e. the
        torque held constant at ``x0[2n:]``.
    via : array_like, shape (m, d), optional
        Hand via points, m, passed in order (:mod:`mtc_planner.core.ilc_via`).
    via_times : array_like, shape (m,), optional
        Their passage times, s, strictly inside ``t``; default free (optimal), as the
        planner's.

    """

    t: np.ndarray
    x0: np.ndarray
    xf: np.ndarray
    hand: Callable[[np.ndarray], np.ndarray]
    initial_torque: Optional[np.ndarray] = None
    via: Optional[np.ndarray] = None
    via_times: Optional[np.ndarray] = None

    def __post_init__(self):
        t = np.array(self.t, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise ValueError(f't must be a 1-D array of at least 2 times, got shape {t.shape}')
        if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise ValueError('t must be finite and strictly increasing')
        t.setflags(write=False)
        object.__setattr__(self, 't', t)
        x0 = np.array(self.x0, dtype=float)
        if x0.ndim != 1 or x0.size == 0 or x0.size % 3:
            raise ValueError(f'x0 must have shape (3n,), got {x0.shape}')
        n = x0.size // 3
        object.__setattr__(self, 'x0', _as_array('x0', x0, (3 * n,)))
        object.__setattr__(self, 'xf', _as_array('xf', self.xf, (3 * n,)))
        if not callable(self.hand):
            raise ValueError('hand must be callable')
        p = np.asarray(self.hand(np.stack([self.x0[:n], self.xf[:n]])), dtype=float)
        if p.ndim != 2 or p.shape[0] != 2:
            raise ValueError(f'hand must map (M, {n}) angles to (M, d) positions, '
                             f'got shape {p.shape} for M = 2')
        if self.initial_torque is not None:
            z = _as_array('initial_torque', self.initial_torque, (t.size, n))
            z0 = self.x0[2 * n:]
            if np.any(np.abs(z[0] - z0) > _Z0_RTOL * (1.0 + np.abs(z0))):
                raise ValueError(f'initial_torque[0] must equal the initial torque x0[2n:] = '
                                 f'{z0.tolist()}, got {z[0].tolist()}')
            object.__setattr__(self, 'initial_torque', z)
        d = p.shape[1]
        if self.via is not None:
            via = np.array(self.via, dtype=float)
            via = via[None] if via.ndim == 1 else via
            if via.ndim != 2 or via.shape[1] != d or via.shape[0] == 0:
                raise ValueError(f'via must have shape (m, {d}) with m >= 1, got '
                                 f'{np.shape(self.via)}')
            object.__setattr__(self, 'via', _as_array('via', via, via.shape))
        if self.via_times is not None:
            if self.via is None:
                raise ValueError('via_times needs via points')
            times = _as_array('via_times', np.ravel(self.via_times),
                              (self.via.shape[0],))
            if np.any(times <= t[0]) or np.any(times >= t[-1]) or np.any(np.diff(times) <= 0):
                raise ValueError('via_times must be increasing and strictly inside '
                                 f'({t[0]}, {t[-1]}) s, got {times.tolist()}')
            object.__setattr__(self, 'via_times', times)

    @property
    def n(self) -> int:
        """Return the number of joints."""
        return self.x0.size // 3

    def first_command(self) -> np.ndarray:
        """Return the initial torque profile, shape (N, n), N m."""
        if self.initial_torque is not None:
            return np.array(self.initial_torque)
        return np.tile(self.x0[2 * self.n:], (self.t.size, 1))


@dataclass(frozen=True)
class IlcIteration:
    """
    What one iteration measured on the nominal rollout of its command.

    Attributes
    ----------
    iteration : int
        0 for the initial command, k for the command after k updates.
    position_error : float
        Distance of the measured terminal hand position from the goal, m.
    state_error : float
        Euclidean norm of E = X_f - X(t_f) (mixed units: rad, rad/s, N m).
    cost : float
        C_T of the executed movement (from the measured torque), N^2 m^2 s^-1.
    step : float
        Relative L2 change of u = dz/dt from the previous command (inf at iteration 0).
    rollouts : int
        Rollouts run so far, this one included.
    wall_time : float
        Seconds since the run started.
    torque : ndarray, shape (N, n)
        The command, N m.
    states : ndarray, shape (N, 3n)
        Measured states.
    hand : ndarray, shape (N, d)
        Measured hand path, m.
    via_error : float
        Largest distance of the measured hand from a via point at its passage time, m
        (0 without via points).
    via_times : tuple of float
        Passage times of this command, s (empty without via points).

    """

    iteration: int
    position_error: float
    state_error: float
    cost: float
    step: float
    rollouts: int
    wall_time: float
    torque: np.ndarray = field(repr=False)
    states: np.ndarray = field(repr=False)
    hand: np.ndarray = field(repr=False)
    via_error: float = 0.0
    via_times: tuple = ()


class IlcResult(OptimizeResult):
    """
    Result of a learning run (a :class:`scipy.optimize.OptimizeResult`).

    Attributes
    ----------
    x : ndarray, shape (N, n)
        The learned torque profile (the last command measured), N m.
    t : ndarray, shape (N,)
        Sample times, s.
    states : ndarray, shape (N, 3n)
        Its measured states; ``hand`` (N, d) its hand path, m.
    alpha : ndarray, shape (3n,)
        Initial costate that generated ``x`` (NaN if ``x`` is the initial command).
    cost, position_error, state_error : float
        C_T, terminal hand error (m) and terminal state error norm of ``x``.
    success : bool
    status : IlcStatus
    message : str
    nit : int
        Command updates made; ``nrollouts`` rollouts run; ``wall_time`` s.
    history : list of IlcIteration
        One entry per measured command (Fig. 9).
    measurement_noise : ndarray, shape (3n,)
        The noise level the command was learned at (rad, rad/s, N m; zeros: noise-free).
    tolerance : float
        Terminal hand position tolerance, m.
    position_error_std : float
        Standard error of ``position_error`` under noise (0 noise-free), m.
    via_times, via_error
        Passage times (m,), s, and the largest via-point error, m (empty and 0 without
        via points).

    """


class IlcLearner:
    """
    Step-by-step learning controller; iterate over it to get one record per iteration.

    Parameters
    ----------
    plant : Plant
        The arm (or any system) to learn on; :class:`BatchPlant` s run the 3n
        perturbed rollouts of an iteration in one call.
    problem : IlcProblem
        Movement and initial command.
    gamma : float
        Slowdown factor of the Newton correction, 0 < gamma <= 1 (Uno et al.: 0.4).
    eps : float or array_like, shape (3n,), optional
        Initial-state perturbations eps_j of eq. A.7 (rad, rad/s, N m), positive; default
        1e-6, or chosen from ``measurement_noise``.
    difference : {'forward', 'central'}, optional
        'forward' is eq. A.7 (3n + 1 rollouts per iteration); 'central' also moves from
        ``x0 - eps_j e_j`` (6n + 1 rollouts) and removes the O(eps) bias.
    alpha_start : {'least-squares', 'previous'}
        Where the Newton correction starts: the least-squares costate of the command just
        executed (converges), or the previous iteration's alpha, the literal reading of
        eq. 5.11 (kept to reproduce its slow convergence and divergence, docs/ilc.md).
    max_iter : int, optional
        Maximum number of command updates (default 20, under noise 60).
    tol_position : float
        Terminal hand position tolerance, m.
    tol_state : float
        Tolerance on the norm of the terminal state error E.
    tol_step : float
        Tolerance on the relative change of u between consecutive commands.
    max_wall_time : float, optional
        Wall-time budget, s, checked before every plant call (a plant call itself must
        time out on its own).
    measurement_noise : float or array_like, shape (2n,) or (3n,), optional
        Standard deviation of the measured angles (rad) and velocities (rad/s) (and
        torques, N m). Above zero the learner chooses eps (unless given), central
        differences (unless given), smoothing of Dx, averaging of the iterates and a
        verification by repeated rollouts (docs/ilc.md section 6); tol_state and tol_step
        then do not apply, and a run whose verified terminal error does not meet
        tol_position ends ``NOISE_LIMITED``.
    max_rollouts : int, optional
        Rollout budget (under noise, default 300).

    Notes
    -----
    A run converges when the measured command meets all three tolerances; the first
    command always gets at least one update, since hitting the goal says nothing about
    optimality. Any exception raised by the plant, or a returned array of the wrong
    shape or not finite, ends the run with ``IlcStatus.ROLLOUT_FAILED``.

    """

    def __init__(self, plant: Plant, problem: IlcProblem, *, gamma: float = 1.0,
                 eps=None, difference: Optional[str] = None,
                 alpha_start: str = 'least-squares', max_iter: Optional[int] = None,
                 tol_position: float = 1e-4, tol_state: float = 1e-3,
                 tol_step: float = 1e-3, max_wall_time: Optional[float] = None,
                 measurement_noise=None, max_rollouts: Optional[int] = None):
        if not callable(getattr(plant, 'rollout', None)):
            raise ValueError('plant must have a rollout(x0, t, z) method')
        if not isinstance(problem, IlcProblem):
            raise ValueError(f'problem must be an IlcProblem, got {type(problem).__name__}')
        n3 = 3 * problem.n
        if not (np.isfinite(gamma) and 0.0 < gamma <= 1.0):
            raise ValueError(f'gamma must be in (0, 1], got {gamma}')
        sigma = measurement_std(measurement_noise, problem.n)
        self.noise = _NoisePlan(sigma, problem) if np.any(sigma > 0) else None
        if eps is None:
            eps = _EPS_NOISE_FREE if self.noise is None else self.noise.eps
        if difference is None:
            difference = 'forward' if self.noise is None else 'central'
        if max_iter is None:
            max_iter = _MAX_ITER if self.noise is None else _MAX_ITER_NOISY
        if max_rollouts is not None and not (
                isinstance(max_rollouts, (int, np.integer)) and max_rollouts >= 1):
            raise ValueError(f'max_rollouts must be a positive integer, got {max_rollouts!r}')
        if max_rollouts is None and self.noise is not None:
            max_rollouts = _MAX_ROLLOUTS_NOISY
        self.max_rollouts = max_rollouts
        self.measurement_noise = sigma
        eps_arr = np.broadcast_to(np.asarray(eps, dtype=float), (n3,)).copy() \
            if np.ndim(eps) == 0 else np.array(eps, dtype=float)
        if eps_arr.shape != (n3,) or not np.all(np.isfinite(eps_arr)) or np.any(eps_arr <= 0):
            raise ValueError(f'eps must be a positive scalar or shape ({n3},), got {eps!r}')
        if difference not in ('forward', 'central'):
            raise ValueError(f"difference must be 'forward' or 'central', got {difference!r}")
        if alpha_start not in ('least-squares', 'previous'):
            raise ValueError("alpha_start must be 'least-squares' or 'previous', got "
                             f'{alpha_start!r}')
        if not (isinstance(max_iter, (int, np.integer)) and max_iter >= 1):
            raise ValueError(f'max_iter must be a positive integer, got {max_iter!r}')
        for name, value in (('tol_position', tol_position), ('tol_state', tol_state),
                            ('tol_step', tol_step)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be positive, got {value}')
        if max_wall_time is not None and not (max_wall_time > 0):
            raise ValueError(f'max_wall_time must be positive, got {max_wall_time}')
        self.plant = plant
        self.problem = problem
        self.gamma = float(gamma)
        self.eps = eps_arr
        self.difference = difference
        self.alpha_start = alpha_start
        self.max_iter = int(max_iter)
        self.tol_position = float(tol_position)
        self.tol_state = float(tol_state)
        self.tol_step = float(tol_step)
        self.max_wall_time = max_wall_time

        n = problem.n
        self._b = np.zeros((n3, n))
        self._b[2 * n:] = np.eye(n)
        self._dt = np.diff(problem.t)
        self._hand_goal = np.asarray(problem.hand(problem.xf[None, :n]), dtype=float)[0]
        self._z = problem.first_command()
        self._alpha = np.full(n3, np.nan)
        self._previous_u = None
        self._history: list[IlcIteration] = []
        self._rollouts = 0
        self._t_start = None
        self._status = None
        self._detail = ''
        self._via_idx = self._initial_via() if problem.via is not None else []
        self._phase = 'descent'
        self._averaged = []
        self._dx_sum = None
        self._dx_count = 0
        self._error_std = np.nan if self.noise is not None else 0.0

    # -- public API --------------------------------------------------------------------

    @property
    def done(self) -> bool:
        """Return True once the run has ended (converged, failed or aborted)."""
        return self._status is not None

    @property
    def rollouts(self) -> int:
        """Return the number of rollouts run so far (records count up to their nominal)."""
        return self._rollouts

    @property
    def history(self) -> list:
        """Return the iterations measured so far (list of :class:`IlcIteration`)."""
        return list(self._history)

    def __iter__(self) -> Iterator[IlcIteration]:
        """Yield one :class:`IlcIteration` per measured command until the run ends."""
        while not self.done:
            record = self.step()
            if record is not None:
                yield record

    def step(self) -> Optional[IlcIteration]:
        """
        Measure the current command and, unless the run ends, compute the next one.

        Returns
        -------
        IlcIteration or None
            The record of the command just measured, or None if the run ended before
            the nominal rollout (failure, timeout, or already done).

        """
        if self.done:
            return None
        if self._t_start is None:
            self._t_start = time.monotonic()
        problem = self.problem
        states = self._run([problem.x0], [self._z])
        if states is None:
            return None
        if self.noise is not None:
            return self._noisy_step(states)
        record = self._record(states[0])
        self._history.append(record)
        if (max(record.position_error, record.via_error) <= self.tol_position
                and record.state_error <= self.tol_state
                and record.step <= self.tol_step):
            self._finish(IlcStatus.CONVERGED)
        elif record.iteration >= self.max_iter:
            self._finish(IlcStatus.MAX_ITERATIONS)
        else:
            self._update(states[0])
        return record

    def _noisy_step(self, states: np.ndarray) -> IlcIteration:
        """One iteration under measurement noise: descend, average the iterates, verify."""
        if self._phase == 'verify':
            more = self._run([self.problem.x0] * (_VERIFY - 1), [self._z] * (_VERIFY - 1))
            if more is None:
                return None
            runs = np.concatenate([states, more])
            record = self._record(runs.mean(axis=0))
            self._history.append(record)
            self._verify(runs, record)
            return record
        record = self._record(states[0])
        self._history.append(record)
        previous = min([h.step for h in self._history[-3:-1]], default=np.inf)
        if self._phase == 'descent' and record.iteration >= _MIN_DESCENT and \
                record.step > _PLATEAU * previous:
            self._phase = 'average'
        if self._phase == 'average':
            self._averaged.append((record.torque, list(self._via_idx)))
        per_update = (6 if self.difference == 'central' else 3) * self.problem.n + 1
        budget = self._rollouts + per_update + 1 + _VERIFY > self.max_rollouts
        if len(self._averaged) >= _AVERAGE or record.iteration >= self.max_iter or budget:
            if self._averaged:
                self._z = np.mean([z for z, _ in self._averaged], axis=0)
                self._via_idx = list(np.mean([v for _, v in self._averaged], axis=0))
            self._phase = 'verify'
            return record
        self._update(states[0])
        return record

    def _verify(self, runs: np.ndarray, record: IlcIteration) -> None:
        """Decide the status from the repeated measurement of the final command."""
        n = self.problem.n
        ends = np.asarray(self.problem.hand(runs[:, -1, :n]), dtype=float)
        spread = float(np.sqrt(np.sum(np.var(ends, axis=0, ddof=1))))
        # The standard error of the mean terminal hand position: from the spread of the
        # runs (sensor and motor noise), never below what the stated sensor noise implies.
        self._error_std = max(spread, self.noise.hand_std) / np.sqrt(runs.shape[0])
        bound = max(record.position_error, record.via_error) + _CONFIDENCE * self._error_std
        detail = (f'terminal hand error {1e3 * record.position_error:.3g} mm '
                  f'+- {1e3 * self._error_std:.2g} mm (mean of {runs.shape[0]} rollouts) '
                  f'against the tolerance {1e3 * self.tol_position:.3g} mm')
        if bound <= self.tol_position:
            self._finish(IlcStatus.CONVERGED, detail)
        else:
            self._finish(IlcStatus.NOISE_LIMITED, detail)

    def abort(self, reason: str = '') -> None:
        """End the run now (for example on a caller's timeout); the result keeps the best."""
        if not self.done:
            self._finish(IlcStatus.ABORTED, reason)

    def result(self) -> IlcResult:
        """Return the result so far (the last measured command), as an :class:`IlcResult`."""
        status = self._status if self._status is not None else IlcStatus.ABORTED
        message = _MESSAGES[status] + (f': {self._detail}' if self._detail else '')
        if self._status is None:
            message = 'run not finished'
        n = self.problem.n
        if self._history:
            last = self._history[-1]
            torque, states, hand = last.torque, last.states, last.hand
            extras = dict(cost=last.cost, position_error=last.position_error,
                          state_error=last.state_error)
        else:
            torque = self._z
            states = np.full((self.problem.t.size, 3 * n), np.nan)
            hand = np.full((self.problem.t.size, self._hand_goal.size), np.nan)
            extras = dict(cost=np.nan, position_error=np.nan, state_error=np.nan)
        alpha = self._alpha if self._history and self._history[-1].iteration > 0 \
            else np.full(3 * n, np.nan)
        return IlcResult(
            x=np.array(torque), t=np.array(self.problem.t), states=np.array(states),
            hand=np.array(hand), alpha=np.array(alpha), success=status == IlcStatus.CONVERGED,
            status=status, message=message,
            nit=self._history[-1].iteration if self._history else 0,
            nrollouts=self._rollouts, wall_time=self._elapsed(),
            history=list(self._history), measurement_noise=np.array(self.measurement_noise),
            tolerance=self.tol_position, position_error_std=self._error_std,
            via_times=np.array(self._history[-1].via_times if self._history else ()),
            via_error=self._history[-1].via_error if self._history else np.nan, **extras)

    # -- internals ---------------------------------------------------------------------

    def _elapsed(self) -> float:
        return 0.0 if self._t_start is None else time.monotonic() - self._t_start

    def _finish(self, status: IlcStatus, detail: str = '') -> None:
        self._status = status
        self._detail = detail

    def _run(self, x0s, zs) -> Optional[np.ndarray]:
        """Run rollouts; return states (m, N, 3n), or None after ending the run on failure."""
        t = self.problem.t
        shape = (t.size, 3 * self.problem.n)
        batch = len(x0s) > 1 and callable(getattr(self.plant, 'rollout_batch', None))
        calls = [(np.array(x0s), np.array(zs))] if batch else list(zip(x0s, zs))
        out = []
        for x0, z in calls:
            if self.max_wall_time is not None and self._elapsed() > self.max_wall_time:
                self._finish(IlcStatus.TIMEOUT,
                             f'{self._elapsed():.3f} s > {self.max_wall_time} s')
                return None
            count = len(x0) if batch else 1
            self._rollouts += count
            try:
                states = np.asarray(self.plant.rollout_batch(x0, t, z) if batch
                                    else self.plant.rollout(x0, t, z), dtype=float)
            except Exception as exc:  # noqa: BLE001 -- any plant failure ends the run
                self._finish(IlcStatus.ROLLOUT_FAILED, f'{type(exc).__name__}: {exc}')
                return None
            expected = (count,) + shape if batch else shape
            if states.shape != expected:
                self._finish(IlcStatus.ROLLOUT_FAILED,
                             f'plant returned shape {states.shape}, expected {expected}')
                return None
            if not np.all(np.isfinite(states)):
                self._finish(IlcStatus.ROLLOUT_FAILED, 'plant returned non-finite states')
                return None
            out.append(states)
        return np.concatenate(out) if batch else np.array(out)

    def _record(self, states: np.ndarray) -> IlcIteration:
        problem = self.problem
        n = problem.n
        hand = np.asarray(problem.hand(states[:, :n]), dtype=float)
        u = np.diff(self._z, axis=0) / self._dt[:, None]
        if self._previous_u is None:
            step = np.inf
        else:
            change = np.sqrt(np.sum((u - self._previous_u) ** 2 * self._dt[:, None]))
            size = np.sqrt(np.sum(u ** 2 * self._dt[:, None]))
            step = float(change / size) if size > 0 else (0.0 if change == 0 else np.inf)
        self._previous_u = u
        return IlcIteration(
            iteration=len(self._history),
            position_error=float(np.linalg.norm(hand[-1] - self._hand_goal)),
            state_error=float(np.linalg.norm(problem.xf - states[-1])),
            cost=torque_change_cost(problem.t, states[:, 2 * n:]),
            step=step, rollouts=self._rollouts, wall_time=self._elapsed(),
            torque=np.array(self._z), states=np.array(states), hand=hand,
            via_error=self._via_error(hand), via_times=self._via_times())

    def _initial_via(self) -> list:
        """Return the first passage samples: given, or along the straight segments."""
        problem = self.problem
        t = problem.t
        if problem.via_times is not None:
            times = problem.via_times
        else:
            n = problem.n
            ends = np.asarray(problem.hand(np.stack([problem.x0[:n], problem.xf[:n]])))
            points = np.vstack([ends[:1], problem.via, ends[1:]])
            length = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0),
                                                                     axis=1))])
            times = t[0] + (t[-1] - t[0]) * length[1:-1] / length[-1]
        # Passages as fractional sample indices (linear in time between samples).
        return [float(np.clip(np.interp(tv, t, np.arange(t.size)), 2, t.size - 3))
                for tv in times]

    def _via_times(self) -> tuple:
        t = self.problem.t
        return tuple(float(np.interp(p, np.arange(t.size), t)) for p in self._via_idx)

    def _via_error(self, hand: np.ndarray) -> float:
        if self.problem.via is None:
            return 0.0
        k = np.arange(hand.shape[0])
        at = np.stack([[np.interp(p, k, hand[:, j]) for j in range(hand.shape[1])]
                       for p in self._via_idx])
        return float(np.max(np.linalg.norm(at - self.problem.via, axis=1)))

    def _fundamental_matrix(self, nominal: np.ndarray) -> Optional[np.ndarray]:
        """Measure Dx(t) (N, 3n, 3n) by eq. A.7/A.8; None after ending the run on failure."""
        problem = self.problem
        n3 = 3 * problem.n
        n = problem.n
        signs = (1.0,) if self.difference == 'forward' else (1.0, -1.0)
        x0s, zs = [], []
        for sign in signs:
            for j in range(n3):
                x0 = problem.x0.copy()
                x0[j] += sign * self.eps[j]
                z = self._z.copy()
                if j >= 2 * n:
                    # A perturbed initial torque under the same u = dz/dt shifts the
                    # whole profile.
                    z[:, j - 2 * n] += sign * self.eps[j]
                x0s.append(x0)
                zs.append(z)
        states = self._run(x0s, zs)
        if states is None:
            return None
        if self.difference == 'forward':
            dx = (states - nominal) / self.eps[:, None, None]
        else:
            dx = (states[:n3] - states[n3:]) / (2.0 * self.eps[:, None, None])
        dx = np.transpose(dx, (1, 2, 0))
        if self.noise is not None:
            # The learner's own perturbations leave u alone, so the torque rows of Dx are
            # exactly [0 0 I]: what the effort reads there is motor noise only.
            dx[:, 2 * n:, :] = self._b.T
            dx = self.noise.smooth(dx)
            if self._phase == 'average':
                # Near the fixed point the movement, and with it Dx, hardly changes from one
                # iteration to the next: pool the measurements of the averaging phase.
                self._dx_sum = dx if self._dx_sum is None else self._dx_sum + dx
                self._dx_count += 1
                dx = self._dx_sum / self._dx_count
        return dx

    def _update(self, nominal: np.ndarray) -> None:
        """Replace the command by the costate command of the next iterate."""
        problem = self.problem
        dx = self._fundamental_matrix(nominal)
        if dx is None:
            return
        n = problem.n
        error = problem.xf - nominal[-1]
        try:
            q = np.linalg.solve(dx, np.broadcast_to(self._b, dx.shape[:1] + self._b.shape))
            cond_dx = np.linalg.cond(dx[-1])
        except np.linalg.LinAlgError as exc:
            self._finish(IlcStatus.NUMERICAL_FAILURE, f'Dx(t): {exc}')
            return
        # u is constant on each interval: integrate with Q at the interval midpoints.
        q_mid = 0.5 * (q[1:] + q[:-1])
        sqrt_dt = np.sqrt(self._dt)[:, None, None]
        # Rows of the least-squares problem min int |u - Q^T alpha|^2 dt, stacked over time.
        a = (sqrt_dt * np.transpose(q_mid, (0, 2, 1))).reshape(-1, 3 * n)
        u = np.diff(self._z, axis=0) / self._dt[:, None]
        rhs = (sqrt_dt[:, :, 0] * u).reshape(-1)
        if not (np.all(np.isfinite(a)) and np.isfinite(cond_dx)) or cond_dx * _RCOND_MIN > 1:
            self._finish(IlcStatus.NUMERICAL_FAILURE, f'cond(Dx(t_f)) = {cond_dx:.3g}')
            return
        qf, r = np.linalg.qr(a)
        diag = np.abs(np.diag(r))
        if diag.min() <= _RCOND_MIN * diag.max():
            self._finish(IlcStatus.NUMERICAL_FAILURE, 'Gramian of Dx is singular')
            return
        alpha_ls = solve_triangular(r, qf.T @ rhs)
        # W^-1 c with W = R^T R, c = Dx(t_f)^-1 E.
        c = np.linalg.solve(dx[-1], error)
        correction = solve_triangular(r, solve_triangular(r, c, trans='T'))
        previous = self.alpha_start == 'previous' and np.all(np.isfinite(self._alpha))
        alpha = (self._alpha if previous else alpha_ls) + self.gamma * correction
        if problem.via is not None:
            hand = np.asarray(problem.hand(nominal[:, :n]), dtype=float)
            update = ViaUpdate(q_mid, self._dt, dx, u, self.gamma * c, hand,
                               hand_jacobian(problem.hand, nominal[:, :n]), problem.via,
                               self.gamma)
            try:
                u_new, self._via_idx = via_update(update, self._via_idx,
                                                  free=problem.via_times is None)
            except np.linalg.LinAlgError as exc:
                self._finish(IlcStatus.NUMERICAL_FAILURE, f'via-point Gram matrix: {exc}')
                return
        else:
            u_new = q_mid.transpose(0, 2, 1) @ alpha
        z_new = np.empty_like(self._z)
        z_new[0] = problem.x0[2 * n:]
        z_new[1:] = z_new[0] + np.cumsum(u_new * self._dt[:, None], axis=0)
        if not np.all(np.isfinite(z_new)):
            self._finish(IlcStatus.NUMERICAL_FAILURE, 'new command is not finite')
            return
        self._alpha = alpha
        self._z = z_new


def learn(plant: Plant, problem: IlcProblem, **options) -> IlcResult:
    """
    Learn the minimum torque-change command of ``problem`` on ``plant``.

    Parameters
    ----------
    plant : Plant
        The system to move.
    problem : IlcProblem
        Movement and initial command.
    **options
        Keyword options of :class:`IlcLearner` (gamma, eps, difference, max_iter,
        tol_position, tol_state, tol_step, max_wall_time, measurement_noise, max_rollouts);
        unknown names raise TypeError.

    Returns
    -------
    IlcResult
        Warns (RuntimeWarning) when the run did not converge.

    """
    learner = IlcLearner(plant, problem, **options)
    for _ in learner:
        pass
    result = learner.result()
    if not result.success:
        warnings.warn(f'learning did not converge: {result.message}', RuntimeWarning,
                      stacklevel=2)
    return result
