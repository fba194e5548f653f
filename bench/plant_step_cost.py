# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Per-step cost of :func:`mtc_planner.core.plant.simulate` called as the simulator node calls it.

Blocks of ``--block`` 1 ms steps (the node's ``block_steps``, 20), each block starting from the
last state of the one before, with gravity, a payload, a spring and all guards on. Prints the
median over ``--repeats`` of the wall time per step, us, for each backend.

Usage: ``python bench/plant_step_cost.py [--blocks 250] [--block 20] [--repeats 5]``.
"""

import argparse
import time

import numpy as np

from mtc_planner.core.arm import Arm
from mtc_planner.core.forces import Spring
from mtc_planner.core.plant import PlantLimits, simulate, warmup


def step_cost(backend: str, blocks: int, block: int) -> float:
    """Return the wall time per 1 ms step, s, of ``blocks`` calls of ``block`` steps."""
    arm = Arm(gravity=(0.0, 9.81), payload_mass=0.2, hand_force=Spring(50.0, (0.1, 0.3)))
    limits = PlantLimits(torque=20.0, velocity=30.0, position_lower=-3.0, position_upper=3.0)
    x = np.r_[0.3, 1.6, 0.0, 0.0, arm.holding_torque(np.array([0.3, 1.6]))]
    t = np.arange(block + 1) * 1e-3
    z = np.repeat(x[None, 4:], block + 1, axis=0)
    start = time.perf_counter()
    for _ in range(blocks):
        x = simulate(arm, x, t, z, limits=limits, backend=backend).states[-1]
    return (time.perf_counter() - start) / (blocks * block)


def main(argv=None) -> int:
    """Print the per-step cost of each backend; return 0."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--blocks', type=int, default=250)
    parser.add_argument('--block', type=int, default=20)
    parser.add_argument('--repeats', type=int, default=5)
    args = parser.parse_args(argv)
    warmup()
    for backend, blocks in (('numba', args.blocks), ('numpy', max(1, args.blocks // 20))):
        costs = sorted(step_cost(backend, blocks, args.block) for _ in range(args.repeats))
        median = costs[len(costs) // 2]
        print(f'{backend}: {1e6 * median:.2f} us per 1 ms step (median of {args.repeats}, '
              f'{1e6 * costs[0]:.2f} to {1e6 * costs[-1]:.2f}); integration alone '
              f'{1e-3 / median:.0f}x real time')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
