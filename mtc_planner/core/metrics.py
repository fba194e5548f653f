# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Metrics of sampled hand and joint trajectories shared by the planners, tests and tools.

Sampled trajectories have time on axis 0: ``t`` of shape (N,) (strictly increasing, not
necessarily uniform), positions and velocities of shape (N, 2), torques of shape (N, n).

* Hand speed and curvature follow Flash & Hogan (1985), footnote 4:
  T = sqrt(x'^2 + y'^2) and C = (x' y'' - y' x'') / (x'^2 + y'^2)^(3/2), signed (positive when
  the path turns counter-clockwise), 1/m.
* Speed peaks are counted with a prominence rule, so that numerical ripple is not counted:
  starting from all local maxima of the speed (the ends of the profile count as zero speed),
  the two adjacent maxima separated by the shallowest valley are merged (the lower one is
  dropped) while that valley is shallower than ``rel_prominence`` times the peak speed, 2 % by
  default. The depth of a valley is the lower of its two neighbouring maxima minus the
  valley's minimum, so equal twin peaks are handled like any others (this is the persistence
  of the peaks; for unequal peaks it equals the prominence of :func:`scipy.signal.find_peaks`).
* Deviation from the chord: signed perpendicular distance of the path from the straight line
  start -> goal, positive to the left of the direction of motion (counter-clockwise side).
* Criteria: C_J = 1/2 int |d^3 x/dt^3|^2 dt (Uno et al. eq. 2.1) and
  C_T = 1/2 int sum_i (dz_i/dt)^2 dt (eq. 2.3). From samples of the integrand's rate
  (jerk, or u = dz/dt) the integral is the trapezoidal rule, error O(dt^2). From samples of
  the quantity itself (acceleration, or torque z) the rate is taken as constant on every
  interval, 1/2 sum_i |z_{i+1} - z_i|^2 / (t_{i+1} - t_i): exact when z is piecewise linear
  (a piecewise-constant control u, as solvers on a time grid use), a lower bound otherwise
  (Cauchy-Schwarz), with relative error O(dt^2) for smooth z.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

__all__ = ['hand_speed', 'curvature', 'speed_peaks', 'number_of_speed_peaks',
           'chord_deviation', 'chord_geometry', 'via_time_ratio', 'jerk_cost',
           'torque_change_cost', 'trajectory_summary']

# Default minimum prominence of a counted speed peak, as a fraction of the peak speed.
DEFAULT_REL_PROMINENCE = 0.02
# Curvature is undefined at rest and ill-conditioned near it (the direction of a tiny velocity
# is dominated by round-off, ~1e-15 m/s here); below this fraction of the peak speed it is NaN.
DEFAULT_REL_MIN_SPEED = 1e-3


def _samples(name: str, value, width: Optional[int] = None, n: Optional[int] = None):
    """Return a finite float array of shape (N, width) (or (N, d) if width is None)."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 2 or (width is not None and arr.shape[1] != width) or arr.shape[0] == 0:
        want = f'(N, {width})' if width is not None else '(N, d)'
        raise ValueError(f'{name} must have shape {want}, got {arr.shape}')
    if n is not None and arr.shape[0] != n:
        raise ValueError(f'{name} must have {n} samples like t, got {arr.shape[0]}')
    if not np.isfinite(arr).all():
        raise ValueError(f'{name} must be finite')
    return arr


def _times(t) -> np.ndarray:
    """Return sample times as a strictly increasing finite array of shape (N,), N >= 2."""
    arr = np.asarray(t, dtype=float)
    if arr.ndim != 1 or arr.size < 2:
        raise ValueError(f't must have shape (N,) with N >= 2, got {arr.shape}')
    if not np.isfinite(arr).all():
        raise ValueError('t must be finite')
    if np.any(np.diff(arr) <= 0.0):
        raise ValueError('t must be strictly increasing')
    return arr


def _point(name: str, value) -> np.ndarray:
    """Return a finite point of shape (2,)."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != (2,) or not np.isfinite(arr).all():
        raise ValueError(f'{name} must be a finite point of shape (2,), got {np.shape(value)}')
    return arr


def hand_speed(velocity) -> np.ndarray:
    """
    Return the tangential hand speed sqrt(x'^2 + y'^2), m/s.

    Parameters
    ----------
    velocity : array_like, shape (N, 2)
        Hand velocity, m/s.

    Returns
    -------
    ndarray, shape (N,)

    """
    v = _samples('velocity', velocity, 2)
    return np.hypot(v[:, 0], v[:, 1])


def curvature(velocity, acceleration, rel_min_speed: float = DEFAULT_REL_MIN_SPEED):
    """
    Return the signed path curvature of Flash & Hogan footnote 4, 1/m.

    Parameters
    ----------
    velocity, acceleration : array_like, shape (N, 2)
        Hand velocity (m/s) and acceleration (m/s^2).
    rel_min_speed : float
        Samples slower than this fraction of the peak speed (where curvature is undefined,
        e.g. at the ends of a movement from and to rest) are NaN.

    Returns
    -------
    ndarray, shape (N,)
        (x' y'' - y' x'') / (x'^2 + y'^2)^(3/2); positive for counter-clockwise turning.

    """
    v = _samples('velocity', velocity, 2)
    a = _samples('acceleration', acceleration, 2, v.shape[0])
    speed2 = v[:, 0] ** 2 + v[:, 1] ** 2
    cross = v[:, 0] * a[:, 1] - v[:, 1] * a[:, 0]
    floor = (rel_min_speed * np.sqrt(speed2.max())) ** 2
    out = np.full(v.shape[0], np.nan)
    ok = speed2 > floor
    out[ok] = cross[ok] / speed2[ok] ** 1.5
    return out


def speed_peaks(speed, rel_prominence: float = DEFAULT_REL_PROMINENCE) -> np.ndarray:
    """
    Return the indices of the speed peaks that pass the prominence rule (module docstring).

    Parameters
    ----------
    speed : array_like, shape (N,)
        Hand speed, m/s.
    rel_prominence : float
        Minimum prominence as a fraction of the maximum speed, in (0, 1].

    Returns
    -------
    ndarray of int, shape (k,)

    """
    s = np.asarray(speed, dtype=float)
    if s.ndim != 1 or s.size == 0 or not np.isfinite(s).all():
        raise ValueError(f'speed must be a finite array of shape (N,), got shape {s.shape}')
    if not 0.0 < rel_prominence <= 1.0:
        raise ValueError(f'rel_prominence must be in (0, 1], got {rel_prominence!r}')
    peak = float(s.max())
    if peak <= 0.0:
        return np.zeros(0, dtype=int)
    # The ends count as zero speed, so a profile still high at an end (a truncated movement)
    # has its end maximum as a candidate.
    padded = np.concatenate([[0.0], s, [0.0]])
    # Imported here: scipy.signal costs about a second at start-up, and every node and tool
    # imports this module.
    from scipy.signal import find_peaks

    idx, _ = find_peaks(padded)
    heights = padded[idx]
    valleys = np.array([padded[a:b + 1].min() for a, b in zip(idx[:-1], idx[1:])])
    threshold = rel_prominence * peak
    while idx.size > 1:
        depth = np.minimum(heights[:-1], heights[1:]) - valleys
        j = int(np.argmin(depth))
        if depth[j] >= threshold:
            break
        # Merge the pair across the shallowest valley: drop the lower maximum (the later one
        # on a tie); the valley between its neighbours is the lower of its two valleys.
        drop = j if heights[j] < heights[j + 1] else j + 1
        idx, heights = np.delete(idx, drop), np.delete(heights, drop)
        lo = max(drop - 1, 0)
        if 0 < drop < valleys.size:
            valleys[lo] = min(valleys[drop - 1], valleys[drop])
            valleys = np.delete(valleys, drop)
        else:
            valleys = np.delete(valleys, lo if drop == 0 else drop - 1)
    if idx.size == 1 and heights[0] < threshold:
        return np.zeros(0, dtype=int)
    return idx - 1


def number_of_speed_peaks(speed, rel_prominence: float = DEFAULT_REL_PROMINENCE) -> int:
    """Return the number of speed peaks that pass the prominence rule (module docstring)."""
    return int(speed_peaks(speed, rel_prominence).size)


def chord_deviation(position, start=None, goal=None) -> float:
    """
    Return the signed maximum deviation of the path from the start-goal chord, m.

    Parameters
    ----------
    position : array_like, shape (N, 2)
        Hand path, m.
    start, goal : array_like, shape (2,), optional
        Chord end points, m; the first and last samples by default.

    Returns
    -------
    float
        The perpendicular distance of largest magnitude, positive to the left of the direction
        start -> goal (counter-clockwise side), negative to the right.

    """
    p = _samples('position', position, 2)
    a = p[0] if start is None else _point('start', start)
    b = p[-1] if goal is None else _point('goal', goal)
    chord = b - a
    length = float(np.hypot(*chord))
    if length == 0.0:
        raise ValueError('start and goal coincide: the chord has no direction')
    rel = p - a
    perp = (chord[0] * rel[:, 1] - chord[1] * rel[:, 0]) / length
    return float(perp[np.argmax(np.abs(perp))])


def chord_geometry(start, goal, via) -> tuple[float, float, float]:
    """
    Return Flash & Hogan's (d1, d2, d3) of a via point (their Fig. 1B construction).

    The perpendicular from the via point to the chord start -> goal splits the chord into d1
    (from the start to the foot) and d2 (from the foot to the goal); d3 is the signed length
    of the perpendicular (positive to the left of start -> goal). d1 or d2 is negative when
    the foot falls outside the chord; d1 + d2 is the chord length. Fig. 10A plots
    t1 / (t1 + t2) against d1 / (d1 + d2).

    Returns
    -------
    tuple of float
        (d1, d2, d3), m.

    """
    a, b, v = _point('start', start), _point('goal', goal), _point('via', via)
    chord = b - a
    length = float(np.hypot(*chord))
    if length == 0.0:
        raise ValueError('start and goal coincide: the chord has no direction')
    u = chord / length
    rel = v - a
    d1 = float(rel @ u)
    return d1, length - d1, float(u[0] * rel[1] - u[1] * rel[0])


def via_time_ratio(t, position, via) -> float:
    """
    Return t1 / (t1 + t2), the relative time at which the path passes a via point.

    t1 is the time of closest approach to ``via`` measured from the first sample and t2 the
    time from there to the last sample. The closest sample is refined by a parabola through
    the squared distances of it and its two neighbours, so the result is not quantised to
    the sampling period.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times, s.
    position : array_like, shape (N, 2)
        Hand path, m.
    via : array_like, shape (2,)
        Via point, m.

    Returns
    -------
    float

    """
    t = _times(t)
    p = _samples('position', position, 2, t.size)
    d2 = np.sum((p - _point('via', via)) ** 2, axis=1)
    k = int(np.argmin(d2))
    tk = t[k]
    if 0 < k < t.size - 1:
        # Vertex of the parabola through (t_{k-1}, d2_{k-1}), (t_k, d2_k), (t_{k+1}, d2_{k+1}).
        x0, x1, x2 = t[k - 1] - tk, 0.0, t[k + 1] - tk
        y0, y1, y2 = d2[k - 1], d2[k], d2[k + 1]
        num = (x0 ** 2 * (y1 - y2) + x1 ** 2 * (y2 - y0) + x2 ** 2 * (y0 - y1))
        den = 2.0 * (x0 * (y1 - y2) + x1 * (y2 - y0) + x2 * (y0 - y1))
        if den != 0.0:
            tk = tk + float(np.clip(num / den, x0, x2))
    return float((tk - t[0]) / (t[-1] - t[0]))


def _rate_integral(t, rate) -> float:
    """Return 1/2 int |rate|^2 dt by the trapezoidal rule."""
    sq = np.sum(rate * rate, axis=1)
    return 0.5 * float(np.sum(0.5 * (sq[1:] + sq[:-1]) * np.diff(t)))


def _difference_integral(t, values) -> float:
    """Return 1/2 sum |v_{i+1} - v_i|^2 / dt_i (rate constant on every interval)."""
    dv = np.diff(values, axis=0)
    return 0.5 * float(np.sum(np.sum(dv * dv, axis=1) / np.diff(t)))


def jerk_cost(t, jerk=None, acceleration=None) -> float:
    """
    Return the minimum-jerk criterion C_J (Uno et al. eq. 2.1), m^2/s^5.

    Give exactly one of ``jerk`` (trapezoidal rule) or ``acceleration`` (jerk constant on
    every interval); see the module docstring for the discretisations.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times, s.
    jerk : array_like, shape (N, 2), optional
        Hand jerk, m/s^3.
    acceleration : array_like, shape (N, 2), optional
        Hand acceleration, m/s^2.

    Returns
    -------
    float

    """
    t = _times(t)
    if (jerk is None) == (acceleration is None):
        raise ValueError('give exactly one of jerk or acceleration')
    if jerk is not None:
        return _rate_integral(t, _samples('jerk', jerk, 2, t.size))
    return _difference_integral(t, _samples('acceleration', acceleration, 2, t.size))


def torque_change_cost(t, torque=None, rate=None) -> float:
    """
    Return the minimum torque-change criterion C_T (Uno et al. eq. 2.3), N^2 m^2 / s.

    Give exactly one of ``torque`` (rate dz/dt constant on every interval, exact for a
    piecewise-constant control) or ``rate`` (samples of u = dz/dt, trapezoidal rule); see the
    module docstring.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times, s.
    torque : array_like, shape (N, n), optional
        Actuator torques z, N m.
    rate : array_like, shape (N, n), optional
        Torque rates dz/dt, N m/s.

    Returns
    -------
    float

    """
    t = _times(t)
    if (torque is None) == (rate is None):
        raise ValueError('give exactly one of torque or rate')
    if rate is not None:
        return _rate_integral(t, _samples('rate', rate, None, t.size))
    return _difference_integral(t, _samples('torque', torque, None, t.size))


def trajectory_summary(t, position, velocity, acceleration, via=None,
                       rel_prominence: float = DEFAULT_REL_PROMINENCE) -> dict:
    """
    Return the standard metrics of a sampled hand trajectory.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times, s.
    position, velocity, acceleration : array_like, shape (N, 2)
        Hand samples, m, m/s, m/s^2.
    via : array_like, shape (2,), optional
        Via point, for ``via_time_ratio``.
    rel_prominence : float
        Speed-peak prominence rule (module docstring).

    Returns
    -------
    dict
        ``duration`` s, ``path_length`` m, ``peak_speed`` m/s, ``speed_peaks`` (count),
        ``chord_deviation`` m (signed), ``max_abs_curvature`` 1/m, ``jerk_cost``
        (from acceleration) m^2/s^5, and ``via_time_ratio`` when ``via`` is given.

    """
    t = _times(t)
    p = _samples('position', position, 2, t.size)
    v = _samples('velocity', velocity, 2, t.size)
    a = _samples('acceleration', acceleration, 2, t.size)
    speed = hand_speed(v)
    curv = curvature(v, a)
    out = {
        'duration': float(t[-1] - t[0]),
        'path_length': float(np.sum(np.hypot(*np.diff(p, axis=0).T))),
        'peak_speed': float(speed.max()),
        'speed_peaks': number_of_speed_peaks(speed, rel_prominence),
        'chord_deviation': chord_deviation(p),
        'max_abs_curvature': float(np.nanmax(np.abs(curv))) if np.isfinite(curv).any()
        else float('nan'),
        'jerk_cost': jerk_cost(t, acceleration=a),
    }
    if via is not None:
        out['via_time_ratio'] = via_time_ratio(t, p, via)
    return out
