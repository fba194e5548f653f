# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Render ``bench/results.json`` as markdown tables into README.md, between the bench markers.

The section between ``<!-- bench:begin -->`` and ``<!-- bench:end -->`` is replaced; the rest
of the README is left as it is. Usage::

    python bench/render_readme.py [--results bench/results.json] [--readme README.md]
    python bench/render_readme.py --stdout      # print the section only
"""

import argparse
import json
from pathlib import Path
import sys

__all__ = ['render', 'replace_section', 'BEGIN', 'END', 'main']

BEGIN = '<!-- bench:begin -->'
END = '<!-- bench:end -->'
ROOT = Path(__file__).resolve().parents[1]


def _num(x, digits: int = 3) -> str:
    if x is None:
        return 'n/a'
    if isinstance(x, bool):
        return 'yes' if x else 'no'
    x = float(x)
    if x != x:
        return 'n/a'
    if x == 0:
        return '0'
    if abs(x) >= 1e5 or abs(x) < 1e-3:
        return f'{x:.1e}'
    return f'{x:.{digits}g}' if abs(x) < 10 ** digits else f'{x:.0f}'


def _time(row) -> tuple:
    t = row.get('time') if row else None
    if not t:
        return ('n/a', 'n/a', 'n/a')
    return (_num(t['median_ms']), f"{_num(t['q1_ms'])}-{_num(t['q3_ms'])}",
            f"{_num(t['min_ms'])}-{_num(t['max_ms'])} ({t['repeats']})")


def _table(head, rows) -> list:
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    lines += ['| ' + ' | '.join(str(c) for c in r) + ' |' for r in rows]
    return lines + ['']


def _header(res) -> list:
    m, v = res.get('machine', {}), res.get('versions', {})
    load = ', '.join(f'{x:.2f}' for x in m.get('load_average_at_start', []))
    src = res.get('source', {})
    changed = ', '.join(src.get('changed_files', [])) or 'files'
    commit = (src.get('commit') or '?')[:10]
    if src.get('dirty'):
        commit += f' with local changes to {changed}'
    lines = [f"Measured by `make bench` ({res.get('date', '?')}, commit {commit}, "
             f"{res.get('wall_s', 0):.0f} s) "
             f"on {m.get('cpu', '?')}, {m.get('cores', '?')} cores, "
             f"{m.get('memory_gib', '?')} GiB, {m.get('os', '')} (load average at start "
             f"{load}: the cores are shared; benchmark priority {res.get('priority', '?')}). "
             f'Python {v.get("python")}, numpy '
             f'{v.get("numpy")}, scipy {v.get("scipy")}, numba {v.get("numba")}, casadi '
             f'{v.get("casadi")}, rclpy {v.get("rclpy")}. Every time is a median over '
             'repeats with its interquartile range and extremes (repeats in brackets); all '
             'figures are in `bench/results.json`.', '']
    if res.get('quick'):
        lines += ['**Quick run** (`--quick`): few repeats and cases, not the figures to quote.',
                  '']
    if res.get('failed'):
        lines += [f"**Failed sections**: {', '.join(res['failed'])} (tracebacks in the "
                  'results).', '']
    return lines


def _targets(res) -> list:
    rows = []
    for t in res.get('targets', []):
        verdict = {True: 'met', False: '**missed**', None: 'not measured'}[t['met']]
        measured = 'n/a' if t['measured'] is None else f"{_num(t['measured'])} {t['unit']}"
        rows.append((t['target'], measured, verdict, t.get('limit') or t.get('note') or ''))
    return ['### Targets', ''] + _table(('target', 'measured', 'verdict',
                                         'what limits it (measured)'), rows)


def _solver_rows(doc, label) -> list:
    rows = []
    for r in doc.get('project', []) + doc.get('baselines', []):
        if 'skipped' in r:
            continue
        method = r['method'] + (f" ({r['variant']})" if r.get('variant') else '')
        med, iqr, ext = _time(r)
        rows.append((r['movement'], method, r.get('backend', label), med, iqr, ext,
                     _num(r.get('nit')), _num(r.get('path_diff_mm')),
                     _num(r.get('ct_rel_diff')), 'yes' if r.get('same_problem') else '**no**'))
    return rows


def _solvers(res) -> list:
    head = ('movement', 'method', 'backend', 'median ms', 'IQR ms', 'min-max ms (n)',
            'iterations', 'path diff mm', 'C_T rel. diff', 'same problem')
    rows = _solver_rows(res.get('solvers', {}), 'numba')
    rows += _solver_rows(res.get('solvers_numpy', {}), 'numpy')
    warm = res.get('solvers', {}).get('warmup_s')
    warm_np = res.get('solvers_numpy', {}).get('warmup_s')
    return ['### 1. Minimum torque-change solves', '',
            'Free T3 -> T6 (0.5 s), via point T3 -> P1 -> T5 (1 s), large T7 -> T8 (1 s), '
            'spring T4 -> T6 against 70 N/m (0.6 s), output every 1 ms. A project solve is '
            '`plan_min_torque_change(problem, method)` (set-up, iterations, sampling at '
            '1 ms). "path diff" is the largest hand-path difference from the reference '
            "(scipy's solve_bvp at tol 1e-8, independent of the project's solvers); "
            '"same problem": boundary '
            'values within 1e-6 and C_T within 0.01 % of the reference, checked before '
            'timing. CasADi: Hermite-Simpson, 250 intervals, IPOPT (`bench/baselines/`). '
            f'Warm-up in a fresh process (numba cache load or compile): {_num(warm)} s '
            f'(numpy backend: {_num(warm_np)} s).', ''] + _table(head, rows)


def _minjerk(res) -> list:
    rows = []
    for name, r in res.get('minjerk', {}).items():
        def rate(kind):
            return _num(r.get(kind, {}).get('plans_per_s'))
        rows.append((name, r.get('n_via'), rate('spline'), rate('sampled'), rate('front_door'),
                     f"{r.get('check')} ({_num(r.get('check_error_m'))} m)"))
    return ['### 2. Minimum-jerk plans per second', '',
            '"spline": `minimum_jerk(..., dt=None)`; "sampled": hand trajectory at 1 ms; '
            '"front door": `plan(problem, model="min-jerk")` (what the node runs: inverse '
            'kinematics, inverse dynamics, costs).', ''] + _table(
        ('movement', 'via points', 'spline /s', 'sampled /s', 'front door /s', 'check'), rows)


def _node(res) -> list:
    node = res.get('planner_node', {})
    if 'error' in node or not node:
        return ['### 3. Planner node over DDS', '', 'Not measured (see the results).', '']
    rows = []
    count = node.get('min-torque-change', {}).get('sequential', {}).get('count')
    after = node.get('first_after_settle')
    settled = '' if not after else (
        f"; to a fresh node one second after its endpoints matched: "
        f"{_num(after['latency_ms'])} ms (solve {_num(after['solve_ms'])} ms)")
    for model in ('min-torque-change', 'min-jerk'):
        r = node.get(model, {})
        s, b = r.get('sequential', {}), r.get('burst', {})
        lat = b.get('latency', {})
        rows.append((model, _num(s.get('p50_ms')), _num(s.get('p99_ms')),
                     _num(r.get('solve_time_p50_ms')), b.get('requests'),
                     _num(b.get('wall_s')), _num(b.get('throughput_per_s')),
                     _num(lat.get('p50_ms')), _num(lat.get('p99_ms'))))
    return ['### 3. Planner node over DDS', '',
            'PlanRequest published in this process, PlanResult received from `planner_node` '
            f"in another ({node.get('movement')}); {count} sequential requests per model, "
            'then a burst. Node start to matched endpoints: '
            f"{_num(node.get('startup_s'))} s; first request: "
            f"{_num(node.get('first_request_ms'))} ms end to end (node-reported solve "
            f"{_num(node.get('first_request_solve_ms'))} ms){settled}; every answer checked "
            'against the in-process plan: '
            f"{'passed' if node.get('correct') else 'FAILED'}.", ''] + _table(
        ('model', 'p50 ms', 'p99 ms', 'node solve p50 ms', 'burst', 'burst wall s',
         'throughput /s', 'burst p50 ms', 'burst p99 ms'), rows)


def _simulator(res) -> list:
    sim = res.get('simulator', {})
    if 'error' in sim or not sim:
        return ['### 4. Simulator', '', 'Not measured (see the results).', '']
    core = sim.get('core_plant', {})
    dec = sim.get('decimated', {})
    text = (f"`arm_sim_node` as fast as possible at {_num(sim.get('rate_hz'))} Hz, publishing "
            f"joint_states every step (hand_position and /clock every `fast.aux_every`) to "
            f"a reliable subscriber in this process: {_num(sim.get('simulated_s'))} "
            f"s simulated in {_num(sim.get('wall_s'))} s (median of {len(sim.get('runs', []))}"
            f"; {_num(sim.get('wall_min_s'))}-{_num(sim.get('wall_max_s'))} s), "
            f"**{_num(sim.get('real_time_factor'))} x real time**")
    if dec:
        text += (f"; with `fast.joint_states_every:={dec.get('joint_states_every')}` "
                 f"(every {dec.get('joint_states_every')}th sample streamed, the rollout's "
                 f"executed_trajectory whole): {_num(dec.get('wall_s'))} s, "
                 f"**{_num(dec.get('real_time_factor'))} x**. One joint_states message costs "
                 f"{_num(sim.get('joint_states_publish_us'))} us")
    off = sim.get('markers_off')
    if off:
        text += (f"; without the markers (`markers.rate:=0`): {_num(off.get('wall_s'))} s, so "
                 f"the markers cost {_num(100 * sim.get('markers_overhead', float('nan')))} %")
    text += (f"; the core plant alone in process: {_num(core.get('real_time_factor'))} x. "
             f"Executed states equal the core plant's: "
             f"{'yes' if sim.get('correct') else 'NO'}.")
    return ['### 4. Simulator', '', text, '']


def _latency(res) -> list:
    lat = res.get('latency', {})
    seq = lat.get('sequential', {})
    if not seq or 'error' in seq:
        return ['### 3b. Latency distributions', '', 'Not measured (see the results).', '']
    rows = []
    for client in ('raw', 'plain'):
        for part in ('end_to_end', 'arrival', 'queue', 'solve', 'delivery'):
            d = seq.get(client, {}).get(part, {})
            rows.append((client, part, _num(d.get('p50_ms')), _num(d.get('p90_ms')),
                         _num(d.get('p99_ms')), _num(d.get('max_ms')), d.get('count'),
                         d.get('lost', '')))
    cl = lat.get('client', {})
    for name in ('planner_client', 'plain_rclpy_client'):
        d = cl.get(name, {})
        if d:
            rows.append((name, 'end_to_end', _num(d.get('p50_ms')), _num(d.get('p90_ms')),
                         _num(d.get('p99_ms')), _num(d.get('max_ms')), d.get('count'), ''))
    burst, sim = lat.get('burst', {}), lat.get('simulator', {})
    text = (f"Sequential torque-change requests (0.15, 0.5) -> (0.15, 0.3) m in 0.5 s at 1 ms "
            f"to {seq.get('processes')} fresh `planner_node` processes, "
            f"{seq.get('requests_per_process')} each, through a raw subscription (no decoding) "
            "and a plain rclpy subscription (deserialising), each answer split by its own "
            "stamps (arrival: publish to the node's callback; queue; solve; delivery: the "
            "answer's stamp to its reception); then `mtc_planner.client` "
            "(`bench/client_latency.py`). Burst: "
            f"{burst.get('requests', burst.get('sent'))} requests from 4 client processes, "
            f"{_num(burst.get('throughput_per_s'))} answered per s, {burst.get('lost')} lost, "
            f"{burst.get('duplicated')} duplicated. Simulator: {sim.get('runs')} rollouts "
            f"as fast as possible, median {_num(sim.get('wall_median_s'))} s, worst "
            f"{_num(sim.get('worst_excess_ms'))} ms over it, {sim.get('stalls')} stalls.")
    return ['### 3b. Latency distributions', '', text, ''] + _table(
        ('client', 'part', 'p50 ms', 'p90 ms', 'p99 ms', 'max ms', 'count', 'lost'), rows)


def _goals(res) -> list:
    goals = res.get('goal_stream', {})
    if 'error' in goals or not goals:
        return ['### 4b. Goal stream', '', 'Not measured (see the results).', '']
    lat = goals.get('latency', {})
    rows = [(_num(r['lead_s'] * 1e3), r['goals'], r['late'],
             _num(r.get('latency', {}).get('p50_ms')), _num(r.get('latency', {}).get('p99_ms')))
            for r in goals.get('per_lead', [])]
    safe = goals.get('safe_lead_s')
    return ['### 4b. Goal stream', '',
            'Goals published in this process to `planner_node`, each as soon as the previous '
            "one's movement started, on a real-time `arm_sim_node`; latency from publishing "
            "the goal to the simulator's first joint_states sample of the new profile (its DDS "
            f"source timestamp). At the default `goal.lead` of "
            f"{_num(goals.get('default_lead_s', 0) * 1e3)} ms: p50 **{_num(lat.get('p50_ms'))} "
            f"ms**, p99 **{_num(lat.get('p99_ms'))} ms** ({lat.get('count')} goals, "
            f"{goals.get('late_at_default')} late); the lead is in it by design. Shortest lead "
            f"with no late plan in {goals.get('goals_per_lead')} goals: **"
            f"{'none of those tried' if safe is None else _num(safe * 1e3) + ' ms'}**.", '']\
        + _table(('lead ms', 'goals', 'late', 'latency p50 ms', 'latency p99 ms'), rows)


def _learning(res) -> list:
    learn = res.get('learning', {})
    ip, ros = learn.get('in_process', {}), learn.get('over_ros', {})
    rows = []
    if ip and 'error' not in ip:
        rows.append(('in process (core plant)', ip.get('status'), ip.get('iterations'),
                     ip.get('rollouts'), _num(ip.get('wall', {}).get('median_ms', 0) / 1e3),
                     f"path {_num(ip.get('path_vs_optimum_mm'))} mm, C_T "
                     f"{_num(ip.get('cost_vs_optimum_rel'))} rel."))
    if ros.get('available'):
        rows.append(('ilc_node on arm_sim_node (DDS)',
                     'CONVERGED' if ros.get('converged') else ros.get('message'),
                     ros.get('iterations'), ros.get('rollouts'), _num(ros.get('wall_time_s')),
                     f"terminal error {_num(ros.get('terminal_position_error_m'))} m"))
    elif ros:
        rows.append(('ilc_node', 'not measured', '', '', '', ros.get('reason', '')))
    return ['### 5. Learning controller', '',
            'The free movement (T3 -> T6, 0.5 s) from alpha = 0, gamma = 1, forward '
            'differences.', ''] + _table(('run', 'status', 'iterations', 'rollouts',
                                          'wall s', 'against the optimum'), rows)


def _scaling(res) -> list:
    rows = []
    for r in res.get('solvers', {}).get('scaling', []):
        med, iqr, _ = _time(r)
        cas = r.get('casadi', {})
        rows.append((r['axis'], _num(r['value']), r['samples'], r['n'], r['n_via'], med, iqr,
                     _num(r.get('nit')), _num(r.get('path_diff_mm')),
                     _time(cas)[0] if cas else 'n/a'))
    return ['### 6. How cost grows', '',
            'Default solver (`msn`, numba) against CasADi/IPOPT solve alone. duration: '
            'T3 -> T6 in 0.25 to 2 s at 1 ms output; via: T4 -> T6 in 1 s through 0 to 5 '
            'via points on a forward arc; links: the same joint movement on the Table 1 arm, '
            'on a three-link arm (a 0.12 m hand added) and a four-link arm (a 0.08 m finger '
            'added), 1 s; links, posture free: the three-link arm to a hand goal with the '
            'final posture chosen by the criterion (path diff against solve_bvp with the '
            'posture fixed at the chosen one; CasADi with the posture free).', ''] + _table(
        ('axis', 'value', 'samples', 'links', 'via points', 'median ms', 'IQR ms',
         'iterations', 'path diff mm', 'CasADi solve ms'), rows)


def render(res: dict) -> str:
    """Return the markdown of the benchmark section for the results document ``res``."""
    lines = _header(res) + _targets(res) + _solvers(res) + _minjerk(res) + _node(res) \
        + _latency(res) + _simulator(res) + _goals(res) + _learning(res) + _scaling(res)
    return '\n'.join(lines).rstrip() + '\n'


def replace_section(text: str, section: str) -> str:
    """
    Return ``text`` with the part between the markers replaced by ``section``.

    Raises
    ------
    ValueError
        If the markers are missing or out of order.

    """
    begin, end = text.find(BEGIN), text.find(END)
    if begin < 0 or end < begin:
        raise ValueError(f'README: markers {BEGIN} ... {END} not found in order')
    return text[:begin + len(BEGIN)] + '\n' + section + text[end:]


def main(argv=None) -> int:
    """Render the results into the README (or to stdout); return 0."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--results', default=str(ROOT / 'bench' / 'results.json'))
    parser.add_argument('--readme', default=str(ROOT / 'README.md'))
    parser.add_argument('--stdout', action='store_true', help='print the section only')
    args = parser.parse_args(argv)
    res = json.loads(Path(args.results).read_text())
    section = render(res)
    if args.stdout:
        sys.stdout.write(section)
        return 0
    readme = Path(args.readme)
    readme.write_text(replace_section(readme.read_text(), section))
    return 0


if __name__ == '__main__':
    sys.exit(main())
