# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The documented target set for the figures of Uno, Kawato & Suzuki (1989).

The paper prints no coordinates, so the positions below are chosen from the figures'
descriptions and the workspace of the Table 1 arm (reach |L1 - L2| = 0.10 m to
L1 + L2 = 0.60 m from the shoulder). Coordinates are in metres in the arm's plane with the
shoulder at the origin. Horizontal plane (Figs. 2-6, 9): X to the subject's right side,
Y forward; the arm is a right arm, so the elbow is 'positive' (0 < theta_2 < pi). Vertical
plane (Fig. 7): X forward, Y DOWN, gravity (0, +9.81) m/s^2, and the elbow is 'negative'
(with Y down, flexing a right elbow turns the forearm clockwise in these axes).

Front targets T1..T6 (Fig. 3: "targets located approximately in front of the body"): a 2 x 3
grid, far row T1 T2 T3 at Y = 0.45 m, near row T4 T5 T6 at Y = 0.30 m, columns at
X = -0.175, -0.05, 0.075 m. The columns are centred 5 cm left of the shoulder, towards the
body's midline (the right shoulder sits about 0.2 m right of it), and the rows lie in the
comfortable middle of the reach (0.30-0.48 m from the shoulder, elbow 74-122 deg), like the
targets of Morasso (1981) and Flash & Hogan (1985) Fig. 1. The Fig. 3 movements then cover
the three kinds of free movement: lateral (T1 -> T3, T4 -> T6, 0.25 m), sagittal
(T3 -> T6, T4 -> T1, 0.15 m) and oblique (T2 -> T6, 0.19 m).

The other points are documented where they are defined. Movement times are chosen in the
range of the papers' movements (Flash & Hogan Fig. 11: 0.85-1.1 s through a via point;
point-to-point movements of 0.5-0.7 s); minimum-jerk peak hand speeds are 0.37-1.43 m/s.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping, Optional

import numpy as np

from mtc_planner.core.arm import Arm, ArmParams
from mtc_planner.core.forces import Spring
from mtc_planner.core.minjerk import DEFAULT_DT, minimum_jerk, MinJerkResult

__all__ = ['Movement', 'TARGETS', 'MOVEMENTS', 'movement', 'mirror_about_line',
           'HORIZONTAL_GRAVITY', 'VERTICAL_GRAVITY', 'SPRING_STIFFNESS', 'SPRING_ANCHOR',
           'VIA_OFFSET']

# Gravity plane vectors, m/s^2: none in the horizontal plane; Y points down in Fig. 7.
HORIZONTAL_GRAVITY = (0.0, 0.0)
VERTICAL_GRAVITY = (0.0, 9.81)


def mirror_about_line(point, a, b) -> np.ndarray:
    """
    Return the mirror image of ``point`` about the line through ``a`` and ``b``.

    Parameters
    ----------
    point, a, b : array_like, shape (2,)
        Plane points, m.

    Returns
    -------
    ndarray, shape (2,)

    """
    p, a, b = (np.asarray(x, dtype=float) for x in (point, a, b))
    u = (b - a) / np.linalg.norm(b - a)
    rel = p - a
    return a + 2.0 * (rel @ u) * u - rel


def _t(x: float, y: float) -> tuple[float, float]:
    return (float(x), float(y))


_FRONT = {
    'T1': _t(-0.175, 0.45), 'T2': _t(-0.05, 0.45), 'T3': _t(0.075, 0.45),
    'T4': _t(-0.175, 0.30), 'T5': _t(-0.05, 0.30), 'T6': _t(0.075, 0.30),
}

# Fig. 4, T7 -> T8: "the starting posture is stretching an arm in the side direction and the
# end point is approximately in front of the body"; the start "is on the boundary of the
# workspace". T7 is 0.589 m from the shoulder (98 % of the reach, elbow 23 deg: stretched but
# not singular), 10 deg in front of the side axis; T8 is in front of the body, left of the
# shoulder, near the middle of the reach (0.41 m). The path is 0.74 m long.
_LARGE = {'T7': _t(0.58, 0.10), 'T8': _t(-0.10, 0.40)}

# Fig. 5: via points P1 and P2, mirror images about the line T3 T5, P1 "further away from the
# body than the line T3T5", P2 nearer. Both lie on the perpendicular bisector of T3 T5
# (d1 = d2), VIA_OFFSET from the line (0.31 of the 0.195 m chord). At this offset the
# minimum-jerk speed profile is on the verge of splitting in two (a 0.4 % dip, one peak by
# the 2 % rule of metrics.speed_peaks), so the torque-change model's single peak through P1
# and double peak through P2 (Uno et al. Figs. 5A-b, 5A-c) are a visible difference.
VIA_OFFSET = 0.06   # m
_T3, _T5 = np.array(_FRONT['T3']), np.array(_FRONT['T5'])
_MID = 0.5 * (_T3 + _T5)
_NORMAL = np.array([-(_T5 - _T3)[1], (_T5 - _T3)[0]]) / np.linalg.norm(_T5 - _T3)
# _NORMAL points towards smaller Y (nearer the body); P1 goes the other way.
_P1 = _MID - VIA_OFFSET * _NORMAL
_VIAS = {'P1': _t(*_P1), 'P2': _t(*mirror_about_line(_P1, _T3, _T5))}

# Fig. 6: a 70 N/m spring between the hand and a fixed anchor; along the movement T4 -> T6 the
# spring force ranged from 3.3 N to 10.4 N, i.e. the hand was 47 mm to 149 mm from the anchor.
# The anchor is placed so that a path along the chord T4 T6 reproduces both numbers: 47 mm on
# the body side of the chord (Y = 0.253 m), 16.4 mm right of the chord's midpoint, so that the
# distance is 149 mm at T4 (the maximum) and 118 mm at T6.
SPRING_STIFFNESS = 70.0   # N/m
_T4, _T6 = np.array(_FRONT['T4']), np.array(_FRONT['T6'])
_SPRING_MIN, _SPRING_MAX = 3.3 / SPRING_STIFFNESS, 10.4 / SPRING_STIFFNESS   # m
_ALONG = np.sqrt(_SPRING_MAX ** 2 - _SPRING_MIN ** 2) - 0.5 * np.linalg.norm(_T6 - _T4)
SPRING_ANCHOR = _t(*(0.5 * (_T4 + _T6) + _ALONG * (_T6 - _T4) / np.linalg.norm(_T6 - _T4)
                     - _SPRING_MIN * np.array([0.0, 1.0])))

# Fig. 7, vertical plane (X forward, Y down): "the large, up and down movement a" from low in
# front (V1, 0.47 m from the shoulder, 58 deg below the horizontal) to high in front (V2,
# 0.40 m, 30 deg above it), 0.61 m; and "the small, front and rear movements b" between V3
# and V4 at a constant height 0.35 m below the shoulder, 0.15 m apart.
_VERTICAL = {'V1': _t(0.25, 0.40), 'V2': _t(0.35, -0.20),
             'V3': _t(0.25, 0.35), 'V4': _t(0.40, 0.35)}

TARGETS: Mapping[str, tuple[float, float]] = MappingProxyType(
    {**_FRONT, **_LARGE, **_VIAS, **_VERTICAL})
"""Named plane points, m: T1..T8, P1, P2 (horizontal plane) and V1..V4 (vertical plane)."""


@dataclass(frozen=True)
class Movement:
    """
    A movement task of the papers: end points, via points, time and environment.

    Parameters
    ----------
    name : str
        Key in :data:`MOVEMENTS`.
    figure : str
        Figure of Uno et al. (1989) it reproduces, e.g. '3A-b'.
    start, goal : tuple of float, shape (2,)
        Start and end hand positions, m.
    duration : float
        Movement time, s.
    via : tuple of tuple, shape (m, 2)
        Via points, m (empty for point-to-point).
    via_times : tuple of float or None
        Passage times, s; None means optimal (free) passage times.
    gravity : tuple of float, shape (2,)
        Gravity plane vector, m/s^2.
    spring_stiffness : float
        Hand spring constant, N/m (0 for none).
    spring_anchor : tuple of float, shape (2,)
        Fixed end of the spring, m.
    payload_mass : float
        Mass held in the hand, kg.
    elbow : {'positive', 'negative'}
        Elbow branch of the inverse kinematics for this plane.
    description : str
        What the figure shows.

    """

    name: str
    figure: str
    start: tuple
    goal: tuple
    duration: float
    via: tuple = ()
    via_times: Optional[tuple] = None
    gravity: tuple = HORIZONTAL_GRAVITY
    spring_stiffness: float = 0.0
    spring_anchor: tuple = (0.0, 0.0)
    payload_mass: float = 0.0
    elbow: str = 'positive'
    description: str = field(default='', compare=False)

    def __post_init__(self):
        """Validate the fields and store them as (hashable) tuples of floats."""
        for name in ('start', 'goal', 'gravity', 'spring_anchor'):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != (2,) or not np.isfinite(arr).all():
                raise ValueError(f'{name} must be a finite pair, got {getattr(self, name)!r}')
            object.__setattr__(self, name, tuple(float(x) for x in arr))
        via = np.asarray(self.via, dtype=float)
        if via.size and (via.ndim != 2 or via.shape[1] != 2 or not np.isfinite(via).all()):
            raise ValueError(f'via must be finite points of shape (m, 2), got {self.via!r}')
        object.__setattr__(self, 'via', tuple(tuple(float(x) for x in v) for v in via))
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f'duration must be positive, got {self.duration!r}')
        object.__setattr__(self, 'duration', float(self.duration))
        if self.via_times is not None:
            if len(self.via_times) != len(self.via):
                raise ValueError('via_times must have one entry per via point')
            object.__setattr__(self, 'via_times', tuple(float(x) for x in self.via_times))
        if not self.spring_stiffness >= 0:
            raise ValueError(f'spring_stiffness must be >= 0, got {self.spring_stiffness!r}')
        if not self.payload_mass >= 0:
            raise ValueError(f'payload_mass must be >= 0, got {self.payload_mass!r}')
        if self.elbow not in ('positive', 'negative'):
            raise ValueError(f"elbow must be 'positive' or 'negative', got {self.elbow!r}")

    @property
    def via_array(self) -> Optional[np.ndarray]:
        """Return the via points as an array of shape (m, 2), or None without via points."""
        return np.array(self.via, dtype=float).reshape(-1, 2) if self.via else None

    @property
    def hand_force(self) -> Optional[Spring]:
        """Return the hand spring, or None."""
        if self.spring_stiffness == 0.0:
            return None
        return Spring(self.spring_stiffness, self.spring_anchor)

    def arm(self, params: Optional[ArmParams] = None) -> Arm:
        """Return the arm model in this movement's environment (Table 1 by default)."""
        return Arm(params, gravity=self.gravity, payload_mass=self.payload_mass,
                   hand_force=self.hand_force)

    def minimum_jerk(self, dt: Optional[float] = DEFAULT_DT) -> MinJerkResult:
        """Return the minimum-jerk plan of this movement (see :func:`minjerk.minimum_jerk`)."""
        return minimum_jerk(self.start, self.goal, self.duration, via=self.via_array,
                            via_times=self.via_times, dt=dt)


def _front(name, figure, a, b, duration, description, **kw) -> Movement:
    return Movement(name=name, figure=figure, start=TARGETS[a], goal=TARGETS[b],
                    duration=duration, description=description, **kw)


# Point-to-point movements in front of the body: 0.6 s (peak speeds 0.47-0.78 m/s).
_P2P_TIME = 0.6       # s
# The large Fig. 4 movement (0.74 m): 1.0 s, peak speed 1.39 m/s.
_LARGE_TIME = 1.0     # s
# Via-point movements (Flash & Hogan's were 0.85-1.1 s): 1.0 s.
_VIA_TIME = 1.0       # s
# Vertical movements: the large one 0.8 s (0.61 m), the small ones 0.5 s (0.15 m).
_VERTICAL_LARGE_TIME = 0.8   # s
_VERTICAL_SMALL_TIME = 0.5   # s
# "Grasped payload of order of several hundreds gram" (Uno et al., Sect. 3).
_PAYLOAD = 0.3        # kg

_MOVEMENTS = [
    _front('fig3b', '3A-b', 'T3', 'T6', _P2P_TIME, 'free movement T3 -> T6 (sagittal)'),
    _front('fig3c', '3A-c', 'T2', 'T6', _P2P_TIME,
           'free movement T2 -> T6 (oblique); torque-change path slightly convex'),
    _front('fig3d', '3A-d', 'T1', 'T3', _P2P_TIME, 'free movement T1 -> T3 (lateral)'),
    _front('fig3e', '3A-e', 'T4', 'T1', _P2P_TIME, 'free movement T4 -> T1 (sagittal)'),
    _front('fig3f', '3A-f', 'T4', 'T6', _P2P_TIME, 'free movement T4 -> T6 (lateral)'),
    _front('fig4', '4A', 'T7', 'T8', _LARGE_TIME,
           'large free movement from the arm stretched sideways to the front of the body; '
           'torque-change path gently convex'),
    _front('fig5b', '5A-b', 'T3', 'T5', _VIA_TIME,
           'T3 -> P1 -> T5, P1 further from the body: convex path, one speed peak',
           via=(TARGETS['P1'],)),
    _front('fig5c', '5A-c', 'T3', 'T5', _VIA_TIME,
           'T3 -> P2 -> T5, P2 nearer the body: concave path, two speed peaks',
           via=(TARGETS['P2'],)),
    _front('fig6b', '6A-b', 'T4', 'T6', _P2P_TIME, 'free movement T4 -> T6 (no spring)'),
    _front('fig6c', '6A-c', 'T4', 'T6', _P2P_TIME,
           'T4 -> T6 against a 70 N/m spring: curved path, speed not necessarily bell-shaped',
           spring_stiffness=SPRING_STIFFNESS, spring_anchor=SPRING_ANCHOR),
    Movement(name='fig7a', figure='7-a', start=TARGETS['V1'], goal=TARGETS['V2'],
             duration=_VERTICAL_LARGE_TIME, gravity=VERTICAL_GRAVITY, elbow='negative',
             description='large upward movement in the vertical plane: curved path'),
    Movement(name='fig7a_down', figure='7 (text)', start=TARGETS['V2'], goal=TARGETS['V1'],
             duration=_VERTICAL_LARGE_TIME, gravity=VERTICAL_GRAVITY, elbow='negative',
             description='the reversed, downward movement: path close to the upward one'),
    Movement(name='fig7a_payload', figure='7 (text)', start=TARGETS['V1'],
             goal=TARGETS['V2'], duration=_VERTICAL_LARGE_TIME, gravity=VERTICAL_GRAVITY,
             payload_mass=_PAYLOAD, elbow='negative',
             description='upward movement holding 0.3 kg: slightly different path'),
    Movement(name='fig7b_forward', figure='7-b', start=TARGETS['V3'], goal=TARGETS['V4'],
             duration=_VERTICAL_SMALL_TIME, gravity=VERTICAL_GRAVITY, elbow='negative',
             description='small forward movement in the vertical plane: roughly straight'),
    Movement(name='fig7b_backward', figure='7-b', start=TARGETS['V4'], goal=TARGETS['V3'],
             duration=_VERTICAL_SMALL_TIME, gravity=VERTICAL_GRAVITY, elbow='negative',
             description='small backward movement in the vertical plane: roughly straight'),
    _front('fig9', '9', 'T3', 'T6', _P2P_TIME,
           'T3 -> T6 computed by the iterative (Newton-like) scheme, ten iterations'),
]

MOVEMENTS: Mapping[str, Movement] = MappingProxyType({m.name: m for m in _MOVEMENTS})
"""The movements of Uno et al. (1989) Figs. 3-7 and 9, by name."""


def movement(name: str) -> Movement:
    """Return the movement called ``name``, or raise ValueError listing the known names."""
    try:
        return MOVEMENTS[name]
    except KeyError:
        raise ValueError(f'unknown movement {name!r}; known: {sorted(MOVEMENTS)}') from None
