# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The learning controller in process (issue 9, section 5): wall time, iterations and rollouts.

:func:`~mtc_planner.core.ilc.learn` on the core plant (``ModelPlant``, RK4 at 1 kHz) for the
free movement of the benchmarks (T3 -> T6, 0.5 s), with the node's defaults (gamma = 1,
forward differences, first command alpha = 0, i.e. the torque held). The learned movement
must converge to the planner's minimum torque-change solution: its hand path within
:data:`PATH_TOL_MM` of it and C_T within :data:`COST_RTOL`. The same cases with the scheme's
other settings are measured by ``bench/ilc_convergence.py`` (docs/ilc.md).
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from mtc_planner.core.arm import Arm
from mtc_planner.core.ilc import IlcProblem, IlcStatus, learn
from mtc_planner.core.mtc import plan_min_torque_change
from mtc_planner.core.noise import NoiseConfig
from mtc_planner.core.plant import ModelPlant, simulate
from mtc_planner.core.problem import MovementProblem
from mtc_planner.core.targets import MOVEMENTS

from bench.harness import profile_top, summary, sweep_problem

__all__ = ['learning_in_process', 'learning_under_noise', 'PATH_TOL_MM', 'COST_RTOL',
           'NOISE_TARGETS_MM']

# The learned movement against the planner's optimum: hand path (mm) and C_T (relative).
PATH_TOL_MM = 0.1
COST_RTOL = 1e-3


def _rest(arm, joints):
    return np.r_[joints, np.zeros(arm.n), arm.holding_torque(joints)]


def learning_in_process(quick: bool = False) -> dict:
    """
    Return the in-process learning run's figures and its check against the optimum.

    Returns
    -------
    dict
        ``status``, ``iterations``, ``rollouts``, ``wall`` (summary over repeats, ms),
        ``path_vs_optimum_mm``, ``cost_vs_optimum_rel``, ``correct``, and a cProfile
        ``profile`` of one run.

    """
    problem = sweep_problem(0.5)
    arm = Arm()
    optimum = plan_min_torque_change(problem)
    q = optimum.joint_positions
    ilc_problem = IlcProblem(optimum.t, _rest(arm, q[0]), _rest(arm, q[-1]),
                             arm.forward_kinematics)

    def run():
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', RuntimeWarning)
            return learn(ModelPlant(arm), ilc_problem)

    walls = []
    for _ in range(1 if quick else 3):
        t0 = time.perf_counter()
        result = run()
        walls.append(time.perf_counter() - t0)
    path = 1e3 * float(np.max(np.linalg.norm(result.hand - optimum.hand, axis=1)))
    cost = abs(result.cost / optimum.cost_torque_change - 1.0)
    out = {'movement': 'free (T3 -> T6, 0.5 s)', 'status': result.status.name,
           'iterations': int(result.nit), 'rollouts': int(result.nrollouts),
           'wall': summary(walls), 'path_vs_optimum_mm': path, 'cost_vs_optimum_rel': cost,
           'correct': bool(result.status == IlcStatus.CONVERGED and path <= PATH_TOL_MM
                           and cost <= COST_RTOL)}
    if not quick:
        out['profile'] = profile_top(run, calls=1)
    return out


# Issue 16's targets under sensor noise (rad and rad/s): sigma -> (terminal error, hand path
# against the optimum), mm, medians over the seeds, the learned command played on the
# noise-free arm; at most NOISE_ROLLOUTS rollouts.
NOISE_TARGETS_MM = {1e-4: (0.2, 0.5), 1e-3: (2.0, 3.0)}
NOISE_ROLLOUTS = 300
# The free movements of core/targets.py in the horizontal plane (fig6b and fig9 repeat
# fig3f and fig3b).
FREE_MOVEMENTS = ('fig3b', 'fig3c', 'fig3d', 'fig3e', 'fig3f', 'fig4')
# Motor noise of the third case: 5 % of |z| (Harris & Wolpert 1998), with sensor noise 1e-4.
MOTOR_FRACTION = 0.05


def _noisy_case(name: str, sigma: float, fraction: float, seeds) -> dict:
    task = MOVEMENTS[name]
    arm = Arm()
    plan = plan_min_torque_change(MovementProblem(arm=arm, duration=task.duration,
                                                  start=task.start, goal=task.goal))
    q = plan.joint_positions
    problem = IlcProblem(plan.t, _rest(arm, q[0]), _rest(arm, q[-1]), arm.forward_kinematics)
    goal = arm.forward_kinematics(q[-1:])[0]
    terminal, path, rollouts, statuses, measured = [], [], [], [], []
    for seed in seeds:
        plant = ModelPlant(arm, noise=NoiseConfig(position=sigma, velocity=sigma,
                                                  torque_fraction=fraction), seed=seed)
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', RuntimeWarning)
            result = learn(plant, problem, measurement_noise=sigma)
        hand = arm.forward_kinematics(simulate(arm, problem.x0, plan.t, result.x).states[:, :2])
        terminal.append(1e3 * float(np.linalg.norm(hand[-1] - goal)))
        path.append(1e3 * float(np.max(np.linalg.norm(hand - plan.hand, axis=1))))
        rollouts.append(int(result.nrollouts))
        statuses.append(result.status.name)
        measured.append(1e3 * float(result.position_error))
    return {'terminal_mm': float(np.median(terminal)), 'path_mm': float(np.median(path)),
            'rollouts': int(np.max(rollouts)), 'measured_terminal_mm': float(np.median(measured)),
            'statuses': statuses, 'terminal_mm_all': terminal, 'path_mm_all': path}


def learning_under_noise(quick: bool = False) -> dict:
    """
    Return issue 16's figures: learning on a noisy arm, every free movement, several seeds.

    Each case learns with ``learn(plant, problem, measurement_noise=sigma)`` on a
    :class:`ModelPlant` with sensor noise sigma (rad, rad/s; and motor noise for the third
    case) from alpha = 0, then plays the learned command on the noise-free arm.

    Returns
    -------
    dict
        ``cases``: {'sigma=..[,motor]': {movement: medians}}, and ``correct`` (every
        movement within :data:`NOISE_TARGETS_MM` in at most :data:`NOISE_ROLLOUTS`).

    """
    seeds = range(2 if quick else 5)
    movements = FREE_MOVEMENTS[:1] if quick else FREE_MOVEMENTS
    cases, correct = {}, True
    for sigma, fraction in ((1e-4, 0.0), (1e-3, 0.0), (1e-4, MOTOR_FRACTION)):
        key = f'sigma={sigma:g}' + (f',motor={fraction:g}' if fraction else '')
        cases[key] = {name: _noisy_case(name, sigma, fraction, seeds) for name in movements}
        if not fraction:
            terminal_tol, path_tol = NOISE_TARGETS_MM[sigma]
            correct &= all(c['terminal_mm'] <= terminal_tol and c['path_mm'] <= path_tol
                           and c['rollouts'] <= NOISE_ROLLOUTS for c in cases[key].values())
    via = {'noise-free': _via_case(0.0, seeds[:1]), 'sigma=0.0001': _via_case(1e-4, seeds)}
    correct &= (via['noise-free']['path_mm'] <= VIA_TARGETS_MM[0.0]
                and via['noise-free']['via_time_error_ms'] <= VIA_TIME_MS
                and via['noise-free']['rollouts'] <= VIA_ROLLOUTS
                and via['sigma=0.0001']['path_mm'] <= VIA_TARGETS_MM[1e-4])
    return {'cases': cases, 'via': via, 'seeds': len(seeds), 'correct': bool(correct)}


# Issue 16's via-point targets (T3 -> P1 -> T5, 1 s): hand path against the planner's
# optimum (mm) by sensor noise, passage time (ms) and rollouts noise-free.
VIA_TARGETS_MM = {0.0: 0.1, 1e-4: 1.0}
VIA_TIME_MS = 2.0
VIA_ROLLOUTS = 60


def _via_case(sigma: float, seeds) -> dict:
    task = MOVEMENTS['fig5b']
    arm = Arm()
    plan = plan_min_torque_change(MovementProblem(arm=arm, duration=task.duration,
                                                  start=task.start, goal=task.goal,
                                                  via=task.via_array))
    q = plan.joint_positions
    problem = IlcProblem(plan.t, _rest(arm, q[0]), _rest(arm, q[-1]), arm.forward_kinematics,
                         via=task.via_array)
    path, times, rollouts = [], [], []
    for seed in seeds:
        plant = ModelPlant(arm, noise=NoiseConfig(position=sigma, velocity=sigma), seed=seed)
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', RuntimeWarning)
            result = learn(plant, problem, measurement_noise=sigma or None)
        hand = arm.forward_kinematics(simulate(arm, problem.x0, plan.t, result.x).states[:, :2])
        path.append(1e3 * float(np.max(np.linalg.norm(hand - plan.hand, axis=1))))
        times.append(1e3 * abs(float(result.via_times[0]) - float(plan.via_times[0])))
        rollouts.append(int(result.nrollouts))
    return {'path_mm': float(np.median(path)), 'via_time_error_ms': float(np.median(times)),
            'rollouts': int(np.max(rollouts)), 'path_mm_all': path}
