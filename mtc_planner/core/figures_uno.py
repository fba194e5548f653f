# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The figures of Uno et al. (1989): Figs. 3 to 7 and 9, and the paper's open questions.

Each function takes the :class:`~mtc_planner.core.reproduction.Reproduction` (which memoises
the movements that figures share) and returns a
:class:`~mtc_planner.core.reproduction.FigureResult` whose claims are decided by the criteria
of :mod:`~mtc_planner.core.reproduction`:

* Figs. 3 and 4, free movements in front of the body and from the arm stretched sideways,
  and Table 1's range of viscosities;
* Fig. 5, via points mirrored about a chord; Fig. 6, a hand spring; Fig. 7, the vertical
  plane with gravity, a payload and reversed movements;
* Fig. 9, the iterations of the paper's Newton-like scheme (``method='shooting'``), and the
  learning controller on a via-point movement (:mod:`~mtc_planner.core.reproduction_learning`);
* the open questions: where one speed peak becomes two as the via point moves away from the
  chord (the sweep, Fig. 5 text), and the final posture a redundant arm chooses
  (Discussion, :mod:`~mtc_planner.core.redundant_figure`).

The functions are private: :data:`mtc_planner.core.figures.FIGURES` is their interface.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from mtc_planner.core import redundant_figure
from mtc_planner.core.arm import ArmParams
from mtc_planner.core.metrics import chord_deviation, number_of_speed_peaks
from mtc_planner.core.path_measures import (bulge_from_shoulder, mirror_points, path_distance,
                                            relative_deviation, spring_force_range)
from mtc_planner.core.planner import plan
from mtc_planner.core.problem import MovementProblem
from mtc_planner.core.reproduction import (
    _chord_frame, _quiet, _standard_table, ASYMMETRY_ATOL, Claim, Comparison, Curve,
    curvature_peak, DT, FIG9_GAMMA, FIG9_ITERATIONS, FIG9_REL, FigureResult, FLASH_HOGAN,
    IDENTICAL_ATOL, MJ, MODEL_NAMES, PATH_REL, Reproduction, series_switch, SHOOTING_MAXITER,
    SIMILAR_REL, SPRING_FORCE_PAPER, SPRING_FORCE_TOL, sweep_point, SWEEP_CHORDS, SWEEP_SIDES,
    Table, TC, TIMING_TOL, UNO, VISCOSITY_RANGE)
from mtc_planner.core.targets import MOVEMENTS, TARGETS, VIA_OFFSET

# The figure functions are reached through mtc_planner.core.figures.FIGURES.
__all__ = []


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


def _uno_fig9_via(rep: Reproduction) -> FigureResult:
    """Compute the learning figure of T3 -> P1 -> T5 (:mod:`.reproduction_learning`)."""
    from mtc_planner.core.reproduction_learning import learned_via_figure
    return learned_via_figure(rep)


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


# ----------------------------------------------------------------------------- the redundant arm
def _redundant(rep: Reproduction) -> FigureResult:
    """Return the redundant arm's figure (:mod:`~mtc_planner.core.redundant_figure`)."""
    numbers = redundant_figure.compute(quick=rep.settings.quick)
    columns = [('goal', 'hand goal (m)'), ('posture_deg', 'chosen final posture (deg)'),
               ('cost', 'C_T'), ('nit', 'iterations'), ('converged', 'converged'),
               ('transversality', 'transversality residual (rel.)')]
    sw = numbers['sweep']
    remark = (f'For the goal {sw["goal"].tolist()} m the criterion turns the last link to '
              f'{np.degrees(sw["chosen_phi"]):.1f} deg (C_T {sw["chosen_cost"]:.4g}); the '
              f'sweep over its orientation has its least C_T '
              f'{np.nanmin(sw["cost"]):.4g} there.')
    return FigureResult('redundant', UNO, 'Discussion (open question)',
                        'The redundant arm: the final posture chosen by minimum torque change',
                        {}, numbers, Table(columns, redundant_figure.table_rows(numbers)),
                        [Claim(UNO, 'Discussion', c, n, holds=h, note=note)
                         for c, n, h, note in redundant_figure.claims(numbers)],
                        remark=remark)
