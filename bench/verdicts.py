# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The speed targets of issue 9, judged from a results document, with what limits a missed one.

:func:`evaluate` returns one row per target: the target, the measured figure, whether it is
met (None when the figure is missing) and, where it is missed, what limits it, written from
the measurements themselves (the profiles and component timings in the results), so the
explanation cannot go stale.
"""

from __future__ import annotations

__all__ = ['evaluate', 'project_row', 'FREE_TARGET_MS', 'OTHER_TARGET_MS', 'NUMPY_TARGET_MS',
           'CASADI_FACTOR', 'MINJERK_RATE', 'NODE_P50_MS', 'SIM_FACTOR', 'LEARN_WALL_S',
           'FIRST_COMPILE_FACTOR', 'REDUNDANT_TARGET_MS', 'REDUNDANT_FACTOR']

FREE_TARGET_MS = 0.5        # free point-to-point solve, numba, at 0.01 mm
FREE_MOONSHOT_MS = 0.25     # issue 17's moonshot for the same solve
CASADI_FACTOR = 100.0       # ... and this many times faster than CasADi/IPOPT's solve alone
OTHER_TARGET_MS = 2.0       # via-point, large and spring movements
NUMPY_TARGET_MS = 5.0       # every movement without numba
MINJERK_RATE = 50_000.0     # minimum-jerk point-to-point plans per second
NODE_P50_MS = 5.0           # planner node, torque-change request, end to end
SIM_FACTOR = 100.0          # simulator real-time factor
LEARN_WALL_S = 10.0         # learning controller converged within
# The first request's solve within this factor of the steady median (at least 1 ms) pays no
# compilation (numba compiles in seconds).
FIRST_COMPILE_FACTOR = 10.0
ACCURACY_MM = 0.01
REDUNDANT_TARGET_MS = 2.0   # issue 17: three-link hand goal, posture free
REDUNDANT_FACTOR = 4.0      # ... and within this factor of the two-link joint movement


def project_row(rows, movement: str, method: str = 'msn'):
    """Return the row of ``method`` on ``movement`` from a list of project rows, or None."""
    for row in rows or ():
        if row.get('movement') == movement and row.get('method') == method:
            return row
    return None


def _median(row):
    return None if row is None or 'time' not in row else row['time']['median_ms']


def _profile_text(profile, count: int = 3) -> str:
    if not profile:
        return ''
    parts = [f"{100 * p['share']:.0f} % {p['function']}" for p in profile[:count]]
    return 'cProfile own time: ' + ', '.join(parts)


def _solver_limit(row) -> str:
    if row is None:
        return 'no measurement'
    if not row.get('same_problem'):
        return f"did not solve the problem (converged {row.get('converged')})"
    text = f"{row['nit']} Newton iterations, {row['samples']} output samples"
    parts = row.get('breakdown')
    if parts:
        text += (f"; of {parts['total']:.2f} ms: minimum-jerk guess "
                 f"{parts['minimum_jerk_guess']:.2f}, sampling at 1 ms "
                 f"{parts['sampling']:.2f}, solver construction "
                 f"{parts['solver_construction']:.2f}, costate guess + Newton + nodes "
                 f"{parts['newton_and_rest']:.2f}")
    build = row.get('problem_build')
    if build:
        text += f"; building the MovementProblem adds {build['median_ms']:.2f} ms"
    prof = _profile_text(row.get('profile'))
    return f'{text}; {prof}' if prof else text


def _row(target, measured, met, limit='', unit=''):
    return {'target': target, 'measured': measured, 'unit': unit, 'met': met,
            'limit': '' if met else limit, 'note': ''}


def _solver_targets(res) -> list:
    out = []
    numba = res.get('solvers', {})
    numpy_ = res.get('solvers_numpy', {})
    project = numba.get('project', [])
    free = project_row(project, 'free')
    t_free = _median(free)
    accurate = free is not None and free.get('path_diff_mm', 1e9) <= ACCURACY_MM
    backend = free.get('backend') if free else None
    out.append(_row(f'free point-to-point solve <= {FREE_TARGET_MS} ms at {ACCURACY_MM} mm '
                    f'(backend {backend})', t_free,
                    None if t_free is None else bool(t_free <= FREE_TARGET_MS and accurate),
                    _solver_limit(free), 'ms'))
    out.append(_row(f'free point-to-point solve <= {FREE_MOONSHOT_MS} ms (issue 17 moonshot)',
                    t_free,
                    None if t_free is None else bool(t_free <= FREE_MOONSHOT_MS and accurate),
                    _solver_limit(free), 'ms'))
    casadi = next((r for r in numba.get('baselines', []) if r.get('movement') == 'free'
                   and r.get('variant', '').startswith('solve alone')), None)
    t_casadi = _median(casadi)
    factor = None if t_free is None or t_casadi is None else t_casadi / t_free
    out.append(_row(f'free solve >= {CASADI_FACTOR:g} x faster than CasADi/IPOPT solve alone',
                    factor, None if factor is None else bool(factor >= CASADI_FACTOR),
                    f'CasADi/IPOPT solve alone {t_casadi:.1f} ms against {t_free:.2f} ms, '
                    f'which is {_solver_limit(free)}' if factor else 'no measurement', 'x'))
    for key in ('via', 'large', 'spring'):
        row = project_row(project, key)
        t = _median(row)
        ok = None if t is None else bool(t <= OTHER_TARGET_MS
                                         and row['path_diff_mm'] <= ACCURACY_MM)
        out.append(_row(f'{key} movement solve <= {OTHER_TARGET_MS} ms', t, ok,
                        _solver_limit(row), 'ms'))
    rows = numpy_.get('project', [])
    worst, worst_key, all_ok = None, None, bool(rows)
    for key in ('free', 'via', 'large', 'spring'):
        row = project_row(rows, key)
        t = _median(row)
        if t is None or not row.get('same_problem'):
            all_ok = False
            continue
        if worst is None or t > worst:
            worst, worst_key = t, key
    met = None if worst is None else bool(all_ok and worst <= NUMPY_TARGET_MS)
    out.append(_row(f'without numba every movement solves <= {NUMPY_TARGET_MS} ms (slowest)',
                    worst, met, f'slowest: {worst_key}; ' + _solver_limit(
                        project_row(rows, worst_key)) if worst_key else 'no measurement',
                    'ms'))
    out += _redundant_targets(numba.get('scaling', []))
    return out


def _redundant_targets(scaling) -> list:
    """
    Issue 17: the three-link hand goal (posture free) against the two-link joint solve.

    The ratio is the median of per-round ratios of the two solves called in alternation
    (``against_two_link``), or, in results without it, the ratio of the two rows' medians.
    """
    three = next((r for r in scaling if r.get('axis') == 'links, posture free'), None)
    two = next((r for r in scaling if r.get('axis') == 'links' and r.get('value') == 2), None)
    t3 = _median(three)
    paired = (three or {}).get('against_two_link')
    if paired:
        ratio = paired['ratio_median']
        t2 = paired['two_link']['median_ms']
        pair_t3 = paired['three_link']['median_ms']
        how = (f'in alternation: {pair_t3:.2f} ms against {t2:.2f} ms, per-round ratio '
               f'quartiles {paired["ratio_q1"]:.2f} to {paired["ratio_q3"]:.2f}')
    else:
        t2 = _median(two)
        ratio = None if t3 is None or t2 is None else t3 / t2
        how = '' if ratio is None else f'{t3:.2f} ms against {t2:.2f} ms'
    limit = _solver_limit(three)
    return [_row(f'three-link free-posture solve <= {REDUNDANT_TARGET_MS} ms', t3,
                 None if t3 is None else bool(t3 <= REDUNDANT_TARGET_MS), limit, 'ms'),
            _row(f'three-link free-posture solve <= {REDUNDANT_FACTOR:g} x the two-link solve',
                 ratio, None if ratio is None else bool(ratio <= REDUNDANT_FACTOR),
                 f'{how}; {limit}' if ratio else 'no measurement', 'x')]


#: Issue 15's targets, ms (sequential torque-change requests to fresh planner processes).
RAW_P50_MS, RAW_P99_MS, RAW_MAX_MS = 2.0, 10.0, 50.0
PLAIN_P99_MS, PLAIN_MAX_MS = 25.0, 60.0
CLIENT_P50_MS, CLIENT_P99_MS = 3.0, 10.0
BURST_RATE = 500.0
STALL_S = 0.1
NETNS_P99_MS, NETNS_MAX_MS = 20.0, 100.0
#: A node's time to stop, s.
STOP_BUDGET_S = 2.0


def _le(value, bound):
    return None if value is None else bool(value <= bound)


def _latency_targets(lat) -> list:
    """Return issue 15's latency targets judged on the ``latency`` section."""
    out = []
    seq = lat.get('sequential', {})
    raw, plain = seq.get('raw', {}), seq.get('plain', {})
    e2e = raw.get('end_to_end', {})
    parts = ', '.join(f"{name} p99 {raw.get(name, {}).get('p99_ms', float('nan')):.2f} ms"
                      for name in ('arrival', 'queue', 'solve', 'delivery'))
    where = f'{seq.get("processes")} fresh planners x {seq.get("requests_per_process")}; ' \
        f'{parts}'
    for label, key, bound in (('p50', 'p50_ms', RAW_P50_MS), ('p99', 'p99_ms', RAW_P99_MS),
                              ('max', 'max_ms', RAW_MAX_MS)):
        value = e2e.get(key)
        ok = _le(value, bound)
        if label == 'max' and ok is not None:
            ok = ok and e2e.get('lost') == 0
        out.append(_row(f'raw subscription, sequential torque-change requests: {label} <= '
                        f'{bound:g} ms (none lost)', value, ok, where, 'ms'))
    pe = plain.get('end_to_end', {})
    for label, key, bound in (('p99', 'p99_ms', PLAIN_P99_MS), ('max', 'max_ms', PLAIN_MAX_MS)):
        out.append(_row(f'plain rclpy client of PlanResult: {label} <= {bound:g} ms',
                        pe.get(key), _le(pe.get(key), bound), '', 'ms'))
    client = lat.get('client', {}).get('planner_client', {})
    for label, key, bound in (('p50', 'p50_ms', CLIENT_P50_MS),
                              ('p99', 'p99_ms', CLIENT_P99_MS)):
        out.append(_row(f'mtc_planner.client PlannerClient.plan: {label} <= {bound:g} ms',
                        client.get(key), _le(client.get(key), bound), '', 'ms'))
    burst = lat.get('burst', {})
    rate = burst.get('throughput_per_s')
    ok = None if rate is None else bool(rate >= BURST_RATE and not burst.get('lost')
                                        and not burst.get('duplicated'))
    out.append(_row(f'burst of requests from 4 clients: >= {BURST_RATE:g} answered per s, '
                    'none lost or duplicated', rate, ok,
                    f"{burst.get('lost')} lost, {burst.get('duplicated')} duplicated", '/s'))
    sim = lat.get('simulator', {})
    stalls = sim.get('stalls')
    out.append(_row(f'simulator rollouts as fast as possible: no stall over {STALL_S * 1e3:g} '
                    f"ms in {sim.get('runs', 30)} runs", stalls,
                    None if stalls is None else bool(stalls == 0),
                    f"worst run {sim.get('worst_excess_ms', float('nan')):.0f} ms over the "
                    'median', 'stalls'))
    netns = lat.get('netns', {})
    trip = netns.get('round_trip', {})
    why = netns.get('skipped') or netns.get('error') or (
        f"{trip.get('count')} requests, PlannerClient on another namespace, UDPv4; p50 "
        f"{trip.get('p50_ms', float('nan')):.2f} ms, {netns.get('failed')} failed")
    for label, key, bound in (('p99', 'p99_ms', NETNS_P99_MS), ('max', 'max_ms', NETNS_MAX_MS)):
        out.append(_row(f'across network namespaces: 300 sequential requests, {label} <= '
                        f'{bound:g} ms', trip.get(key), _le(trip.get(key), bound), why, 'ms'))
    return out


def evaluate(res: dict) -> list:
    """
    Return the targets of issue 9 judged on the results document ``res``.

    Returns
    -------
    list of dict
        ``target`` (text), ``measured`` (number or None), ``unit``, ``met`` (bool or None
        when not measured), ``limit`` (what limits a missed target, from the results) and
        ``note`` (context shown whether met or not).

    """
    out = _solver_targets(res)
    mj = res.get('minjerk', {}).get('point_to_point', {})
    rate = mj.get('spline', {}).get('plans_per_s')
    out.append(_row(f'minimum-jerk point-to-point plans >= {MINJERK_RATE:,.0f} /s', rate,
                    None if rate is None else bool(rate >= MINJERK_RATE),
                    _profile_text(mj.get('profile')) or 'no profile', '/s'))
    node = res.get('planner_node', {})
    tc = node.get('min-torque-change', {})
    p50 = tc.get('sequential', {}).get('p50_ms')
    solve = tc.get('solve_time_p50_ms')
    out.append(_row(f'planner node torque-change request p50 <= {NODE_P50_MS} ms end to end',
                    p50, None if p50 is None else bool(p50 <= NODE_P50_MS),
                    f'the solve is {solve:.2f} ms of it (node-reported p50); the rest is DDS '
                    'transport, executor wake-ups and message conversion' if solve else '',
                    'ms'))
    first = node.get('first_request_solve_ms')
    latency = node.get('first_request_ms')
    settled = node.get('first_after_settle', {})
    steady = solve or 0.0
    note = '' if latency is None else (
        f'end to end {latency:.0f} ms when sent as soon as the endpoints matched'
        + (f", {settled['latency_ms']:.0f} ms one second later" if settled else '')
        + ': the rest is DDS start-up, not the node')
    ok = None if first is None else bool(first <= FIRST_COMPILE_FACTOR * max(steady, 1.0))
    out.append(_row(f"no compilation on a request: the first request's solve (node-reported) "
                    f'within {FIRST_COMPILE_FACTOR:g} x the steady p50', first, ok,
                    f'first solve {first:.1f} ms against a steady {steady:.2f} ms; {note}'
                    if first is not None else note, 'ms'))
    out[-1]['note'] = note
    sim = res.get('simulator', {})
    factor = sim.get('real_time_factor')
    core = sim.get('core_plant', {})
    limit = ''
    if core:
        limit = (f"the core plant alone (no ROS, same blocks) runs at "
                 f"{core['real_time_factor']:.0f} x real time; one joint_states message to a "
                 f"reliable subscriber in another process costs "
                 f"{sim.get('joint_states_publish_us', float('nan')):.0f} us in Fast DDS, "
                 "more than the 10 us a step that 100 x allows")
    out.append(_row(f'simulator >= {SIM_FACTOR:g} x real time (1 kHz, joint_states every '
                    'step)', factor, None if factor is None else bool(factor >= SIM_FACTOR),
                    limit, 'x'))
    dec = sim.get('decimated', {})
    if dec.get('real_time_factor') is not None:
        fac = dec['real_time_factor']
        out.append(_row(f'simulator >= {SIM_FACTOR:g} x real time (1 kHz, joint_states every '
                        f"{dec.get('joint_states_every')}th step: fast.joint_states_every)",
                        fac, bool(fac >= SIM_FACTOR),
                        'executed_trajectory still carries every step', 'x'))
    out += _latency_targets(res.get('latency', {}))
    goals = res.get('goal_stream', {})
    if goals.get('per_lead'):
        safe, lead = goals.get('safe_lead_s'), goals.get('default_lead_s')
        out.append(_row('goal stream: the default goal.lead has no late plan (it is at least '
                        'the safe lead measured)', None if safe is None else safe * 1e3,
                        None if safe is None else bool(goals.get('late_at_default') == 0
                                                       and lead >= safe),
                        f"goal-to-motion p50 {goals.get('latency', {}).get('p50_ms', 0):.1f} ms "
                        f'at the default lead of {lead * 1e3:g} ms', 'ms'))
    stop = res.get('stop', {})
    if stop.get('time'):
        worst = stop['time'].get('max_ms')
        bad = stop['over_budget'] + stop['hung'] + len(stop['bad_exit'])
        out.append(_row(f"a node stops within {STOP_BUDGET_S:g} s of SIGINT/SIGTERM with exit "
                        f"code 0 ({stop['stops']} stops of the {stop['node']} under "
                        f"{stop['busy']} busy processes): slowest", worst,
                        bool(bad == 0 and worst <= STOP_BUDGET_S * 1e3),
                        f"{stop['hung']} hung, {stop['over_budget']} over the budget, exit codes "
                        f"{[b['code'] for b in stop['bad_exit']]}", 'ms'))
    learn = res.get('learning', {})
    wall = learn.get('in_process', {}).get('wall', {}).get('median_ms')
    wall = None if wall is None else wall / 1e3
    ok = learn.get('in_process', {}).get('correct')
    out.append(_row(f'learning controller converged within {LEARN_WALL_S:g} s (in process)',
                    wall, None if wall is None else bool(ok and wall <= LEARN_WALL_S),
                    _profile_text(learn.get('in_process', {}).get('profile')), 's'))
    ros = learn.get('over_ros', {})
    if ros.get('available'):
        wall = ros.get('wall_time_s')
        limit = ''
        if factor and ros.get('rollouts'):
            simulated = ros['rollouts'] * ros.get('movement_s', 0.5)
            limit = (f"{ros['rollouts']} rollouts, {simulated:.1f} s simulated: at the "
                     f"simulator's {factor:.1f} x real time that alone takes "
                     f"{simulated / factor:.1f} s; the rest is the rollout protocol over DDS "
                     '(reset, profile, samples)')
        out.append(_row(f'learning controller converged within {LEARN_WALL_S:g} s (ilc_node '
                        'on arm_sim_node over DDS)', wall,
                        None if wall is None else bool(ros.get('converged')
                                                       and wall <= LEARN_WALL_S),
                        limit, 's'))
    out += _learning_noise_targets(res.get('learning_noise', {}))
    return out


def _learning_noise_targets(noise) -> list:
    """Issue 16: learning on a noisy arm (worst movement of each sigma) and via points."""
    from bench.learning import (NOISE_ROLLOUTS, NOISE_TARGETS_MM, VIA_ROLLOUTS,
                                VIA_TARGETS_MM, VIA_TIME_MS)

    out = []
    for sigma, (end_tol, path_tol) in NOISE_TARGETS_MM.items():
        cases = noise.get('cases', {}).get(f'sigma={sigma:g}', {})
        if not cases:
            continue
        worst = max(cases, key=lambda name: cases[name]['path_mm'] / path_tol)
        case = cases[worst]
        ok = bool(all(c['terminal_mm'] <= end_tol and c['path_mm'] <= path_tol
                      and c['rollouts'] <= NOISE_ROLLOUTS for c in cases.values()))
        out.append(_row(f'learning with sensor noise sigma = {sigma:g}: every free movement '
                        f'ends within {end_tol:g} mm and follows the optimum within '
                        f'{path_tol:g} mm in <= {NOISE_ROLLOUTS} rollouts (worst path)',
                        case['path_mm'], ok,
                        f"{worst}: end {case['terminal_mm']:.2f} mm, path "
                        f"{case['path_mm']:.2f} mm, {case['rollouts']} rollouts (medians of "
                        f"{noise.get('seeds')} seeds)", 'mm'))
    via = noise.get('via', {}).get('noise-free')
    if via:
        ok = bool(via['path_mm'] <= VIA_TARGETS_MM[0.0] and via['rollouts'] <= VIA_ROLLOUTS
                  and via['via_time_error_ms'] <= VIA_TIME_MS)
        out.append(_row(f'via-point learning (noise-free): path within {VIA_TARGETS_MM[0.0]:g} '
                        f'mm, passage time within {VIA_TIME_MS:g} ms, <= {VIA_ROLLOUTS} '
                        'rollouts', via['path_mm'], ok,
                        f"{via['rollouts']} rollouts, passage time off by "
                        f"{via['via_time_error_ms']:.2f} ms", 'mm'))
    return out
