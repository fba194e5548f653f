# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Tests of the reproduction's computations (core.reproduction and its figures), without drawing.

The claims are recomputed here from the planners and metrics directly (not through the
Reproduction's cache) and compared with the claim rows; the geometry helpers are checked
against analytic cases; and an AST check makes sure no claim's ``holds`` is a literal.
"""

import ast
import json
from pathlib import Path
import warnings

import numpy as np
import pytest
from scipy.spatial import cKDTree

from mtc_planner.core import figures_flash, figures_uno, reproduction as R
from mtc_planner.core.figures import FIGURES
from mtc_planner.core.arm import Arm
from mtc_planner.core.metrics import chord_deviation, hand_speed, number_of_speed_peaks
from mtc_planner.core.minjerk import minimum_jerk, optimal_via_time
from mtc_planner.core.planner import plan
from mtc_planner.core.problem import MovementProblem
from mtc_planner.core.targets import MOVEMENTS, SPRING_ANCHOR, SPRING_STIFFNESS, TARGETS

# The modules whose Claim(...) calls are checked (the figures and the framework).
SOURCES = [Path(m.__file__) for m in (R, figures_uno, figures_flash)]


@pytest.fixture(scope='module')
def rep():
    """Return a reduced reproduction with every figure computed."""
    out = R.Reproduction(R.Settings.reduced())
    out.run()
    return out


def _claims(rep, key):
    return rep.figure(key).claims


def _claim(rep, key, text):
    found = [c for c in _claims(rep, key) if text in c.claim]
    assert len(found) == 1, f'{len(found)} claims of {key} contain {text!r}'
    return found[0]


def _independent_tc(name, **kw):
    """Plan a targets.py movement with the torque-change model, bypassing the cache."""
    mv = MOVEMENTS[name]
    problem = MovementProblem(arm=mv.arm(), duration=mv.duration, start=mv.start,
                              goal=mv.goal, via=mv.via_array, elbow=mv.elbow, **kw)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)
        return plan(problem)


# ----------------------------------------------------------------------------- structure
def test_every_claim_has_its_fields_and_a_bool_verdict(rep):
    summary = rep.summary()
    text = json.dumps(summary, allow_nan=False)
    assert json.loads(text)['claims_total'] == len(summary['claims'])
    assert len(summary['claims']) >= 30
    for c in summary['claims']:
        assert set(c) >= {'paper', 'figure', 'claim', 'numbers', 'holds', 'note', 'key'}
        assert c['paper'] in R.PAPERS
        assert isinstance(c['holds'], bool)
        assert isinstance(c['numbers'], dict) and c['numbers'], c['claim']
        assert c['key'] in FIGURES
    assert summary['claims_hold'] == sum(c['holds'] for c in summary['claims'])
    # Both outcomes occur: the verdicts are not all the same constant.
    assert 0 < summary['claims_hold'] < summary['claims_total']
    for key, fig in summary['figures'].items():
        assert fig['table']['rows'], key
        keys = {k for k, _ in fig['table']['columns']}
        assert all(set(r) <= keys for r in fig['table']['rows']), key


def test_no_claim_verdict_is_a_literal():
    calls = [(path.name, n) for path in SOURCES for n in ast.walk(ast.parse(path.read_text()))
             if isinstance(n, ast.Call) and getattr(n.func, 'id', None) == 'Claim']
    assert len(calls) >= 30
    for name, call in calls:
        assert len(call.args) <= 4, f'{name} line {call.lineno}: holds passed by position'
        holds = [k.value for k in call.keywords if k.arg == 'holds']
        assert holds, f'{name} line {call.lineno}: Claim without holds='
        assert not isinstance(holds[0], ast.Constant), \
            f'{name} line {call.lineno}: literal holds'


def test_standard_tables_carry_the_required_columns(rep):
    table = rep.figure('uno_fig6').table.to_dict()
    keys = [k for k, _ in table['columns']]
    for k in ('cost_torque_change', 'peak_speed', 'speed_peaks', 'chord_deviation_mm',
              'spring_force_N'):
        assert k in keys
    rows = {(r['movement'], r['model']) for r in table['rows']}
    assert ('T4 -> T6, 70 N/m spring', 'torque change') in rows
    assert ('T4 -> T6, 70 N/m spring', 'minimum jerk') in rows
    via = rep.figure('uno_fig5').table.to_dict()['rows']
    assert all(len(r['via_times_s']) == 1 for r in via)


# ----------------------------------------------------------------------------- recomputed
def test_fig3_straightness_recomputed(rep):
    claim = _claim(rep, 'uno_fig3', 'in front of the body are roughly straight')
    for name, label in figures_uno._FIG3:
        res = _independent_tc(name)
        chord = np.linalg.norm(np.subtract(MOVEMENTS[name].goal, MOVEMENTS[name].start))
        rel = abs(chord_deviation(res.hand)) / chord
        assert claim.numbers['deviation_rel'][label] == pytest.approx(rel, rel=1e-6, abs=1e-9)
    assert claim.holds == (max(claim.numbers['deviation_rel'].values()) < R.PATH_REL)


def test_fig5_peak_counts_recomputed(rep):
    claim = _claim(rep, 'uno_fig5', 'one peak through P1')
    p1, p2 = _independent_tc('fig5b'), _independent_tc('fig5c')
    n1, n2 = number_of_speed_peaks(hand_speed(p1.hand_velocity)), \
        number_of_speed_peaks(hand_speed(p2.hand_velocity))
    assert claim.numbers['speed_peaks_P1'] == n1
    assert claim.numbers['speed_peaks_P2'] == n2
    assert claim.holds == (n1 == 1 and n2 == 2)
    # The note names the sweep's switch offsets, which the sweep figure holds.
    contrast = rep.figure('sweep').data['contrast']['T3-T5']
    assert f'{1e3 * contrast["far_switch"]:.1f} mm' in claim.note


def test_fig5_minimum_jerk_mirror_invariance_recomputed(rep):
    claim = _claim(rep, 'uno_fig5', 'identical paths')
    t3, t5 = TARGETS['T3'], TARGETS['T5']
    a = minimum_jerk(t3, t5, 1.0, via=TARGETS['P1'])
    b = minimum_jerk(t3, t5, 1.0, via=TARGETS['P2'])
    np.testing.assert_allclose(R.mirror_points(b.position, t3, t5), a.position, atol=1e-12)
    np.testing.assert_allclose(hand_speed(a.velocity), hand_speed(b.velocity), atol=1e-12)
    assert claim.holds
    assert claim.numbers['max_speed_difference_m_s'] < 1e-9


def test_fig6_spring_force_range_recomputed(rep):
    claim = _claim(rep, 'uno_fig6', 'spring force along the path')
    res = _independent_tc('fig6c')
    dist = np.hypot(*(res.hand - np.array(SPRING_ANCHOR)).T)
    assert claim.numbers['force_min_N'] == pytest.approx(SPRING_STIFFNESS * dist.min(),
                                                         rel=1e-6)
    assert claim.numbers['force_max_N'] == pytest.approx(SPRING_STIFFNESS * dist.max(),
                                                         rel=1e-6)
    # The anchor was placed so that the straight chord sees exactly the paper's range.
    assert claim.numbers['force_min_mj_N'] == pytest.approx(3.3, abs=1e-3)
    assert claim.numbers['force_max_mj_N'] == pytest.approx(10.4, abs=1e-9)


def test_fig7_payload_distance_recomputed(rep):
    claim = _claim(rep, 'uno_fig7', 'payload of several hundred grams')
    up, load = _independent_tc('fig7a'), _independent_tc('fig7a_payload')
    chord = np.linalg.norm(np.subtract(MOVEMENTS['fig7a'].goal, MOVEMENTS['fig7a'].start))
    # An independent (dense, brute-force) point-to-path distance.
    d = R.path_distance(up.hand, load.hand)
    dense = max(_brute_distance(up.hand, load.hand), _brute_distance(load.hand, up.hand))
    assert d == pytest.approx(dense, abs=2e-5)
    assert claim.numbers['path_distance_rel'] == pytest.approx(d / chord, rel=1e-6)
    assert claim.holds == (d / chord < R.PATH_REL)


def _brute_distance(a, b):
    """Largest distance of a's samples to b's polyline, by finely resampling b."""
    s = np.linspace(0.0, 1.0, 20 * b.shape[0])
    k = np.linspace(0.0, 1.0, b.shape[0])
    fine = np.column_stack([np.interp(s, k, b[:, j]) for j in range(2)])
    return float(cKDTree(fine).query(a)[0].max())


def test_fig9_tenth_iteration_recomputed(rep):
    claim = _claim(rep, 'uno_fig9', 'tenth iteration')
    mv = MOVEMENTS['fig9']
    problem = MovementProblem(arm=mv.arm(), duration=mv.duration, start=mv.start, goal=mv.goal)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)
        res = plan(problem, method='shooting', gamma=0.4, maxiter=9)
        opt = plan(problem)
    assert len(res.history) == 10
    tenth = res.history[9]
    assert claim.numbers['error_norm'] == pytest.approx(tenth['error_norm'], rel=1e-9)
    dist = np.max(np.hypot(*(tenth['hand'] - opt.hand).T))
    assert 1e3 * dist == pytest.approx(claim.numbers['distance_mm'], rel=1e-3)
    # The iterates approach the optimum monotonically (gamma = 0.4 damps every step).
    table = rep.figure('uno_fig9').table.rows[:10]
    dists = [r['distance_mm'] for r in table]
    assert all(b < a for a, b in zip(dists, dists[1:]))


def test_vmax_constant_recomputed(rep):
    claim = _claim(rep, 'fh_vmax', 'V_max = C A / t')
    # Analytic: the peak of 30 s^2 (1 - s)^2 is 15/8 at s = 1/2.
    assert R.VMAX_CONSTANT == pytest.approx(15.0 / 8.0, rel=1e-15)
    res = minimum_jerk((0.0, 0.3), (0.2, 0.4), 0.7)
    amp = np.hypot(0.2, 0.1)
    assert hand_speed(res.velocity).max() * 0.7 / amp == pytest.approx(1.875, rel=1e-6)
    assert claim.numbers['c_mj_min'] == pytest.approx(1.875, abs=1e-5)
    assert claim.numbers['c_mj_max'] == pytest.approx(1.875, abs=1e-5)
    assert claim.holds


def test_fig10a_band_limit_recomputed(rep):
    claim = _claim(rep, 'fh_fig10a', 'roughly 0.5')
    d3 = claim.numbers['min_d3_rel_for_band']
    # At the band's edge the relative via time at d1/(d1+d2) = 0.1 is exactly 0.5 - 0.1.
    ratio = optimal_via_time((0.0, 0.0), (0.1, d3), (1.0, 0.0), 1.0)
    assert ratio == pytest.approx(0.5 - R.ISOCHRONY_TOL, abs=1e-6)
    # Symmetric via points pass at half time, whatever d3 (mirror symmetry of C_J).
    for h in (0.1, 0.5, 1.0):
        assert optimal_via_time((0.0, 0.0), (0.5, h), (1.0, 0.0), 1.0) == pytest.approx(0.5)
    worst = claim.numbers['max_abs_deviation_from_half_by_d3_rel']
    assert claim.holds == all(v <= R.ISOCHRONY_TOL for v in worst.values())


def test_sweep_switch_offsets_recomputed(rep):
    sweep = rep.figure('sweep')
    res = sweep.data['resolution']
    for (chord, side, model), sw in sweep.data['switches'].items():
        if model != R.MJ:
            continue
        a, b, mid, n = R._chord_frame(chord)
        sign = 1.0 if side == 'far' else -1.0

        def peaks(d):
            r = minimum_jerk(a, b, R.SWEEP_DURATION, via=mid + sign * d * n)
            return number_of_speed_peaks(hand_speed(r.velocity))

        assert peaks(sw) == 2
        assert peaks(sw - res) == 1
    # The torque-change switch of one series, planned directly.
    chord, side = 'T4-T6', 'near'
    sw = sweep.data['switches'][(chord, side, R.TC)]
    a, b, mid, n = R._chord_frame(chord)
    for d, want in ((sw, 2), (sw - res, 1)):
        problem = MovementProblem(arm=Arm(), duration=R.SWEEP_DURATION, start=a, goal=b,
                                  via=mid - d * n)
        got = number_of_speed_peaks(hand_speed(plan(problem).hand_velocity))
        assert got == want, d


def test_sweep_contrast_claim_matches_switches(rep):
    claim = _claim(rep, 'sweep', 'On the chord T3 T5')
    far = rep.figure('sweep').data['switches'][('T3-T5', 'far', R.TC)]
    near = rep.figure('sweep').data['switches'][('T3-T5', 'near', R.TC)]
    assert claim.numbers['far_switch_mm'] == pytest.approx(1e3 * far)
    assert claim.numbers['near_switch_mm'] == pytest.approx(1e3 * near)
    assert claim.holds == (near < far)


# ----------------------------------------------------------------------------- helpers
def test_path_distance_of_two_samplings_of_one_curve_is_zero():
    s1, s2 = np.linspace(0, np.pi, 301), np.linspace(0, np.pi, 997) ** 1.01 / np.pi ** 0.01
    circle = lambda s: np.column_stack([np.cos(s), np.sin(s)])   # noqa: E731
    # Chord sagitta of the coarser sampling: h^2 / 8 for unit radius.
    assert R.path_distance(circle(s1), circle(s2)) < (np.pi / 300) ** 2 / 8 + 1e-12
    shifted = circle(s2) + np.array([0.0, 0.01])
    assert R.path_distance(circle(s1), shifted) == pytest.approx(0.01, rel=0.05)


def test_bulge_sign_and_mirror():
    s = np.linspace(0.0, 1.0, 101)
    # A chord from (-0.1, 0.4) to (0.1, 0.4): a bulge to larger Y is away from the shoulder.
    away = np.column_stack([-0.1 + 0.2 * s, 0.4 + 0.02 * np.sin(np.pi * s)])
    assert R.bulge_from_shoulder(away) == pytest.approx(0.02, rel=1e-3)
    toward = R.mirror_points(away, (-0.1, 0.4), (0.1, 0.4))
    assert R.bulge_from_shoulder(toward) == pytest.approx(-0.02, rel=1e-3)
    np.testing.assert_allclose(R.mirror_points(toward, (-0.1, 0.4), (0.1, 0.4)), away,
                               atol=1e-15)
    # Reversing the direction of travel keeps the bulge's side.
    assert R.bulge_from_shoulder(away[::-1]) == pytest.approx(0.02, rel=1e-3)


def test_speed_valley_of_two_bumps():
    t = np.linspace(0.0, 1.0, 1001)
    speed = np.exp(-((t - 0.3) / 0.1) ** 2) + 0.8 * np.exp(-((t - 0.7) / 0.1) ** 2)
    v = R.speed_valley(t, speed)
    k = int(np.argmin(np.where((t > 0.3) & (t < 0.7), speed, np.inf)))
    assert v['time'] == pytest.approx(t[k])
    assert v['depth'] == pytest.approx((speed[700] - speed[k]) / speed.max(), rel=1e-2)
    assert R.speed_valley(t, np.sin(np.pi * t)) is None


def test_series_switch_bisects_to_the_step():
    step = 0.0123
    grid = [{'offset': d, 'peaks': 2 if d >= step else 1} for d in np.linspace(0, 0.05, 6)]
    sw = R.series_switch(grid, lambda d: 2 if d >= step else 1, 12)
    assert step <= sw <= step + 0.01 / 2 ** 12
    assert R.series_switch(grid) == pytest.approx(0.02)
    assert R.series_switch([{'offset': 0.0, 'peaks': 1}]) is None


def test_bad_input_is_rejected():
    with pytest.raises(ValueError, match='side'):
        R.sweep_point('T3-T5', 'left', 0.05, R.MJ)
    with pytest.raises(ValueError, match='unknown figure'):
        R.Reproduction().figure('fig99')


def test_double_step_recomputed(rep):
    """The double-step numbers from independent plans: superposition, replans, path lengths."""
    from mtc_planner.core.double_step import DOUBLE_STEP as spec

    arm = Arm()
    a, b, c = (np.array(TARGETS[n]) for n in (spec.start, spec.goal, spec.new_goal))
    x1 = minimum_jerk(a, b, spec.first_duration, dt=None).spline
    x2 = minimum_jerk(np.zeros(2), c - b, spec.second_duration, dt=None).spline
    rows = {(r['switch_s'], r['strategy']): r for r in rep.figure('double_step').table.rows}
    first = plan(MovementProblem(arm=arm, duration=spec.first_duration, start=a, goal=b))
    for ts in spec.switch_times:
        # Superposition: the whole path is x1 (held at B after T1) plus x2 from the jump.
        t = np.arange(0.0, ts + spec.second_duration + 5e-4, 1e-3)
        path = x1(np.minimum(t, spec.first_duration)) + x2(np.clip(t - ts, 0.0, None))
        length = np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1))
        assert rows[(ts, 'min-jerk superpose')]['path_length_mm'] == pytest.approx(
            1e3 * length, abs=1e-6)
        # Torque change replanned from the first movement's state at ts.
        k = int(round(ts / 1e-3))
        state = np.concatenate([first.joint_positions[k], first.joint_velocities[k],
                                first.torques[k]])
        second = plan(MovementProblem.from_state(arm, state, duration=spec.second_duration,
                                                 goal=c))
        whole = np.concatenate([first.hand[:k], second.hand])
        length = np.sum(np.linalg.norm(np.diff(whole, axis=0), axis=1))
        assert rows[(ts, 'min-torque-change')]['path_length_mm'] == pytest.approx(
            1e3 * length, abs=1e-6)
        assert rows[(ts, 'min-torque-change')]['cost_torque_change'] == pytest.approx(
            second.cost_torque_change, rel=1e-9)
        assert rows[(ts, 'min-jerk replan')]['cost_jerk'] < \
            rows[(ts, 'min-jerk superpose')]['cost_jerk']
    cont = _claim(rep, 'double_step', 'Superposing')
    assert cont.holds and cont.numbers['largest_jump'] <= R.HANDOVER_ATOL


def test_redundant_arm_figure_chooses_the_sweep_minimum(rep):
    fig = rep.figure('redundant')
    assert all(c.holds for c in fig.claims), [c.numbers for c in fig.claims]
    sweep = fig.data['sweep']
    finite = np.isfinite(sweep['cost'])
    # The sweep sees other orientations cost more (not a flat line), and its best is the
    # chosen posture's.
    assert np.nanmax(sweep['cost']) > 2.0 * sweep['chosen_cost']
    k = int(np.nanargmin(np.where(finite, sweep['cost'], np.nan)))
    assert abs(sweep['phi'][k] - sweep['chosen_phi']) < 1e-12
    for row in fig.table.rows:
        assert row['converged'] and row['transversality'] < 1e-6
