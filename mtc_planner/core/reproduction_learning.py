# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The learning figure of a via-point movement, as Uno et al. (1989) Fig. 9 (issue 16).

Fig. 9 shows the Newton-like scheme's iterations on a point-to-point movement computed on a
model; here the learning controller (:mod:`mtc_planner.core.ilc`) learns the via-point
movement T3 -> P1 -> T5 of Fig. 5 on the in-process plant, from alpha = 0, without a model,
and the figure shows the hand paths and speed profiles of its iterations against the
planner's optimum, with the learned passage time. Hooked into
:data:`mtc_planner.core.figures.FIGURES` as ``uno_fig9_via``.
"""

from __future__ import annotations

import numpy as np

from mtc_planner.core.ilc import IlcProblem, learn
from mtc_planner.core.plant import ModelPlant
from mtc_planner.core.reproduction import UNO, Claim, FigureResult, Reproduction, Table

__all__ = ['learned_via_figure', 'VIA_PATH_TOL', 'VIA_TIME_TOL', 'VIA_ROLLOUTS']

# Issue 16's targets for the learned via-point movement, noise-free: hand path against the
# planner's optimum (m), passage time (s), rollouts.
VIA_PATH_TOL = 1e-4
VIA_TIME_TOL = 2e-3
VIA_ROLLOUTS = 60


def _rest(arm, q):
    return np.r_[q, np.zeros(arm.n), arm.holding_torque(q)]


def learned_via_figure(rep: Reproduction) -> FigureResult:
    """
    Return the figure ``uno_fig9_via``: learning T3 -> P1 -> T5 from alpha = 0.

    ``data['iterations']``: per measured command, ``iteration``, ``t`` (N,) s, ``hand``
    (N, 2) m, ``speed`` (N,) m/s, ``via_time`` s, ``distance`` (largest distance to the
    optimum, m).
    """
    opt = rep.movement('fig5b', 'T3 -> P1 -> T5')
    problem = opt.problem
    arm = problem.arm
    t = opt.tc.t
    q0, qf = arm.inverse_kinematics(np.vstack([problem.start, problem.goal]),
                                    elbow=problem.elbow)
    ilc_problem = IlcProblem(t, _rest(arm, q0), _rest(arm, qf), arm.forward_kinematics,
                             via=problem.via)
    result = learn(ModelPlant(arm), ilc_problem)
    iters = []
    for h in result.history:
        hand = np.asarray(h.hand)
        speed = np.hypot(*np.gradient(hand, t, axis=0).T)
        iters.append({'iteration': h.iteration, 't': t, 'hand': hand, 'speed': speed,
                      'via_time': h.via_times[0] if h.via_times else float('nan'),
                      'cost': h.cost,
                      'distance': float(np.max(np.hypot(*(hand - opt.tc.position).T)))})
    last = iters[-1]
    time_error = abs(last['via_time'] - float(opt.tc.via_times[0]))
    claims = [
        Claim(UNO, 'Fig. 5 / Sect. 5', 'Learning from measured movements alone, from alpha = '
              '0, reaches the via-point optimum: hand path within '
              f'{1e3 * VIA_PATH_TOL:g} mm of the planner\'s, passage time within '
              f'{1e3 * VIA_TIME_TOL:g} ms, in at most {VIA_ROLLOUTS} rollouts.',
              {'distance_mm': 1e3 * last['distance'], 'via_time_s': last['via_time'],
               'via_time_optimum_s': float(opt.tc.via_times[0]),
               'via_time_error_ms': 1e3 * time_error, 'rollouts': int(result.nrollouts),
               'iterations': int(result.nit), 'status': result.status.name},
              holds=bool(result.success and last['distance'] <= VIA_PATH_TOL
                         and time_error <= VIA_TIME_TOL
                         and result.nrollouts <= VIA_ROLLOUTS)),
    ]
    table = Table([('iteration', 'iteration'), ('via_time', 'passage time (s)'),
                   ('cost', 'C_T (N^2 m^2/s)'), ('peak_speed', 'peak speed (m/s)'),
                   ('distance_mm', 'max distance to the optimum (mm)')],
                  [{'iteration': it['iteration'], 'via_time': it['via_time'],
                    'cost': it['cost'], 'peak_speed': float(it['speed'].max()),
                    'distance_mm': 1e3 * it['distance']} for it in iters])
    table.rows.append({'iteration': 'optimum', 'via_time': float(opt.tc.via_times[0]),
                       'cost': opt.tc.cost_torque_change,
                       'peak_speed': float(opt.tc.speed.max()), 'distance_mm': 0.0})
    return FigureResult('uno_fig9_via', UNO, 'Fig. 9 (via point)',
                        'The learning controller on T3 -> P1 -> T5, from alpha = 0',
                        {opt.name: opt}, {'iterations': iters}, table, claims)
