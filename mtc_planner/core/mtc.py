# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Minimum torque-change planning (Uno, Kawato & Suzuki 1989): the entry point and warm-up.

``plan_min_torque_change(problem, method='msn', **options)`` maps ``method`` to a solver
class, scipy style, and rejects options the solver does not take:

* ``'msn'``: :class:`~mtc_planner.core.multiple_shooting.MultipleShooting`, the fast solver
  (multiple shooting, Newton with line search, minimum-jerk start, via points with optimal
  passage times);
* ``'shooting'``: :class:`~mtc_planner.core.shooting.PaperShooting`, the paper's scheme
  (eqs. 5.7 to 5.11, alpha = 0 start, slowdown gamma = 0.4).

With ``'msn'``, a point-to-point movement whose Newton iteration stalls is solved again by
continuation on the goal posture (:mod:`~mtc_planner.core.continuation`).

:func:`warmup` compiles (or loads from numba's on-disk cache) every compiled kernel, so that
no request pays for compilation; nodes call it when they start.
"""

from __future__ import annotations

import functools
import inspect
import time
import warnings

import numpy as np

from mtc_planner.core.arm import Arm, ArmParams
from mtc_planner.core.continuation import continue_on_goal
from mtc_planner.core.forces import Spring
from mtc_planner.core.hamiltonian import HAVE_NUMBA, make_kernels, state_size
from mtc_planner.core.multiple_shooting import MultipleShooting
from mtc_planner.core.problem import MovementProblem
from mtc_planner.core.result import TorqueChangeResult
from mtc_planner.core.shooting import PaperShooting
from mtc_planner.core.tableaus import TABLEAUS

__all__ = ['METHODS', 'DEFAULT_METHOD', 'plan_min_torque_change', 'solver_for', 'warmup']

METHODS = {MultipleShooting.method: MultipleShooting, PaperShooting.method: PaperShooting}
DEFAULT_METHOD = MultipleShooting.method


@functools.lru_cache(maxsize=None)
def _options_of(cls) -> list:
    """Return the keyword-only option names of a solver class."""
    return [name for name, par in inspect.signature(cls.__init__).parameters.items()
            if par.kind == par.KEYWORD_ONLY]


def solver_for(problem: MovementProblem, method: str = DEFAULT_METHOD, **options):
    """
    Return the solver object for ``method`` with ``options`` (not yet run).

    Raises
    ------
    ValueError
        For an unknown method or an option the method does not take (naming it).

    """
    if method not in METHODS:
        raise ValueError(f'method must be one of {sorted(METHODS)}, got {method!r}')
    cls = METHODS[method]
    accepted = _options_of(cls)
    unknown = sorted(set(options) - set(accepted))
    if unknown:
        raise ValueError(f'unknown option(s) {unknown} for method {method!r}; '
                         f'accepted: {accepted}')
    return cls(problem, **options)


def plan_min_torque_change(problem: MovementProblem, method: str = DEFAULT_METHOD, *,
                           continuation: bool = True, **options) -> TorqueChangeResult:
    """
    Plan the minimum torque-change movement of ``problem``.

    Parameters
    ----------
    problem : MovementProblem
        The movement.
    method : {'msn', 'shooting'}
        Solver (see the module docstring).
    continuation : bool
        With ``'msn'``, when the direct solve of a point-to-point movement does not
        converge, solve it again by continuation on the goal posture
        (:func:`~mtc_planner.core.continuation.continue_on_goal`); the result's
        ``continuation`` then lists the members solved.
    **options
        Keyword options of the solver class (``help(METHODS[method])``).

    Returns
    -------
    TorqueChangeResult
        ``success`` is False, with a RuntimeWarning, when the solver did not converge.

    """
    if (method != MultipleShooting.method or not continuation or problem.n_via
            or 'initial' in options):
        return solver_for(problem, method, **options).solve()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always', RuntimeWarning)
        first = solver_for(problem, method, **options).solve()
    if first.success:
        return first
    result = continue_on_goal(
        problem, first,
        lambda member, initial: solver_for(member, method, initial=initial, **options).solve())
    if not result.success:
        for w in caught:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return result


def warmup() -> float:
    """
    Compile or load every numba kernel by solving two small problems; return the time, s.

    A no-op apart from a quick numpy solve when numba is not available.
    """
    t0 = time.perf_counter()
    arms = [Arm(), Arm(gravity=(0.0, 9.81), hand_force=Spring(70.0, (0.0, 0.2)))]
    for arm in arms:
        problem = MovementProblem(arm=arm, duration=0.3, start=(0.05, 0.35),
                                  goal=(-0.05, 0.4), via=(0.02, 0.39))
        plan_min_torque_change(problem, backend='auto' if HAVE_NUMBA else 'numpy')
    # A redundant arm with a free final posture compiles the general-n kernels and the
    # free posture's terminal conditions.
    problem = MovementProblem(arm=Arm(ArmParams.uno1989_with_hand()), duration=0.3,
                              start_joints=(0.3, 1.2, 0.4), goal=(0.25, 0.5))
    plan_min_torque_change(problem, backend='auto' if HAVE_NUMBA else 'numpy')
    if HAVE_NUMBA:
        # The kernels' Python entry points, which the solves above reach only from inside
        # compiled code: the paper's shooting scheme integrates through them (a fresh
        # clone's first `mtc-plan --method shooting` compiled for 20 s without this), and
        # the minimum-jerk plans take their torques from inverse_dynamics.
        kernels = make_kernels(arms[1], 'numba')
        y = np.zeros((1, state_size(2)))
        kernels.rhs(np.zeros(1), y)
        for record in (False, True):
            kernels.integrate(y, 0.0, 1e-3, 1, TABLEAUS['rk4'], record=record)
        q = np.zeros((2, 2))
        kernels.inverse_dynamics(arms[1], np.zeros(2), q, q, q)
    return time.perf_counter() - t0
