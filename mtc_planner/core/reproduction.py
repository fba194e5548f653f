# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Reproduce the figures and check the claims of Uno et al. (1989) and Flash & Hogan (1985).

The double-step figure (a target jump mid-movement, Flash & Henis 1991) is computed by
:mod:`~mtc_planner.core.double_step` and its claims decided here.

Pure computation (numpy/scipy and the project's planners, no plotting): every figure is a
:class:`FigureResult` holding the planned movements of both models (:class:`Curve`), the
figure's table (C_T of both models, peak speed, number of speed peaks, signed maximum
deviation from the chord, via times, spring force range) and the papers' claims about it
(:class:`Claim`), each decided by a comparison of computed numbers with a criterion named
once below. ``mtc-reproduce`` (:mod:`mtc_planner.cli.reproduce`) draws the figures and writes
``summary.json`` and ``README.md`` from :meth:`Reproduction.summary`.

Models: the minimum torque-change plans come from the fast multiple-shooting solver
(:func:`mtc_planner.core.mtc.plan_min_torque_change`, ``method='msn'``), Fig. 9 from the
paper's Newton-like scheme (``method='shooting'``); the minimum-jerk plans from
:mod:`mtc_planner.core.minjerk` through :func:`mtc_planner.core.planner.plan`, with C_T of
their inverse-dynamics torques. Movements are those of :mod:`mtc_planner.core.targets`; the
Flash & Hogan movements, which use the same target grid, are documented here.

Criteria (the papers state claims in words; these make them decidable, and every claim row
shows the numbers so a reader can apply another threshold):

* a path is *roughly straight* when its largest deviation from the chord is below
  ``PATH_REL`` (3 %) of the chord length and *curved* otherwise; two paths of one movement
  are *close* (the same, slightly different) when their geometric distance is below the
  same fraction of the chord;
* *similar* speed profiles have the same number of peaks and peak speeds within
  ``SIMILAR_REL`` (10 %);
* a speed profile is *single-peaked (bell-shaped)* or *double-peaked* by the prominence rule
  of :func:`mtc_planner.core.metrics.speed_peaks` (2 % of the peak speed);
* *roughly 0.5* (the isochrony of Flash & Hogan Fig. 10A) is within ``ISOCHRONY_TOL`` (0.1);
* a curvature peak *coincides* with a speed valley within ``TIMING_TOL`` (5 %) of the
  movement time; curvature is searched where the speed exceeds ``CURVATURE_MIN_SPEED``
  (10 %) of its peak, since near rest any small turn has a large curvature;
* Fig. 9's optimum is *almost perfectly realised* when the iterate's hand is within
  ``FIG9_REL`` (2 %) of the movement amplitude of the optimum at every time.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math
import time
from typing import Callable, Optional
import warnings

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.spatial import cKDTree

from mtc_planner.core.arm import Arm, ArmParams
from mtc_planner.core.double_step import DOUBLE_STEP, run_double_step, STRATEGIES
from mtc_planner.core.metrics import (chord_deviation, chord_geometry, curvature, hand_speed,
                                      number_of_speed_peaks, speed_peaks, via_time_ratio)
from mtc_planner.core.minjerk import minimum_jerk, MinJerkResult, optimal_via_time
from mtc_planner.core.planner import plan
from mtc_planner.core.problem import MovementProblem
from mtc_planner.core.targets import MOVEMENTS, Movement, TARGETS, VIA_OFFSET

__all__ = ['Claim', 'Curve', 'Comparison', 'Table', 'FigureResult', 'Settings',
           'Reproduction', 'FIGURES', 'TC', 'MJ', 'UNO', 'FLASH_HOGAN', 'FLASH_HENIS',
           'HOFF_ARBIB', 'THIS_PROJECT', 'PAPERS', 'HANDOVER_ATOL', 'FH_MOVEMENTS',
           'SWEEP_CHORDS', 'PATH_REL', 'SIMILAR_REL', 'ISOCHRONY_TOL', 'TIMING_TOL',
           'CURVATURE_MIN_SPEED', 'FIG9_REL', 'VMAX_CONSTANT', 'curve_of', 'path_distance',
           'bulge_from_shoulder', 'mirror_points', 'speed_valley', 'curvature_peak',
           'relative_deviation', 'spring_force_range', 'sweep_point', 'series_switch']

TC = 'min-torque-change'
MJ = 'min-jerk'
UNO = 'Uno et al. 1989'
FLASH_HOGAN = 'Flash & Hogan 1985'
FLASH_HENIS = 'Flash & Henis 1991'
HOFF_ARBIB = 'Hoff & Arbib 1993'
THIS_PROJECT = 'this project'
# Every source a claim names (the last: observations of this project's own experiments).
PAPERS = (UNO, FLASH_HOGAN, FLASH_HENIS, HOFF_ARBIB, THIS_PROJECT)
MODEL_NAMES = {TC: 'torque change', MJ: 'minimum jerk'}

# ----------------------------------------------------------------------------- criteria
PATH_REL = 0.03
SIMILAR_REL = 0.10
ISOCHRONY_TOL = 0.1
TIMING_TOL = 0.05
CURVATURE_MIN_SPEED = 0.1
FIG9_REL = 0.02
# Paths that the minimum-jerk model makes identical, and speed profiles it makes equal, agree
# to round-off; this bound (m, or m/s) separates round-off from a real difference.
IDENTICAL_ATOL = 1e-6
# A hand-over is continuous when position (m), velocity (m/s), acceleration (m/s^2) and
# torque (N m) jump by less than this at it (round-off of the state hand-over).
HANDOVER_ATOL = 1e-9
# Two torque-change paths are "not symmetric" when they differ by more than this, m.
ASYMMETRY_ATOL = 1e-3
# Fig. 6: the paper's spring force range along the path, N, and the tolerance used, N.
SPRING_FORCE_PAPER = (3.3, 10.4)
SPRING_FORCE_TOL = 1.0
# Flash & Hogan: V_max = C A / t with C = 15/8 for minimum-jerk point-to-point movements, and
# their measured C over 30 movements (mean, standard deviation).
VMAX_CONSTANT = 1.875
VMAX_MEASURED = (1.805, 0.153)
# Table 1 text: trajectories "basically the same" for b_i from 0.02 to 0.2 kg m^2/s.
VISCOSITY_RANGE = (0.02, 0.2)
# Fig. 9: slowdown factor, iterations shown, and the iteration limit of the convergence runs.
FIG9_GAMMA = 0.4
FIG9_ITERATIONS = 10
SHOOTING_MAXITER = 200
# Seed of the random point-to-point movements of the V_max relation.
VMAX_SEED = 1985
# Sampling period of every plan, s (the project's 1 kHz rate).
DT = 1e-3

# ----------------------------------------------------------------------------- movements
# Flash & Hogan print no coordinates either; their movements are placed on the target grid of
# targets.py (minimum-jerk trajectories do not depend on where, only the torque-change
# comparison does).
#   Fig. 1A: a point-to-point movement T4 -> T3 across the grid (0.29 m, oblique), 0.6 s like
#            the point-to-point movements of targets.py.
#   Fig. 1B: a curved movement T4 -> T6 (0.25 m, lateral) through a via point 35 % of the way
#            along the chord (d1 < d2, so the second speed peak is the higher one) and
#            d3 = 0.15 m (0.6 chords) away from the body, far enough for two speed peaks;
#            1.0 s like the via-point movements of targets.py.
#   Fig. 11: the Fig. 1B movement at Flash & Hogan's two durations, 1.1 s and 0.85 s.
_FH_VIA_FRACTION = 0.35
_FH_VIA_D3 = 0.15    # m
_T4, _T6 = np.array(TARGETS['T4']), np.array(TARGETS['T6'])
_FH_VIA = tuple(float(x) for x in _T4 + _FH_VIA_FRACTION * (_T6 - _T4) + (0.0, _FH_VIA_D3))
FH_MOVEMENTS = {
    'fh1a': Movement(name='fh1a', figure='F&H 1A', start=TARGETS['T4'], goal=TARGETS['T3'],
                     duration=0.6, description='point-to-point movement T4 -> T3'),
    'fh1b': Movement(name='fh1b', figure='F&H 1B', start=TARGETS['T4'], goal=TARGETS['T6'],
                     duration=1.0, via=(_FH_VIA,),
                     description='curved movement T4 -> T6 through a via point'),
    'fh11_slow': Movement(name='fh11_slow', figure='F&H 11A', start=TARGETS['T4'],
                          goal=TARGETS['T6'], duration=1.1, via=(_FH_VIA,),
                          description='the Fig. 1B movement in 1.1 s'),
    'fh11_fast': Movement(name='fh11_fast', figure='F&H 11B', start=TARGETS['T4'],
                          goal=TARGETS['T6'], duration=0.85, via=(_FH_VIA,),
                          description='the Fig. 1B movement in 0.85 s'),
}
"""The Flash & Hogan (1985) movements, by name (coordinates in m, durations in s)."""

# The open question of Uno et al. (Fig. 5 text): where does the speed profile switch from one
# to two peaks as the via point moves away from the chord? Via points on the perpendicular
# bisector of the chord, on the side away from the body ('far', the side of P1) and towards it
# ('near', the side of P2), for the Fig. 5 chord T3 T5 and the lateral chord T4 T6.
SWEEP_CHORDS = {'T3-T5': ('T3', 'T5'), 'T4-T6': ('T4', 'T6')}
SWEEP_SIDES = ('far', 'near')
SWEEP_DURATION = MOVEMENTS['fig5b'].duration
# Vertical-plane payloads compared with the unloaded Fig. 7-a path, kg.
_PAYLOADS_FULL = (0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5)
_PAYLOADS_QUICK = (0.1, 0.3)


@dataclass(frozen=True)
class Settings:
    """
    Grid sizes of a reproduction run.

    Parameters
    ----------
    quick : bool
        Reduced grids (for tests): fewer sweep offsets, bisection steps, random movements.
    sweep_max_offset : float
        Largest via-point distance from the chord in the sweep, m.
    sweep_points : int
        Offsets on the sweep grid, from 0 to ``sweep_max_offset``.
    sweep_bisections : int
        Bisection steps refining each switch offset between two grid points.
    vmax_movements : int
        Random point-to-point movements of the V_max relation.
    fig10_points : int
        d1 / (d1 + d2) values of the minimum-jerk curves of Flash & Hogan Fig. 10A.
    fig10_tc_points : int
        d1 / (d1 + d2) values planned with the torque-change model in Fig. 10A.
    payloads : tuple of float
        Payloads compared with the unloaded Fig. 7-a movement, kg.
    newton_all : bool
        Run the plain (gamma = 1) and slowed-down Newton-like scheme on every point-to-point
        movement (False: Fig. 9's and Fig. 4's only).

    """

    quick: bool = False
    sweep_max_offset: float = 0.18
    sweep_points: int = 37
    sweep_bisections: int = 10
    vmax_movements: int = 20
    fig10_points: int = 49
    fig10_tc_points: int = 9
    payloads: tuple = _PAYLOADS_FULL
    newton_all: bool = True

    @classmethod
    def reduced(cls) -> 'Settings':
        """Return the reduced grids of ``--quick``."""
        return cls(quick=True, sweep_points=7, sweep_bisections=4, vmax_movements=5,
                   fig10_points=11, fig10_tc_points=3, payloads=_PAYLOADS_QUICK,
                   newton_all=False)

    def to_dict(self) -> dict:
        """Return the settings as JSON-ready values."""
        return {'quick': self.quick, 'sweep_max_offset_m': self.sweep_max_offset,
                'sweep_points': self.sweep_points, 'sweep_bisections': self.sweep_bisections,
                'vmax_movements': self.vmax_movements, 'fig10_points': self.fig10_points,
                'fig10_tc_points': self.fig10_tc_points, 'payloads_kg': list(self.payloads),
                'newton_all': self.newton_all}


# ----------------------------------------------------------------------------- records
@dataclass(frozen=True)
class Claim:
    """
    One claim of a paper with the numbers that decide it here.

    Attributes
    ----------
    paper : str
        ``UNO`` or ``FLASH_HOGAN``.
    figure : str
        The figure (or text passage) the claim belongs to, e.g. 'Fig. 5'.
    claim : str
        The claim, paraphrased, with the criterion applied.
    numbers : dict
        The measured numbers (SI units or as named: '_mm', '_rel', '_s').
    holds : bool
        Whether the numbers satisfy the criterion.
    note : str
        Where the claim does hold when it does not here (or other context), from the numbers.

    """

    paper: str
    figure: str
    claim: str
    numbers: dict
    holds: bool
    note: str = ''

    def __post_init__(self):
        """Store ``holds`` as a plain bool (numpy comparisons give numpy booleans)."""
        object.__setattr__(self, 'holds', bool(self.holds))

    def to_dict(self) -> dict:
        """Return the claim as JSON-ready values."""
        return {'paper': self.paper, 'figure': self.figure, 'claim': self.claim,
                'numbers': jsonable(self.numbers), 'holds': self.holds, 'note': self.note}


@dataclass(frozen=True, eq=False)
class Curve:
    """
    A planned movement of one model, sampled.

    Attributes
    ----------
    model : str
        ``TC`` or ``MJ``.
    t : ndarray, shape (N,)
        Sample times, s.
    position, velocity, acceleration : ndarray, shape (N, 2)
        Hand samples, m, m/s, m/s^2.
    cost_torque_change : float
        C_T, N^2 m^2 / s.
    cost_jerk : float
        C_J, m^2 / s^5.
    via_times : ndarray, shape (m,)
        Via-point passage times, s.
    converged : bool
        Whether the planner converged.
    message : str
        The planner's message.

    """

    model: str
    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    cost_torque_change: float
    cost_jerk: float
    via_times: np.ndarray
    converged: bool
    message: str

    @property
    def duration(self) -> float:
        """Movement time, s."""
        return float(self.t[-1] - self.t[0])

    @property
    def speed(self) -> np.ndarray:
        """Hand speed, m/s, shape (N,)."""
        return hand_speed(self.velocity)

    @property
    def curvature(self) -> np.ndarray:
        """Signed path curvature, 1/m, shape (N,) (NaN at rest)."""
        return curvature(self.velocity, self.acceleration)

    @property
    def chord_length(self) -> float:
        """Distance from the first to the last hand sample, m."""
        return float(np.hypot(*(self.position[-1] - self.position[0])))

    def at(self, s, nu: int = 0) -> np.ndarray:
        """
        Interpolate the hand at normalised times (cubic spline, error O(dt^4)).

        Parameters
        ----------
        s : array_like, shape (M,)
            Normalised times t / T in [0, 1].
        nu : {0, 1}
            0 position (m), 1 velocity (m/s).

        Returns
        -------
        ndarray, shape (M, 2)

        """
        data = self.position if nu == 0 else self.velocity
        spline = CubicSpline((self.t - self.t[0]) / self.duration, data, axis=0)
        return spline(np.asarray(s, dtype=float))


def curve_of(result) -> Curve:
    """
    Return the :class:`Curve` of a planner result (torque-change or minimum-jerk).

    Parameters
    ----------
    result : TorqueChangeResult or MinJerkPlan
        From :func:`mtc_planner.core.planner.plan`.

    Returns
    -------
    Curve

    """
    t = np.asarray(result.t, dtype=float)
    if result.model == MJ:
        acc = result.spline(t, 2)
    else:
        acc = result.problem.arm.hand_acceleration(result.joint_positions,
                                                   result.joint_velocities,
                                                   result.joint_accelerations)
    return Curve(model=result.model, t=t, position=np.asarray(result.hand, dtype=float),
                 velocity=np.asarray(result.hand_velocity, dtype=float),
                 acceleration=np.asarray(acc, dtype=float),
                 cost_torque_change=float(result.cost_torque_change),
                 cost_jerk=float(result.cost_jerk),
                 via_times=np.asarray(result.via_times, dtype=float),
                 converged=bool(result.success), message=str(result.message))


@dataclass(frozen=True, eq=False)
class Comparison:
    """
    One movement planned by both models.

    Attributes
    ----------
    name : str
        Key (e.g. 'fig5b').
    label : str
        Readable description, e.g. 'T3 -> P1 -> T5'.
    problem : MovementProblem
        The problem both models solved.
    tc, mj : Curve
        Torque-change and minimum-jerk plans.
    spring : tuple or None
        (stiffness N/m, anchor (2,) m) of a hand spring, or None.

    """

    name: str
    label: str
    problem: MovementProblem
    tc: Curve
    mj: Curve
    spring: Optional[tuple] = None

    def curve(self, model: str) -> Curve:
        """Return the curve of ``model`` (``TC`` or ``MJ``)."""
        return self.tc if model == TC else self.mj

    def row(self, model: str) -> dict:
        """Return the standard table row of ``model``'s plan."""
        c = self.curve(model)
        speed = c.speed
        row = {'movement': self.label, 'model': MODEL_NAMES[model],
               'cost_torque_change': c.cost_torque_change, 'cost_jerk': c.cost_jerk,
               'peak_speed': float(speed.max()),
               'speed_peaks': number_of_speed_peaks(speed),
               'chord_deviation_mm': 1e3 * chord_deviation(c.position),
               'via_times_s': [float(x) for x in c.via_times],
               'via_time_ratio': [float(x) / c.duration for x in c.via_times],
               'converged': c.converged}
        if self.spring is not None:
            row['spring_force_N'] = list(spring_force_range(c.position, *self.spring))
        return row


STANDARD_COLUMNS = (
    ('movement', 'movement'), ('model', 'model'),
    ('cost_torque_change', 'C_T (N^2 m^2/s)'), ('cost_jerk', 'C_J (m^2/s^5)'),
    ('peak_speed', 'peak speed (m/s)'), ('speed_peaks', 'speed peaks'),
    ('chord_deviation_mm', 'max chord deviation (mm)'), ('via_times_s', 'via time (s)'),
    ('via_time_ratio', 't1/(t1+t2)'), ('spring_force_N', 'spring force min, max (N)'),
    ('converged', 'converged'))


@dataclass(eq=False)
class Table:
    """
    A figure's table: ``columns`` as (key, header) pairs and ``rows`` as dicts.

    Rows may lack keys of some columns (left empty when rendered).
    """

    columns: list
    rows: list = field(default_factory=list)

    def to_dict(self) -> dict:
        """Return the table as JSON-ready values, keeping only columns some row fills."""
        cols = [(k, h) for k, h in self.columns if any(k in r for r in self.rows)]
        return {'columns': [list(c) for c in cols], 'rows': jsonable(self.rows)}


@dataclass(eq=False)
class FigureResult:
    """
    One reproduced figure.

    Attributes
    ----------
    key : str
        Key in :data:`FIGURES` (also the PNG's file stem).
    paper, figure, title : str
        Source paper, figure label and a one-line title.
    comparisons : dict of str to Comparison
        Movements planned by both models.
    data : dict
        Figure-specific arrays for drawing (documented by each figure function).
    table : Table
    claims : list of Claim
    seconds : float
        Wall time of the computation, s.
    remark : str
        A sentence summarising the figure's numbers (e.g. the sweep's answer), or ''.

    """

    key: str
    paper: str
    figure: str
    title: str
    comparisons: dict
    data: dict
    table: Table
    claims: list
    seconds: float = 0.0
    remark: str = ''


def jsonable(value):
    """Return ``value`` with numpy types as Python ones and non-finite floats as None."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


# ----------------------------------------------------------------------------- geometry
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


def curvature_peak(curve: Curve) -> dict:
    """
    Return the largest |curvature| where the hand moves, and its time.

    Returns
    -------
    dict
        ``time`` s and ``curvature`` 1/m (absolute), searched where the speed is at least
        ``CURVATURE_MIN_SPEED`` of its peak.

    """
    speed, curv = curve.speed, np.abs(curve.curvature)
    curv = np.where(speed >= CURVATURE_MIN_SPEED * speed.max(), curv, np.nan)
    if not np.isfinite(curv).any():
        return {'time': float('nan'), 'curvature': float('nan')}
    k = int(np.nanargmax(curv))
    return {'time': float(curve.t[k]), 'curvature': float(curv[k])}


def spring_force_range(position, stiffness, anchor) -> tuple:
    """Return (min, max) of the spring force magnitude k |p - anchor| along a path, N."""
    d = np.hypot(*(np.asarray(position, dtype=float) - np.asarray(anchor, dtype=float)).T)
    return float(stiffness * d.min()), float(stiffness * d.max())


def _min_jerk_curve(res: MinJerkResult) -> Curve:
    """Return the :class:`Curve` of a sampled minimum-jerk plan (C_T unknown: NaN)."""
    return Curve(model=MJ, t=res.t, position=res.position, velocity=res.velocity,
                 acceleration=res.acceleration, cost_torque_change=float('nan'),
                 cost_jerk=float(res.cost), via_times=np.asarray(res.via_times),
                 converged=bool(res.success), message=str(res.message))


def _chord_frame(chord: str):
    """Return (start, goal, midpoint, unit normal away from the body) of a sweep chord."""
    a, b = (np.array(TARGETS[k]) for k in SWEEP_CHORDS[chord])
    mid = 0.5 * (a + b)
    n = np.array([-(b - a)[1], (b - a)[0]]) / np.linalg.norm(b - a)
    # The shoulder (origin) is on the body side: point the normal away from it.
    if n @ (-mid) > 0.0:
        n = -n
    return a, b, mid, n


def _quiet(fun, *args, **kwargs):
    """Call a planner, recording non-convergence in its result rather than as a warning."""
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)
        return fun(*args, **kwargs)


def sweep_point(chord: str, side: str, offset: float, model: str,
                duration: float = SWEEP_DURATION) -> dict:
    """
    Plan one via-point movement of the sweep and measure its speed profile.

    Parameters
    ----------
    chord : str
        Key of :data:`SWEEP_CHORDS`.
    side : {'far', 'near'}
        Via point away from the body (P1's side) or towards it (P2's side).
    offset : float
        Distance of the via point from the chord, on the chord's perpendicular bisector, m.
    model : str
        ``TC`` or ``MJ``.
    duration : float
        Movement time, s.

    Returns
    -------
    dict
        ``offset`` m, ``peaks`` (count), ``depth`` (valley depth, 0 with one peak),
        ``curvature`` (1/m, largest where the hand moves), ``valley_curvature`` (|curvature|
        at the speed valley, 1/m, NaN with one peak), ``timing`` (|t_curvature peak -
        t_valley| / T, NaN with one peak), ``via_time_ratio`` and ``converged``.

    """
    if side not in SWEEP_SIDES:
        raise ValueError(f'side must be one of {SWEEP_SIDES}, got {side!r}')
    a, b, mid, n = _chord_frame(chord)
    via = mid + (offset if side == 'far' else -offset) * n
    if model == MJ:
        # The speed profile needs no joint-space mapping: plan the hand path directly.
        curve = _min_jerk_curve(minimum_jerk(a, b, duration, via=via, dt=DT))
    else:
        problem = MovementProblem(arm=Arm(), duration=duration, start=a, goal=b, via=via,
                                  dt=DT)
        curve = curve_of(_quiet(plan, problem, model=model))
    valley = speed_valley(curve.t, curve.speed)
    cpk = curvature_peak(curve)
    timing = float('nan') if valley is None else abs(cpk['time'] - valley['time']) / duration
    at_valley = float('nan')
    if valley is not None:
        k = int(np.argmin(np.abs(curve.t - valley['time'])))
        at_valley = float(abs(curve.curvature[k]))
    return {'offset': float(offset), 'peaks': number_of_speed_peaks(curve.speed),
            'depth': 0.0 if valley is None else valley['depth'],
            'curvature': cpk['curvature'], 'valley_curvature': at_valley, 'timing': timing,
            'via_time_ratio': float(curve.via_times[0]) / duration,
            'converged': curve.converged}


def series_switch(points, refine: Optional[Callable] = None, steps: int = 0):
    """
    Return the offset where a sweep series first has two or more speed peaks, m.

    Parameters
    ----------
    points : list of dict
        :func:`sweep_point` results on an increasing offset grid.
    refine : callable, optional
        ``refine(offset) -> peaks``; when given, the switch is bisected ``steps`` times
        between the last one-peak and the first two-peak grid offsets.
    steps : int
        Bisection steps.

    Returns
    -------
    float or None
        The offset (the upper end of the final bracket), or None if the series never has two
        peaks.

    """
    first = next((k for k, p in enumerate(points) if p['peaks'] >= 2), None)
    if first is None:
        return None
    hi = points[first]['offset']
    if first == 0 or refine is None:
        return hi
    lo = points[first - 1]['offset']
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        if refine(mid) >= 2:
            hi = mid
        else:
            lo = mid
    return hi


# ----------------------------------------------------------------------------- the run
class Reproduction:
    """
    The computations behind every figure, memoised so figures can share movements.

    Parameters
    ----------
    settings : Settings, optional
        Grid sizes (full run by default).
    on_step : callable, optional
        ``on_step(label, done, total)``, called while a sweep advances (progress bars).

    """

    def __init__(self, settings: Optional[Settings] = None,
                 on_step: Optional[Callable] = None):
        """Store the settings; nothing is computed until a figure is asked for."""
        self.settings = Settings() if settings is None else settings
        self.on_step = on_step
        self._comparisons = {}
        self._figures = {}

    # ------------------------------------------------------------------ shared movements
    def compare(self, name: str, mv: Movement, label: str, params=None) -> Comparison:
        """Return ``mv`` planned by both models (memoised by ``name``)."""
        if name not in self._comparisons:
            arm = mv.arm(params)
            problem = MovementProblem(arm=arm, duration=mv.duration, start=mv.start,
                                      goal=mv.goal, via=mv.via_array, elbow=mv.elbow, dt=DT)
            tc = curve_of(_quiet(plan, problem, model=TC))
            mj = curve_of(_quiet(plan, problem, model=MJ))
            spring = None
            if mv.spring_stiffness:
                spring = (mv.spring_stiffness, np.array(mv.spring_anchor))
            self._comparisons[name] = Comparison(name, label, problem, tc, mj, spring)
        return self._comparisons[name]

    def movement(self, name: str, label: str) -> Comparison:
        """Return a movement of targets.py or :data:`FH_MOVEMENTS` planned by both models."""
        mv = FH_MOVEMENTS[name] if name in FH_MOVEMENTS else MOVEMENTS[name]
        return self.compare(name, mv, label)

    def figure(self, key: str) -> FigureResult:
        """Return the figure ``key`` of :data:`FIGURES`, computing it on first use."""
        if key not in FIGURES:
            raise ValueError(f'unknown figure {key!r}; known: {list(FIGURES)}')
        if key not in self._figures:
            t0 = time.perf_counter()
            fig = FIGURES[key][1](self)
            fig.seconds = time.perf_counter() - t0
            self._figures[key] = fig
        return self._figures[key]

    def run(self, on_figure: Optional[Callable] = None) -> list:
        """
        Compute every figure in :data:`FIGURES` order.

        Parameters
        ----------
        on_figure : callable, optional
            ``on_figure(index, total, FigureResult)`` after each figure.

        Returns
        -------
        list of FigureResult

        """
        out = []
        for k, key in enumerate(FIGURES):
            out.append(self.figure(key))
            if on_figure is not None:
                on_figure(k + 1, len(FIGURES), out[-1])
        return out

    def summary(self, files: Optional[dict] = None, wall_time: Optional[float] = None) -> dict:
        """
        Return the JSON-ready summary of the figures computed so far.

        Parameters
        ----------
        files : dict, optional
            Figure key to PNG file name.
        wall_time : float, optional
            Wall time of the whole run, s.

        Returns
        -------
        dict
            ``settings``, ``criteria``, ``claims`` (each key of its figure, paper, figure,
            claim, numbers, holds, note), ``claims_hold``, ``claims_total``, ``figures`` (key
            to paper, figure, title, file, seconds, table), ``targets``, ``movements`` and
            ``wall_time_s``.

        """
        figs = [self._figures[k] for k in FIGURES if k in self._figures]
        claims = [{'key': f.key, **c.to_dict()} for f in figs for c in f.claims]
        return {
            'settings': self.settings.to_dict(),
            'criteria': {'path_rel': PATH_REL, 'similar_rel': SIMILAR_REL,
                         'isochrony_tol': ISOCHRONY_TOL, 'timing_tol': TIMING_TOL,
                         'curvature_min_speed': CURVATURE_MIN_SPEED, 'fig9_rel': FIG9_REL,
                         'identical_atol_m': IDENTICAL_ATOL,
                         'asymmetry_atol_m': ASYMMETRY_ATOL,
                         'spring_force_tol_N': SPRING_FORCE_TOL,
                         'speed_peak_rel_prominence': 0.02},
            'claims': claims,
            'claims_hold': sum(c['holds'] for c in claims),
            'claims_total': len(claims),
            'figures': {f.key: {'paper': f.paper, 'figure': f.figure, 'title': f.title,
                                'file': (files or {}).get(f.key), 'seconds': f.seconds,
                                'remark': f.remark, 'table': f.table.to_dict()}
                        for f in figs},
            'targets': {k: list(v) for k, v in TARGETS.items()},
            'movements': {name: _movement_dict(mv) for name, mv in
                          list(MOVEMENTS.items()) + list(FH_MOVEMENTS.items())},
            'wall_time_s': wall_time,
        }


def _movement_dict(mv: Movement) -> dict:
    """Return a movement's definition as JSON-ready values (m, s, N/m, kg)."""
    out = {'start': list(mv.start), 'goal': list(mv.goal), 'duration_s': mv.duration,
           'via': [list(v) for v in mv.via], 'description': mv.description}
    if mv.gravity != (0.0, 0.0):
        out['gravity'] = list(mv.gravity)
    if mv.spring_stiffness:
        out['spring'] = {'stiffness': mv.spring_stiffness, 'anchor': list(mv.spring_anchor)}
    if mv.payload_mass:
        out['payload_kg'] = mv.payload_mass
    return out


def _standard_table(comparisons) -> Table:
    """Return the standard two-rows-per-movement table of ``comparisons``."""
    return Table(list(STANDARD_COLUMNS),
                 [c.row(m) for c in comparisons for m in (TC, MJ)])


# ----------------------------------------------------------------------------- Uno et al.
_FIG3 = (('fig3b', 'T3 -> T6'), ('fig3c', 'T2 -> T6'), ('fig3d', 'T1 -> T3'),
         ('fig3e', 'T4 -> T1'), ('fig3f', 'T4 -> T6'))


def _uno_fig3(rep: Reproduction) -> FigureResult:
    """Compute Fig. 3A: five free movements in front of the body."""
    comps = [rep.movement(n, lab) for n, lab in _FIG3]
    rel = {c.label: relative_deviation(c.tc.position) for c in comps}
    peaks = {c.label: number_of_speed_peaks(c.tc.speed) for c in comps}
    t2t6 = comps[1]
    bulge = bulge_from_shoulder(t2t6.tc.position)
    gap = {c.label: path_distance(c.tc.position, c.mj.position) / c.tc.chord_length
           for c in comps}
    vpk = {c.label: float(c.tc.speed.max() / c.mj.speed.max() - 1.0) for c in comps}
    claims = [
        Claim(UNO, 'Fig. 3', 'Torque-change paths between targets in front of the body are '
              f'roughly straight (|max chord deviation| < {PATH_REL:.0%} of the chord).',
              {'deviation_rel': rel, 'max_deviation_rel': max(rel.values())},
              holds=max(rel.values()) < PATH_REL),
        Claim(UNO, 'Fig. 3', 'The torque-change path T2 -> T6 is slightly convex (bulges '
              'away from the shoulder, yet roughly straight).',
              {'bulge_from_shoulder_mm': 1e3 * bulge, 'deviation_rel': rel[t2t6.label]},
              holds=(bulge > 0.0) and rel[t2t6.label] < PATH_REL),
        Claim(UNO, 'Fig. 3', 'Torque-change speed profiles are single-peaked and bell-shaped.',
              {'speed_peaks': peaks}, holds=all(v == 1 for v in peaks.values())),
        Claim(UNO, 'Fig. 3', 'These trajectories coincide with the minimum-jerk model\'s '
              f'(paths within {PATH_REL:.0%} of the chord, peak speeds within '
              f'{SIMILAR_REL:.0%}).',
              {'path_distance_rel': gap, 'peak_speed_diff_rel': vpk},
              holds=max(gap.values()) < PATH_REL
              and max(abs(v) for v in vpk.values()) < SIMILAR_REL),
    ]
    return FigureResult('uno_fig3', UNO, 'Fig. 3', 'Free movements in front of the body',
                        {c.name: c for c in comps}, {}, _standard_table(comps), claims)


def _uno_fig4(rep: Reproduction) -> FigureResult:
    """Compute Fig. 4A (the large movement from the stretched arm) and Table 1's viscosity."""
    c = rep.movement('fig4', 'T7 -> T8')
    fig3 = rep.figure('uno_fig3')
    rel_tc, rel_mj = relative_deviation(c.tc.position), relative_deviation(c.mj.position)
    bulge = bulge_from_shoulder(c.tc.position)
    pk_tc, pk_mj = number_of_speed_peaks(c.tc.speed), number_of_speed_peaks(c.mj.speed)
    vdiff = float(c.tc.speed.max() / c.mj.speed.max() - 1.0)
    rel3 = max(relative_deviation(x.tc.position) for x in fig3.comparisons.values())
    claims = [
        Claim(UNO, 'Fig. 4', 'The torque-change path T7 -> T8 is a gently convex curve '
              f'(bulges away from the shoulder by >= {PATH_REL:.0%} of the chord); the '
              'minimum-jerk path is straight.',
              {'bulge_from_shoulder_mm': 1e3 * bulge, 'deviation_rel_tc': rel_tc,
               'deviation_rel_mj': rel_mj},
              holds=bulge > 0.0 and rel_tc >= PATH_REL and rel_mj < PATH_REL),
        Claim(UNO, 'Fig. 4', 'The two models\' speed profiles are similar (same number of '
              f'peaks, peak speeds within {SIMILAR_REL:.0%}).',
              {'speed_peaks_tc': pk_tc, 'speed_peaks_mj': pk_mj,
               'peak_speed_tc': float(c.tc.speed.max()),
               'peak_speed_mj': float(c.mj.speed.max()), 'peak_speed_diff_rel': vdiff},
              holds=pk_tc == pk_mj and abs(vdiff) < SIMILAR_REL),
        Claim(UNO, 'Figs. 3, 4', 'The torque-change path shape depends on the region of the '
              'workspace: the large movement from the workspace boundary is more curved than '
              'any movement in front of the body.',
              {'deviation_rel_fig4': rel_tc, 'max_deviation_rel_fig3': rel3},
              holds=rel_tc > rel3),
    ]
    claims.append(_viscosity_claim(rep, fig3, c))
    return FigureResult('uno_fig4', UNO, 'Fig. 4', 'Large movement from the arm stretched '
                        'sideways to the front', {c.name: c}, {}, _standard_table([c]),
                        claims)


def _viscosity_claim(rep: Reproduction, fig3: FigureResult, fig4: Comparison) -> Claim:
    """Check Table 1's text: trajectories basically the same for b_i in 0.02..0.2 kg m^2/s."""
    base = list(fig3.comparisons.values()) + [fig4]
    worst, peaks_same = {}, True
    for b in VISCOSITY_RANGE:
        params = replace(ArmParams.uno1989(), viscosity=np.full(2, b))
        for c in base:
            mv = MOVEMENTS[c.name]
            other = rep.compare(f'{c.name}_b{b}', mv, c.label, params=params)
            d = path_distance(other.tc.position, c.tc.position) / c.tc.chord_length
            key = c.label
            worst[key] = max(worst.get(key, 0.0), d)
            peaks_same &= (number_of_speed_peaks(other.tc.speed)
                           == number_of_speed_peaks(c.tc.speed))
    return Claim(UNO, 'Table 1', 'Torque-change trajectories are basically the same for '
                 f'b_i from {VISCOSITY_RANGE[0]} to {VISCOSITY_RANGE[1]} kg m^2/s (paths within '
                 f'{PATH_REL:.0%} of the chord of the b_i = 0.08 path, same number of speed '
                 'peaks; Fig. 3 and 4 movements).',
                 {'path_distance_rel': worst, 'same_speed_peaks': peaks_same},
                 holds=max(worst.values()) < PATH_REL and peaks_same)


def _uno_fig5(rep: Reproduction) -> FigureResult:
    """Compute Fig. 5A: via points P1 and P2, mirror images about T3 T5."""
    p1, p2 = rep.movement('fig5b', 'T3 -> P1 -> T5'), rep.movement('fig5c', 'T3 -> P2 -> T5')
    t3, t5 = TARGETS['T3'], TARGETS['T5']
    mj_path = path_distance(p1.mj.position, mirror_points(p2.mj.position, t3, t5))
    mj_speed = float(np.max(np.abs(p1.mj.speed - p2.mj.speed)))
    b1, b2 = bulge_from_shoulder(p1.tc.position), bulge_from_shoulder(p2.tc.position)
    pk1, pk2 = number_of_speed_peaks(p1.tc.speed), number_of_speed_peaks(p2.tc.speed)
    asym = path_distance(p1.tc.position, mirror_points(p2.tc.position, t3, t5))
    sweep = rep.figure('sweep')
    ranges = sweep.data['contrast']
    note = '; '.join(
        f'chord {ch}: far side splits at {1e3 * r["far_switch"]:.1f} mm, near side at '
        f'{1e3 * r["near_switch"]:.1f} mm, so ' + (
            f'it holds for offsets {1e3 * r["near_switch"]:.1f}-{1e3 * r["far_switch"]:.1f} mm'
            if r['holds'] else 'no offset shows it (the order is reversed)')
        for ch, r in ranges.items() if r['far_switch'] is not None
        and r['near_switch'] is not None)
    claims = [
        Claim(UNO, 'Fig. 5', 'The minimum-jerk model predicts identical paths (up to the '
              'mirror image) and identical speed profiles through P1 and P2.',
              {'mirrored_path_distance_m': mj_path, 'max_speed_difference_m_s': mj_speed},
              holds=mj_path < IDENTICAL_ATOL and mj_speed < IDENTICAL_ATOL),
        Claim(UNO, 'Fig. 5', 'The torque-change path through P1 is convex and through P2 '
              'concave (bulging away from / towards the shoulder).',
              {'bulge_from_shoulder_P1_mm': 1e3 * b1, 'bulge_from_shoulder_P2_mm': 1e3 * b2},
              holds=b1 > 0.0 and b2 < 0.0),
        Claim(UNO, 'Fig. 5', 'The torque-change speed profile has one peak through P1 and two '
              f'through P2 (via points {1e3 * VIA_OFFSET:.0f} mm from the chord).',
              {'speed_peaks_P1': pk1, 'speed_peaks_P2': pk2,
               'via_offset_mm': 1e3 * VIA_OFFSET},
              holds=pk1 == 1 and pk2 == 2, note=note),
        Claim(UNO, 'Fig. 5', 'The torque-change convex and concave paths are not symmetric '
              f'about the line T3 T5 (differ by > {1e3 * ASYMMETRY_ATOL:.0f} mm).',
              {'mirrored_path_distance_mm': 1e3 * asym,
               'cost_torque_change_P1': p1.tc.cost_torque_change,
               'cost_torque_change_P2': p2.tc.cost_torque_change},
              holds=asym > ASYMMETRY_ATOL),
    ]
    comps = [p1, p2]
    data = {'curvature_peaks': {c.name: curvature_peak(c.curve(m))
                                for c in comps for m in (TC,)}}
    return FigureResult('uno_fig5', UNO, 'Fig. 5', 'Via points P1 and P2 mirrored about T3 T5',
                        {c.name: c for c in comps}, data, _standard_table(comps), claims)


def _peak_time(c: Curve) -> float:
    """Return the time of the peak speed over the movement time."""
    return float((c.t[int(np.argmax(c.speed))] - c.t[0]) / c.duration)


def _uno_fig6(rep: Reproduction) -> FigureResult:
    """Compute Fig. 6A: T4 -> T6 free and against the spring."""
    free = rep.movement('fig6b', 'T4 -> T6 free')
    spring = rep.movement('fig6c', 'T4 -> T6, 70 N/m spring')
    rel_free, rel_spring = (relative_deviation(c.tc.position) for c in (free, spring))
    lo, hi = spring_force_range(spring.tc.position, *spring.spring)
    lo_mj, hi_mj = spring_force_range(spring.mj.position, *spring.spring)

    def bell_gap(c: Comparison) -> float:
        # Largest difference between the normalised speed profile and the minimum-jerk bell.
        s = np.linspace(0.0, 1.0, 501)
        tn = lambda x: (x.t - x.t[0]) / x.duration   # noqa: E731
        v = np.interp(s, tn(c.tc), c.tc.speed) / c.tc.speed.max()
        w = np.interp(s, tn(c.mj), c.mj.speed) / c.mj.speed.max()
        return float(np.max(np.abs(v - w)))

    gap_free, gap_spring = bell_gap(free), bell_gap(spring)
    mj_same = path_distance(free.mj.position, spring.mj.position)
    claims = [
        Claim(UNO, 'Fig. 6', 'Without the spring the torque-change path is straight and the '
              'speed profile bell-shaped.',
              {'deviation_rel': rel_free, 'speed_peaks': number_of_speed_peaks(free.tc.speed)},
              holds=rel_free < PATH_REL and number_of_speed_peaks(free.tc.speed) == 1),
        Claim(UNO, 'Fig. 6', 'With the 70 N/m spring the torque-change path is curved '
              f'(>= {PATH_REL:.0%} of the chord).',
              {'deviation_rel_spring': rel_spring, 'deviation_rel_free': rel_free,
               'path_distance_free_spring_mm':
               1e3 * path_distance(free.tc.position, spring.tc.position)},
              holds=rel_spring >= PATH_REL),
        Claim(UNO, 'Fig. 6', 'With the spring the speed profile is not necessarily '
              'bell-shaped: it departs from the minimum-jerk bell more than the free '
              'movement\'s does.',
              {'bell_gap_spring': gap_spring, 'bell_gap_free': gap_free,
               'speed_peaks_spring': number_of_speed_peaks(spring.tc.speed),
               'peak_time_rel_spring': _peak_time(spring.tc),
               'peak_time_rel_free': _peak_time(free.tc)},
              holds=gap_spring > gap_free),
        Claim(UNO, 'Fig. 6', f'The spring force along the path ranges from '
              f'{SPRING_FORCE_PAPER[0]} N to {SPRING_FORCE_PAPER[1]} N (within '
              f'{SPRING_FORCE_TOL:.0f} N; the anchor is placed from these numbers).',
              {'force_min_N': lo, 'force_max_N': hi, 'force_min_mj_N': lo_mj,
               'force_max_mj_N': hi_mj},
              holds=abs(lo - SPRING_FORCE_PAPER[0]) <= SPRING_FORCE_TOL
              and abs(hi - SPRING_FORCE_PAPER[1]) <= SPRING_FORCE_TOL),
        Claim(UNO, 'Fig. 6', 'The minimum-jerk model predicts the same straight path with and '
              'without the spring.',
              {'path_distance_m': mj_same, 'deviation_rel': relative_deviation(
                  spring.mj.position)},
              holds=mj_same < IDENTICAL_ATOL
              and relative_deviation(spring.mj.position) < IDENTICAL_ATOL),
    ]
    comps = [free, spring]
    data = {'spring': spring.spring}
    return FigureResult('uno_fig6', UNO, 'Fig. 6', 'T4 -> T6 free and against a 70 N/m spring',
                        {c.name: c for c in comps}, data, _standard_table(comps), claims)


def _uno_fig7(rep: Reproduction) -> FigureResult:
    """Compute Fig. 7 (vertical plane with gravity) and its payload and reversal text."""
    up = rep.movement('fig7a', 'V1 -> V2 (up)')
    down = rep.movement('fig7a_down', 'V2 -> V1 (down)')
    load = rep.movement('fig7a_payload', 'V1 -> V2, 0.3 kg payload')
    fwd = rep.movement('fig7b_forward', 'V3 -> V4 (forward)')
    back = rep.movement('fig7b_backward', 'V4 -> V3 (backward)')
    comps = [up, down, load, fwd, back]
    chord = up.tc.chord_length
    rel = {c.label: relative_deviation(c.tc.position) for c in comps}
    rel_mj = max(relative_deviation(c.mj.position) for c in comps)
    peaks = {c.label: number_of_speed_peaks(c.tc.speed) for c in comps}
    d_dir = path_distance(up.tc.position, down.tc.position) / chord
    d_load = path_distance(up.tc.position, load.tc.position) / chord
    spring_fig = rep.figure('uno_fig6')
    free6, spring6 = spring_fig.comparisons['fig6b'], spring_fig.comparisons['fig6c']
    d_spring = path_distance(free6.tc.position, spring6.tc.position) / free6.tc.chord_length
    # The payload range where the path stays close (the claim's reading of "slightly").
    payload_d = {}
    for m in rep.settings.payloads:
        mv = replace(MOVEMENTS['fig7a_payload'], name=f'fig7a_payload_{m}', payload_mass=m)
        other = rep.compare(mv.name, mv, f'V1 -> V2, {m} kg')
        payload_d[m] = path_distance(up.tc.position, other.tc.position) / chord
    close = [m for m, d in payload_d.items() if d < PATH_REL]
    load_note = (f'the path stays within {PATH_REL:.0%} of the chord for payloads up to '
                 f'{max(close)} kg' if close else
                 f'no payload tried ({min(payload_d)}-{max(payload_d)} kg) keeps the path '
                 f'within {PATH_REL:.0%} of the chord')
    claims = [
        Claim(UNO, 'Fig. 7', 'The minimum-jerk model predicts straight paths with bell-shaped '
              'speed profiles in the vertical plane.',
              {'max_deviation_rel_mj': rel_mj,
               'speed_peaks_mj': [number_of_speed_peaks(c.mj.speed) for c in comps]},
              holds=rel_mj < IDENTICAL_ATOL
              and all(number_of_speed_peaks(c.mj.speed) == 1 for c in comps)),
        Claim(UNO, 'Fig. 7', 'The torque-change model predicts a curved path for the large '
              f'up/down movement (>= {PATH_REL:.0%} of the chord).',
              {'deviation_rel': rel[up.label], 'deviation_mm':
               1e3 * chord_deviation(up.tc.position)},
              holds=rel[up.label] >= PATH_REL),
        Claim(UNO, 'Fig. 7', 'The torque-change model predicts roughly straight paths for the '
              'small front/back movements.',
              {'deviation_rel_forward': rel[fwd.label], 'deviation_rel_backward':
               rel[back.label]},
              holds=rel[fwd.label] < PATH_REL and rel[back.label] < PATH_REL),
        Claim(UNO, 'Fig. 7', 'The torque-change speed profiles are bell-shaped for both '
              'movements.', {'speed_peaks': peaks},
              holds=all(v == 1 for v in peaks.values())),
        Claim(UNO, 'Fig. 7 (text)', 'The downward movement\'s path is close to the upward '
              f'one (within {PATH_REL:.0%} of the chord).',
              {'path_distance_rel': d_dir, 'path_distance_mm': 1e3 * d_dir * chord},
              holds=d_dir < PATH_REL),
        Claim(UNO, 'Fig. 7 (text)', 'With a payload of several hundred grams (0.3 kg) the '
              f'path is only slightly different (within {PATH_REL:.0%} of the chord).',
              {'path_distance_rel': d_load, 'path_distance_mm': 1e3 * d_load * chord,
               'deviation_mm_payload': 1e3 * chord_deviation(load.tc.position),
               'path_distance_rel_by_payload_kg': payload_d},
              holds=d_load < PATH_REL, note=load_note),
        Claim(UNO, 'Fig. 7 (text)', 'Reversing the direction distorts the path less than the '
              'spring of Fig. 6 does (distances relative to each chord).',
              {'reversal_rel': d_dir, 'spring_rel': d_spring}, holds=d_dir < d_spring),
        Claim(UNO, 'Fig. 7 (text)', 'The 0.3 kg payload distorts the path less than the '
              'spring of Fig. 6 does (distances relative to each chord).',
              {'payload_rel': d_load, 'spring_rel': d_spring}, holds=d_load < d_spring),
    ]
    table = _standard_table(comps)
    table.columns.append(('path_distance_to_up_mm', 'distance to the up path (mm)'))
    for m, d in payload_d.items():
        table.rows.append({'movement': f'V1 -> V2, {m} kg payload', 'model': MODEL_NAMES[TC],
                           'path_distance_to_up_mm': 1e3 * d * chord})
    data = {'payload_distance_rel': payload_d}
    return FigureResult('uno_fig7', UNO, 'Fig. 7', 'Vertical plane with gravity',
                        {c.name: c for c in comps}, data, table, claims)


def _shooting(problem: MovementProblem, gamma: float, maxiter: int, record: bool):
    """Run the paper's Newton-like scheme from alpha = 0."""
    return _quiet(plan, problem, model=TC, method='shooting', gamma=gamma, maxiter=maxiter,
                  record_paths=record)


def _uno_fig9(rep: Reproduction) -> FigureResult:
    """Compute Fig. 9: the Newton-like scheme's first ten iterations with gamma = 0.4."""
    opt = rep.movement('fig9', 'T3 -> T6')
    problem = opt.problem
    res = _shooting(problem, FIG9_GAMMA, FIG9_ITERATIONS - 1, record=True)
    amplitude = opt.tc.chord_length
    iters = []
    for k, h in enumerate(res.history[:FIG9_ITERATIONS]):
        s = (h['t'] - h['t'][0]) / (h['t'][-1] - h['t'][0])
        hand = np.asarray(h['hand'])
        ref = opt.tc.at(s)
        iters.append({'iteration': k + 1, 't': np.asarray(h['t']), 'hand': hand,
                      'speed': np.asarray(h['speed']), 'error_norm': h['error_norm'],
                      'scaled_error': h['scaled_error'], 'cost': h['cost'],
                      'distance': float(np.max(np.hypot(*(hand - ref).T)))})
    last = iters[-1]
    # Plain Newton (gamma = 1) and the slowed-down scheme, run to convergence.
    names = [n for n, mv in MOVEMENTS.items() if not mv.via]
    if not rep.settings.newton_all:
        names = ['fig9', 'fig4']
    runs = {}
    for n in names:
        mv = MOVEMENTS[n]
        p = MovementProblem(arm=mv.arm(), duration=mv.duration, start=mv.start, goal=mv.goal,
                            elbow=mv.elbow, dt=DT)
        plain = _shooting(p, 1.0, SHOOTING_MAXITER, record=False)
        slow = _shooting(p, FIG9_GAMMA, SHOOTING_MAXITER, record=False)
        runs[n] = {'plain': plain, 'slow': slow}
    plain9 = runs['fig9']['plain']
    diverged = [n for n, r in runs.items() if not r['plain'].success]
    slow9 = runs['fig9']['slow']
    agree = float(np.max(np.hypot(*(slow9.hand - opt.tc.position).T)))
    div_note = (f'plain Newton from alpha = 0 diverges here for {", ".join(diverged)} '
                f'(of {len(runs)} point-to-point movements tried)' if diverged else
                f'plain Newton converges for all {len(runs)} point-to-point movements tried')
    claims = [
        Claim(UNO, 'Fig. 9', f'With gamma = {FIG9_GAMMA} from alpha = 0 the optimal trajectory '
              f'is almost perfectly realised by the tenth iteration (hand within '
              f'{FIG9_REL:.0%} of the amplitude of the optimum at every time).',
              {'distance_mm': 1e3 * last['distance'], 'distance_rel':
               last['distance'] / amplitude, 'error_norm': last['error_norm'],
               'cost_iteration_10': last['cost'], 'cost_optimum': opt.tc.cost_torque_change},
              holds=last['distance'] / amplitude <= FIG9_REL),
        Claim(UNO, 'Sect. 5', 'With Table 1\'s arm the plain Newton-like iteration (gamma = 1) '
              'diverges from alpha = 0 (for the Fig. 9 movement T3 -> T6).',
              {'status_fig9': int(plain9.status), 'iterations_fig9': int(plain9.nit),
               'diverged': diverged, 'tried': list(runs)},
              holds=not plain9.success, note=div_note),
        Claim(UNO, 'Sect. 5', f'The slowdown factor gamma = {FIG9_GAMMA} makes the iteration '
              'converge from alpha = 0.',
              {'iterations': {n: int(r['slow'].nit) for n, r in runs.items()},
               'converged': {n: bool(r['slow'].success) for n, r in runs.items()}},
              holds=all(r['slow'].success for r in runs.values())),
        Claim(UNO, 'Sect. 5', 'The Newton-like scheme\'s converged trajectory is the '
              'minimum torque-change optimum used for the figures (fast solver): same hand '
              'path to 1 um.',
              {'max_distance_m': agree, 'cost_scheme': float(slow9.cost_torque_change),
               'cost_fast_solver': opt.tc.cost_torque_change},
              holds=slow9.success and agree < IDENTICAL_ATOL),
    ]
    table = Table([('iteration', 'iteration'), ('error_norm', '|E|'),
                   ('scaled_error', 'largest scaled |E|'), ('cost', 'C_T (N^2 m^2/s)'),
                   ('peak_speed', 'peak speed (m/s)'),
                   ('distance_mm', 'max distance to the optimum (mm)')],
                  [{'iteration': it['iteration'], 'error_norm': it['error_norm'],
                    'scaled_error': it['scaled_error'], 'cost': it['cost'],
                    'peak_speed': float(it['speed'].max()),
                    'distance_mm': 1e3 * it['distance']} for it in iters])
    table.rows.append({'iteration': 'optimum', 'cost': opt.tc.cost_torque_change,
                       'peak_speed': float(opt.tc.speed.max()), 'distance_mm': 0.0})
    return FigureResult('uno_fig9', UNO, 'Fig. 9', 'The Newton-like scheme, ten iterations, '
                        f'gamma = {FIG9_GAMMA}', {opt.name: opt}, {'iterations': iters},
                        table, claims)


# ----------------------------------------------------------------------------- Flash & Hogan
def _fh_fig1(rep: Reproduction) -> FigureResult:
    """Compute F&H Fig. 1: a point-to-point and a curved via-point movement."""
    a, b = rep.movement('fh1a', 'T4 -> T3'), rep.movement('fh1b', 'T4 -> via -> T6')
    mj = a.mj
    s = (mj.t - mj.t[0]) / mj.duration
    speed = mj.speed
    t_peak = float(s[int(np.argmax(speed))])
    symmetry = float(np.max(np.abs(speed - speed[::-1])))
    rel = relative_deviation(mj.position)
    valley = speed_valley(b.mj.t, b.mj.speed)
    cpk = curvature_peak(b.mj)
    d1, d2, d3 = chord_geometry(b.problem.hand_start, b.problem.hand_goal, b.problem.via[0])
    timing = float('nan') if valley is None else abs(cpk['time'] - valley['time']) / b.mj.duration
    claims = [
        Claim(FLASH_HOGAN, 'Fig. 1A', 'The minimum-jerk point-to-point path is a straight line '
              'with a bell-shaped, symmetric, unimodal speed profile peaking at t/t_F = 0.5.',
              {'deviation_rel': rel, 'speed_peaks': number_of_speed_peaks(speed),
               'peak_time_rel': t_peak, 'max_asymmetry_m_s': symmetry},
              holds=rel < IDENTICAL_ATOL and number_of_speed_peaks(speed) == 1
              and abs(t_peak - 0.5) <= DT / mj.duration and symmetry < IDENTICAL_ATOL),
        Claim(FLASH_HOGAN, 'Fig. 1B', 'At the point of high curvature the tangential velocity '
              f'is reduced: the curvature peak coincides with the speed valley (within '
              f'{TIMING_TOL:.0%} of the movement time).',
              {'curvature_peak_time_s': cpk['time'],
               'speed_valley_time_s': None if valley is None else valley['time'],
               'timing_rel': timing},
              holds=valley is not None and timing <= TIMING_TOL),
        Claim(FLASH_HOGAN, 'Fig. 1B', 'The velocity peak of the longer chord segment is the '
              'higher one (here d2 > d1: the second peak).',
              {'d1_m': d1, 'd2_m': d2, 'd3_m': d3,
               'peak_speeds_m_s': None if valley is None else valley['peaks']},
              holds=valley is not None and (valley['peaks'][1] > valley['peaks'][0])
              == (d2 > d1)),
    ]
    comps = [a, b]
    return FigureResult('fh_fig1', FLASH_HOGAN, 'Fig. 1', 'Point-to-point and curved '
                        'minimum-jerk movements', {c.name: c for c in comps},
                        {'d': (d1, d2, d3)}, _standard_table(comps), claims)


# d3 / chord of the Fig. 10A minimum-jerk curves, and of the torque-change points.
_FIG10_D3 = (0.2, 0.4, 0.8)
_FIG10_TC_D3 = 0.4
_FIG10_RANGE = (0.1, 0.9)


def _fh_fig10a(rep: Reproduction) -> FigureResult:
    """Compute F&H Fig. 10A: t1 / (t1 + t2) against d1 / (d1 + d2), both models."""
    a, b = _T4, _T6
    chord = float(np.linalg.norm(b - a))
    u = (b - a) / chord
    normal = np.array([-u[1], u[0]])          # away from the body for T4 -> T6 (+Y)
    ratios = np.linspace(0.02, 0.98, rep.settings.fig10_points)

    def mj_ratio(r, d3):
        via = a + r * chord * u + d3 * chord * normal
        return optimal_via_time(a, via, b, 1.0)

    curves = {d3: np.array([mj_ratio(r, d3) for r in ratios]) for d3 in _FIG10_D3}
    inner = (ratios >= _FIG10_RANGE[0] - 1e-12) & (ratios <= _FIG10_RANGE[1] + 1e-12)
    worst = {d3: float(np.max(np.abs(c[inner] - 0.5))) for d3, c in curves.items()}
    spread = float(np.max(np.ptp(np.array([c[inner] for c in curves.values()]), axis=0)))
    far_d3 = _FIG10_D3[-2:]
    spread_far = float(np.max(np.abs(curves[far_d3[0]][inner] - curves[far_d3[1]][inner])))
    # Smallest d3 / chord for which the isochrony band holds on the whole inner range: the
    # worst case is at the ends of the range (t1 / (t1 + t2) is monotonic in d1).
    lo, hi = 0.0, 2.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if abs(mj_ratio(_FIG10_RANGE[0], mid) - 0.5) <= ISOCHRONY_TOL:
            hi = mid
        else:
            lo = mid
    tc_points = []
    for r in np.linspace(_FIG10_RANGE[0], _FIG10_RANGE[1], rep.settings.fig10_tc_points):
        via = tuple(a + r * chord * u + _FIG10_TC_D3 * chord * normal)
        mv = Movement(name=f'fh10_{r:.3f}', figure='F&H 10A', start=tuple(a), goal=tuple(b),
                      duration=1.0, via=(via,))
        c = rep.compare(mv.name, mv, f'T4 -> T6, d1/(d1+d2) = {r:.2f}')
        tc_points.append({'d_ratio': float(r),
                          'tc': float(c.tc.via_times[0]) / c.tc.duration,
                          'mj': float(c.mj.via_times[0]) / c.mj.duration,
                          'mj_sampled': via_time_ratio(c.mj.t, c.mj.position, via),
                          'converged': c.tc.converged})
    claims = [
        Claim(FLASH_HOGAN, 'Fig. 10A', 't1/(t1+t2) is roughly 0.5 (within '
              f'{ISOCHRONY_TOL}) for d1/(d1+d2) from {_FIG10_RANGE[0]} to {_FIG10_RANGE[1]}, '
              'whatever the via point\'s distance d3 from the chord.',
              {'max_abs_deviation_from_half_by_d3_rel': worst,
               'min_d3_rel_for_band': hi},
              holds=all(v <= ISOCHRONY_TOL for v in worst.values()),
              note=f'holds for d3 >= {hi:.3f} chord lengths (d3 = {hi * chord * 1e3:.0f} mm on '
              f'a {chord * 1e3:.0f} mm chord)'),
        Claim(FLASH_HOGAN, 'Fig. 10A', 'For similar d1/(d1+d2), t1/(t1+t2) is independent of '
              f'the via point\'s distance from the chord (spread over d3 / chord in '
              f'{list(_FIG10_D3)} within {ISOCHRONY_TOL / 2}).',
              {'max_spread': spread, f'max_spread_d3_{far_d3[0]}_{far_d3[1]}': spread_far},
              holds=spread <= ISOCHRONY_TOL / 2,
              note=f'between d3 = {far_d3[0]} and {far_d3[1]} chord the spread is '
              f'{spread_far:.3f}' + (' (holds there)' if spread_far <= ISOCHRONY_TOL / 2
                                     else ' (does not hold there either)')),
    ]
    columns = [('d_ratio', 'd1/(d1+d2)')]
    columns += [(f'mj_{d3}', f'MJ, d3 = {d3} chord') for d3 in _FIG10_D3]
    rows = []
    pick = np.unique(np.round(np.linspace(0, ratios.size - 1, min(ratios.size, 11))).astype(int))
    for k in pick:
        rows.append({'d_ratio': float(ratios[k]),
                     **{f'mj_{d3}': float(curves[d3][k]) for d3 in _FIG10_D3}})
    columns += [('tc', f'TC, d3 = {_FIG10_TC_D3} chord'), ('mj', f'MJ, d3 = {_FIG10_TC_D3} chord')]
    rows += [{'d_ratio': p['d_ratio'], 'tc': p['tc'], 'mj': p['mj']} for p in tc_points]
    data = {'ratios': ratios, 'curves': curves, 'tc_points': tc_points,
            'tc_d3': _FIG10_TC_D3, 'band': ISOCHRONY_TOL}
    return FigureResult('fh_fig10a', FLASH_HOGAN, 'Fig. 10A', 'Relative via-point time '
                        't1/(t1+t2) against d1/(d1+d2)', {}, data, Table(columns, rows),
                        claims)


def _random_movements(count: int):
    """Yield (start, goal, duration) point-to-point movements in front of the body."""
    rng = np.random.default_rng(VMAX_SEED)
    made = 0
    while made < count:
        start = rng.uniform((-0.25, 0.25), (0.15, 0.50))
        angle = rng.uniform(0.0, 2.0 * np.pi)
        amp = rng.uniform(0.05, 0.30)          # m
        goal = start + amp * np.array([np.cos(angle), np.sin(angle)])
        # Inside this box every straight path stays 0.2-0.55 m from the shoulder (reachable,
        # away from the stretched and folded singularities).
        if not (-0.30 <= goal[0] <= 0.20 and 0.20 <= goal[1] <= 0.52):
            continue
        if max(np.hypot(*start), np.hypot(*goal)) > 0.55:
            continue
        made += 1
        yield start, goal, float(rng.uniform(0.4, 1.2))


def _fh_vmax(rep: Reproduction) -> FigureResult:
    """Compute the F&H relation V_max = 1.875 A / t on random point-to-point movements."""
    rows = []
    for k, (start, goal, duration) in enumerate(_random_movements(rep.settings.vmax_movements)):
        mv = Movement(name=f'vmax{k}', figure='F&H Vmax', start=tuple(start),
                      goal=tuple(goal), duration=duration)
        c = rep.compare(mv.name, mv, f'random movement {k + 1}')
        amp = float(np.linalg.norm(goal - start))
        rows.append({'movement': c.label, 'amplitude_m': amp, 'duration_s': duration,
                     'a_over_t': amp / duration,
                     'vmax_mj': float(c.mj.speed.max()), 'vmax_tc': float(c.tc.speed.max()),
                     'c_mj': float(c.mj.speed.max()) * duration / amp,
                     'c_tc': float(c.tc.speed.max()) * duration / amp,
                     'converged': c.tc.converged})
    c_mj = np.array([r['c_mj'] for r in rows])
    c_tc = np.array([r['c_tc'] for r in rows])
    mean, sd = VMAX_MEASURED
    claims = [
        Claim(FLASH_HOGAN, 'V_max relation', 'For minimum-jerk point-to-point movements '
              f'V_max = C A / t with C = {VMAX_CONSTANT}, whatever the amplitude and duration '
              '(to 1e-4).',
              {'c_mj_min': float(c_mj.min()), 'c_mj_max': float(c_mj.max()),
               'movements': len(rows)},
              holds=float(np.max(np.abs(c_mj - VMAX_CONSTANT))) < 1e-4),
        Claim(FLASH_HOGAN, 'V_max relation', f'Measured C = {mean} (sd {sd}) over 30 '
              'movements: the torque-change model\'s C lies within one measured standard '
              'deviation of the measured mean.',
              {'c_tc_mean': float(c_tc.mean()), 'c_tc_sd': float(c_tc.std(ddof=1))
               if c_tc.size > 1 else 0.0, 'c_tc_min': float(c_tc.min()),
               'c_tc_max': float(c_tc.max())},
              holds=abs(float(c_tc.mean()) - mean) <= sd),
    ]
    table = Table([('movement', 'movement'), ('amplitude_m', 'A (m)'),
                   ('duration_s', 't (s)'), ('a_over_t', 'A/t (m/s)'),
                   ('vmax_mj', 'V_max MJ (m/s)'),
                   ('vmax_tc', 'V_max TC (m/s)'), ('c_mj', 'C MJ'), ('c_tc', 'C TC'),
                   ('converged', 'converged')], rows)
    return FigureResult('fh_vmax', FLASH_HOGAN, 'V_max relation', 'V_max = 1.875 A / t',
                        {}, {'rows': rows}, table, claims)


def _fh_fig11(rep: Reproduction) -> FigureResult:
    """Compute F&H Fig. 11: time scaling of a via-point movement (1.1 s and 0.85 s)."""
    slow = rep.movement('fh11_slow', 'T4 -> via -> T6, 1.1 s')
    fast = rep.movement('fh11_fast', 'T4 -> via -> T6, 0.85 s')
    ratio = slow.mj.duration / fast.mj.duration
    s = np.linspace(0.0, 1.0, 1001)
    out = {}
    for model in (TC, MJ):
        a, b = slow.curve(model), fast.curve(model)
        va, vb = hand_speed(a.at(s, 1)), hand_speed(b.at(s, 1))
        out[model] = {
            'path_distance_m': path_distance(a.position, b.position),
            'time_aligned_distance_m': float(np.max(np.hypot(*(a.at(s) - b.at(s)).T))),
            'scaling_error_rel': float(np.max(np.abs(vb - ratio * va)) / vb.max())}
    claims = [
        Claim(FLASH_HOGAN, 'Fig. 11', 'Curved minimum-jerk trajectories scale with time: the '
              'path is the same for the fast and the slow movement and the speed scales by the '
              f'ratio of the durations ({ratio:.3f}).',
              {'time_aligned_distance_m': out[MJ]['time_aligned_distance_m'],
               'path_distance_m': out[MJ]['path_distance_m'],
               'scaling_error_rel': out[MJ]['scaling_error_rel']},
              holds=out[MJ]['time_aligned_distance_m'] < IDENTICAL_ATOL
              and out[MJ]['scaling_error_rel'] < IDENTICAL_ATOL),
    ]
    comps = [slow, fast]
    table = _standard_table(comps)
    table.columns += [('path_distance_mm', 'path distance 1.1 s vs 0.85 s (mm)'),
                      ('scaling_error_rel', 'speed scaling error (rel.)')]
    for row in table.rows:
        if row['movement'] == fast.label:
            model = TC if row['model'] == MODEL_NAMES[TC] else MJ
            row['path_distance_mm'] = 1e3 * out[model]['path_distance_m']
            row['scaling_error_rel'] = out[model]['scaling_error_rel']
    return FigureResult('fh_fig11', FLASH_HOGAN, 'Fig. 11', 'Time scaling of a via-point '
                        'movement (1.1 s and 0.85 s)', {c.name: c for c in comps},
                        {'ratio': ratio, 'scaling': out}, table, claims)


# ----------------------------------------------------------------------------- the sweep
def _sweep(rep: Reproduction) -> FigureResult:
    """Compute the open question: where one speed peak becomes two, for each model."""
    st = rep.settings
    offsets = np.linspace(0.0, st.sweep_max_offset, st.sweep_points)
    series = [(ch, side, model) for ch in SWEEP_CHORDS for side in SWEEP_SIDES
              for model in (TC, MJ)]
    # Every series advances the bar by its grid points plus its bisection steps (steps not
    # needed, when a series has no bracket, are counted at its end).
    budget = st.sweep_points + st.sweep_bisections
    total = len(series) * budget
    done = 0

    def tick():
        nonlocal done
        done += 1
        if rep.on_step is not None:
            rep.on_step('sweep', done, total)

    results, switches = {}, {}
    for ch, side, model in series:
        first = done
        pts = []
        for d in offsets:
            pts.append(sweep_point(ch, side, float(d), model))
            tick()

        def refine(d, ch=ch, side=side, model=model):
            tick()
            return sweep_point(ch, side, d, model)['peaks']

        sw = series_switch(pts, refine, st.sweep_bisections)
        while done < first + budget:
            tick()
        results[(ch, side, model)] = pts
        switches[(ch, side, model)] = sw

    def monotonic(pts):
        counts = [p['peaks'] for p in pts]
        return counts[0] == 1 and counts[-1] >= 2 and all(
            b >= a for a, b in zip(counts, counts[1:]))

    def deepening(pts):
        two = [p for p in pts if p['peaks'] >= 2]
        if len(two) < 2:
            return True
        depth = np.array([p['depth'] for p in two])
        curv = np.array([p['valley_curvature'] for p in two])
        return bool(np.all(np.diff(depth) > 0.0) and np.all(np.diff(curv) > 0.0))

    mono = {_series_key(k): monotonic(v) for k, v in results.items()}
    deep = {_series_key(k): deepening(v) for k, v in results.items()}
    double = [p for v in results.values() for p in v if p['peaks'] >= 2]
    timing = [p['timing'] for p in double]
    worst_timing = float(np.nanmax(timing)) if timing else float('nan')
    # Near the switch the valley is shallow and the path's curvature may peak elsewhere: every
    # movement with a deeper valley than the deepest failing one satisfies the claim.
    failing = [p['depth'] for p in double if not p['timing'] <= TIMING_TOL]
    timing_note = (f'fails only for shallow valleys: every double-peaked movement with a '
                   f'valley deeper than {max(failing):.1%} of the peak speed satisfies it'
                   if failing else '')
    contrast = {}
    for ch in SWEEP_CHORDS:
        far, near = switches[(ch, 'far', TC)], switches[(ch, 'near', TC)]
        contrast[ch] = {'far_switch': far, 'near_switch': near,
                        'holds': far is not None and near is not None and near < far}
    mj_sym = {ch: (switches[(ch, 'far', MJ)], switches[(ch, 'near', MJ)])
              for ch in SWEEP_CHORDS}
    step = st.sweep_max_offset / (st.sweep_points - 1)
    resolution = step / 2 ** st.sweep_bisections
    fig5 = contrast['T3-T5']
    lateral = [f'{ch}: {1e3 * r["near_switch"]:.1f}-{1e3 * r["far_switch"]:.1f} mm'
               for ch, r in contrast.items() if r['holds']]
    claims = [
        Claim(UNO, 'Fig. 5 (text)', 'In both models a via point near the chord gives one speed '
              'peak and one further away two (the count grows with the offset, 0 to '
              f'{1e3 * st.sweep_max_offset:.0f} mm, both sides of both chords).',
              {'monotonic_by_series': mono}, holds=all(mono.values())),
        Claim(UNO, 'Fig. 5 (text)', 'The more curved the path, the deeper the valley between '
              'the speed peaks (valley depth and the curvature at the valley both grow with '
              'the offset).',
              {'deepening_by_series': deep}, holds=all(deep.values())),
        Claim(FLASH_HOGAN, 'Fig. 1B, 5-7', 'Speed valleys coincide with curvature peaks '
              f'(within {TIMING_TOL:.0%} of the movement time, every double-peaked movement '
              'of the sweep).',
              {'worst_timing_rel': worst_timing, 'double_peaked_movements': len(timing),
               'failing_movements': len(failing),
               'deepest_failing_valley': max(failing) if failing else None},
              holds=bool(timing) and worst_timing <= TIMING_TOL, note=timing_note),
        Claim(UNO, 'Fig. 5', 'On the chord T3 T5 there are via offsets where the torque-change '
              'profile has one peak on P1\'s side (away from the body) and two on P2\'s side.',
              {'far_switch_mm': None if fig5['far_switch'] is None
               else 1e3 * fig5['far_switch'],
               'near_switch_mm': None if fig5['near_switch'] is None
               else 1e3 * fig5['near_switch'], 'resolution_mm': 1e3 * resolution},
              holds=fig5['holds'],
              note=('holds on ' + '; '.join(lateral)) if lateral else ''),
        Claim(UNO, 'Fig. 5', 'The minimum-jerk model switches at the same offset on both '
              'sides of a chord (mirror invariance).',
              {f'{ch}_mm': [None if x is None else 1e3 * x for x in v]
               for ch, v in mj_sym.items()},
              holds=all(f is not None and n is not None and abs(f - n) <= resolution
                        for f, n in mj_sym.values())),
    ]
    columns = [('chord', 'chord'), ('side', 'via side'), ('model', 'model'),
               ('switch_mm', 'switch offset (mm)'), ('switch_rel', 'switch offset / chord'),
               ('via_time_ratio', 't1/(t1+t2) at the switch')]
    rows = []
    for (ch, side, model), sw in switches.items():
        a, b, _, _ = _chord_frame(ch)
        chord = float(np.linalg.norm(b - a))
        row = {'chord': ch, 'side': side, 'model': MODEL_NAMES[model],
               'switch_mm': None if sw is None else 1e3 * sw,
               'switch_rel': None if sw is None else sw / chord}
        if sw is not None:
            row['via_time_ratio'] = sweep_point(ch, side, sw, model)['via_time_ratio']
        rows.append(row)
    data = {'offsets': offsets, 'series': results, 'switches': switches,
            'contrast': contrast, 'resolution': resolution}
    mj_rel = sorted({round(r['switch_rel'], 3) for r in rows
                     if r['model'] == MODEL_NAMES[MJ] and r['switch_rel'] is not None})
    tc_text = ', '.join(f'{r["chord"]} {r["side"]} {r["switch_mm"]:.1f} mm '
                        f'({r["switch_rel"]:.2f} chords)' for r in rows
                        if r['model'] == MODEL_NAMES[TC] and r['switch_mm'] is not None)
    tc_rel = [r['switch_rel'] for r in rows
              if r['model'] == MODEL_NAMES[TC] and r['switch_rel'] is not None]
    varies = bool(tc_rel) and max(tc_rel) - min(tc_rel) > 0.01
    remark = ('Answer: the minimum-jerk profile splits in two at '
              + ' / '.join(f'{x:.3f}' for x in mj_rel) + ' chord lengths from the chord '
              f'({len(mj_rel)} value(s) over every chord and side); the torque-change profile '
              f'splits at {tc_text}, so ' + (
                  'where it splits depends on the posture and on the side of the chord.'
                  if varies else 'it splits at the same relative offset everywhere.'))
    return FigureResult('sweep', UNO, 'open question', 'Where one speed peak becomes two '
                        '(via point moved away from the chord)', {}, data,
                        Table(columns, rows), claims, remark=remark)


def _series_key(key) -> str:
    """Return 'chord/side/model' for a sweep series key."""
    ch, side, model = key
    return f'{ch}/{side}/{MODEL_NAMES[model]}'


def _double_step(rep: Reproduction) -> FigureResult:
    """Compute the double-step figure: a target jump at three times, three take-overs."""
    spec = DOUBLE_STEP
    trials = run_double_step(spec, dt=DT)
    by = {(tr.switch_time, tr.strategy): tr.numbers for tr in trials}
    switches = sorted({tr.switch_time for tr in trials})
    jumps = ('jump_position_m', 'jump_velocity_m_s', 'jump_acceleration_m_s2')

    def worst(strategy, keys):
        return max(by[(ts, strategy)][k] for ts in switches for k in keys)

    sup, rep_mj, tc = STRATEGIES[2], STRATEGIES[1], STRATEGIES[0]
    end_error = max(abs(by[(ts, sup)]['end_time_s'] - ts - spec.second_duration)
                    + by[(ts, sup)]['final_error_m'] for ts in switches)
    longer = {s: all(by[(a, s)]['path_length'] < by[(b, s)]['path_length']
                     for a, b in zip(switches, switches[1:])) for s in STRATEGIES}
    claims = [
        Claim(FLASH_HENIS, 'double step', 'Superposing a minimum-jerk movement from 0 to '
              'C - B, started at the jump, on the ongoing movement A -> B keeps the hand\'s '
              'position, velocity and acceleration continuous at the jump and ends at rest at '
              'C after T2.',
              {'largest_jump': worst(sup, jumps), 'end_error': end_error},
              holds=worst(sup, jumps) <= HANDOVER_ATOL and end_error <= HANDOVER_ATOL),
        Claim(HOFF_ARBIB, 'double step', 'Replanning from the moving state (minimum jerk from '
              'the hand\'s position, velocity and acceleration; torque change from '
              'X = (q, qd, z)) is continuous at the jump, torque included.',
              {'largest_jump_min_jerk': worst(rep_mj, jumps + ('jump_torque_Nm',)),
               'largest_jump_torque_change': worst(tc, jumps + ('jump_torque_Nm',))},
              holds=max(worst(rep_mj, jumps + ('jump_torque_Nm',)),
                        worst(tc, jumps + ('jump_torque_Nm',))) <= 1e3 * HANDOVER_ATOL),
        Claim(HOFF_ARBIB, 'double step', 'Replanning minimum jerk from the state has a lower '
              'C_J after the jump than the superposition, at every jump time (it is the '
              'minimum over all paths from that state).',
              {f'{ts:g}_s': {'replan': by[(ts, rep_mj)]['cost_jerk'],
                             'superpose': by[(ts, sup)]['cost_jerk']} for ts in switches},
              holds=all(by[(ts, rep_mj)]['cost_jerk'] < by[(ts, sup)]['cost_jerk']
                        for ts in switches)),
        Claim(THIS_PROJECT, 'double step', 'The later the target jumps, the longer the hand '
              'path (every strategy).',
              {s: [by[(ts, s)]['path_length'] for ts in switches] for s in STRATEGIES},
              holds=all(longer.values())),
    ]
    columns = [('switch_s', 'jump at (s)'), ('strategy', 'take-over'),
               ('peak_speed', 'peak speed (m/s)'), ('speed_peaks', 'speed peaks'),
               ('path_length_mm', 'path length (mm)'), ('reach_time_s', 'within 1 mm of C (s)'),
               ('largest_jump', 'largest jump at the hand-over'),
               ('cost_jerk', 'C_J after the jump (m^2/s^5)'),
               ('cost_torque_change', 'C_T after the jump (N^2 m^2/s)'),
               ('converged', 'converged')]
    rows = [{'switch_s': tr.switch_time, 'strategy': tr.strategy,
             'peak_speed': tr.numbers['peak_speed'], 'speed_peaks': tr.numbers['speed_peaks'],
             'path_length_mm': 1e3 * tr.numbers['path_length'],
             'reach_time_s': tr.numbers['reach_time_s'],
             'largest_jump': max(tr.numbers[k] for k in jumps),
             'cost_jerk': tr.numbers['cost_jerk'],
             'cost_torque_change': tr.numbers['cost_torque_change'],
             'converged': tr.numbers['converged']} for tr in trials]
    distance = {f'{ts:g}_s': 1e3 * path_distance(
        next(tr.position for tr in trials if (tr.switch_time, tr.strategy) == (ts, rep_mj)),
        next(tr.position for tr in trials if (tr.switch_time, tr.strategy) == (ts, sup)))
        for ts in switches}
    remark = (f'{spec.label} at ' + ', '.join(f'{1e3 * ts:.0f}' for ts in switches)
              + f' ms into the {spec.first_duration:g} s movement, {spec.second_duration:g} s '
              'from the jump to rest at the new target. Replanned and superposed minimum-jerk '
              'paths differ by ' + ', '.join(f'{d:.1f}' for d in distance.values())
              + ' mm (largest distance between the paths).')
    data = {'trials': trials, 'targets': (spec.start, spec.goal, spec.new_goal)}
    return FigureResult('double_step', FLASH_HENIS, 'double step',
                        'A target jump mid-movement taken over three ways', {}, data,
                        Table(columns, rows), claims, remark=remark)


FIGURES = {
    'uno_fig3': ('Uno et al. Fig. 3', _uno_fig3),
    'uno_fig4': ('Uno et al. Fig. 4', _uno_fig4),
    'uno_fig5': ('Uno et al. Fig. 5', _uno_fig5),
    'uno_fig6': ('Uno et al. Fig. 6', _uno_fig6),
    'uno_fig7': ('Uno et al. Fig. 7', _uno_fig7),
    'uno_fig9': ('Uno et al. Fig. 9', _uno_fig9),
    'fh_fig1': ('Flash & Hogan Fig. 1', _fh_fig1),
    'fh_fig10a': ('Flash & Hogan Fig. 10A', _fh_fig10a),
    'fh_vmax': ('Flash & Hogan V_max = 1.875 A/t', _fh_vmax),
    'fh_fig11': ('Flash & Hogan Fig. 11', _fh_fig11),
    'sweep': ('Open question: one or two speed peaks', _sweep),
    'double_step': ('Double step (target jump)', _double_step),
}
"""Figure key to (progress label, computing function), in README order."""
