# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Measures of sampled hand paths and speed profiles that decide the papers' claims.

Functions of arrays (SI units; a path has shape (N, 2), m): the largest deviation from the
chord relative to the chord's length, the side a path bulges to, mirror images about a line,
the distance between two paths, the valley between two speed peaks and the force of a hand
spring along a path. Re-exported by :mod:`mtc_planner.core.reproduction`, which keeps
:func:`~mtc_planner.core.reproduction.curvature_peak` (it measures a ``Curve`` against the
criterion ``CURVATURE_MIN_SPEED``).
"""

from __future__ import annotations

from typing import Optional

import numpy as np
from scipy.spatial import cKDTree

from mtc_planner.core.metrics import chord_deviation, speed_peaks

__all__ = ['relative_deviation', 'bulge_from_shoulder', 'mirror_points', 'path_distance',
           'speed_valley', 'spring_force_range']


def relative_deviation(position) -> float:
    """Return |max chord deviation| / chord length of a path (N, 2)."""
    p = np.asarray(position, dtype=float)
    return abs(chord_deviation(p)) / float(np.hypot(*(p[-1] - p[0])))


def bulge_from_shoulder(position, shoulder=(0.0, 0.0)) -> float:
    """
    Return the signed maximum chord deviation, positive away from the shoulder, m.

    A path bulging away from the shoulder is convex as seen from the body (Uno et al.: the
    path through P1, "further away from the body than the line T3T5", is convex).

    Parameters
    ----------
    position : array_like, shape (N, 2)
        Hand path, m.
    shoulder : array_like, shape (2,)
        Shoulder position, m.

    Returns
    -------
    float

    """
    p = np.asarray(position, dtype=float)
    a, chord = p[0], p[-1] - p[0]
    rel = np.asarray(shoulder, dtype=float) - a
    shoulder_left = chord[0] * rel[1] - chord[1] * rel[0] > 0.0
    dev = chord_deviation(p)
    return -dev if shoulder_left else dev


def mirror_points(points, a, b) -> np.ndarray:
    """Return the mirror images of ``points`` (N, 2) about the line through a and b, m."""
    p = np.asarray(points, dtype=float)
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    u = (b - a) / np.linalg.norm(b - a)
    rel = p - a
    return a + 2.0 * (rel @ u)[:, None] * u - rel


def _point_to_polyline(points, line, tree) -> np.ndarray:
    """Return the distance of every point (N, 2) to the polyline ``line`` (M, 2), m."""
    k = min(4, line.shape[0])
    _, near = tree.query(points, k=k)
    near = near.reshape(points.shape[0], -1)
    best = np.full(points.shape[0], np.inf)
    for j in range(near.shape[1]):
        for off in (-1, 0):
            i0 = np.clip(near[:, j] + off, 0, line.shape[0] - 2)
            a, b = line[i0], line[i0 + 1]
            ab = b - a
            den = np.maximum(np.sum(ab * ab, axis=1), np.finfo(float).tiny)
            s = np.clip(np.sum((points - a) * ab, axis=1) / den, 0.0, 1.0)
            best = np.minimum(best, np.hypot(*(points - a - s[:, None] * ab).T))
    return best


def path_distance(a, b) -> float:
    """
    Return the (symmetric Hausdorff) distance between two sampled paths, m.

    Each sample is measured against the other path's polyline (not only its samples), so two
    samplings of one curve are at distance ~0 whatever their spacing.

    Parameters
    ----------
    a, b : array_like, shape (N, 2) and (M, 2)
        Paths, m.

    Returns
    -------
    float

    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(max(_point_to_polyline(a, b, cKDTree(b)).max(),
                     _point_to_polyline(b, a, cKDTree(a)).max()))


def speed_valley(t, speed) -> Optional[dict]:
    """
    Return the valley between the first two speed peaks, or None with fewer than two.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times, s.
    speed : array_like, shape (N,)
        Hand speed, m/s.

    Returns
    -------
    dict or None
        ``time`` s, ``speed`` m/s, ``depth`` (lower neighbouring peak minus the valley, over
        the peak speed) and ``peaks`` (the two peak speeds, m/s).

    """
    s = np.asarray(speed, dtype=float)
    pk = speed_peaks(s)
    if pk.size < 2:
        return None
    i, j = int(pk[0]), int(pk[1])
    k = i + int(np.argmin(s[i:j + 1]))
    return {'time': float(np.asarray(t)[k]), 'speed': float(s[k]),
            'depth': float((min(s[i], s[j]) - s[k]) / s.max()),
            'peaks': [float(s[i]), float(s[j])]}


def spring_force_range(position, stiffness, anchor) -> tuple:
    """Return (min, max) of the spring force magnitude k |p - anchor| along a path, N."""
    d = np.hypot(*(np.asarray(position, dtype=float) - np.asarray(anchor, dtype=float)).T)
    return float(stiffness * d.min()), float(stiffness * d.max())
