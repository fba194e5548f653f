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
from mtc_planner.core.plant import ModelPlant

from bench.harness import profile_top, summary, sweep_problem

__all__ = ['learning_in_process', 'PATH_TOL_MM', 'COST_RTOL']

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
