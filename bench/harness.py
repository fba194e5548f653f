# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Shared pieces of the benchmarks: timing statistics, the machine and versions, the movements.

Every timed figure is a :func:`summary` of repeated measurements: the median with the
interquartile range and the extremes, in milliseconds unless the key says otherwise.
"""

from __future__ import annotations

import cProfile
import datetime
import gc
import importlib.metadata
import os
from pathlib import Path
import platform
import pstats
import subprocess
import time

import numpy as np

from mtc_planner.core.arm import Arm, ArmParams
from mtc_planner.core.problem import MovementProblem
from mtc_planner.core.targets import MOVEMENTS, TARGETS

__all__ = ['summary', 'measure', 'machine_info', 'versions', 'source', 'today', 'bench_problem',
           'BENCH_MOVEMENTS', 'via_problem', 'three_link_params', 'three_link_problem',
           'sweep_problem', 'hand_path_difference_mm', 'profile_top']

# The movements of issue 9, section 1: name -> (target-set movement, duration override s).
# 'free' is T3 -> T6 (Uno et al. Fig. 3A-b and Fig. 9) in 0.5 s; the others are the target
# set's via-point (Fig. 5A-b), large (Fig. 4) and spring (Fig. 6A-c) movements as documented
# in mtc_planner/core/targets.py.
BENCH_MOVEMENTS = {'free': ('fig3b', 0.5), 'via': ('fig5b', None), 'large': ('fig4', None),
                   'spring': ('fig6c', None)}


def summary(samples_s) -> dict:
    """
    Summarise wall times.

    Parameters
    ----------
    samples_s : array_like, shape (k,)
        Measured times, s.

    Returns
    -------
    dict
        ``median_ms``, ``q1_ms``, ``q3_ms``, ``min_ms``, ``max_ms`` and ``repeats``.

    """
    x = np.asarray(samples_s, dtype=float) * 1e3
    q1, med, q3 = np.percentile(x, [25, 50, 75])
    return {'median_ms': float(med), 'q1_ms': float(q1), 'q3_ms': float(q3),
            'min_ms': float(x.min()), 'max_ms': float(x.max()), 'repeats': int(x.size)}


def measure(fn, repeats: int, budget_s: float = 10.0, warmup: int = 1, min_repeats: int = 3):
    """
    Time ``fn()`` repeatedly and return ``(summary, last return value)``.

    Parameters
    ----------
    fn : callable
        Called without arguments.
    repeats : int
        Repeats wanted.
    budget_s : float
        Wall-time budget, s: fewer repeats (but at least ``min_repeats``) when ``fn`` is slow.
    warmup : int
        Untimed calls first (caches, lazy imports).
    min_repeats : int
        Fewest timed calls.

    """
    value = None
    for _ in range(warmup):
        value = fn()
    times = []
    gc.collect()
    start = time.perf_counter()
    while len(times) < repeats:
        t0 = time.perf_counter()
        value = fn()
        times.append(time.perf_counter() - t0)
        if len(times) >= min_repeats and time.perf_counter() - start > budget_s:
            break
    return summary(times), value


def measure_interleaved(fns, repeats: int, budget_s: float = 10.0, warmup: int = 1,
                        min_repeats: int = 3):
    """
    Time several functions in alternation; return their summaries and the per-round ratios.

    A ratio of two medians measured one after the other follows the host's speed, which
    drifts by a third within minutes on this machine; calls in alternation share it.

    Parameters
    ----------
    fns : sequence of callable
        Called without arguments, in this order, once per round.
    repeats : int
        Rounds wanted.
    budget_s : float
        Wall-time budget, s: fewer rounds (but at least ``min_repeats``) when slow.
    warmup : int
        Untimed rounds first.
    min_repeats : int
        Fewest timed rounds.

    Returns
    -------
    summaries : list of dict
        :func:`summary` of each function's times.
    ratios : ndarray, shape (len(fns) - 1, rounds)
        Each round's time of ``fns[k + 1]`` over that of ``fns[0]``.

    """
    for _ in range(warmup):
        for fn in fns:
            fn()
    times = [[] for _ in fns]
    gc.collect()
    start = time.perf_counter()
    while len(times[0]) < repeats:
        for fn, out in zip(fns, times):
            t0 = time.perf_counter()
            fn()
            out.append(time.perf_counter() - t0)
        if len(times[0]) >= min_repeats and time.perf_counter() - start > budget_s:
            break
    arr = np.asarray(times)
    return [summary(x) for x in arr], arr[1:] / arr[0]


def profile_top(fn, calls: int = 20, top: int = 6) -> list:
    """
    Profile ``calls`` calls of ``fn`` with cProfile; return the heaviest functions.

    Returns
    -------
    list of dict
        ``function`` (file:line(name)), ``share`` of the total own time (0..1) and
        ``own_ms_per_call`` (own time per call of ``fn``), heaviest first.

    """
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(calls):
        fn()
    prof.disable()
    stats = pstats.Stats(prof).stats
    total = sum(v[2] for v in stats.values()) or 1.0
    rows = sorted(stats.items(), key=lambda kv: -kv[1][2])[:top]
    out = []
    for (path, line, name), v in rows:
        where = f'{_short(path)}:{line}({name})' if line else name
        out.append({'function': where, 'share': v[2] / total,
                    'own_ms_per_call': 1e3 * v[2] / calls})
    return out


def _short(path: str) -> str:
    """Return a path relative to the repository or site-packages, for display."""
    for marker in ('mtc_planner/', 'bench/', 'site-packages/'):
        if marker in path:
            tail = path.rsplit(marker, 1)[1]
            return tail if marker == 'site-packages/' else marker + tail
    return os.path.basename(path)


def machine_info() -> dict:
    """Return the CPU model, core count, memory and load average of this machine."""
    model = platform.processor() or platform.machine()
    try:
        with open('/proc/cpuinfo') as f:
            for line in f:
                if line.startswith('model name'):
                    model = line.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    memory = None
    try:
        with open('/proc/meminfo') as f:
            for line in f:
                if line.startswith('MemTotal'):
                    memory = round(int(line.split()[1]) / 1024 ** 2, 1)
                    break
    except OSError:
        pass
    return {'cpu': model, 'cores': os.cpu_count(), 'memory_gib': memory,
            'os': f'{platform.system()} {platform.release()}',
            'load_average_at_start': list(os.getloadavg())}


def _version(*dists):
    for dist in dists:
        try:
            return importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            continue
    return None


def versions() -> dict:
    """Return the versions of python and the numerical and ROS packages (None if absent)."""
    return {'python': platform.python_version(), 'numpy': _version('numpy'),
            'scipy': _version('scipy'), 'numba': _version('numba'),
            'casadi': _version('casadi'), 'rclpy': _version('ros-rclpy', 'rclpy')}


def source() -> dict:
    """
    Return the code measured: the git commit and the tracked files changed since it.

    ``MTC_BENCH_COMMIT`` in the environment names the commit of an exported tree (no .git).
    """
    root = Path(__file__).resolve().parents[1]
    commit = os.environ.get('MTC_BENCH_COMMIT')
    if commit:
        return {'commit': commit, 'dirty': False, 'exported': True}
    try:
        commit = subprocess.run(['git', '-C', str(root), 'rev-parse', 'HEAD'],
                                capture_output=True, text=True, check=True).stdout.strip()
        status = subprocess.run(['git', '-C', str(root), 'status', '--porcelain',
                                 '--untracked-files=no'], capture_output=True, text=True,
                                check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return {'commit': None, 'dirty': None, 'exported': False}
    # The benchmark's own outputs do not count as changes to the code measured.
    changed = sorted(line[3:] for line in status.splitlines() if line.strip()
                     and line[3:] not in ('README.md', 'bench/results.json'))
    return {'commit': commit, 'dirty': bool(changed), 'changed_files': changed,
            'exported': False}


def today() -> str:
    """Return the current date and time, ISO 8601 with the UTC offset."""
    return datetime.datetime.now(datetime.timezone.utc).astimezone().isoformat(
        timespec='seconds')


def bench_problem(key: str, dt: float = 1e-3) -> MovementProblem:
    """Return the problem of a :data:`BENCH_MOVEMENTS` entry, sampled every ``dt`` s."""
    name, duration = BENCH_MOVEMENTS[key]
    m = MOVEMENTS[name]
    return MovementProblem(arm=m.arm(), duration=duration or m.duration, start=m.start,
                           goal=m.goal, via=m.via_array, elbow=m.elbow, dt=dt)


def via_problem(count: int, duration: float = 1.0) -> MovementProblem:
    """
    Return T4 -> T6 (0.25 m lateral) through ``count`` via points on a forward arc.

    The via points sit at equal fractions of the chord, pushed forward (+Y) by
    0.04 sin(pi s) m, so the path bulges smoothly; 0 gives the free movement.
    """
    a, b = np.array(TARGETS['T4']), np.array(TARGETS['T6'])
    s = np.arange(1, count + 1) / (count + 1)
    via = a + s[:, None] * (b - a) + 0.04 * np.sin(np.pi * s)[:, None] * np.array([0.0, 1.0])
    return MovementProblem(arm=Arm(), duration=duration, start=a, goal=b,
                           via=via if count else None)


def sweep_problem(duration: float) -> MovementProblem:
    """Return the free movement T3 -> T6 in ``duration`` s, sampled at 1 ms."""
    m = MOVEMENTS['fig3b']
    return MovementProblem(arm=Arm(), duration=duration, start=m.start, goal=m.goal)


def three_link_params() -> ArmParams:
    """
    Return the three-link arm of the solver tests: Table 1's two links and a light hand.

    Hand link 0.12 m, 0.4 kg, 0.003 kg m^2 about the wrist, viscosity 0.05 N m s/rad.
    """
    return ArmParams.uno1989_with_hand()


def four_link_params() -> ArmParams:
    """
    Return a four-link arm: :func:`three_link_params` and a light finger.

    Finger link 0.08 m, 0.3 kg, centre of mass 0.04 m, 0.002 kg m^2 about its joint,
    viscosity 0.05 N m s/rad.
    """
    three = three_link_params()
    return ArmParams(mass=(*three.mass, 0.3), length=(*three.length, 0.08),
                     com=(*three.com, 0.04), inertia=(*three.inertia, 0.002),
                     viscosity=(*three.viscosity, 0.05))


def three_link_problem(links: int = 3, duration: float = 1.0) -> MovementProblem:
    """
    Return a free movement given by joint angles (rad) in ``duration`` s, for 2 to 4 links.

    Three links: (0.3, 1.2, 0.4) -> (1.0, 0.9, -0.2) rad on :func:`three_link_params`; two
    links: the same shoulder and elbow angles on the Table 1 arm; four links: the three-link
    movement and the finger 0.2 -> 0.3 rad on :func:`four_link_params`.
    """
    if links == 4:
        return MovementProblem(arm=Arm(four_link_params()), duration=duration,
                               start_joints=(0.3, 1.2, 0.4, 0.2),
                               goal_joints=(1.0, 0.9, -0.2, 0.3))
    if links == 3:
        return MovementProblem(arm=Arm(three_link_params()), duration=duration,
                               start_joints=(0.3, 1.2, 0.4), goal_joints=(1.0, 0.9, -0.2))
    if links == 2:
        return MovementProblem(arm=Arm(), duration=duration, start_joints=(0.3, 1.2),
                               goal_joints=(1.0, 0.9))
    raise ValueError(f'links must be 2, 3 or 4, got {links!r}')


def free_posture_problem(duration: float = 1.0) -> MovementProblem:
    """
    Return the three-link movement from (0.3, 1.2, 0.4) rad to the hand goal (0.2, 0.45) m.

    The final posture is free (chosen by the criterion; ``docs/redundant_arm.md``).
    """
    return MovementProblem(arm=Arm(three_link_params()), duration=duration,
                           start_joints=(0.3, 1.2, 0.4), goal=(0.2, 0.45))


def hand_path_difference_mm(problem: MovementProblem, t, hand, reference) -> float:
    """
    Return max |hand(t) - reference hand(t)|, mm, the reference sampled at the same times.

    Parameters
    ----------
    problem : MovementProblem
        The movement (its arm maps the reference's joint angles to the hand).
    t : ndarray, shape (M,)
        Times of ``hand``, s.
    hand : ndarray, shape (M, 2)
        Hand positions of the method, m.
    reference : OptimizeResult
        The reference solution, with ``joint_positions_at(t)`` (rad, shape (M, n)).

    """
    t = np.clip(np.asarray(t, dtype=float), 0.0, problem.duration)
    q = reference.joint_positions_at(t)
    ref_hand = problem.arm.forward_kinematics(q)
    return float(1e3 * np.max(np.linalg.norm(np.asarray(hand) - ref_hand, axis=1)))
