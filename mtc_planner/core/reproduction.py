# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Reproduce the figures and check the claims of Uno et al. (1989) and Flash & Hogan (1985).

This module is the framework: the papers' names and the criteria, the records of a figure
(:class:`Claim`, :class:`Curve`, :class:`Comparison`, :class:`Table`, :class:`FigureResult`),
the Flash & Hogan movements, the sweep's single measurement (:func:`sweep_point`,
:func:`series_switch`) and :class:`Reproduction`, which computes and memoises the figures.
The figures themselves are computed in :mod:`~mtc_planner.core.figures_uno` (Uno et al.) and
:mod:`~mtc_planner.core.figures_flash` (Flash & Hogan, and the double step of Flash & Henis
1991) and registered in :data:`mtc_planner.core.figures.FIGURES` (which :class:`Reproduction`
imports when it computes a figure, since the figure modules import this one); the measures
of paths and speed profiles are in :mod:`~mtc_planner.core.path_measures` (re-exported
here).

Pure computation (numpy/scipy and the project's planners, no plotting): every figure is a
:class:`FigureResult` holding the planned movements of both models (:class:`Curve`), the
figure's table (C_T of both models, peak speed, number of speed peaks, signed maximum
deviation from the chord, via times, spring force range) and the papers' claims about it
(:class:`Claim`), each decided by a comparison of computed numbers with a criterion named
once below. ``mtc-reproduce`` (:mod:`mtc_planner.cli.reproduce`) draws the figures and writes
``summary.json`` and ``README.md`` from :meth:`Reproduction.summary`.

Models: the minimum torque-change plans come from the fast multiple-shooting solver
(:func:`mtc_planner.core.mtc.plan_min_torque_change`, ``method='msn'``); the minimum-jerk
plans from :mod:`mtc_planner.core.minjerk` through :func:`mtc_planner.core.planner.plan`,
with C_T of their inverse-dynamics torques. Movements are those of
:mod:`mtc_planner.core.targets`; the Flash & Hogan movements, which use the same target grid,
are documented here.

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

from dataclasses import dataclass, field
import math
import time
from typing import Callable, Optional
import warnings

import numpy as np
from scipy.interpolate import CubicSpline

from mtc_planner.core.arm import Arm
from mtc_planner.core.metrics import chord_deviation, curvature, hand_speed, number_of_speed_peaks
from mtc_planner.core.minjerk import minimum_jerk, MinJerkResult
from mtc_planner.core.path_measures import (bulge_from_shoulder, mirror_points, path_distance,
                                            relative_deviation, speed_valley,
                                            spring_force_range)
from mtc_planner.core.planner import plan
from mtc_planner.core.problem import MovementProblem
from mtc_planner.core.targets import MOVEMENTS, Movement, TARGETS

__all__ = ['Claim', 'Curve', 'Comparison', 'Table', 'FigureResult', 'Settings',
           'Reproduction', 'TC', 'MJ', 'UNO', 'FLASH_HOGAN', 'FLASH_HENIS',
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
        from mtc_planner.core.figures import FIGURES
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
        from mtc_planner.core.figures import FIGURES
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
        from mtc_planner.core.figures import FIGURES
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
