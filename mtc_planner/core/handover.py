# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Hand-over of a moving arm to a new plan: when, and from which state.

A new goal never resets the arm. The planner picks a hand-over time t_h a short lead ahead
of the arm's time, predicts the arm's state X(t_h) = (theta, theta_dot, z) by integrating
its model from the latest measured state under the torques it is going to play until then
(the executing profile, a profile already scheduled, or the held torque of an idle arm),
plans from X(t_h), and sends the new profile stamped to start at t_h. The simulator
(:mod:`mtc_planner.ros.arm_sim`) plays the same torques on the same fixed-step RK4, so the
prediction is its state at t_h to round-off when the models agree; z is a state, known
exactly from the profiles, so the torque stays continuous even when they do not.

Times are integer nanoseconds of arm (simulation) time here, the stamps' own resolution, so
that grid points and profile starts compare exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Optional, Sequence

import numpy as np

from mtc_planner.core.plant import PlantLimits, simulate

__all__ = ['ScheduledProfile', 'HandOver', 'handover_time', 'torque_schedule',
           'plays_after', 'predict_handover', 'NS_PER_S']

NS_PER_S = 1_000_000_000


@dataclass(frozen=True, eq=False)
class ScheduledProfile:
    """
    A torque profile the arm plays from arm time ``start_ns`` on, as the simulator does.

    Parameters
    ----------
    start_ns : int
        Arm time of sample 0, ns.
    t : array_like, shape (N,)
        Sample times from the start, s (N >= 2, strictly increasing, t[0] = 0).
    z : array_like, shape (N, n)
        Actuator torque at the samples, N m, played piecewise linearly and held after the
        last sample.
    profile_id : str
        The rollout id (the profile's header frame_id).

    """

    start_ns: int
    t: np.ndarray
    z: np.ndarray
    profile_id: str = ''
    t_ns: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        """Check the arrays; keep the sample times in ns."""
        t = np.asarray(self.t, dtype=float)
        z = np.asarray(self.z, dtype=float)
        if t.ndim != 1 or t.size < 2 or not np.all(np.diff(t) > 0) or t[0] != 0.0:
            raise ValueError('t must be a strictly increasing 1-D array of at least 2 times '
                             f'from 0 s, got shape {t.shape}')
        if z.ndim != 2 or z.shape[0] != t.size or not np.all(np.isfinite(z)):
            raise ValueError(f'z must be finite with shape ({t.size}, n), got {z.shape}')
        object.__setattr__(self, 'start_ns', int(self.start_ns))
        object.__setattr__(self, 't', t)
        object.__setattr__(self, 'z', z)
        object.__setattr__(self, 't_ns', np.round(t * NS_PER_S).astype(np.int64))

    @property
    def end_ns(self) -> int:
        """Return the arm time of the last sample, ns."""
        return self.start_ns + int(self.t_ns[-1])


@dataclass(frozen=True, eq=False)
class HandOver:
    """
    Where a new plan takes over.

    Attributes
    ----------
    time_ns : int
        Hand-over time t_h, arm time, ns (the new profile's stamp).
    state : ndarray, shape (3n,)
        Predicted state at t_h: theta rad, theta_dot rad/s, z N m.
    measured_ns : int
        Arm time of the measured state the prediction starts from, ns.
    playing : str
        Id of the profile playing at t_h ('' for an idle arm holding its torque).

    """

    time_ns: int
    state: np.ndarray
    measured_ns: int
    playing: str

    @property
    def time(self) -> float:
        """Return t_h, s."""
        return self.time_ns / NS_PER_S

    @property
    def horizon(self) -> float:
        """Return the prediction horizon t_h - t_measured, s."""
        return (self.time_ns - self.measured_ns) / NS_PER_S


def handover_time(measured_ns: int, now_ns: int, lead: float, dt: float) -> int:
    """
    Return the hand-over time: the first step of the measured grid ``lead`` s after now.

    Parameters
    ----------
    measured_ns : int
        Arm time of the latest measured state, ns (a point of the arm's step grid).
    now_ns : int
        Estimated arm time now, ns (>= measured_ns).
    lead : float
        Time the plan and its transport need, s (>= 0).
    dt : float
        The arm's step, s.

    Returns
    -------
    int
        t_h, ns, on the grid ``measured_ns + k dt`` with k >= 1.

    """
    if not (lead >= 0.0 and math.isfinite(lead)):
        raise ValueError(f'lead must be finite and >= 0, got {lead}')
    dt_ns = int(round(dt * NS_PER_S))
    if dt_ns <= 0:
        raise ValueError(f'dt must be at least 1 ns, got {dt}')
    wanted = max(int(now_ns), int(measured_ns)) + int(round(lead * NS_PER_S))
    steps = max(1, -(-(wanted - int(measured_ns)) // dt_ns))
    return int(measured_ns) + steps * dt_ns


def _active(profiles: Sequence[ScheduledProfile], t_ns: np.ndarray) -> np.ndarray:
    """Index of the latest profile started at each time, -1 before every start."""
    starts = np.array([p.start_ns for p in profiles], dtype=np.int64)
    # A later profile replaces an earlier one from its start on.
    idx = np.full(t_ns.shape, -1)
    for k in np.argsort(starts, kind='stable'):
        idx[t_ns >= starts[k]] = k
    return idx


def torque_schedule(profiles: Sequence[ScheduledProfile], held, t_ns) -> np.ndarray:
    """
    Return the torque the arm plays at arm times ``t_ns``.

    Parameters
    ----------
    profiles : sequence of ScheduledProfile
        The profiles playing or scheduled; at each time the latest started one plays (held at
        its last torque after its end).
    held : array_like, shape (n,)
        Torque of the arm before any profile starts (the measured, held torque), N m.
    t_ns : array_like of int, shape (M,)
        Arm times, ns.

    Returns
    -------
    ndarray, shape (M, n)
        N m.

    """
    t_ns = np.asarray(t_ns, dtype=np.int64)
    held = np.asarray(held, dtype=float)
    out = np.tile(held, (t_ns.size, 1))
    if not profiles:
        return out
    idx = _active(profiles, t_ns)
    for k, profile in enumerate(profiles):
        rows = idx == k
        if np.any(rows):
            rel = (t_ns[rows] - profile.start_ns).astype(float)
            out[rows] = np.column_stack([np.interp(rel, profile.t_ns.astype(float),
                                                   profile.z[:, j])
                                         for j in range(profile.z.shape[1])])
    return out


def plays_after(profile: ScheduledProfile, frame_id: str, measured_ns: int) -> bool:
    """
    Return whether the arm plays ``profile`` from a measured state on.

    It does when the measurement belongs to it (the sample's frame_id is its id) or when it
    starts at or after the measurement. A profile starting exactly at the sample's time is
    played from there although the sample carries its predecessor's id: the simulator's
    state at a hand-over ends the old profile and starts the new one, and is published as
    the old one's last sample.

    Parameters
    ----------
    profile : ScheduledProfile
        A profile sent to the arm.
    frame_id : str
        The measured sample's header.frame_id (the profile it was played under).
    measured_ns : int
        The sample's arm time, ns.

    """
    return profile.profile_id == frame_id or profile.start_ns >= int(measured_ns)


def predict_handover(arm, measured, measured_ns: int, time_ns: int,
                     profiles: Sequence[ScheduledProfile] = (), dt: float = 1e-3,
                     limits: Optional[PlantLimits] = None) -> HandOver:
    """
    Predict the arm's state at the hand-over by integrating its model from a measured state.

    Parameters
    ----------
    arm : Arm
        The arm model (with its environment), as in :func:`~mtc_planner.core.plant.simulate`.
    measured : array_like, shape (3n,)
        Measured state at ``measured_ns``: theta rad, theta_dot rad/s, z N m.
    measured_ns : int
        Its arm time, ns.
    time_ns : int
        Hand-over time t_h, ns (>= measured_ns).
    profiles : sequence of ScheduledProfile
        What the arm plays from ``measured_ns`` on: the profile playing at ``measured_ns``
        (give it only if it is the one the measurement belongs to) and those scheduled after
        it. Before the first start the arm holds the measured torque.
    dt : float
        Largest RK4 step, s (the simulator's step: 1 ms at 1 kHz).
    limits : PlantLimits, optional
        Guards of the prediction.

    Returns
    -------
    HandOver

    Raises
    ------
    ValueError
        For a hand-over before the measurement, a measured state of the wrong shape, the
        playing profile's torque at ``measured_ns`` differing from the measured one by more
        than 1e-6 N m (the profile is not what the arm plays), or a prediction stopped by a
        guard.

    """
    x_m = np.asarray(measured, dtype=float)
    n = arm.n
    if x_m.shape != (3 * n,) or not np.all(np.isfinite(x_m)):
        raise ValueError(f'measured must be a finite state of shape ({3 * n},), got '
                         f'{x_m.shape}')
    measured_ns, time_ns = int(measured_ns), int(time_ns)
    if time_ns < measured_ns:
        raise ValueError(f'the hand-over ({time_ns} ns) must not be before the measured '
                         f'state ({measured_ns} ns)')
    profiles = list(profiles)
    held = x_m[2 * n:]
    z_m = torque_schedule(profiles, held, [measured_ns])[0]
    if np.any(np.abs(z_m - held) > 1e-6):
        raise ValueError(f'the profiles play {z_m.tolist()} N m at the measured state\'s time, '
                         f'the arm measured {held.tolist()} N m: they are not what it plays')
    playing = ''
    if profiles:
        k = int(_active(profiles, np.array([time_ns]))[0])
        playing = profiles[k].profile_id if k >= 0 and \
            time_ns <= profiles[k].end_ns else ''
    if time_ns == measured_ns:
        return HandOver(time_ns, x_m.copy(), measured_ns, playing)
    # The step grid from the measurement, the profiles' knots and starts, and t_h.
    dt_ns = int(round(dt * NS_PER_S))
    grid = [np.arange(measured_ns, time_ns, dt_ns, dtype=np.int64), [time_ns]]
    for profile in profiles:
        knots = profile.start_ns + profile.t_ns
        grid.append(knots[(knots > measured_ns) & (knots < time_ns)])
    t_ns = np.unique(np.concatenate(grid))
    z = torque_schedule(profiles, held, t_ns)
    z[0] = held
    res = simulate(arm, x_m, (t_ns - measured_ns) / NS_PER_S, z, dt=dt, limits=limits)
    if not res.success:
        raise ValueError(f'the predicted movement up to the hand-over fails: {res.message}')
    state = res.states[-1].copy()
    # z is known exactly: the torque played at t_h (round-off free).
    state[2 * n:] = z[-1]
    return HandOver(time_ns, state, measured_ns, playing)
