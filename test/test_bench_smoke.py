# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Smoke test of the benchmarks (bench/): every benchmark's correctness checks on tiny sizes.

No timing is asserted: the checks that the methods solved the same problem, the baselines'
dynamics and solutions, the minimum-jerk oracles, the learning run's optimum, the node round
trips and the simulator's executed states, the verdicts and the README rendering.
"""

from pathlib import Path
import sys

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from bench import harness, render_readme, solvers, verdicts  # noqa: E402
from bench.baselines import casadi_collocation, solve_bvp  # noqa: E402
from mtc_planner.core.arm import Arm  # noqa: E402
from mtc_planner.core.forces import Spring  # noqa: E402
from mtc_planner.core.hamiltonian import KernelModel  # noqa: E402


@pytest.fixture(scope='module')
def free():
    problem = harness.bench_problem('free')
    return problem, solvers.reference(problem)


@pytest.mark.parametrize('arm', [
    Arm(gravity=(0.0, 9.81), payload_mass=0.3, hand_force=Spring(70.0, (0.0, 0.2))),
    Arm(harness.three_link_params(), gravity=(1.0, -3.0), hand_force=Spring(20.0, (0.1, 0.3))),
], ids=['two_link_gravity_spring_payload', 'three_link'])
def test_casadi_dynamics_equal_the_arm(arm):
    rng = np.random.default_rng(7)
    f = casadi_collocation.arm_dynamics(KernelModel.from_arm(arm))
    n = arm.n
    for _ in range(5):
        x = rng.uniform(-1.0, 1.0, 3 * n)
        u = rng.uniform(-1.0, 1.0, n)
        xdot = np.array(f(x, u)).ravel()
        qdd = arm.forward_dynamics(x[:n], x[n:2 * n], x[2 * n:])
        np.testing.assert_allclose(xdot, np.r_[x[n:2 * n], qdd, u], rtol=1e-10, atol=1e-10)


def test_collocation_baseline_solves_the_same_problem(free):
    problem, ref = free
    hs = casadi_collocation.HermiteSimpson(problem, intervals=40, expand=False)
    res = hs.solve()
    check = solvers.check_solution(problem, res, ref)
    assert check['same_problem'], check
    assert check['path_diff_mm'] < 0.01


def test_collocation_baseline_via_point_time_is_free():
    problem = harness.via_problem(1)
    ref = solvers.reference(problem)
    res = casadi_collocation.HermiteSimpson(problem, intervals=40, expand=False).solve()
    assert solvers.check_solution(problem, res, ref)['same_problem']
    assert res.via_times[0] == pytest.approx(ref.via_times[0], abs=1e-4)


def test_solve_bvp_baseline_with_a_via_point():
    problem = harness.via_problem(1)
    ref = solvers.reference(problem)
    res = solve_bvp.solve_state_costate_bvp(problem, tol=1e-5)
    check = solvers.check_solution(problem, res, ref)
    assert check['same_problem'], check
    assert res.via_times[0] == pytest.approx(ref.via_times[0], abs=1e-6)


def test_the_check_rejects_another_problem(free):
    problem, ref = free
    other = harness.sweep_problem(0.6)
    res = solvers.reference(other)
    check = solvers.check_solution(problem, res, ref)
    assert not check['same_problem']
    assert check['ct_rel_diff'] > solvers.CT_RTOL


def test_project_rows_check_before_timing(monkeypatch):
    rows = solvers.project_rows(['free'], repeats=2, budget_s=0.1, profile=False,
                                methods=('msn',))
    assert [r['method'] for r in rows] == ['msn']
    assert rows[0]['same_problem'] and rows[0]['path_diff_mm'] < 0.01
    assert rows[0]['time']['repeats'] >= 1
    # A method slower than _SLOW_S is timed once and skipped on the next movements (the
    # paper's shooting, about 13 s a solve: checked against msn in test_core_mtc_solvers).
    monkeypatch.setattr(solvers, '_SLOW_S', 0.0)
    rows = solvers.project_rows(['free', 'spring'], repeats=5, budget_s=0.1, profile=False,
                                methods=('msn',))
    assert rows[0]['same_problem'] and rows[0]['time']['repeats'] == 1
    assert 'not repeated' in rows[1]['skipped']


def test_breakdown_parts_add_up(free):
    parts = solvers.breakdown(free[0], repeats=2)
    assert parts['total'] > 0 and all(parts[k] >= 0 for k in
                                      ('solver_construction', 'minimum_jerk_guess', 'sampling'))
    assert parts['newton_and_rest'] == pytest.approx(
        parts['total'] - parts['solver_construction'] - parts['minimum_jerk_guess']
        - parts['sampling'])


def test_scaling_axes_include_three_links():
    problem = harness.three_link_problem(3)
    assert problem.n == 3
    row = solvers._scaling_row('links', 3, problem, repeats=1, budget_s=0.1,
                               with_casadi=False)
    assert row['same_problem'], row


def test_minjerk_oracles():
    from bench import minjerk_rate
    assert minjerk_rate._check_point_to_point(harness.sweep_problem(0.5)) < 1e-12
    assert minjerk_rate._check_via(harness.via_problem(3)) < 1e-9


def test_learning_in_process_reaches_the_optimum():
    from bench.learning import learning_in_process
    out = learning_in_process(quick=True)
    assert out['correct'], out


def test_learning_under_noise_quick():
    from bench.learning import learning_under_noise
    out = learning_under_noise(quick=True)
    assert out['correct'], out
    assert set(out['cases']) == {'sigma=0.0001', 'sigma=0.001', 'sigma=0.0001,motor=0.05'}
    assert out['via']['noise-free']['rollouts'] <= 60


def test_summary_quartiles():
    s = harness.summary([0.001, 0.002, 0.003, 0.004, 0.005])
    assert (s['median_ms'], s['q1_ms'], s['q3_ms'], s['min_ms'], s['max_ms']) == \
        pytest.approx((3.0, 2.0, 4.0, 1.0, 5.0))


def test_interleaved_timing_pairs_the_rounds():
    calls = []
    (first, second), ratios = harness.measure_interleaved(
        [lambda: calls.append('a'), lambda: calls.append('b')], repeats=4, warmup=1)
    assert calls == ['a', 'b'] * 5
    assert first['repeats'] == second['repeats'] == 4 and ratios.shape == (1, 4)


def test_redundant_ratio_verdict_prefers_the_alternating_measurement():
    two = {'axis': 'links', 'value': 2, 'time': harness.summary([0.4e-3])}
    three = {'axis': 'links, posture free', 'value': 3, 'time': harness.summary([1.8e-3])}
    # Rows timed apart: 1.8 / 0.4 = 4.5, missed.
    assert verdicts._redundant_targets([two, three])[1]['met'] is False
    three['against_two_link'] = {'two_link': harness.summary([0.6e-3]),
                                 'three_link': harness.summary([1.9e-3]),
                                 'ratio_median': 3.1, 'ratio_q1': 3.0, 'ratio_q3': 3.3}
    rows = verdicts._redundant_targets([two, three])
    assert rows[1]['measured'] == 3.1 and rows[1]['met'] is True
    assert rows[0]['measured'] == pytest.approx(1.8) and rows[0]['met'] is True
    three['against_two_link']['ratio_median'] = 4.2
    missed = verdicts._redundant_targets([two, three])[1]
    assert missed['met'] is False and 'in alternation' in missed['limit']


def _results(free_ms, casadi_ms):
    row = {'movement': 'free', 'method': 'msn', 'backend': 'numba', 'nit': 3, 'samples': 501,
           'path_diff_mm': 1e-4, 'same_problem': True, 'time': harness.summary([free_ms / 1e3])}
    cas = {'movement': 'free', 'method': 'casadi-hs', 'variant': 'solve alone (SX)',
           'same_problem': True, 'time': harness.summary([casadi_ms / 1e3])}
    return {'solvers': {'project': [row], 'baselines': [cas]}}


def test_verdicts_judge_the_figures():
    met = verdicts.evaluate(_results(0.4, 50.0))
    assert met[0]['met'] is True and met[2]['met'] is True
    # 0.4 ms meets the 0.5 ms target but not the 0.25 ms moonshot.
    assert 'moonshot' in met[1]['target'] and met[1]['met'] is False
    assert verdicts.evaluate(_results(0.2, 50.0))[1]['met'] is True
    missed = verdicts.evaluate(_results(0.9, 50.0))
    assert missed[0]['met'] is False and missed[2]['met'] is False
    assert '3 Newton iterations' in missed[0]['limit']
    assert all(row['met'] is None for row in met[3:])


def test_verdicts_of_the_netns_series_and_the_stops():
    res = {'latency': {'netns': {'round_trip': {'p50_ms': 3.0, 'p99_ms': 30.0, 'max_ms': 50.0,
                                                'count': 300}, 'failed': 0}},
           'stop': {'node': 'arm_sim', 'busy': 2, 'stops': 20, 'over_budget': 0, 'hung': 1,
                    'bad_exit': [], 'time': {'max_ms': 600.0}}}
    rows = {r['target']: r for r in verdicts.evaluate(res)}
    netns = [r for t, r in rows.items() if t.startswith('across network namespaces')]
    assert [r['met'] for r in netns] == [False, True] and netns[0]['measured'] == 30.0
    stop = next(r for t, r in rows.items() if t.startswith('a node stops'))
    assert stop['met'] is False and '1 hung' in stop['limit']
    skipped = verdicts.evaluate({'latency': {'netns': {'skipped': 'not root'}}})
    assert any(r['met'] is None and 'not root' in r['limit'] for r in skipped)


def test_verdicts_of_learning_under_noise():
    case = {'terminal_mm': 0.1, 'path_mm': 0.3, 'rollouts': 295}
    res = {'learning_noise': {'seeds': 5, 'cases': {
        'sigma=0.0001': {'fig3b': case, 'fig4': dict(case, path_mm=0.45)},
        'sigma=0.001': {'fig3b': dict(case, terminal_mm=3.1, path_mm=4.5)}},
        'via': {'noise-free': {'path_mm': 0.013, 'rollouts': 36, 'via_time_error_ms': 0.03}}}}
    rows = [r for r in verdicts.evaluate(res) if 'sensor noise' in r['target']
            or 'via-point learning' in r['target']]
    assert [r['met'] for r in rows] == [True, False, True]
    assert rows[0]['measured'] == 0.45 and 'fig3b: end 3.10 mm' in rows[1]['limit']


def test_render_between_the_markers():
    res = {**_results(0.9, 50.0), 'date': 'today', 'machine': {'cpu': 'cpu'}, 'versions': {}}
    res['targets'] = verdicts.evaluate(res)
    section = render_readme.render(res)
    assert '**missed**' in section and '| free | msn |' in section
    text = f'# x\n\n## Benchmarks\n\n{render_readme.BEGIN}\nold\n{render_readme.END}\ntail\n'
    out = render_readme.replace_section(text, section)
    assert 'old' not in out and out.endswith(f'{render_readme.END}\ntail\n')
    assert render_readme.replace_section(out, section) == out
    with pytest.raises(ValueError):
        render_readme.replace_section('# no markers\n', section)


@pytest.mark.ros
def test_planner_node_round_trips():
    from bench import ros_bench
    out = ros_bench.planner_latency(sequential=2, burst=3)
    assert out['correct'], out['errors']
    assert out['min-torque-change']['burst']['requests'] == 3


@pytest.mark.ros
def test_simulator_executes_the_profile():
    from bench import ros_bench
    out = ros_bench.simulator_speed(duration=0.3, repeats=1)
    assert out['correct'], out['runs']
    # The same profile without markers (issue 18's comparison) is measured and correct too.
    assert out['markers_off']['correct'] and 'markers_overhead' in out


def test_scaling_row_of_the_free_posture_agrees_with_both_references():
    row = solvers._free_posture_row(repeats=1, budget_s=0.1, with_casadi=True)
    assert row['same_problem'] and row['path_diff_mm'] < 0.01
    # The alternating measurement is there (its values are timings: judged in make bench).
    paired = row['against_two_link']
    assert paired['two_link']['repeats'] == paired['three_link']['repeats'] >= 1
    assert paired['ratio_q1'] <= paired['ratio_median'] <= paired['ratio_q3']
    assert row['casadi']['same_problem'] and row['casadi']['path_diff_mm'] < 0.01


@pytest.mark.ros
def test_goal_stream_bench_measures_latency_and_a_lead():
    from bench.goal_bench import goal_latency
    # Leads long enough for a loaded machine (at the 60 ms default one goal of two was late in
    # a fresh-clone run): this checks the bench, not the machine.
    out = goal_latency(goals_per_lead=2, leads=(0.2,), lead=0.15)
    # The hand-over is the lead after the goal: the latency cannot be shorter.
    assert out['default_lead_s'] == 0.15
    assert out['latency']['count'] == 2 and out['latency']['min_ms'] >= 1e3 * 0.15
    assert out['per_lead'][0]['lead_s'] == 0.2
    assert out['safe_lead_s'] in (None, 0.2)
