# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The redundant-arm figure of ``mtc-reproduce``: which final posture the criterion chooses.

Uno, Kawato & Suzuki (1989) end with the redundant arm as an open question. On the
three-link arm :meth:`~mtc_planner.core.arm.ArmParams.uno1989_with_hand` (horizontal plane)
this computes, from one start posture, the minimum torque-change movements to a fan of hand
goals with the final posture free (:mod:`~mtc_planner.core.free_posture`), and for one goal
the sweep of C_T over the final orientation of the last link with the posture otherwise
fixed (the rest of the arm reaching the wrist point, same elbow branch): the chosen posture
should sit at the sweep's minimum. Numbers only; :mod:`~mtc_planner.core.figures_uno` wraps
them as a figure and ``mtc-reproduce`` draws it.
"""

from __future__ import annotations

import warnings

import numpy as np

from mtc_planner.core.arm import Arm, ArmParams
from mtc_planner.core.free_posture import last_link_postures, transversality
from mtc_planner.core.mtc import plan_min_torque_change
from mtc_planner.core.problem import MovementProblem

__all__ = ['compute', 'START', 'FAN', 'SWEEP_GOAL', 'DURATION']

# Start posture (rad), movement time (s) and the fan of hand goals (m) of the figure.
START = (0.3, 1.2, 0.4)
DURATION = 1.0
FAN = ((0.35, 0.3), (0.25, 0.3), (0.2, 0.45), (0.1, 0.35), (0.0, 0.4), (0.0, 0.5),
       (-0.1, 0.5), (-0.15, 0.45))
_FAN_QUICK = ((0.25, 0.3), (0.2, 0.45), (-0.1, 0.5))
# The goal of the orientation sweep, and the sweep: offsets from the chosen orientation
# over the whole circle plus a fine ring around it (rad).
SWEEP_GOAL = (0.2, 0.45)
_SWEEP = np.concatenate([np.linspace(-np.pi, np.pi, 25)[:-1], np.linspace(-0.1, 0.1, 5)])
_SWEEP_QUICK = np.concatenate([np.linspace(-np.pi, np.pi, 7)[:-1], [-0.05, 0.0, 0.05]])
# Relative C_T agreement of the chosen posture with the sweep at it.
_SAME_REL = 1e-4
# Largest transversality residual accepted, relative to max(1, |psi_theta(t_f)|).
_TRANSVERSAL_REL = 1e-6


def _arm() -> Arm:
    return Arm(ArmParams.uno1989_with_hand())


def _solve(problem):
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)
        return plan_min_torque_change(problem)


def _posture_at(arm: Arm, hand, phi: float, q_near):
    """Return the posture with the hand at ``hand``, the last link at phi, q_near's elbow."""
    for q in last_link_postures(arm, q_near, hand, phi):
        if (q[1] > 0) == (q_near[1] > 0):
            return q
    return None


def compute(quick: bool = False) -> dict:
    """
    Return the figure's numbers.

    Returns
    -------
    dict
        ``start`` (3,) rad; ``fan``: per goal ``goal`` (2,) m, ``posture`` (3,) rad (the
        chosen final posture), ``hand`` (N, 2) m, ``cost`` C_T (N^2 m^2 / s), ``nit``,
        ``success``, ``transversality`` (largest relative residual); ``sweep``: ``goal``,
        ``chosen_phi`` (rad, the chosen posture's last-link angle), ``chosen_cost``,
        ``phi`` (M,) rad, ``cost`` (M,) (NaN where the fixed solve failed or the wrist is
        out of reach), ``at_chosen`` (C_T with the posture fixed at the chosen one).

    """
    arm = _arm()
    fan = []
    for goal in (_FAN_QUICK if quick else FAN):
        problem = MovementProblem(arm=arm, duration=DURATION, start_joints=START, goal=goal)
        res = _solve(problem)
        y = res.nodes.y[-1]
        scale = max(1.0, float(np.max(np.abs(y[9:12]))))
        fan.append({'goal': np.array(goal), 'posture': y[:3].copy(), 'hand': res.hand,
                    'cost': float(res.cost_torque_change), 'nit': int(res.nit),
                    'success': bool(res.success),
                    'transversality': float(np.max(np.abs(transversality(arm, y, DURATION))))
                    / scale})
    chosen = next(f for f in fan if tuple(f['goal']) == SWEEP_GOAL)
    q_star = chosen['posture']
    phi_star = float(np.sum(q_star))
    offsets = np.sort(_SWEEP_QUICK if quick else _SWEEP)
    costs = np.full(offsets.size, np.nan)
    for k, d in enumerate(offsets):
        q = _posture_at(arm, SWEEP_GOAL, phi_star + d, q_star)
        if q is None:
            continue
        res = _solve(MovementProblem(arm=arm, duration=DURATION, start_joints=START,
                                     goal_joints=q))
        if res.success:
            costs[k] = res.cost_torque_change
    at = float(costs[np.argmin(np.abs(offsets))])
    return {'start': np.array(START), 'fan': fan,
            'sweep': {'goal': np.array(SWEEP_GOAL), 'chosen_phi': phi_star,
                      'chosen_cost': chosen['cost'], 'phi': phi_star + offsets, 'cost': costs,
                      'at_chosen': at}}


def claims(numbers: dict) -> list:
    """
    Return the figure's claims as (claim, numbers, holds, note) tuples.

    The chosen posture is a minimum over the manifold (no swept orientation costs less, and
    fixing it costs the same), and every fan movement ends on its goal with the
    transversality condition met.
    """
    sw = numbers['sweep']
    finite = np.isfinite(sw['cost'])
    best = float(np.min(sw['cost'][finite]))
    same = abs(sw['at_chosen'] - sw['chosen_cost']) <= _SAME_REL * sw['chosen_cost']
    worst = max(f['transversality'] for f in numbers['fan'])
    out = [
        ('The posture chosen by the criterion (final posture free) is where C_T over the '
         'last link\'s final orientation is least: no swept orientation costs less, and '
         f'fixing the chosen posture costs the same within {_SAME_REL:g}',
         {'chosen_cost': sw['chosen_cost'], 'sweep_min_cost': best,
          'at_chosen_cost': sw['at_chosen'], 'orientations': int(finite.sum())},
         bool(same and best >= sw['chosen_cost'] * (1.0 - _SAME_REL)), ''),
        ('Every movement of the fan ends on its goal with the final costate normal to the '
         f'posture manifold (transversality residual <= {_TRANSVERSAL_REL:g} relative)',
         {'movements': len(numbers['fan']),
          'converged': sum(f['success'] for f in numbers['fan']),
          'largest_transversality_rel': worst},
         bool(all(f['success'] for f in numbers['fan']) and worst <= _TRANSVERSAL_REL), ''),
    ]
    return out


def table_rows(numbers: dict) -> list:
    """Return one table row per fan movement (goal, chosen posture in degrees, C_T)."""
    return [{'goal': f['goal'].tolist(), 'posture_deg': np.degrees(f['posture']).round(1)
             .tolist(), 'cost': f['cost'], 'nit': f['nit'], 'converged': f['success'],
             'transversality': f['transversality']} for f in numbers['fan']]
