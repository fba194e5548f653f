# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Measure the learning controller's convergence (the numbers of docs/ilc.md, section 4).

Runs :func:`mtc_planner.core.ilc.learn` on the in-process plant (``ModelPlant``, RK4 at
1 kHz) for the project's movements T3 -> T6 (Fig. 9) and T7 -> T8 (Fig. 4), from alpha = 0
and from the minimum-jerk command, with gamma = 1 and 0.4; on a plant with a 0.5 kg payload
the learner does not know; with large perturbations (forward and central differences); and
with alpha carried over between iterations (the literal reading of eq. 5.11). The reference
is the planner's minimum torque-change solution (``plan_min_torque_change``).

Usage: ``python bench/ilc_convergence.py [--json FILE]``.
"""

import argparse
import json
import sys
import time
import warnings

import numpy as np

from mtc_planner.core.arm import Arm
from mtc_planner.core.ilc import IlcProblem, learn
from mtc_planner.core.minjerk import joint_trajectory
from mtc_planner.core.mtc import plan_min_torque_change
from mtc_planner.core.plant import ModelPlant, simulate
from mtc_planner.core.problem import MovementProblem
from mtc_planner.core.targets import MOVEMENTS

# Payload in the hand that only the plant knows, kg.
PAYLOAD = 0.5


def _rest(arm, joints):
    return np.r_[joints, np.zeros(arm.n), arm.holding_torque(joints)]


def _reference(movement, payload=0.0):
    arm = Arm(payload_mass=payload)
    plan = plan_min_torque_change(MovementProblem(arm=arm, duration=movement.duration,
                                                  start=movement.start, goal=movement.goal))
    if not plan.success:
        raise RuntimeError(f'reference plan failed: {plan.message}')
    return plan


def _run(label, plant, problem, reference, **options):
    start = time.monotonic()
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)
        result = learn(plant, problem, **options)
    wall = time.monotonic() - start
    arm = Arm()
    path = np.max(np.linalg.norm(result.hand - arm.forward_kinematics(reference.joint_positions),
                                 axis=1))
    row = dict(case=label, status=result.status.name, iterations=result.nit,
               rollouts=result.nrollouts, wall_time_s=wall,
               terminal_error_mm=result.position_error * 1e3, path_vs_optimum_mm=path * 1e3,
               cost_vs_optimum_pct=100 * (result.cost / reference.cost_torque_change - 1),
               error_history_mm=[h.position_error * 1e3 for h in result.history],
               cost_history=[h.cost for h in result.history])
    print(f"{label:55s} {row['status']:14s} it {row['iterations']:2d}  rollouts "
          f"{row['rollouts']:3d}  {wall:6.2f} s  terminal {row['terminal_error_mm']:9.2e} mm  "
          f"path {row['path_vs_optimum_mm']:9.2e} mm  C_T {row['cost_vs_optimum_pct']:+.4f} %")
    return row


def main(argv=None) -> int:
    """Run all cases, print one line each, optionally write them to JSON; return 0."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--json', help='write the rows (with error histories) to this file')
    args = parser.parse_args(argv)
    arm = Arm()
    rows = []
    for name in ('fig3b', 'fig4'):
        movement = MOVEMENTS[name]
        reference = _reference(movement)
        q = reference.joint_positions
        jerk = joint_trajectory(movement.minimum_jerk(), arm).torque
        for gamma in (1.0, 0.4):
            for start, torque in (('alpha = 0', None), ('minimum jerk', jerk)):
                problem = IlcProblem(reference.t, _rest(arm, q[0]), _rest(arm, q[-1]),
                                     arm.forward_kinematics, torque)
                rows.append(_run(f'{name} gamma={gamma} from {start}', ModelPlant(arm),
                                 problem, reference, gamma=gamma, max_iter=60))
        problem = IlcProblem(reference.t, _rest(arm, q[0]), _rest(arm, q[-1]),
                             arm.forward_kinematics)
        for gamma in (1.0, 0.4):
            rows.append(_run(f'{name} gamma={gamma} alpha carried over (eq. 5.11 literally)',
                             ModelPlant(arm), problem, reference, gamma=gamma,
                             alpha_start='previous', max_iter=60))
        for eps, difference in ((1e-4, 'forward'), (1e-2, 'forward'), (1e-2, 'central')):
            rows.append(_run(f'{name} eps={eps:g} {difference}', ModelPlant(arm), problem,
                             reference, eps=eps, difference=difference))

    movement = MOVEMENTS['fig3b']
    model_plan, true_plan = _reference(movement), _reference(movement, PAYLOAD)
    plant_arm = Arm(payload_mass=PAYLOAD)
    q, z = model_plan.joint_positions, model_plan.torques
    open_loop = simulate(plant_arm, _rest(arm, q[0]), model_plan.t, z)
    goal = arm.forward_kinematics(q[-1])
    miss = np.linalg.norm(arm.forward_kinematics(open_loop.states[-1, :2]) - goal)
    apart = np.max(np.linalg.norm(model_plan.hand - true_plan.hand, axis=1))
    print(f'payload {PAYLOAD} kg: the model plan played open loop misses by {miss * 1e3:.1f} mm; '
          f'it is {apart * 1e3:.1f} mm from the true optimum')
    for gamma in (1.0, 0.4):
        for start, torque in (('the wrong-model plan', z), ('alpha = 0', None)):
            problem = IlcProblem(model_plan.t, _rest(arm, q[0]), _rest(arm, q[-1]),
                                 arm.forward_kinematics, torque)
            rows.append(_run(f'fig3b +{PAYLOAD} kg gamma={gamma} from {start}',
                             ModelPlant(plant_arm), problem, true_plan, gamma=gamma,
                             max_iter=60))
    if args.json:
        with open(args.json, 'w') as out:
            json.dump(dict(payload_open_loop_miss_mm=miss * 1e3, rows=rows), out, indent=1)
    return 0


if __name__ == '__main__':
    sys.exit(main())
