# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Flash & Henis (1991) superposition: a second minimum-jerk movement added to an ongoing one.

When the target of an ongoing minimum-jerk movement A -> B (duration T1) jumps to C at time
t_s, the hand of Flash & Henis's subjects (J. Cogn. Neurosci. 3:220-230, 1991) followed::

    x(t) = x1(t) + x2(t - t_s),

x1 the unchanged first movement and x2 a minimum-jerk movement from 0 to C - B of duration T2
(x2 = 0 before t_s, so the hand stays continuous in position, velocity and acceleration, and
each movement ends at rest: x ends at C at rest at max(T1, t_s + T2)). A later jump adds a
third movement from 0 to D - C, and so on. This module holds that sum,
:class:`SuperposedTrajectory` (a hand trajectory evaluable like
:class:`~mtc_planner.core.minjerk.MinJerkSpline`), and :func:`superpose`, which adds a
movement to an ongoing trajectory and re-times it from the jump (t = 0 at the hand-over). The
planner's front door (:func:`mtc_planner.core.planner.plan`, ``min_jerk_takeover='superpose'``)
maps it to joint space as other minimum-jerk plans.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mtc_planner.core.minjerk import DEFAULT_DT, MinJerkSpline, minimum_jerk, sample_times

__all__ = ['SuperposedTrajectory', 'superpose']

# Derivative orders of sampled trajectories: position, velocity, acceleration, jerk.
_SAMPLED_ORDERS = (0, 1, 2, 3)


@dataclass(frozen=True, eq=False)
class SuperposedTrajectory:
    """
    A hand trajectory x(t) = base + sum_k [s_k(c_k(t - t_k)) - s_k(0)], c_k = clip to [0, T_k].

    Each component is a minimum-jerk spline s_k of duration T_k started at t_k (s, on this
    trajectory's clock; negative for components started before its t = 0); before t_k it
    contributes nothing and after t_k + T_k its whole displacement, with zero derivatives.

    Parameters
    ----------
    base : ndarray, shape (2,)
        Position before every component, m.
    components : tuple of (float, MinJerkSpline)
        Start time t_k (s) and spline of every component.

    """

    base: np.ndarray
    components: tuple

    @classmethod
    def of(cls, trajectory) -> 'SuperposedTrajectory':
        """Return ``trajectory`` (a MinJerkSpline or a SuperposedTrajectory) as a sum."""
        if isinstance(trajectory, SuperposedTrajectory):
            return trajectory
        if not isinstance(trajectory, MinJerkSpline):
            raise ValueError('superposition needs a minimum-jerk trajectory (MinJerkSpline or '
                             f'SuperposedTrajectory), got {type(trajectory).__name__}')
        return cls(np.asarray(trajectory(0.0), dtype=float), ((0.0, trajectory),))

    @property
    def duration(self) -> float:
        """Return the time at which the last component ends, s (at least 0)."""
        return max([0.0] + [t0 + s.duration for t0, s in self.components])

    @property
    def via_times(self) -> np.ndarray:
        """Return the via passage times of the components inside [0, duration], s."""
        times = [t0 + tv for t0, s in self.components for tv in s.via_times]
        return np.array(sorted(t for t in times if 0.0 <= t <= self.duration))

    @property
    def goal(self) -> np.ndarray:
        """Return the final position, m, shape (2,)."""
        return self(self.duration)

    def shifted(self, delay: float) -> 'SuperposedTrajectory':
        """
        Return the trajectory on a clock whose zero is at ``delay`` s on this one.

        Components finished by then are folded into the base.
        """
        base = np.array(self.base, dtype=float)
        keep = []
        for t0, s in self.components:
            t0 = t0 - float(delay)
            if t0 + s.duration <= 0.0:
                base = base + s(s.duration) - s(0.0)
            else:
                keep.append((t0, s))
        return SuperposedTrajectory(base, tuple(keep))

    def __call__(self, t, nu: int = 0) -> np.ndarray:
        """
        Evaluate the nu-th time derivative (nu = 0..5) at times ``t``.

        Parameters
        ----------
        t : float or array_like, shape (N,)
            Times, s.
        nu : int
            Derivative order (0 position m, 1 velocity m/s, 2 acceleration m/s^2, ...).

        Returns
        -------
        ndarray, shape (2,) or (N, 2)

        """
        if nu not in range(6):
            raise ValueError(f'nu must be an integer in 0..5, got {nu!r}')
        t = np.asarray(t, dtype=float)
        flat = np.atleast_1d(t).ravel()
        out = np.zeros((flat.size, 2))
        if nu == 0:
            out += self.base
        for t0, s in self.components:
            local = flat - t0
            inside = (local >= 0.0) & (local <= s.duration)
            if nu == 0:
                out += s(np.clip(local, 0.0, s.duration)) - s(0.0)
            elif np.any(inside):
                out[inside] += s(local[inside], nu)
        return out.reshape(t.shape + (2,))

    def sample(self, dt: float = DEFAULT_DT) -> dict:
        """
        Sample position, velocity, acceleration and jerk on [0, duration] every ``dt`` s.

        Returns
        -------
        dict
            As :meth:`~mtc_planner.core.minjerk.MinJerkSpline.sample`.

        """
        t = sample_times(self.duration, dt)
        names = ('position', 'velocity', 'acceleration', 'jerk')
        out = {name: self(t, nu) for name, nu in zip(names, _SAMPLED_ORDERS)}
        out['t'] = t
        return out


def superpose(ongoing, switch_time: float, goal, duration: float) -> SuperposedTrajectory:
    """
    Add a minimum-jerk movement to the new goal at ``switch_time`` (Flash & Henis 1991).

    Parameters
    ----------
    ongoing : MinJerkSpline or SuperposedTrajectory
        The hand trajectory being executed, on its own clock (t = 0 its start).
    switch_time : float
        Time of the target jump on that clock, s (>= 0).
    goal : array_like, shape (2,)
        New target C, m.
    duration : float
        Duration T2 of the added movement, s (> 0).

    Returns
    -------
    SuperposedTrajectory
        On the clock of the jump (t = 0 at ``switch_time``), ending at rest at ``goal`` at
        max(T1 - t_s, T2): the ongoing movement plus a minimum-jerk movement from 0 to
        ``goal`` minus the ongoing movement's final position.

    Raises
    ------
    ValueError
        For an ongoing trajectory of another kind, a negative or non-finite switch time, or
        a bad goal or duration (naming it).

    """
    first = SuperposedTrajectory.of(ongoing)
    switch_time = float(switch_time)
    if not (np.isfinite(switch_time) and switch_time >= 0.0):
        raise ValueError(f'switch_time must be finite and >= 0, got {switch_time!r}')
    shifted = first.shifted(switch_time)
    goal = np.asarray(goal, dtype=float)
    if goal.shape != (2,) or not np.all(np.isfinite(goal)):
        raise ValueError(f'goal must be a finite point of shape (2,), got {goal!r}')
    displacement = goal - shifted.goal
    second = minimum_jerk(np.zeros(2), displacement, duration, dt=None).spline
    return SuperposedTrajectory(shifted.base, shifted.components + ((0.0, second),))
