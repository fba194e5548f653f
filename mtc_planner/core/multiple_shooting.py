# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Fast solver of the minimum torque-change problem: multiple shooting on the state-costate BVP.

The two-point boundary-value problem of Uno et al. (1989) eqs. 5.4 and 5.6 is solved by
multiple shooting with a globalised Newton method:

* **Mesh.** The movement is cut into phases at the via points; each phase takes a fixed
  number of steps of an explicit Runge-Kutta scheme (eighth-order DOP853 by default, a few
  steps per 0.5 s) whose size scales with the phase duration, at most 2 / (fastest rate of
  the linearised arm), and the steps are grouped into shooting segments of at most 2 / rate
  (a light, viscous hand link of 22 /s: 12 one-step segments for 1 s).
* **Unknowns** (named index helpers in :class:`Layout`): the initial costate psi(0) (3n), the
  augmented state Y = (X, psi) at the start of every later segment (6n each) and, per via
  point, the interior multiplier nu (2) and the passage time t_v.
* **Residuals.** Continuity defects at the segment joins; X(t_f) - X_f (eq. 5.4); and per
  via point the interior-point conditions of an optimal control problem with a constraint
  p(q(t_v)) = p_via at a free time t_v (Bryson & Ho 1975, section 3.5)::

      psi_theta(t_v+) = psi_theta(t_v-) + J(q)^T nu     (costate jump; X and the rest of psi
                                                         are continuous)
      p(q(t_v)) - p_via = 0                             (the hand passes the via point)
      H(t_v+) - H(t_v-) = nu . (J(q) theta_dot) = 0     (Hamiltonian continuity: optimal t_v)

  The last line is H = |psi_z|^2 / 2 + psi . f evaluated on both sides of the jump: only
  psi_theta . theta_dot changes, by (J^T nu) . theta_dot.
* **Newton step.** Segment sensitivities by forward differences, all integrated in one batch
  (with numba by RK6 while the residuals keep DOP853: see :data:`_JACOBIAN_SCHEME`);
  the linear system is condensed (eliminating the node states forward in time) to a system
  in psi(0), nu and t_v only, which is the exact Newton step of the full system. The
  condensed matrix is the product of all segment sensitivities, with the conditioning
  exp(rate t_f) of single shooting (1e9 for the light hand, 1e25 for a four-link arm with a
  light finger): without via points and with rate t_f above 30 the numba backend instead
  factorises the full block-bidiagonal system by banded LU with partial pivoting, which
  does not inherit it (five times the condensing's cost for three links).
* **Globalisation.** The error-oriented damping strategy of Deuflhard (NLEQ-ERR; P. Deuflhard,
  Newton Methods for Nonlinear Problems, Springer 2004, section 3.3): a damped step
  x + lam dx is accepted when the simplified Newton correction -J(x)^-1 F(x + lam dx) is
  smaller than dx (scaled root-mean-square norm), and lam is predicted from the observed
  nonlinearity. It is affine invariant, so the badly scaled residuals of the state-costate
  system do not mislead it as a residual-norm line search can. When a full step is tried its
  sensitivities are integrated together with it, so an accepted full step costs one batch.
  Once the contraction is fast (simplified correction below a tenth of the step) the Jacobian
  is kept and the next steps are simplified Newton steps (one cheap batch each). The numba
  backend integrates every trial point without sensitivities (for three links a twentieth
  of a Jacobian's rows) and evaluates the Jacobian after accepting a point whose contraction
  was slow; its factorisation is kept with it, so a simplified correction is a recursion of
  vectors.
* **Backends.** With numba the whole iteration runs compiled
  (:mod:`~mtc_planner.core.msn_compiled`; DOP853, two steps per segment, its cost is the
  number of integrated rows); with numpy it runs here, vectorised over the segments
  (Butcher's sixth-order RK6 at 40 ms, one step per segment: its cost is the number of
  vectorised calls, seven a batch, whose fixed cost exceeds that of the rows at these batch
  sizes; the condensing is one banded forward substitution).

The initial guess is the minimum-jerk movement and its costate
(:mod:`~mtc_planner.core.initial_guess`), or a nearby movement's solution (``initial``, used
by :mod:`~mtc_planner.core.continuation` when the direct solve stalls). Measured on the
bench movements (2 cores shared with other jobs, ``make bench`` has the figures): about
0.3 ms for the free 0.5 s movement with numba (0.4 to 1.2 ms for the spring, large and
via-point movements) and 1.2 to 1.4 ms for the three-link hand goal with the posture free
(12 one-step segments, two Jacobians of 19 RK6 rows a segment, five simplified steps: 4362
field evaluations of about 0.17 us, 0.73 ms; set-up 0.13 ms, sampling 1001 points 0.22 ms);
with numpy about 5 ms for the free movement and 7 to 10 ms for the
spring, large and via-point ones (3 to 5 Newton iterations of about 0.6 to 0.9 ms each,
most of it the fixed cost of the field's array operations).
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
import math
import time
import warnings

import numpy as np
import scipy.linalg.lapack

from mtc_planner.core.free_posture import terminal_residual
from mtc_planner.core.hamiltonian import idx, Kernels, make_kernels, state_size
from mtc_planner.core.initial_guess import (costate_on_mesh, reference_trajectory,
                                            REFERENCES, via_jump_multiplier)
from mtc_planner.core.msn_compiled import nodes_compiled, solve_compiled
from mtc_planner.core.problem import MovementProblem
from mtc_planner.core.result import NodeTrajectory, Status, TorqueChangeResult
from mtc_planner.core.tableaus import TABLEAUS

__all__ = ['MultipleShooting', 'Layout']

# Scheme of the numba backend's sensitivity rows (None: the residuals' own). Butcher's RK6
# (7 stages against DOP853's 12) gives the Jacobian of a map within about 0.3 % of the
# DOP853 one at the largest steps (h rate = 2): a Jacobian costs 58 %, the contraction
# barely changes (three-link free posture 4362 field evaluations instead of 6120, one more
# iteration), and the solution is the DOP853 residuals' (RK4 at 33 % contracts too slowly).
_JACOBIAN_SCHEME = 'rk6'
# Statuses after which a solve with the cheaper Jacobian is repeated with the exact one.
_STALLED = (Status.LINE_SEARCH, Status.SINGULAR, Status.DIVERGED)
# Relative forward-difference step for the segment sensitivities: about sqrt(machine eps).
_FD_STEP = 1.5e-8
# Default (integrator, max_step) per backend; see the class docstring.
_DEFAULT_MESH = {'numba': ('dop853', 0.125), 'numpy': ('rk6', 0.04)}
# Largest product of the step and the fastest rate of the linearised arm: with DOP853 this
# keeps C_T within about 3e-7 and the hand path within 2e-4 mm of a fine mesh, the accuracy
# of the paper's arm at max_step (its rates are 1.5 to 10 /s, so its steps are max_step; a
# light, viscous third link of 0.003 kg m^2 has 22 /s: 12 steps for 1 s instead of 23 at 1).
_STEP_RATE = 2.0
# Largest product of a shooting segment's duration and that rate (the costate grows as
# exp(rate t) across a segment, which the Newton iteration's linearisation must follow):
# with the numba backend's default, segments of at most two steps within it.
_SEGMENT_RATE = 2.0
# Above this product of the fastest rate and the duration the numba backend factorises the
# whole Newton system instead of condensing it (see the module docstring).
_BANDED_RATE = 30.0
# Central-difference step of that linearisation (rad, rad/s).
_RATE_FD_STEP = 1e-6
# Contraction ||simplified correction|| / ||step|| below which the Jacobian is kept for the
# next step (a simplified Newton step costs one evaluation without sensitivities).
_THETA_REUSE = 0.1
# Placeholder of the terminal Jacobian when only the residuals are wanted.
_NO_JAC = np.empty((0, 0))
# Smallest damping factor of the Newton step before the solver gives up.
_MIN_DAMPING = 1e-4
# A phase may shrink by at most this factor per Newton step (keeps via times ordered).
_MAX_PHASE_SHRINK = 0.5


@dataclass(frozen=True, eq=False)
class Layout:
    """
    Mesh and unknown layout of a multiple-shooting problem.

    Attributes
    ----------
    n : int
        Number of joints.
    n_via : int
        Number of via points (phases = n_via + 1).
    phase_steps : ndarray of int, shape (n_via + 1,)
        Integration steps per phase.
    seg_phase, seg_steps, seg_first : ndarray of int, shape (K,)
        Phase, number of steps and index of the first step (within its phase) of each segment.
    n_free : int
        Terminal multipliers mu of a free final posture (2), else 0
        (:mod:`~mtc_planner.core.free_posture`).

    """

    n: int
    n_via: int
    phase_steps: np.ndarray
    seg_phase: np.ndarray
    seg_steps: np.ndarray
    seg_first: np.ndarray
    n_free: int = 0

    @classmethod
    def build(cls, n: int, phase_steps, steps_per_segment: int, free: bool = False) -> 'Layout':
        """Split each phase into segments of at most ``steps_per_segment`` steps."""
        return _layout(int(n), tuple(int(m) for m in phase_steps), int(steps_per_segment),
                       bool(free))

    @classmethod
    def _build(cls, n: int, phase_steps, steps_per_segment: int, free: bool) -> 'Layout':
        phase, steps, first = [], [], []
        for p, m in enumerate(phase_steps):
            start = 0
            while start < m:
                k = min(steps_per_segment, m - start)
                phase.append(p)
                steps.append(k)
                first.append(start)
                start += k
        # int64: the compiled solver takes these arrays as they are.
        return cls(n, len(phase_steps) - 1, np.asarray(phase_steps, dtype=np.int64),
                   np.array(phase, dtype=np.int64), np.array(steps, dtype=np.int64),
                   np.array(first, dtype=np.int64), 2 if free else 0)

    @property
    def segments(self) -> int:
        """Return the number of shooting segments K."""
        return int(self.seg_phase.size)

    @property
    def node_segment(self) -> np.ndarray:
        """Return the segment of every integration node, phase by phase (via times twice)."""
        return self._node_index[0]

    @property
    def node_step(self) -> np.ndarray:
        """Return the step index, within its segment, of every integration node."""
        return self._node_index[1]

    @property
    def phase_end_nodes(self) -> np.ndarray:
        """Return the positions of the phases' last nodes among the integration nodes."""
        return self._node_index[2]

    @functools.cached_property
    def _node_index(self):
        last = np.append(self.seg_phase[1:] != self.seg_phase[:-1], True)
        count = self.seg_steps + last
        seg = np.repeat(np.arange(self.segments), count)
        first = np.cumsum(count) - count
        step = np.arange(seg.size) - first[seg]
        return seg, step, (np.cumsum(count) - 1)[last]

    # ---------------------------------------------------------------- unknown index helpers
    def psi0(self) -> slice:
        """Slice of psi(0) in the unknown vector."""
        return slice(0, 3 * self.n)

    def node(self, k: int) -> slice:
        """Slice of the augmented state (without the cost) at the start of segment k >= 1."""
        start = 3 * self.n + 6 * self.n * (k - 1)
        return slice(start, start + 6 * self.n)

    def nu(self, v: int) -> slice:
        """Slice of the via multiplier nu_v (2)."""
        start = 3 * self.n + 6 * self.n * (self.segments - 1) + 3 * v
        return slice(start, start + 2)

    def via_time(self, v: int) -> int:
        """Index of the passage time t_v."""
        return 3 * self.n + 6 * self.n * (self.segments - 1) + 3 * v + 2

    def mu(self) -> slice:
        """Slice of the terminal multiplier mu of a free final posture (empty if fixed)."""
        start = 3 * self.n + 6 * self.n * (self.segments - 1) + 3 * self.n_via
        return slice(start, start + self.n_free)

    @property
    def terminal_rows(self) -> int:
        """Return the number of terminal conditions (3n, or 3n + 2 with a free posture)."""
        return 3 * self.n + self.n_free

    @property
    def size(self) -> int:
        """Return the length of the unknown vector."""
        return 3 * self.n + 6 * self.n * (self.segments - 1) + 3 * self.n_via + self.n_free

    def via_node(self, v: int) -> int:
        """Index of the segment that starts at via point v."""
        return int(np.flatnonzero((self.seg_phase == v + 1) & (self.seg_first == 0))[0])


@functools.lru_cache(maxsize=256)
def _layout(n: int, phase_steps: tuple, steps_per_segment: int, free: bool) -> Layout:
    # Layouts are immutable and few (they depend on small integers only): built once each.
    return Layout._build(n, phase_steps, steps_per_segment, free)


@functools.lru_cache(maxsize=256)
def _via_nodes(layout: Layout) -> tuple:
    """Return the index of the segment starting at every via point of ``layout``."""
    return tuple(layout.via_node(v) for v in range(layout.n_via))


@functools.lru_cache(maxsize=256)
def _band_index(layout: Layout):
    """Return where the blocks -G_1 .. -G_K-1 go in the banded storage of the condensing."""
    m, K = 6 * layout.n, layout.segments
    row, col = np.indices((m, m))
    offset = (m + row - col).ravel()
    column = np.arange(K - 1)[:, None] * m + col.ravel()
    return offset[None, :], column


def _forward_substitution(band, rhs):
    """
    Solve a unit lower-triangular banded system (LAPACK dtbtrs).

    ``band`` (kd + 1, N) in LAPACK's lower band storage (row 0, the diagonal, is not read),
    ``rhs`` (N, r); returns (N, r).
    """
    x, _ = scipy.linalg.lapack.dtbtrs(band, rhs, uplo='L', diag='U')
    return x


def _hand_and_jacobian(length, q):
    """
    Return the hand position p(q) (2,), m, and Jacobian J(q) (2, n), m/rad, of a planar arm.

    ``length`` (n,) the link lengths, m (the arm's effective ones); ``q`` (n,) rad. The same
    kinematics as :class:`~mtc_planner.core.arm.Arm`, without its argument checks (these run
    on every Newton step).
    """
    phi = np.cumsum(q)
    jac = np.empty((2, q.size))
    # J[:, i] = sum_{k >= i} L_k e'(phi_k); its first column sums the whole arm, so p is in it.
    jac[0] = np.cumsum((-length * np.sin(phi))[::-1])[::-1]
    jac[1] = np.cumsum((length * np.cos(phi))[::-1])[::-1]
    return np.array([jac[1, 0], -jac[0, 0]]), jac


def _jt_nu_and_hessian(length, q, nu):
    """Return J(q)^T nu (n,) and its symmetric derivative d(J^T nu)/dq (n, n)."""
    phi = np.cumsum(q)
    _, jac = _hand_and_jacobian(length, q)
    jt_nu = jac.T @ nu
    # (J^T nu)_i = sum_{k >= i} L_k e'(phi_k) . nu, so d/dtheta_j sums -L_k e(phi_k) . nu
    # over k >= max(i, j): T^T diag(w) T with w_k = -L_k e_k . nu.
    w = -length * (np.cos(phi) * nu[0] + np.sin(phi) * nu[1])
    tail = np.cumsum(w[::-1])[::-1]
    hess = tail[np.maximum.outer(np.arange(q.size), np.arange(q.size))]
    return jt_nu, hess


class MultipleShooting:
    """
    Multiple-shooting Newton solver of the minimum torque-change BVP (``method='msn'``).

    Parameters
    ----------
    problem : MovementProblem
        The movement.
    integrator : {'dop853', 'rk6', 'rk4'}, optional
        Fixed-step scheme (see :mod:`~mtc_planner.core.tableaus`); by default DOP853 for the
        numba backend and RK6 for numpy (see ``steps_per_segment``).
    max_step : float, optional
        Largest integration step, s; by default 0.125 s with DOP853 and 40 ms with RK6,
        both within about 1e-5 of the converged C_T and 2e-3 mm of the hand path on the
        paper's movements (DOP853 at 0.125 s: at most 3.7e-4 mm and 3e-7 in C_T from a
        20 ms mesh over all 16). The step is also kept below 1 / (fastest rate of the arm's
        linearised dynamics at the ends).
    min_steps : int
        Fewest integration steps per phase.
    steps_per_segment : int or None
        Steps per shooting segment; None picks 1 for the numpy backend (all segments then
        advance together, one vectorised step, so the cost is the number of stages: RK6's 7
        against DOP853's 12) and for numba 2, or 1 when two steps would make a segment
        longer than 2 / (fastest rate) (numba's cost is the number of steps, not segments).
    backend : {'auto', 'numba', 'numpy'}
        Kernel implementation (:func:`~mtc_planner.core.hamiltonian.make_kernels`).
    reference : {'joint', 'hand'}
        Minimum-jerk reference of the initial guess (:mod:`~mtc_planner.core.initial_guess`).
    tol : float
        Convergence threshold on the largest scaled residual (residuals divided by the
        variable-group scales of the initial guess: for joint angles, rad).
    maxiter : int
        Newton iteration limit.
    initial : TorqueChangeResult, optional
        A solution of a nearby point-to-point problem (same arm size and duration, no via
        points) whose state and costate start the Newton iteration instead of the
        minimum-jerk guess (:mod:`~mtc_planner.core.continuation` uses it). The scales of
        the unknowns, and so the meaning of ``tol``, still come from the minimum-jerk guess.

    """

    method = 'msn'

    def __init__(self, problem: MovementProblem, *, integrator=None, max_step=None,
                 min_steps: int = 3, steps_per_segment=None,
                 backend: str = 'auto', reference: str = 'joint', tol: float = 1e-9,
                 maxiter: int = 50, initial: TorqueChangeResult = None):
        """Validate the options and build the mesh, the kernels and the initial guess."""
        if not isinstance(problem, MovementProblem):
            raise ValueError(f'problem must be a MovementProblem, got {type(problem).__name__}')
        if initial is not None:
            if not isinstance(initial, TorqueChangeResult):
                raise ValueError('initial must be a TorqueChangeResult, got '
                                 f'{type(initial).__name__}')
            if problem.n_via or initial.problem.n_via:
                raise ValueError('initial is for point-to-point movements; this one has '
                                 f'{problem.n_via} via point(s), initial '
                                 f'{initial.problem.n_via}')
            if initial.problem.n != problem.n or initial.problem.duration != problem.duration:
                raise ValueError(f'initial must be a movement of n={problem.n} joints and '
                                 f'duration {problem.duration} s, got n={initial.problem.n} '
                                 f'and {initial.problem.duration} s')
            if not np.all(np.isfinite(initial.nodes.y)):
                raise ValueError('initial has non-finite states')
        self.initial = initial
        if integrator is not None and integrator not in TABLEAUS:
            raise ValueError(f'integrator must be one of {sorted(TABLEAUS)}, got {integrator!r}')
        if max_step is not None and not (np.isfinite(max_step) and max_step > 0):
            raise ValueError(f'max_step must be positive, got {max_step!r}')
        for name, value in (('min_steps', min_steps), ('maxiter', maxiter)):
            if int(value) != value or value < 1:
                raise ValueError(f'{name} must be a positive integer, got {value!r}')
        if steps_per_segment is not None and (int(steps_per_segment) != steps_per_segment
                                              or steps_per_segment < 1):
            raise ValueError(f'steps_per_segment must be a positive integer or None, got '
                             f'{steps_per_segment!r}')
        if not (np.isfinite(tol) and tol > 0):
            raise ValueError(f'tol must be positive, got {tol!r}')
        if reference not in REFERENCES:
            raise ValueError(f'reference must be one of {REFERENCES}, got {reference!r}')
        self.problem = problem
        self.kernels: Kernels = make_kernels(problem.arm, backend)
        if problem.free_goal and not self.kernels.model.linear:
            raise ValueError('goal: a free final posture supports gravity and a Spring hand '
                             f'force only, not {type(self.kernels.model.force).__name__}')
        self._hand_goal = np.ascontiguousarray(problem.hand_goal, dtype=float)
        default_integrator, default_step = _DEFAULT_MESH[self.kernels.backend]
        self.tableau = TABLEAUS[default_integrator if integrator is None else integrator]
        self.jacobian_tableau = self.tableau if _JACOBIAN_SCHEME is None else TABLEAUS[
            _JACOBIAN_SCHEME]
        self.tol = float(tol)
        self.maxiter = int(maxiter)
        self.max_step = float(default_step if max_step is None else max_step)
        self.min_steps = int(min_steps)
        self.reference_kind = reference
        # None: resolved with the mesh (_setup).
        self.steps_per_segment = None if steps_per_segment is None else int(steps_per_segment)
        self.fd_step, self.min_damping, self.max_shrink = _FD_STEP, _MIN_DAMPING, \
            _MAX_PHASE_SHRINK
        # Keeping the Jacobian saves the sensitivities' rows (numba) and the condensing of
        # the Newton system (both backends).
        self.theta_reuse = _THETA_REUSE
        self.banded_rate = _BANDED_RATE

    # ================================================================ set-up
    def _setup(self):
        """Build reference, mesh, scales and the initial unknown vector."""
        prob, n = self.problem, self.problem.n
        ref = reference_trajectory(prob, self.reference_kind)
        bounds = np.concatenate([[0.0], ref.via_times, [prob.duration]])
        rate = self._rate()
        step = min(self.max_step, _STEP_RATE / rate)
        edges = bounds.tolist()
        phase_steps = [max(self.min_steps, math.ceil((b - a) / step - 1e-9))
                       for a, b in zip(edges[:-1], edges[1:])]
        per_segment = self.steps_per_segment
        if per_segment is None:
            longest = max((b - a) / m for a, b, m in zip(edges[:-1], edges[1:], phase_steps))
            per_segment = 1 if self.kernels.backend == 'numpy' else int(
                min(2, max(1, math.floor(_SEGMENT_RATE / (longest * rate) + 1e-9))))
        self.segment_steps = per_segment
        # The numba backend factorises the whole Newton system (banded) instead of the
        # condensed one when the latter's conditioning exp(rate t_f) would swamp the
        # forward differences' accuracy (the three-link arm's 22 converges either way, the
        # four-link arm's 58 only banded); via points always condense.
        self.banded = bool(len(bounds) == 2 and rate * prob.duration > self.banded_rate)
        lay = Layout.build(n, phase_steps, per_segment, prob.free_goal)
        self.layout, self.reference = lay, ref
        guess, first_row = costate_on_mesh(prob, ref, self.kernels, bounds, lay.phase_steps)
        # Variable-group scales from the guess over the whole movement (joint angles: 1 rad).
        # (theta_dot, z, psi_theta, psi_thetadot, psi_z): largest magnitude over the guess;
        # the torques' scale is at least the holding torques.
        group = np.abs(guess[:, :6 * n]).reshape(-1, 6, n).max(axis=(0, 2))
        ends = np.abs(np.concatenate([prob.x0[idx.z(n)], prob.xf[idx.z(n)]]))
        group[2] = max(group[2], ends.max())
        group[0] = 1.0
        self.scale = np.repeat(np.maximum(group, 1e-12), n)
        length = float(np.max(prob.arm.effective_params.length))
        self.via_scale = np.array([length, length, self.scale[n] * self.scale[3 * n]])
        # Terminal conditions: X(t_f) - X_f in the state's scales, or the free posture's hand,
        # rest, holding torque (3n + 2) and transversality (in psi_theta's scale).
        self.terminal_scale = (self.scale[:3 * n].copy() if not prob.free_goal else
                               np.concatenate([[length, length], self.scale[n:4 * n]]))
        w = np.empty(lay.size)
        if self.initial is not None:
            w = self._initial_unknowns(w, bounds)
            self._initial_mu(w, self.initial.nodes.y[-1])
            return w
        w[lay.psi0()] = guess[0, idx.psi(n)]
        if lay.segments > 1:
            rows = first_row[lay.seg_phase[1:]] + lay.seg_first[1:]
            w[lay.node(1).start:lay.node(lay.segments - 1).stop] = \
                guess[rows, :6 * n].ravel()
        for v in range(lay.n_via):
            right = guess[first_row[v + 1]]
            left = guess[first_row[v + 1] - 1]
            jump = right[idx.psi_theta(n)] - left[idx.psi_theta(n)]
            w[lay.nu(v)] = via_jump_multiplier(prob.arm, right[idx.theta(n)], jump)
            w[lay.via_time(v)] = ref.via_times[v]
        self._initial_mu(w, guess[-1])
        return w

    def _initial_mu(self, w, y_final):
        """Set mu to the least-squares fit of the transversality condition at ``y_final``."""
        lay, n = self.layout, self.problem.n
        if not lay.n_free:
            return
        res = np.empty(lay.terminal_rows)
        mu = np.zeros(2)
        jac = np.empty((lay.terminal_rows, 6 * n + 2))
        model = self.kernels.model
        terminal_residual(np.ascontiguousarray(y_final, dtype=float), mu, self._hand_goal, n,
                          model.packed, model.has_force, True, res, jac)
        # res[-n:] = t - J^T mu at mu = 0; jac[-n:, 6n:] = -J^T. The least-squares mu of
        # J^T mu = -t, by the 2 x 2 normal equations written out (lstsq's set-up cost more
        # than the solve). (The fit of the solution's multiplier would be J^T mu = t; from
        # that start the via-point test of test_core_redundant does not converge, and the
        # free three-link movement takes the same iterations.)
        jt, t = -jac[-n:, 6 * n:], -res[-n:]
        a, b, d = jt[:, 0] @ jt[:, 0], jt[:, 0] @ jt[:, 1], jt[:, 1] @ jt[:, 1]
        r0, r1 = jt[:, 0] @ t, jt[:, 1] @ t
        det = a * d - b * b
        if det > 1e-12 * a * d:
            w[lay.mu()] = (d * r0 - b * r1) / det, (a * r1 - b * r0) / det
        else:                                 # a singular posture: the least-norm fit
            w[lay.mu()] = np.linalg.lstsq(jt, t, rcond=None)[0]

    def _initial_unknowns(self, w, bounds):
        """Fill ``w`` from :attr:`initial` sampled at the segment starts (no via points)."""
        lay, n = self.layout, self.problem.n
        t0 = bounds[0] + lay.seg_first * (bounds[1] - bounds[0]) / lay.phase_steps[0]
        smp = self.initial.nodes.sample(t0)
        rows = np.concatenate([smp['q'], smp['qd'], smp['z'], smp['psi']], axis=1)
        w[lay.psi0()] = rows[0, idx.psi(n)]
        if lay.segments > 1:
            w[lay.node(1).start:lay.node(lay.segments - 1).stop] = rows[1:].ravel()
        return w

    def _rate(self) -> float:
        """
        Return the fastest rate of the arm's linearised dynamics at the two ends, 1/s.

        The eigenvalues of d(theta, theta_dot)/dt with respect to (theta, theta_dot) at rest
        (viscosity, gravity and spring stiffness over the inertia); the state-costate system
        has them and their negatives, so they bound the step and the segment length.
        """
        rate = self.kernels.fastest_rate(np.stack([self.problem.x0, self.problem.xf]),
                                         _RATE_FD_STEP)
        return max(rate, 1e-6)

    # ================================================================ evaluation
    def _bounds(self, w):
        """Return the phase boundary times (0, t_1..t_m, t_f), s."""
        lay = self.layout
        tv = [w[lay.via_time(v)] for v in range(lay.n_via)]
        return np.concatenate([[0.0], tv, [self.problem.duration]])

    def _starts(self, w):
        """Return the segment start states (K, 6n + 1), start times (K,) and steps (K,)."""
        lay, n = self.layout, self.problem.n
        starts = np.zeros((lay.segments, state_size(n)))
        starts[0, idx.x(n)] = self.problem.x0
        starts[0, idx.psi(n)] = w[lay.psi0()]
        if lay.segments > 1:
            starts[1:, idx.state_costate(n)] = w[lay.node(1).start:lay.node(
                lay.segments - 1).stop].reshape(lay.segments - 1, 6 * n)
        bounds = self._bounds(w)
        h_phase = np.diff(bounds) / lay.phase_steps
        h = h_phase[lay.seg_phase]
        t0 = bounds[lay.seg_phase] + lay.seg_first * h
        return starts, t0, h

    def _evaluate(self, w, jacobian: bool):
        """Integrate all segments (and their sensitivities) at ``w``; return an eval dict."""
        lay, n = self.layout, self.problem.n
        m = 6 * n
        starts, t0, h = self._starts(w)
        K = lay.segments
        if not jacobian:
            y_end = self.kernels.integrate(starts, t0, h, lay.seg_steps, self.tableau)
            return self._residuals(w, starts, y_end)
        # A block of rows per segment: the segment's start, then its start with each of the
        # 6n components perturbed (the first segment's fixed X_0 too: six spare rows keep
        # the blocks regular), then, with via points, its start with a perturbed step.
        with_h = int(lay.n_via > 0)
        rows = 1 + m + with_h
        y0 = np.repeat(starts[:, None, :], rows, axis=1)
        comp = np.arange(m)
        eps = _FD_STEP * np.maximum(np.abs(starts[:, :m]), self.scale)
        y0[:, 1 + comp, comp] += eps
        hh = np.repeat(h[:, None], rows, axis=1)
        if with_h:
            eps_h = _FD_STEP * h
            hh[:, -1] += eps_h
        y_end_all = self.kernels.integrate(
            y0.reshape(K * rows, -1), np.repeat(t0, rows), hh.ravel(),
            np.repeat(lay.seg_steps, rows), self.tableau).reshape(K, rows, -1)
        y_end = y_end_all[:, 0]
        # sens[k, :, j] = dY_end / dY_0,j of segment k.
        sens = ((y_end_all[:, 1:1 + m, :m] - y_end[:, None, :m])
                / eps[:, :, None]).transpose(0, 2, 1)
        ev = self._residuals(w, starts, y_end)
        ev['sens'] = sens
        if lay.n_free and np.isfinite(ev['merit']):
            # The terminal conditions' derivatives in (Y(t_f), mu).
            term_jac = np.empty((lay.terminal_rows, m + 2))
            model = self.kernels.model
            terminal_residual(y_end[K - 1], w[lay.mu()], self._hand_goal, n, model.packed,
                              model.has_force, True, np.empty(lay.terminal_rows), term_jac)
            ev['term_jac'] = term_jac
        if with_h:
            ev['sens_h'] = (y_end_all[:, -1, :m] - y_end[:, :m]) / eps_h[:, None]
        return ev

    def _residuals(self, w, starts, y_end):
        """Return the residual parts and the merit at ``w`` given the segment end states."""
        lay, n = self.layout, self.problem.n
        m = 6 * n
        K = lay.segments
        if not (np.isfinite(y_end).all() and np.isfinite(starts).all()):
            return {'starts': starts, 'y_end': y_end, 'merit': np.inf, 'max_res': np.inf}
        defects = y_end[:K - 1, :m] - starts[1:, :m]
        jumps = {}
        length = self.kernels.model.length
        via_rows = np.zeros((lay.n_via, 3))
        for v, k in enumerate(_via_nodes(self.layout)):
            nu = w[lay.nu(v)]
            jt_nu, hess = _jt_nu_and_hessian(length, y_end[k - 1, idx.theta(n)], nu)
            defects[k - 1, idx.psi_theta(n)] += jt_nu
            jumps[v] = hess
            q, qd = starts[k, idx.theta(n)], starts[k, idx.theta_dot(n)]
            hand, jac = _hand_and_jacobian(length, q)
            via_rows[v, :2] = hand - self.problem.via[v]
            via_rows[v, 2] = nu @ (jac @ qd)
        if lay.n_free:
            terminal = np.empty(lay.terminal_rows)
            model = self.kernels.model
            terminal_residual(y_end[K - 1], w[lay.mu()], self._hand_goal, n, model.packed,
                              model.has_force, False, terminal, _NO_JAC)
        else:
            terminal = y_end[K - 1, idx.x(n)] - self.problem.xf
        scaled = np.concatenate([(defects / self.scale).ravel(),
                                 terminal / self.terminal_scale,
                                 (via_rows / self.via_scale).ravel()])
        finite = bool(np.isfinite(scaled).all())
        return {'starts': starts, 'y_end': y_end, 'defects': defects, 'terminal': terminal,
                'via_rows': via_rows, 'jump_hess': jumps,
                'merit': 0.5 * float(scaled @ scaled) if finite else np.inf,
                'max_res': float(np.abs(scaled).max()) if finite else np.inf}

    # ================================================================ Newton step
    def _newton_step(self, w, ev, res=None):
        """
        Return the condensed Newton step, or None if the system is singular.

        The Jacobian is the one evaluated at ``w`` (``ev``, with sensitivities); the residuals
        are those of ``res`` (default ``ev``): with the residuals of a trial point this is the
        simplified Newton correction of the damping strategy. The residual-independent part
        of the condensing is kept in ``ev``, so a simplified correction costs a recursion of
        vectors.
        """
        res = ev if res is None else res
        if 'condensed' not in ev:
            ev['condensed'] = self._condense(w, ev)
        cond = ev['condensed']
        lay, n = self.layout, self.problem.n
        K, P = lay.segments, lay.n_via
        nz = 3 * n + 3 * P + lay.n_free
        nt = lay.terminal_rows
        a_nodes = cond['a_nodes']
        # The residual part b_k of the node corrections dY_k = A_k dz + b_k:
        # b_0 = 0, b_k+1 = G_k b_k + d_k with d_k the defects.
        b_nodes = np.zeros((K + 1, 6 * n))
        b_nodes[1:K] = res['defects']
        b_nodes[1:] = _forward_substitution(cond['band'], b_nodes[1:].reshape(-1, 1)).reshape(
            K, 6 * n)
        b_end = b_nodes[K]
        rhs = np.empty(nz)
        if lay.n_free:
            rhs[:nt] = -(res['terminal'] + ev['term_jac'][:, :6 * n] @ b_end[:6 * n])
        else:
            rhs[:nt] = -(res['terminal'] + b_end[idx.x(n)])
        ti, td = idx.theta(n), idx.theta_dot(n)
        for v, (k, jac, hess_qd, jt_nu) in enumerate(cond['via']):
            row = nt + 3 * v
            rhs[row:row + 2] = -(res['via_rows'][v, :2] + jac @ b_nodes[k, ti])
            rhs[row + 2] = -(res['via_rows'][v, 2] + hess_qd @ b_nodes[k, ti]
                             + jt_nu @ b_nodes[k, td])
        try:
            zsol = np.linalg.solve(cond['matrix'], rhs)
        except np.linalg.LinAlgError:
            return None
        step = np.empty(lay.size)
        step[lay.psi0()] = zsol[:3 * n]
        if K > 1:
            step[lay.node(1).start:lay.node(K - 1).stop] = (
                a_nodes[1:K] @ zsol + b_nodes[1:K]).ravel()
        for v in range(P):
            step[lay.nu(v)] = zsol[3 * n + 3 * v:3 * n + 3 * v + 2]
            step[lay.via_time(v)] = zsol[3 * n + 3 * v + 2]
        step[lay.mu()] = zsol[3 * n + 3 * P:]
        return step

    def _condense(self, w, ev):
        """
        Return the residual-independent part of the condensed Newton system at ``w``.

        A dict: ``band`` the banded recursion matrix (see below), ``a_nodes`` (K + 1, 6n, nz) the
        node corrections' dependence A_k on dz, ``via`` the per-via-point linearisation
        (node, J, (d(J^T nu)/dq) theta_dot, J^T nu) and ``matrix`` (nz, nz) the reduced
        system.
        """
        lay, n = self.layout, self.problem.n
        m = 6 * n
        K, P = lay.segments, lay.n_via
        nz = 3 * n + 3 * P + lay.n_free
        # Condensing: the node corrections are affine in dz = (dpsi0, dnu_v, dt_v),
        # dY_k = A_k dz + b_k, with dY_0 = (0, dpsi0) and
        # dY_k+1 = (I + E_k)(S_k dY_k + s_k dh) + J^T dnu + d_k,
        # E_k the jump's linearisation at a via node. Per segment: A_k+1 = G_k A_k + R_k.
        gain = ev['sens'].copy()                      # G_k = (I + E_k) S_k
        extra = np.zeros((K, m, nz))                   # R_k = (I + E_k) s_k dh + J^T
        if P:
            dh = np.zeros((P + 1, nz))
            for v in range(P):
                col = 3 * n + 3 * v + 2
                dh[v, col] += 1.0 / lay.phase_steps[v]
                dh[v + 1, col] -= 1.0 / lay.phase_steps[v + 1]
            extra[:] = ev['sens_h'][:, :, None] * dh[lay.seg_phase][:, None, :]
        ti, pt = idx.theta(n), idx.psi_theta(n)
        length = self.kernels.model.length
        for v, node in enumerate(_via_nodes(self.layout)):
            k = node - 1                             # the segment ending at via point v
            hess = ev['jump_hess'][v]
            gain[k, pt] += hess @ gain[k, ti]
            extra[k, pt] += hess @ extra[k, ti]
            extra[k, pt, 3 * n + 3 * v:3 * n + 3 * v + 2] += _hand_and_jacobian(
                length, ev['y_end'][k, ti])[1].T
        # The recursion is a block-bidiagonal lower-triangular system in (Y_1 .. Y_K) with
        # unit diagonal and -G_k below it, solved by banded forward substitution.
        band = np.zeros((2 * m, K * m))
        offset, column = _band_index(self.layout)
        band[offset, column] = -gain[1:].reshape(K - 1, m * m)
        a_nodes = np.empty((K + 1, m, nz))
        a_nodes[0] = 0.0
        a_nodes[0, idx.psi(n), :3 * n] = np.eye(3 * n)
        extra[0] += gain[0] @ a_nodes[0]
        a_nodes[1:] = _forward_substitution(band, extra.reshape(K * m, nz)).reshape(K, m, nz)
        if lay.n_free:
            # mu enters the terminal conditions only: its columns of A_K are zero.
            term = ev['term_jac'][:, :m] @ a_nodes[K]
            term[:, 3 * n + 3 * P:] += ev['term_jac'][:, m:]
            rows = [term]
        else:
            rows = [a_nodes[K, idx.x(n)]]
        via = []
        for v, k in enumerate(_via_nodes(self.layout)):
            a_k = a_nodes[k]
            start = ev['starts'][k]
            qv, qd = start[ti], start[idx.theta_dot(n)]
            _, jac = _hand_and_jacobian(length, qv)
            jt_nu, hess = _jt_nu_and_hessian(length, qv, w[lay.nu(v)])
            hess_qd = hess @ qd
            rows.append(jac @ a_k[ti])
            h_row = hess_qd @ a_k[ti] + jt_nu @ a_k[idx.theta_dot(n)]
            h_row[3 * n + 3 * v:3 * n + 3 * v + 2] += jac @ qd
            rows.append(h_row[None, :])
            via.append((k, jac, hess_qd, jt_nu))
        return {'band': band, 'a_nodes': a_nodes, 'via': via, 'matrix': np.vstack(rows)}

    def _max_alpha(self, w, step):
        """Return the largest step fraction keeping every phase above half its duration."""
        if not self.layout.n_via:
            return 1.0
        dur = np.diff(self._bounds(w))
        ddur = np.diff(np.concatenate([[0.0], [step[self.layout.via_time(v)]
                                               for v in range(self.layout.n_via)], [0.0]]))
        shrink = ddur < 0
        if not np.any(shrink):
            return 1.0
        return float(min(1.0, np.min(_MAX_PHASE_SHRINK * dur[shrink] / -ddur[shrink])))

    # ================================================================ solve
    def _norm(self, step) -> float:
        """Return the root-mean-square of a step of the unknowns in their scales."""
        scaled = step * self.inverse_scale
        return float(np.sqrt(scaled @ scaled / scaled.size))

    def solve(self) -> TorqueChangeResult:
        """Run the solver and return a :class:`~mtc_planner.core.result.TorqueChangeResult`."""
        t_start = time.perf_counter()
        self.kernels.nrhs = 0
        w = self._setup()
        self.unknown_scale = self._unknown_scale()
        if self.kernels.backend == 'numba':
            status, nit, nrhs, hist, y_end = solve_compiled(self, w)
            if (Status(status) in _STALLED and self.jacobian_tableau is not self.tableau):
                # The cheaper Jacobian's contraction did not carry the damped iteration
                # (a few hard movements): the exact one from where it stalled.
                self.jacobian_tableau = self.tableau
                status, more, nrhs_more, hist, y_end = solve_compiled(self, w)
                nit, nrhs = nit + more, nrhs + nrhs_more
            self.kernels.nrhs += nrhs
            history = [{'max_residual': float(r), 'damping': float(d)} for r, d in hist]
            ev = {'y_end': y_end, 'max_res': float(hist[-1, 0])}
        else:
            w, ev, status, nit, history = self._iterate(w)
        messages = {Status.MAXITER: f'iteration limit {self.maxiter} reached',
                    Status.LINE_SEARCH: 'damping factor below its minimum',
                    Status.SINGULAR: 'singular Newton system',
                    Status.DIVERGED: 'non-finite residuals'}
        status = Status(status)
        message = messages.get(status, (f'converged: largest scaled residual '
                                        f'{ev["max_res"]:.2e} <= tol {self.tol:.1e}'))
        nodes = self._nodes(w, ev)
        solve_time = time.perf_counter() - t_start
        result = TorqueChangeResult.from_nodes(
            self.problem, nodes, method=self.method, status=status, message=message,
            nit=nit, nfev=self.kernels.nrhs, solve_time=solve_time, history=history,
            backend=self.kernels.backend)
        if status != Status.CONVERGED:
            warnings.warn(f'msn: {message}', RuntimeWarning, stacklevel=2)
        return result

    def _iterate(self, w):
        """Run the damped Newton iteration in Python (numpy backend); see the module doc."""
        self.inverse_scale = 1.0 / self.unknown_scale
        ev = self._evaluate(w, jacobian=True)
        jac_ev = ev                       # where the Jacobian in use was evaluated
        jac_w = w
        status, nit = Status.MAXITER, 0
        history = [{'max_residual': ev['max_res'], 'damping': 0.0}]
        step = None if not np.isfinite(ev['merit']) else self._newton_step(w, ev)
        if not np.isfinite(ev['merit']):
            status = Status.DIVERGED
        elif step is None:
            status = Status.SINGULAR
        lam, theta = 1.0, np.inf
        while status == Status.MAXITER and ev['max_res'] > self.tol and nit < self.maxiter:
            nit += 1
            norm_step = self._norm(step)
            lam = min(lam, self._max_alpha(w, step))
            # With a fast contraction the Jacobian is kept (simplified Newton steps, one cheap
            # evaluation each); otherwise a full step is tried together with its sensitivities.
            reuse = theta < self.theta_reuse
            reduced = False
            while True:
                trial = w + lam * step
                ev_t = self._evaluate(trial, jacobian=not reuse and lam == 1.0)
                simple = (self._newton_step(jac_w, jac_ev, ev_t)
                          if np.isfinite(ev_t['merit']) else None)
                if simple is None:
                    theta, mu = np.inf, 0.25 * lam
                else:
                    theta = self._norm(simple) / norm_step
                    mu = 0.5 * norm_step * lam ** 2 / max(
                        self._norm(simple - (1.0 - lam) * step), 1e-300)
                if theta >= 1.0 - lam / 4.0 and ev_t['max_res'] > self.tol:
                    if reuse:
                        break                         # stale Jacobian: refresh it, then retry
                    lam = min(mu, 0.5 * lam)          # monotonicity test failed: damp more
                    reduced = True
                    if lam < _MIN_DAMPING:
                        break
                    continue
                if not reduced and lam < 1.0 and min(1.0, mu) >= 4.0 * lam:
                    lam = min(1.0, mu)                # the model trusts a larger step: retry
                    reduced = True                    # (once)
                    continue
                break
            if reuse and theta >= 1.0 - lam / 4.0 and ev_t['max_res'] > self.tol:
                ev = jac_ev = self._evaluate(w, jacobian=True)
                jac_w = w
                step = self._newton_step(w, ev)
                theta, lam = np.inf, 1.0
                if step is None:
                    status = Status.SINGULAR
                    break
                continue
            if lam < _MIN_DAMPING:
                status = Status.LINE_SEARCH
                break
            w = trial
            history.append({'max_residual': ev_t['max_res'], 'damping': lam})
            if ev_t['max_res'] <= self.tol:
                ev = ev_t
                break
            if 'sens' not in ev_t and theta < self.theta_reuse and lam == 1.0:
                ev, step = ev_t, simple               # keep the Jacobian
                continue
            ev = jac_ev = ev_t if 'sens' in ev_t else self._evaluate(w, jacobian=True)
            jac_w = w
            new_step = self._newton_step(w, ev)
            if new_step is None:
                status = Status.SINGULAR
                break
            # Deuflhard's prediction of the next damping factor.
            denom = self._norm(simple - new_step) * self._norm(new_step)
            lam = 1.0 if denom == 0.0 else min(1.0, norm_step * self._norm(simple) / denom * lam)
            step = new_step
        if ev['max_res'] <= self.tol and np.isfinite(ev['merit']):
            status = Status.CONVERGED
        return w, ev, status, nit, history

    def _unknown_scale(self) -> np.ndarray:
        """Return the scale of every unknown (variable-group scales, via times in t_f)."""
        lay, n = self.layout, self.problem.n
        scale = np.empty(lay.size)
        scale[lay.psi0()] = self.scale[idx.psi(n)]
        for k in range(1, lay.segments):
            scale[lay.node(k)] = self.scale
        length = float(np.max(self.problem.arm.effective_params.length))
        for v in range(lay.n_via):
            scale[lay.nu(v)] = self.scale[3 * n] / length
            scale[lay.via_time(v)] = self.problem.duration
        scale[lay.mu()] = self.scale[3 * n] / length
        return scale

    def _nodes(self, w, ev) -> NodeTrajectory:
        """Return every integration step's state at the solution, phase by phase."""
        lay, n = self.layout, self.problem.n
        bounds = self._bounds(w)
        if self.kernels.backend == 'numba':
            t, y, dy, ddy = nodes_compiled(self, w, NodeTrajectory.flow_step(bounds[-1]))
            return NodeTrajectory(t=t, y=y, dy=dy, ddy=ddy, via_times=bounds[1:-1],
                                  kernels=self.kernels)
        starts, t0, h = self._starts(w)
        if np.all(lay.seg_steps == 1):
            traj = np.stack([starts, ev['y_end']], axis=1)
        else:
            _, traj = self.kernels.integrate(starts, t0, h, lay.seg_steps, self.tableau,
                                             record=True)
        seg, step = lay.node_segment, lay.node_step
        y = traj[seg, step]
        t = t0[seg] + h[seg] * step
        t[lay.phase_end_nodes] = bounds[1:]      # exactly the via times and t_f
        # Each segment integrated the cost from zero: add the cost of the segments before it.
        seg_cost = traj[np.arange(lay.segments), lay.seg_steps, idx.cost(n)]
        before = np.concatenate([[0.0], np.cumsum(seg_cost)[:-1]])
        y[:, idx.cost(n)] += before[seg]
        return NodeTrajectory.from_phases(self.kernels, [t], [y], bounds[1:-1])
