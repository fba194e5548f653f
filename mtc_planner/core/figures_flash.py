# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The figures of Flash & Hogan (1985) and the double step of Flash & Henis (1991).

Each function takes the :class:`~mtc_planner.core.reproduction.Reproduction` (which memoises
the movements that figures share) and returns a
:class:`~mtc_planner.core.reproduction.FigureResult` whose claims are decided by the criteria
of :mod:`~mtc_planner.core.reproduction`:

* Flash & Hogan Fig. 1, a point-to-point and a curved via-point movement; Fig. 10A, the
  relative via-point time t1 / (t1 + t2) against d1 / (d1 + d2); Fig. 11, time scaling; and
  the relation V_max = 1.875 A / t on random point-to-point movements (their movements are
  :data:`~mtc_planner.core.reproduction.FH_MOVEMENTS`);
* the double-step figure (a target jump mid-movement, Flash & Henis 1991), computed by
  :mod:`~mtc_planner.core.double_step`, with its claims (and Hoff & Arbib's 1993 replanning
  from the moving state) decided here.

The functions are private: :data:`mtc_planner.core.figures.FIGURES` is their interface.
"""

from __future__ import annotations

import numpy as np

from mtc_planner.core.double_step import DOUBLE_STEP, run_double_step, STRATEGIES
from mtc_planner.core.metrics import (chord_geometry, hand_speed, number_of_speed_peaks,
                                      via_time_ratio)
from mtc_planner.core.minjerk import optimal_via_time
from mtc_planner.core.path_measures import path_distance, relative_deviation, speed_valley
from mtc_planner.core.reproduction import (
    _standard_table, _T4, _T6, Claim, curvature_peak, DT, FigureResult, FLASH_HENIS,
    FLASH_HOGAN, HANDOVER_ATOL, HOFF_ARBIB, IDENTICAL_ATOL, ISOCHRONY_TOL, MJ, MODEL_NAMES,
    Reproduction, Table, TC, THIS_PROJECT, TIMING_TOL, VMAX_CONSTANT, VMAX_MEASURED, VMAX_SEED)
from mtc_planner.core.targets import Movement

# The figure functions are reached through mtc_planner.core.figures.FIGURES.
__all__ = []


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


# ----------------------------------------------------------------------------- Flash & Henis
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
