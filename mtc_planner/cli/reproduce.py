# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
``mtc-reproduce``: redraw the papers' figures and check their claims on this project's numbers.

::

    mtc-reproduce --out DIR [--quick] [--dpi DPI]

Writes into DIR one PNG per figure (Uno et al. 1989 Figs. 3, 4, 5, 6, 7, 9; Flash & Hogan 1985
Figs. 1, 10A, 11 and the V_max = 1.875 A/t relation; the one-or-two speed peaks sweep; the
redundant arm's chosen final postures), each
with the torque-change model solid and the minimum-jerk model dashed, hand path on the left
and speed (and curvature) on the right; ``summary.json`` (the claims, each with ``paper``,
``figure``, ``claim``, ``numbers`` and ``holds``, and a table per figure); and ``README.md``
rendering them. One progress line per figure, a progress bar during the sweep. ``--quick``
uses reduced grids (fewer sweep offsets and random movements), for tests.

The computations are in :mod:`mtc_planner.core.reproduction`; this module only draws and
writes. Exit status: 0 done, 2 invalid input (one line on standard error).
"""

import argparse
import json
import os
import sys
import time

import numpy as np

from mtc_planner.core.metrics import hand_speed
from mtc_planner.core.mtc import warmup
from mtc_planner.core.figures import FIGURES
from mtc_planner.core.reproduction import (CURVATURE_MIN_SPEED, FIG9_GAMMA, MJ, Reproduction,
                                           Settings, SPRING_FORCE_PAPER, SWEEP_CHORDS, TC,
                                           VMAX_CONSTANT, VMAX_MEASURED)
from mtc_planner.core.targets import TARGETS, VIA_OFFSET

__all__ = ['main', 'build_parser', 'render_readme', 'DRAW']

EXIT_OK = 0
EXIT_USAGE = 2
# Resolution of the PNGs: keeps each below 300 kB.
DEFAULT_DPI = 90
# Line styles of the two models, as in the papers' comparisons.
STYLE = {TC: '-', MJ: '--'}
LABEL = {TC: 'torque change', MJ: 'minimum jerk'}
_BAR_WIDTH = 30


class _UsageError(Exception):
    """Invalid command-line input."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors raise instead of exiting."""

    def error(self, message):
        """Raise a usage error carrying argparse's message."""
        raise _UsageError(message)


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``mtc-reproduce``."""
    parser = _Parser(prog='mtc-reproduce',
                     description="Redraw the papers' figures and check their claims on this "
                     "project's numbers: PNGs, summary.json and README.md in --out.")
    parser.add_argument('--out', required=True, help='output folder (created if missing)')
    parser.add_argument('--quick', action='store_true',
                        help='reduced grids (fewer sweep offsets and random movements)')
    parser.add_argument('--dpi', type=int, default=DEFAULT_DPI,
                        help=f'PNG resolution (default {DEFAULT_DPI})')
    return parser


# ----------------------------------------------------------------------------- drawing
def _pyplot():
    """Return pyplot on the Agg backend (imported here: drawing is optional)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _colors(n):
    """Return n distinct colours."""
    return [f'C{k % 10}' for k in range(n)]


def _masked_curvature(curve):
    """Return the curvature with NaN where the hand is nearly at rest (ill-defined there)."""
    curv = curve.curvature.copy()
    curv[curve.speed < CURVATURE_MIN_SPEED * curve.speed.max()] = np.nan
    return curv


def _path_axes(ax, title, equal=True):
    ax.set_xlabel('X (m)')
    ax.set_ylabel('Y (m)')
    ax.set_title(title, fontsize=10)
    if equal:
        ax.set_aspect('equal', adjustable='datalim')
    ax.grid(alpha=0.3)


def _targets(ax, names):
    for name in names:
        x, y = TARGETS[name]
        ax.plot(x, y, 'o', color='0.3', ms=4)
        ax.annotate(name, (x, y), textcoords='offset points', xytext=(4, 4), fontsize=8)


def _model_legend(ax, loc='best'):
    from matplotlib.lines import Line2D
    handles = [Line2D([], [], color='k', ls=STYLE[m], label=LABEL[m]) for m in (TC, MJ)]
    ax.legend(handles=handles, loc=loc, fontsize=8)


def _both(ax, comp, x, y, color, **kw):
    """Plot ``y(curve)`` against ``x(curve)`` for both models of a comparison."""
    for m in (TC, MJ):
        c = comp.curve(m)
        ax.plot(x(c), y(c), STYLE[m], color=color, lw=1.4 if m == TC else 1.1, **kw)


def _hand(c):
    return c.position[:, 0]


def _hand_y(c):
    return c.position[:, 1]


def _t(c):
    return c.t


def _speed(c):
    return c.speed


def _draw_uno_fig3(fig_result, path, dpi):
    plt = _pyplot()
    comps = list(fig_result.comparisons.values())
    fig = plt.figure(figsize=(11, 6.5))
    gs = fig.add_gridspec(len(comps), 2, width_ratios=[1.25, 1.0], hspace=0.45)
    ax = fig.add_subplot(gs[:, 0])
    for comp, color in zip(comps, _colors(len(comps))):
        _both(ax, comp, _hand, _hand_y, color)
    _targets(ax, ['T1', 'T2', 'T3', 'T4', 'T5', 'T6'])
    _path_axes(ax, 'a: hand paths (shoulder at the origin)')
    _model_legend(ax, 'lower left')
    for k, (comp, color) in enumerate(zip(comps, _colors(len(comps)))):
        sp = fig.add_subplot(gs[k, 1])
        _both(sp, comp, _t, _speed, color)
        sp.set_title(f'{"bcdef"[k]}: {comp.label}', fontsize=9, loc='left')
        sp.set_ylabel('m/s', fontsize=8)
        sp.tick_params(labelsize=8)
        sp.grid(alpha=0.3)
        if k == len(comps) - 1:
            sp.set_xlabel('t (s)')
    fig.suptitle('Uno et al. Fig. 3A: free movements in front of the body', fontsize=11)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _arm_pose(ax, comp, q, **kw):
    pts = comp.problem.arm.joint_positions(q)
    ax.plot(pts[:, 0], pts[:, 1], '-o', color='0.6', ms=3, lw=2, **kw)


def _draw_uno_fig4(fig_result, path, dpi):
    plt = _pyplot()
    comp = fig_result.comparisons['fig4']
    fig, (ax, sp) = plt.subplots(1, 2, figsize=(11, 4.8), width_ratios=[1.2, 1.0])
    _arm_pose(ax, comp, comp.problem.q0)
    _arm_pose(ax, comp, comp.problem.qf)
    _both(ax, comp, _hand, _hand_y, 'C0')
    _targets(ax, ['T7', 'T8'])
    ax.plot(0.0, 0.0, 'k+', ms=10)
    _path_axes(ax, 'a: hand path T7 -> T8 (arm at start and end, grey)')
    _model_legend(ax, 'lower left')
    _both(sp, comp, _t, _speed, 'C0')
    sp.set_xlabel('t (s)')
    sp.set_ylabel('hand speed (m/s)')
    sp.set_title('b: speed', fontsize=10)
    sp.grid(alpha=0.3)
    fig.suptitle('Uno et al. Fig. 4A: large movement from the arm stretched sideways',
                 fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _draw_uno_fig5(fig_result, path, dpi):
    plt = _pyplot()
    p1, p2 = fig_result.comparisons['fig5b'], fig_result.comparisons['fig5c']
    fig = plt.figure(figsize=(11, 5.5))
    gs = fig.add_gridspec(2, 3, width_ratios=[1.2, 1.0, 1.0], hspace=0.4, wspace=0.35)
    ax = fig.add_subplot(gs[:, 0])
    t3, t5 = np.array(TARGETS['T3']), np.array(TARGETS['T5'])
    ax.plot(*np.c_[t3, t5], ':', color='0.5', lw=1)
    for comp, color in ((p1, 'C0'), (p2, 'C3')):
        _both(ax, comp, _hand, _hand_y, color)
    for name in ('P1', 'P2'):
        x, y = TARGETS[name]
        ax.plot(x, y, 'x', color='k', ms=7)
        ax.annotate(name, (x, y), textcoords='offset points', xytext=(5, -10), fontsize=8)
    _targets(ax, ['T3', 'T5'])
    _path_axes(ax, f'a: via P1 (blue), P2 (red), {1e3 * VIA_OFFSET:.0f} mm from T3 T5')
    _model_legend(ax, 'lower right')
    for col, (comp, color, letter) in enumerate(((p1, 'C0', 'b'), (p2, 'C3', 'c'))):
        sp = fig.add_subplot(gs[0, col + 1])
        _both(sp, comp, _t, _speed, color)
        for m in (TC, MJ):
            for tv in comp.curve(m).via_times:
                sp.axvline(tv, color=color, ls=STYLE[m], lw=0.6, alpha=0.5)
        sp.set_title(f'{letter}: speed, {comp.label}', fontsize=9)
        sp.set_ylabel('m/s')
        sp.grid(alpha=0.3)
        cv = fig.add_subplot(gs[1, col + 1], sharex=sp)
        _both(cv, comp, _t, _masked_curvature, color)
        cv.set_title(f'{letter}: curvature', fontsize=9)
        cv.set_ylabel('1/m')
        cv.set_xlabel('t (s)')
        cv.grid(alpha=0.3)
    fig.suptitle('Uno et al. Fig. 5A: via points mirrored about T3 T5 (via times: thin lines)',
                 fontsize=11)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _draw_uno_fig6(fig_result, path, dpi):
    plt = _pyplot()
    free, spring = fig_result.comparisons['fig6b'], fig_result.comparisons['fig6c']
    k, anchor = spring.spring
    fig = plt.figure(figsize=(11, 5.5))
    gs = fig.add_gridspec(3, 2, width_ratios=[1.2, 1.0], hspace=0.55)
    ax = fig.add_subplot(gs[:, 0])
    _both(ax, free, _hand, _hand_y, 'C0')
    _both(ax, spring, _hand, _hand_y, 'C3')
    ax.plot(*anchor, 'k^', ms=7)
    ax.annotate(f'spring anchor ({k:.0f} N/m)', anchor, textcoords='offset points',
                xytext=(6, -12), fontsize=8)
    for p in (spring.tc.position[0], spring.tc.position[-1]):
        ax.plot(*np.c_[anchor, p], color='0.6', lw=0.8, ls=':')
    _targets(ax, ['T4', 'T6'])
    _path_axes(ax, 'a: free (blue) and with the spring (red)')
    _model_legend(ax, 'upper left')
    for row, (comp, color, letter) in enumerate(((free, 'C0', 'b'), (spring, 'C3', 'c'))):
        sp = fig.add_subplot(gs[row, 1])
        _both(sp, comp, _t, _speed, color)
        sp.set_title(f'{letter}: speed, {comp.label}', fontsize=9)
        sp.set_ylabel('m/s')
        sp.grid(alpha=0.3)
    fp = fig.add_subplot(gs[2, 1])
    _both(fp, spring, _t, lambda c: k * np.hypot(*(c.position - anchor).T), 'C3')
    for f in SPRING_FORCE_PAPER:
        fp.axhline(f, color='0.4', lw=0.8, ls=':')
    fp.set_title(f'spring force along the path (paper: {SPRING_FORCE_PAPER[0]}-'
                 f'{SPRING_FORCE_PAPER[1]} N, dotted)', fontsize=9)
    fp.set_ylabel('N')
    fp.set_xlabel('t (s)')
    fp.grid(alpha=0.3)
    fig.suptitle('Uno et al. Fig. 6A: T4 -> T6 free and against a spring', fontsize=11)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _draw_uno_fig7(fig_result, path, dpi):
    plt = _pyplot()
    comps = fig_result.comparisons
    fig, (ax, sp) = plt.subplots(1, 2, figsize=(11, 5.2), width_ratios=[1.1, 1.0])
    styles = {'fig7a': 'C0', 'fig7a_down': 'C2', 'fig7a_payload': 'C4', 'fig7b_forward': 'C3',
              'fig7b_backward': 'C1'}
    for name, color in styles.items():
        _both(ax, comps[name], _hand, _hand_y, color)
        _both(sp, comps[name], _t, _speed, color)
    ax.plot(0.0, 0.0, 'k+', ms=10)
    ax.annotate('shoulder', (0.0, 0.0), textcoords='offset points', xytext=(5, 5), fontsize=8)
    _targets(ax, ['V1', 'V2', 'V3', 'V4'])
    _path_axes(ax, 'hand paths (X forward, Y down)')
    ax.invert_yaxis()
    _model_legend(ax, 'upper left')
    from matplotlib.lines import Line2D
    sp.legend(handles=[Line2D([], [], color=c, label=comps[n].label)
                       for n, c in styles.items()], fontsize=8, loc='upper right')
    sp.set_xlabel('t (s)')
    sp.set_ylabel('hand speed (m/s)')
    sp.set_title('speed', fontsize=10)
    sp.grid(alpha=0.3)
    fig.suptitle('Uno et al. Fig. 7: vertical plane with gravity (a: large up/down, '
                 'b: small front/back)', fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _draw_uno_fig9(fig_result, path, dpi):
    plt = _pyplot()
    iters = fig_result.data['iterations']
    opt = next(iter(fig_result.comparisons.values()))
    cmap = plt.get_cmap('viridis')
    fig, (ax, sp, er) = plt.subplots(1, 3, figsize=(12, 4.6), width_ratios=[1.1, 1.1, 0.8])
    for it in iters:
        color = cmap((it['iteration'] - 1) / max(len(iters) - 1, 1))
        ax.plot(it['hand'][:, 0], it['hand'][:, 1], '-', color=color, lw=1.1)
        ax.annotate(str(it['iteration']), it['hand'][-1], fontsize=7, color=color,
                    textcoords='offset points', xytext=(4, 0))
        sp.plot(it['t'], it['speed'], '-', color=color, lw=1.1)
        k = int(np.argmax(it['speed']))
        sp.annotate(str(it['iteration']), (it['t'][k], it['speed'][k]), fontsize=7,
                    color=color, textcoords='offset points', xytext=(0, 3))
    ax.plot(opt.tc.position[:, 0], opt.tc.position[:, 1], 'k-', lw=0.8, label='optimum')
    sp.plot(opt.tc.t, opt.tc.speed, 'k-', lw=0.8, label='optimum')
    _targets(ax, ['T3', 'T6'])
    _path_axes(ax, 'hand paths of iterations 1-10')
    ax.legend(fontsize=8, loc='lower left')
    sp.set_xlabel('t (s)')
    sp.set_ylabel('hand speed (m/s)')
    sp.set_title('speed profiles', fontsize=10)
    sp.grid(alpha=0.3)
    sp.legend(fontsize=8, loc='upper left')
    er.semilogy([it['iteration'] for it in iters], [it['error_norm'] for it in iters], 'o-',
                ms=3, label='|E| (end-state error)')
    er.semilogy([it['iteration'] for it in iters],
                [max(it['distance'], 1e-12) for it in iters], 's-', ms=3,
                label='max distance to optimum (m)')
    er.set_xlabel('iteration')
    er.set_title('convergence', fontsize=10)
    er.grid(alpha=0.3, which='both')
    er.legend(fontsize=8)
    fig.suptitle(f'Uno et al. Fig. 9: Newton-like scheme T3 -> T6, gamma = {FIG9_GAMMA}, '
                 'from alpha = 0', fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _draw_uno_fig9_via(fig_result, path, dpi):
    plt = _pyplot()
    iters = fig_result.data['iterations']
    opt = next(iter(fig_result.comparisons.values()))
    cmap = plt.get_cmap('viridis')
    fig, (ax, sp) = plt.subplots(1, 2, figsize=(10, 4.6))
    for it in iters:
        color = cmap(it['iteration'] / max(len(iters) - 1, 1))
        ax.plot(it['hand'][:, 0], it['hand'][:, 1], '-', color=color, lw=1.1,
                label=f'iteration {it["iteration"]}')
        sp.plot(it['t'], it['speed'], '-', color=color, lw=1.1)
        if np.isfinite(it['via_time']):
            sp.axvline(it['via_time'], color=color, lw=0.5, ls=':')
    ax.plot(opt.tc.position[:, 0], opt.tc.position[:, 1], 'k--', lw=0.8, label='optimum')
    sp.plot(opt.tc.t, opt.tc.speed, 'k--', lw=0.8, label='optimum')
    sp.axvline(opt.tc.via_times[0], color='k', lw=0.8, ls='--')
    _targets(ax, ['T3', 'P1', 'T5'])
    _path_axes(ax, 'hand paths of the learned commands')
    ax.legend(fontsize=7, loc='best')
    sp.set_xlabel('t (s)')
    sp.set_ylabel('hand speed (m/s)')
    sp.set_title('speed profiles (dotted: passage times)', fontsize=10)
    sp.grid(alpha=0.3)
    fig.suptitle('Learning T3 -> P1 -> T5 on the arm from alpha = 0 (free passage time)',
                 fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _draw_fh_fig1(fig_result, path, dpi):
    plt = _pyplot()
    a, b = fig_result.comparisons['fh1a'], fig_result.comparisons['fh1b']
    fig, axes = plt.subplots(2, 3, figsize=(12, 7.2), width_ratios=[1.1, 1.0, 1.0])
    for row, comp in enumerate((a, b)):
        ax, sp, vx = axes[row]
        _both(ax, comp, _hand, _hand_y, 'C0')
        start, goal = comp.problem.hand_start, comp.problem.hand_goal
        ax.plot(*np.c_[start, goal], ':', color='0.5', lw=1)
        if comp.problem.n_via:
            via = comp.problem.via[0]
            u = (goal - start) / np.linalg.norm(goal - start)
            foot = start + ((via - start) @ u) * u
            ax.plot(*np.c_[foot, via], ':', color='0.5', lw=1)
            ax.plot(*via, 'kx', ms=7)
            d1, d2, d3 = fig_result.data['d']
            for text, xy in ((f'd1 = {1e3 * d1:.0f} mm', 0.5 * (start + foot)),
                             (f'd2 = {1e3 * d2:.0f} mm', 0.5 * (foot + goal)),
                             (f'd3 = {1e3 * d3:.0f} mm', 0.5 * (foot + via))):
                ax.annotate(text, xy, fontsize=8, textcoords='offset points', xytext=(3, -10))
        _targets(ax, ['T3', 'T4', 'T6'])
        _path_axes(ax, f'{"AB"[row]}: path P, {comp.label}')
        _model_legend(ax, 'lower right')
        vmax = comp.mj.speed.max()
        _both(sp, comp, lambda c: (c.t - c.t[0]) / c.duration, lambda c: c.speed / vmax, 'C0')
        sp.set_xlabel('t / t_F')
        sp.set_ylabel('V / V_M (minimum jerk)')
        sp.grid(alpha=0.3)
        if comp.problem.n_via:
            cv = sp.twinx()
            _both(cv, comp, lambda c: (c.t - c.t[0]) / c.duration, _masked_curvature, 'C1')
            cv.set_ylabel('curvature C (1/m)', color='C1')
            sp.set_title('speed T (blue) and curvature C (orange)', fontsize=10)
        else:
            sp.set_title('speed profile', fontsize=10)
        _both(vx, comp, _t, lambda c: c.velocity[:, 0], 'C2')
        _both(vx, comp, _t, lambda c: c.velocity[:, 1], 'C4')
        vx.set_title('V_x (green), V_y (purple)', fontsize=10)
        vx.set_xlabel('t (s)')
        vx.set_ylabel('m/s')
        vx.grid(alpha=0.3)
    fig.suptitle('Flash & Hogan Fig. 1: point-to-point (A) and curved (B) movements',
                 fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _draw_fh_fig10a(fig_result, path, dpi):
    plt = _pyplot()
    d = fig_result.data
    fig, ax = plt.subplots(figsize=(7.5, 5))
    ax.axhspan(0.5 - d['band'], 0.5 + d['band'], color='0.9', label='0.5 +- 0.1')
    for d3, color in zip(d['curves'], _colors(len(d['curves']))):
        ax.plot(d['ratios'], d['curves'][d3], STYLE[MJ], color=color,
                label=f'minimum jerk, d3 = {d3} chord')
    pts = d['tc_points']
    ax.plot([p['d_ratio'] for p in pts], [p['tc'] for p in pts], 'o' + STYLE[TC], color='k',
            ms=4, label=f'torque change (T4 -> T6), d3 = {d["tc_d3"]} chord')
    ax.set_xlabel('d1 / (d1 + d2)')
    ax.set_ylabel('t1 / (t1 + t2)')
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc='upper left')
    ax.set_title('Flash & Hogan Fig. 10A: relative via time against relative via position',
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _draw_fh_vmax(fig_result, path, dpi):
    plt = _pyplot()
    rows = fig_result.data['rows']
    x = np.array([r['a_over_t'] for r in rows])
    fig, ax = plt.subplots(figsize=(7.5, 5))
    line = np.linspace(0.0, 1.05 * x.max(), 2)
    mean, sd = VMAX_MEASURED
    ax.fill_between(line, (mean - sd) * line, (mean + sd) * line, color='0.9',
                    label=f'measured C = {mean} +- {sd}')
    ax.plot(line, VMAX_CONSTANT * line, STYLE[MJ], color='0.3', label=f'C = {VMAX_CONSTANT}')
    ax.plot(x, [r['vmax_mj'] for r in rows], 'x', color='C0', label='minimum jerk')
    ax.plot(x, [r['vmax_tc'] for r in rows], 'o', mfc='none', color='C3',
            label='torque change')
    ax.set_xlabel('A / t (m/s)')
    ax.set_ylabel('V_max (m/s)')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title('Flash & Hogan: V_max = C A / t, random point-to-point movements',
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _draw_fh_fig11(fig_result, path, dpi):
    plt = _pyplot()
    slow, fast = fig_result.comparisons['fh11_slow'], fig_result.comparisons['fh11_fast']
    fig, (ax, sp, sc) = plt.subplots(1, 3, figsize=(12, 4.4), width_ratios=[1.1, 1.0, 1.0])
    for comp, color in ((slow, 'C0'), (fast, 'C3')):
        _both(ax, comp, _hand, _hand_y, color)
        _both(sp, comp, _t, _speed, color)
        _both(sc, comp, lambda c: (c.t - c.t[0]) / c.duration, lambda c: c.speed * c.duration,
              color)
    ax.plot(*slow.problem.via[0], 'kx', ms=7)
    _targets(ax, ['T4', 'T6'])
    _path_axes(ax, 'paths: 1.1 s (blue), 0.85 s (red)')
    _model_legend(ax, 'lower right')
    sp.set_title('speed', fontsize=10)
    sp.set_xlabel('t (s)')
    sp.set_ylabel('m/s')
    sp.grid(alpha=0.3)
    sc.set_title('speed x duration against t / T (scaled)', fontsize=10)
    sc.set_xlabel('t / T')
    sc.set_ylabel('m')
    sc.grid(alpha=0.3)
    fig.suptitle('Flash & Hogan Fig. 11: time scaling of a via-point movement', fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _draw_sweep(fig_result, path, dpi):
    plt = _pyplot()
    d = fig_result.data
    fig, axes = plt.subplots(2, len(SWEEP_CHORDS), figsize=(12, 6.5), sharex=True)
    colors = {'far': 'C0', 'near': 'C3'}
    for col, chord in enumerate(SWEEP_CHORDS):
        top, bottom = axes[0, col], axes[1, col]
        for (ch, side, model), pts in d['series'].items():
            if ch != chord:
                continue
            off = 1e3 * np.array([p['offset'] for p in pts])
            # Small vertical offsets keep overlapping step lines apart.
            shift = {('far', TC): 0.06, ('far', MJ): 0.02, ('near', TC): -0.02,
                     ('near', MJ): -0.06}[(side, model)]
            top.step(off, np.array([p['peaks'] for p in pts]) + shift, STYLE[model],
                     where='post', color=colors[side], lw=1.3,
                     label=f'{LABEL[model]}, {side} side')
            bottom.plot(off, [p['depth'] for p in pts], STYLE[model] + 'o', ms=2.5,
                        color=colors[side], lw=1.2)
            sw = d['switches'][(ch, side, model)]
            if sw is not None:
                top.axvline(1e3 * sw, color=colors[side], ls=STYLE[model], lw=0.7, alpha=0.6)
        if chord == 'T3-T5':
            top.axvline(1e3 * VIA_OFFSET, color='k', ls=':', lw=0.8)
            top.annotate('P1, P2', (1e3 * VIA_OFFSET, 2.2), fontsize=8)
        top.set_title(f'chord {chord}: number of speed peaks', fontsize=10)
        top.set_yticks([0, 1, 2, 3])
        top.grid(alpha=0.3)
        top.legend(fontsize=7, loc='upper left')
        bottom.set_title('valley depth (fraction of the peak speed)', fontsize=10)
        bottom.set_xlabel('via-point distance from the chord (mm)')
        bottom.grid(alpha=0.3)
    fig.suptitle('Open question: where does one speed peak become two? (far: away from the '
                 'body, near: towards it)', fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _draw_double_step(fig_result, path, dpi):
    plt = _pyplot()
    d = fig_result.data
    switches = sorted({tr.switch_time for tr in d['trials']})
    fig, axes = plt.subplots(2, len(switches), figsize=(4.2 * len(switches), 7.5))
    style = {'min-torque-change': ('k', '-'), 'min-jerk replan': ('C0', '--'),
             'min-jerk superpose': ('C3', ':')}
    for col, ts in enumerate(switches):
        top, bottom = axes[0, col], axes[1, col]
        for tr in (tr for tr in d['trials'] if tr.switch_time == ts):
            color, ls = style[tr.strategy]
            k = int(np.searchsorted(tr.t, ts))
            top.plot(tr.position[:, 0], tr.position[:, 1], ls, color=color, lw=1.4,
                     label=tr.strategy)
            top.plot(*tr.position[k], '.', color=color, ms=7)
            bottom.plot(tr.t, hand_speed(tr.velocity), ls, color=color, lw=1.4,
                        label=tr.strategy)
        _targets(top, d['targets'])
        _path_axes(top, f'target jumps at {1e3 * ts:.0f} ms (dot: hand-over)')
        bottom.axvline(ts, color='0.5', lw=0.8, ls=':')
        bottom.set_xlabel('t (s)')
        bottom.set_ylabel('hand speed (m/s)')
        bottom.set_title('speed', fontsize=10)
        bottom.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8, loc='best')
    fig.suptitle('Double step: torque change and both minimum-jerk take-overs', fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _draw_redundant(fig_result, path, dpi):
    plt = _pyplot()
    from mtc_planner.core.arm import Arm, ArmParams
    arm = Arm(ArmParams.uno1989_with_hand())
    d = fig_result.data
    fig, (ax, sp) = plt.subplots(1, 2, figsize=(11, 4.8), width_ratios=[1.1, 1.0])
    pts = arm.joint_positions(d['start'])
    ax.plot(pts[:, 0], pts[:, 1], '-o', color='0.5', ms=3, lw=2.5, label='start posture')
    for k, (f, color) in enumerate(zip(d['fan'], _colors(len(d['fan'])))):
        pts = arm.joint_positions(f['posture'])
        ax.plot(pts[:, 0], pts[:, 1], '-o', color=color, ms=2.5, lw=1.5, alpha=0.9)
        ax.plot(f['hand'][:, 0], f['hand'][:, 1], ':', color=color, lw=1)
        ax.plot(*f['goal'], 's', color=color, ms=4)
    ax.plot(0.0, 0.0, 'k+', ms=10)
    _path_axes(ax, 'a: from one start posture to a fan of hand goals: chosen final postures '
               '(hand paths dotted)')
    ax.title.set_fontsize(9)
    ax.legend(fontsize=8, loc='lower left')
    sw = d['sweep']
    order = np.argsort(sw['phi'])
    sp.semilogy(np.degrees(sw['phi'][order]), sw['cost'][order], 'k.-', lw=1,
                label='final posture fixed')
    sp.semilogy([np.degrees(sw['chosen_phi'])], [sw['chosen_cost']], 'o', color='C3',
                ms=8, mfc='none', mew=2, label='posture left free (chosen)')
    sp.set_xlabel('final orientation of the last link (deg)')
    sp.set_ylabel('C_T')
    sp.set_title(f'b: C_T over the last link\'s final orientation, goal '
                 f'{tuple(sw["goal"].tolist())} m', fontsize=10)
    sp.grid(alpha=0.3, which='both')
    sp.legend(fontsize=8)
    fig.suptitle('The redundant arm (three links): the final posture chosen by minimum '
                 'torque change', fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


DRAW = {
    'uno_fig3': _draw_uno_fig3, 'uno_fig4': _draw_uno_fig4, 'uno_fig5': _draw_uno_fig5,
    'uno_fig6': _draw_uno_fig6, 'uno_fig7': _draw_uno_fig7, 'uno_fig9': _draw_uno_fig9,
    'uno_fig9_via': _draw_uno_fig9_via,
    'fh_fig1': _draw_fh_fig1, 'fh_fig10a': _draw_fh_fig10a, 'fh_vmax': _draw_fh_vmax,
    'fh_fig11': _draw_fh_fig11, 'sweep': _draw_sweep, 'double_step': _draw_double_step,
    'redundant': _draw_redundant,
}
"""Figure key to drawing function ``draw(FigureResult, path, dpi)``."""


# ----------------------------------------------------------------------------- README
def _fmt(value) -> str:
    """Format a summary value for a Markdown table cell."""
    if value is None:
        return '-'
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f'{value:.4g}'
    if isinstance(value, (list, tuple)):
        return ', '.join(_fmt(v) for v in value) if value else '-'
    if isinstance(value, dict):
        return '; '.join(f'{k}: {_fmt(v)}' for k, v in value.items())
    return str(value).replace('|', '/')


def _table(columns, rows) -> list:
    """Return the Markdown lines of a table."""
    lines = ['| ' + ' | '.join(h for _, h in columns) + ' |',
             '|' + '---|' * len(columns)]
    for row in rows:
        lines.append('| ' + ' | '.join(_fmt(row.get(k)) for k, _ in columns) + ' |')
    return lines


def _verdict(claim) -> str:
    return 'holds' if claim['holds'] else '**does not hold here**'


def render_readme(summary: dict) -> str:
    """
    Return the README.md text of a reproduction summary.

    Parameters
    ----------
    summary : dict
        :meth:`mtc_planner.core.reproduction.Reproduction.summary` (with ``files``).

    Returns
    -------
    str

    """
    claims = summary['claims']
    crit = summary['criteria']
    wall = summary.get('wall_time_s')
    quick = summary['settings']['quick']
    lines = [
        '# Reproduced figures and claims',
        '',
        'Generated by `mtc-reproduce --out DIR' + (' --quick' if quick else '') + '`'
        + (f' in {wall:.0f} s' if wall is not None else '') + '; every number below is '
        'computed by that run (`summary.json` holds them all). Torque-change model (Uno, '
        'Kawato & Suzuki 1989; fast multiple-shooting solver) solid, minimum-jerk model '
        '(Flash & Hogan 1985) dashed. Coordinates in metres, shoulder at the origin; the '
        'target set is documented in `mtc_planner/core/targets.py` (the papers print no '
        'coordinates) and listed at the end.',
        '',
        f'**{summary["claims_hold"]} of {summary["claims_total"]} claims hold here.** '
        'The papers state their claims in words; the criteria that decide them are: paths '
        f'roughly straight (or two paths close) within {crit["path_rel"]:.0%} of the chord, '
        f'curved otherwise; similar peak speeds within {crit["similar_rel"]:.0%}; speed peaks '
        f'counted with a {crit["speed_peak_rel_prominence"]:.0%} prominence rule; '
        f'isochrony within {crit["isochrony_tol"]}; timing within '
        f'{crit["timing_tol"]:.0%} of the movement time; curvature where the speed exceeds '
        f'{crit["curvature_min_speed"]:.0%} of its peak; Fig. 9 within {crit["fig9_rel"]:.0%}'
        ' of the amplitude. Each claim shows its numbers, so other thresholds can be applied.',
        '',
        '## All claims',
        '',
        '| paper | figure | claim | here | where it does hold / note |',
        '|---|---|---|---|---|',
    ]
    for c in claims:
        lines.append(f'| {c["paper"]} | {c["figure"]} | {_fmt(c["claim"])} | {_verdict(c)} '
                     f'| {_fmt(c["note"]) if c["note"] else ""} |')
    for key, fig in summary['figures'].items():
        lines += ['', f'## {fig["paper"]}, {fig["figure"]}: {fig["title"]}', '']
        if fig.get('file'):
            lines += [f'![{fig["paper"]} {fig["figure"]}]({fig["file"]})', '']
        table = fig['table']
        if table['rows']:
            lines += _table(table['columns'], table['rows']) + ['']
        if fig.get('remark'):
            lines += [fig['remark'], '']
        for c in (c for c in claims if c['key'] == key):
            verdict = 'Holds' if c['holds'] else 'Does not hold here'
            lines.append(f'- {c["figure"]}: {c["claim"]} **{verdict}.** '
                         f'Numbers: {_fmt(c["numbers"])}.'
                         + (f' {c["note"][0].upper()}{c["note"][1:]}.' if c['note'] else ''))
    lines += ['', '## Movements', '',
              '| name | start (m) | goal (m) | via (m) | duration (s) | environment | '
              'description |', '|---|---|---|---|---|---|---|']
    for name, mv in summary['movements'].items():
        env = []
        if 'gravity' in mv:
            env.append(f'gravity {_fmt(mv["gravity"])} m/s^2 (vertical plane, Y down)')
        if 'spring' in mv:
            env.append(f'spring {_fmt(mv["spring"]["stiffness"])} N/m at '
                       f'{_fmt(mv["spring"]["anchor"])}')
        if 'payload_kg' in mv:
            env.append(f'payload {_fmt(mv["payload_kg"])} kg')
        lines.append(f'| {name} | {_fmt(mv["start"])} | {_fmt(mv["goal"])} | '
                     f'{"; ".join(_fmt(v) for v in mv["via"]) or "-"} | '
                     f'{_fmt(mv["duration_s"])} | {"; ".join(env) or "horizontal, free"} | '
                     f'{_fmt(mv["description"])} |')
    return '\n'.join(lines) + '\n'


# ----------------------------------------------------------------------------- main
class _Progress:
    """One line per figure on standard output; a progress bar during the sweep."""

    def __init__(self, stream):
        self.stream = stream
        self.tty = stream.isatty()
        self._last = None

    def step(self, label, done, total):
        """Redraw the bar (in place on a terminal; once, when complete, otherwise)."""
        if not self.tty and done < total:
            return
        fill = int(_BAR_WIDTH * done / total)
        text = f'      {label} [{"#" * fill}{"." * (_BAR_WIDTH - fill)}] {done}/{total}'
        end = '\n' if done >= total else ''
        self.stream.write(('\r' if self.tty else '') + text + end)
        self.stream.flush()

    def line(self, text):
        """Write one progress line."""
        self.stream.write(text + '\n')
        self.stream.flush()


def main(argv=None) -> int:
    """Run ``mtc-reproduce``; return the exit status (0 or 2)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.dpi < 20 or args.dpi > 600:
            raise _UsageError(f'--dpi must be in 20..600, got {args.dpi}')
        try:
            os.makedirs(args.out, exist_ok=True)
        except OSError as exc:
            raise _UsageError(f'--out: cannot create {args.out!r}: {exc.strerror}') from None
        if not os.access(args.out, os.W_OK):
            raise _UsageError(f'--out: {args.out!r} is not writable')
    except _UsageError as exc:
        sys.stderr.write(f'mtc-reproduce: error: {exc}\n')
        return EXIT_USAGE
    t0 = time.perf_counter()
    out = _Progress(sys.stdout)
    out.line(f'mtc-reproduce: {"reduced" if args.quick else "full"} run into {args.out}; '
             f'solver kernels ready in {warmup():.1f} s')
    rep = Reproduction(Settings.reduced() if args.quick else Settings(), on_step=out.step)
    files = {}
    for k, (key, (label, _)) in enumerate(FIGURES.items()):
        fig = rep.figure(key)
        t_draw = time.perf_counter()
        name = f'{key}.png'
        DRAW[key](fig, os.path.join(args.out, name), args.dpi)
        files[key] = name
        size = os.path.getsize(os.path.join(args.out, name))
        ok = sum(c.holds for c in fig.claims)
        out.line(f'[{k + 1:2d}/{len(FIGURES)}] {label:<38s} computed {fig.seconds:5.1f} s, '
                 f'drawn {time.perf_counter() - t_draw:4.1f} s -> {name} ({size // 1024} kB); '
                 f'{ok}/{len(fig.claims)} claims hold')
    summary = rep.summary(files, wall_time=time.perf_counter() - t0)
    with open(os.path.join(args.out, 'summary.json'), 'w', encoding='utf-8') as f:
        json.dump(summary, f, indent=1, allow_nan=False)
        f.write('\n')
    with open(os.path.join(args.out, 'README.md'), 'w', encoding='utf-8') as f:
        f.write(render_readme(summary))
    out.line(f'{summary["claims_hold"]} of {summary["claims_total"]} claims hold; wrote '
             f'summary.json and README.md in {time.perf_counter() - t0:.1f} s')
    return EXIT_OK


if __name__ == '__main__':
    sys.exit(main())
