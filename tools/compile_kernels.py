# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Compile the package's numba kernels into numba's on-disk cache (a step of ``make setup``).

A fresh checkout has no cache: the first solve compiles the state-costate integrators, the
free-posture conditions and the plant's RK4 loop, 2 to 3 minutes on this machine's two
cores, which would otherwise fall on the first node start (the planner's configure) or on
the first test that solves. Later processes load the kernels from the cache in under a
second. Without numba (or with ``MTC_PLANNER_NO_NUMBA=1``) there is nothing to compile.

The old cache is deleted first: numba keys a cached function on its own source file only,
so a kernel that calls or inlines one of another file (the solver's iteration in
``msn_compiled.py`` and the field in ``hamiltonian.py``) would otherwise keep its old
machine code after the other file changes.
"""

from pathlib import Path
import time

from mtc_planner.core import mtc, plant
from mtc_planner.core.hamiltonian import HAVE_NUMBA


def main():
    if not HAVE_NUMBA:
        print('numba not available: nothing to compile')
        return 0
    started = time.perf_counter()
    core = Path(mtc.__file__).resolve().parent
    for cached in core.glob('__pycache__/*.nb[ic]'):
        cached.unlink(missing_ok=True)
    plant.warmup()
    mtc.warmup()
    print(f'numba kernels compiled (or loaded from the cache) in '
          f'{time.perf_counter() - started:.1f} s')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
