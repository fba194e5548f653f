# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Run every benchmark of issue 9 and write ``results.json`` (``make bench``).

Sections (issue 9, "What to measure"):

1. ``solvers``: minimum torque-change solves of the free, via-point, large and spring
   movements by the project's solvers (numba), the CasADi/IPOPT collocation baseline and
   scipy's solve_bvp, each checked against the reference first (:mod:`bench.solvers`);
   ``solvers_numpy``: the project's solvers again in a process where numba is hidden
   (``MTC_PLANNER_NO_NUMBA=1``);
2. ``minjerk``: minimum-jerk plans per second (:mod:`bench.minjerk_rate`);
3. ``planner_node``: end-to-end latency and burst throughput over DDS
   (:func:`bench.ros_bench.planner_latency`);
4. ``simulator``: real-time factor as fast as possible (:func:`bench.ros_bench.simulator_speed`);
5. ``learning``: the learning controller in process and over DDS (:mod:`bench.learning`,
   :func:`bench.ros_bench.learning_over_ros`);
6. ``solvers.scaling``: solve time against output samples, via points and links.
7. ``learning_noise``: learning on a noisy arm, every free movement over five seeds, and
   the via-point movement (issue 16; :func:`bench.learning.learning_under_noise`).

The document also holds the machine, the versions, the date, the commit measured, the wall
time of every section and ``targets``, the verdicts of :func:`bench.verdicts.evaluate`. The
script lowers its nice value by 10 where allowed (``priority``), for itself and the node
processes it starts. A section that fails is
recorded with its traceback and the script exits 1 after writing the rest.

Usage: ``python bench/run_all.py --out bench/results.json [--quick]``.
"""

import argparse
import json
import math
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time
import traceback

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from bench import harness, verdicts  # noqa: E402

__all__ = ['main', 'run_solvers']

# Nice decrement of the benchmark process and its children.
_NICE = 10


def run_solvers(quick: bool, numba: bool) -> dict:
    """
    Run :mod:`bench.solvers` in a fresh process and return its document.

    With ``numba=False`` the process hides numba and runs only the project's solvers.
    """
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join([str(ROOT), env.get('PYTHONPATH', '')]).rstrip(
        os.pathsep)
    env['MTC_PLANNER_NO_NUMBA'] = '0' if numba else '1'
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / 'solvers.json'
        args = [sys.executable, '-m', 'bench.solvers', '--json', str(out)]
        if quick:
            args.append('--quick')
        if not numba:
            args.append('--project-only')
        t0 = time.perf_counter()
        proc = subprocess.run(args, cwd=ROOT, env=env, capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f'bench.solvers exited {proc.returncode}:\n{proc.stderr}')
        doc = json.loads(out.read_text())
        doc['process_wall_s'] = time.perf_counter() - t0
        return doc


def _sections(quick: bool):
    from bench.learning import learning_in_process, learning_under_noise
    from bench.minjerk_rate import minjerk_rates
    from bench import ros_bench
    from bench.goal_bench import goal_latency
    from bench.latency import latency_section
    from bench.stop_bench import stop_times

    def learning():
        return {'in_process': learning_in_process(quick),
                'over_ros': ros_bench.learning_over_ros(quick)}

    return [('solvers', lambda: run_solvers(quick, numba=True)),
            ('solvers_numpy', lambda: run_solvers(quick, numba=False)),
            ('minjerk', lambda: minjerk_rates(quick)),
            ('planner_node', lambda: ros_bench.planner_latency(quick)),
            ('latency', lambda: latency_section(quick)),
            ('simulator', lambda: ros_bench.simulator_speed(quick)),
            ('goal_stream', lambda: goal_latency(quick)),
            ('stop', lambda: stop_times(4 if quick else 20)),
            ('learning', learning),
            ('learning_noise', lambda: learning_under_noise(quick))]


def _finite(value):
    """Return ``value`` with non-finite floats replaced by None (strict JSON)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def _raise_priority() -> str:
    """
    Lower this process's nice value by 10 where allowed; return what was done.

    The cores are shared with other jobs; a higher priority (inherited by the node processes
    started later) keeps them from taking the CPU in the middle of a timed call.
    """
    try:
        os.nice(-_NICE)
    except OSError as error:
        return f'unchanged ({error.strerror})'
    return f'nice -{_NICE}'


def main(argv=None) -> int:
    """Run the sections, write the results document; return 0, or 1 if a section failed."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--out', required=True, help='results file (JSON)')
    parser.add_argument('--quick', action='store_true',
                        help='fewer repeats and cases (a check that everything runs)')
    parser.add_argument('--only', nargs='*', metavar='SECTION',
                        help='run these sections only (names as in the results)')
    args = parser.parse_args(argv)
    t_start = time.perf_counter()
    priority = _raise_priority()
    res = {'date': harness.today(), 'quick': bool(args.quick), 'source': harness.source(),
           'priority': priority,
           'machine': harness.machine_info(), 'versions': harness.versions(),
           'section_wall_s': {}, 'failed': []}
    for name, run in _sections(args.quick):
        if args.only and name not in args.only:
            continue
        print(f'bench: {name} ...', flush=True)
        t0 = time.perf_counter()
        try:
            res[name] = run()
        except Exception:  # noqa: B902 - one failing section must not lose the others
            res[name] = {'error': traceback.format_exc()}
            res['failed'].append(name)
            print(res[name]['error'], file=sys.stderr, flush=True)
        res['section_wall_s'][name] = time.perf_counter() - t0
        print(f'bench: {name} done in {res["section_wall_s"][name]:.1f} s', flush=True)
    res['targets'] = verdicts.evaluate(res)
    res['wall_s'] = time.perf_counter() - t_start
    Path(args.out).write_text(json.dumps(_finite(res), indent=1, allow_nan=False) + '\n')
    for row in res['targets']:
        mark = {True: 'met', False: 'MISSED', None: 'n/a'}[row['met']]
        value = 'n/a' if row['measured'] is None else f"{row['measured']:.4g} {row['unit']}"
        print(f'  [{mark:6s}] {row["target"]}: {value}')
    print(f'bench: wrote {args.out} in {res["wall_s"]:.0f} s')
    return 1 if res['failed'] else 0


if __name__ == '__main__':
    sys.exit(main())
