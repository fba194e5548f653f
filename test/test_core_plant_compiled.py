# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""The plant's compiled RK4 loop against its Python loop and solve_ivp (core.plant)."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mtc_planner.core import hamiltonian
from mtc_planner.core.arm import Arm, ArmParams
from mtc_planner.core.forces import CallableForce, Spring
from mtc_planner.core.plant import (ModelPlant, PlantLimits, SimulationError, SimulationStatus,
                                    simulate, warmup)

pytestmark = pytest.mark.skipif(not hamiltonian.HAVE_NUMBA, reason='numba is not available')

RTOL = 1e-12


def _close(a, b):
    """Elementwise |a - b| <= RTOL (1 + |b|), NaN where b is NaN."""
    same_nan = np.array_equal(np.isnan(a), np.isnan(b))
    ok = np.isnan(b) | (np.abs(a - b) <= RTOL * (1.0 + np.abs(b)))
    return same_nan and bool(np.all(ok))


def _random_case(rng, arm, samples=61, span=0.3, uniform=True):
    """Return x0 (3n,), t (N,), z (N, n): a random smooth profile from a random state."""
    n = arm.n
    if uniform:
        t = np.linspace(0.0, span, samples)
    else:
        t = np.concatenate([[0.0], np.cumsum(rng.uniform(2e-4, 4e-3, samples - 1))])
    q0 = rng.uniform(-0.5, 0.5, n) + np.r_[0.4, np.full(n - 1, 1.2)]
    qd0 = rng.normal(0.0, 0.5, n)
    z0 = arm.holding_torque(q0) + rng.normal(0.0, 0.2, n)
    s = (t / t[-1])[:, None]
    freq = rng.uniform(0.5, 3.0, n)
    z = z0 + rng.normal(0.0, 1.5, n) * np.sin(np.pi * freq * s) * s
    return np.r_[q0, qd0, z0], t, z


def _arms():
    base = ArmParams.uno1989()
    three = ArmParams(mass=np.r_[base.mass, 0.4], length=np.r_[base.length, 0.18],
                      com=np.r_[base.com, 0.09], inertia=np.r_[base.inertia, 0.005],
                      viscosity=np.r_[base.viscosity, 0.1])
    return {
        'free': Arm(),
        'gravity': Arm(gravity=(0.0, 9.81)),
        'payload-spring': Arm(payload_mass=0.5, hand_force=Spring(70.0, (0.1, 0.3))),
        'gravity-payload-spring': Arm(gravity=(0.0, 9.81), payload_mass=0.3,
                                      hand_force=Spring(40.0, (-0.1, 0.4))),
        'three-links': Arm(three, gravity=(0.0, 9.81), hand_force=Spring(30.0, (0.2, 0.2))),
    }


ARMS = _arms()


@pytest.mark.parametrize('name', sorted(ARMS))
@pytest.mark.parametrize('seed', [0, 1])
def test_compiled_equals_python_loop(name, seed):
    arm = ARMS[name]
    rng = np.random.default_rng(seed)
    for uniform in (True, False):
        x0, t, z = _random_case(rng, arm, uniform=uniform)
        fast = simulate(arm, x0, t, z, backend='numba')
        slow = simulate(arm, x0, t, z, backend='numpy')
        assert fast.success and slow.success
        assert fast.nsteps == slow.nsteps and np.array_equal(fast.t, slow.t)
        assert _close(fast.states, slow.states)
        # z is pinned to the profile at the samples on both paths.
        assert np.array_equal(fast.states[:, 2 * arm.n:], z)


def _limits_cases():
    # The torque limit is PlantLimits(torque=...) about the holding torque (see below).
    return [
        ('torque', SimulationStatus.TORQUE_LIMIT),
        (PlantLimits(velocity=(1.0, 100.0)), SimulationStatus.VELOCITY_LIMIT),
        (PlantLimits(position_lower=(-np.pi, 1.45)), SimulationStatus.POSITION_LIMIT),
        (PlantLimits(position_upper=(0.5, np.pi)), SimulationStatus.POSITION_LIMIT),
        (PlantLimits(divergence=10.0), SimulationStatus.DIVERGED),
    ]


@pytest.mark.parametrize('name', ['free', 'gravity-payload-spring'])
@pytest.mark.parametrize('limits, status', _limits_cases())
def test_guards_trip_alike(name, limits, status):
    arm = ARMS[name]
    t = np.linspace(0.0, 0.5, 51)
    x0 = np.r_[0.3, 1.6, 0.0, 0.0, arm.holding_torque(np.array([0.3, 1.6]))]
    s = (t / t[-1])[:, None]
    z = x0[4:] + np.sin(np.pi * s) * np.array([4.0, -2.5])
    if limits == 'torque':
        limits = PlantLimits(torque=np.abs(x0[4:]) + 1.2)
    fast = simulate(arm, x0, t, z, limits=limits, backend='numba')
    slow = simulate(arm, x0, t, z, limits=limits, backend='numpy')
    assert fast.status == slow.status == status and not fast.success
    assert fast.t_fail == slow.t_fail and 0.0 < fast.t_fail < t[-1]
    assert fast.nsteps == slow.nsteps
    assert _close(fast.states, slow.states)
    assert np.all(np.isnan(fast.states[t >= fast.t_fail]))
    assert fast.message.split(':')[0] == slow.message.split(':')[0]


def test_guarded_initial_state_alike():
    arm = ARMS['free']
    t = np.linspace(0.0, 0.01, 3)
    x0 = np.r_[0.3, 1.6, 0.0, 0.0, 2.0, 0.0]
    z = np.tile(x0[4:], (3, 1))
    results = [simulate(arm, x0, t, z, limits=PlantLimits(torque=1.0), backend=b)
               for b in ('numba', 'numpy')]
    for res in results:
        assert res.status == SimulationStatus.TORQUE_LIMIT and res.t_fail == 0.0
        assert res.nsteps == 0 and np.all(np.isnan(res.states))
    assert results[0].message == results[1].message


def test_overflow_is_divergence_for_the_whole_batch():
    # No divergence bound: a velocity whose square overflows makes a stage non-finite. The
    # Python loop then makes every rollout of the batch NaN and names rollout 0.
    arm = ARMS['gravity']
    t = np.linspace(0.0, 0.003, 4)
    x0s = np.array([[0.3, 1.6, 0.0, 0.0, 0.0, 0.0], [0.3, 1.6, 0.0, 1e160, 0.0, 0.0]])
    zs = np.zeros((2, t.size, 2))
    errors = []
    for backend in ('numba', 'numpy'):
        plant = ModelPlant(arm, limits=PlantLimits(divergence=math.inf), backend=backend)
        with pytest.raises(SimulationError) as info:
            plant.rollout_batch(x0s, t, zs)
        errors.append(info.value)
    assert errors[0].status == errors[1].status == SimulationStatus.DIVERGED
    assert errors[0].time == errors[1].time == pytest.approx(1e-3)
    assert str(errors[0]) == str(errors[1]) and 'rollout 0 of 2' in str(errors[0])


def test_batch_compiled_equals_python_and_names_the_failing_rollout():
    arm = ARMS['gravity-payload-spring']
    rng = np.random.default_rng(3)
    cases = [_random_case(rng, arm, samples=41, span=0.2) for _ in range(4)]
    t = cases[0][1]
    x0s = np.array([c[0] for c in cases])
    zs = np.array([c[2] for c in cases])
    fast = ModelPlant(arm, backend='numba').rollout_batch(x0s, t, zs)
    slow = ModelPlant(arm, backend='numpy').rollout_batch(x0s, t, zs)
    assert _close(fast, slow)
    limits = PlantLimits(torque=np.max(np.abs(zs)) + 0.1)
    zs[2, 20:, 0] += 30.0  # only rollout 2 exceeds the torque limit
    errors = []
    for backend in ('numba', 'numpy'):
        with pytest.raises(SimulationError) as info:
            ModelPlant(arm, limits=limits, backend=backend).rollout_batch(x0s, t, zs)
        errors.append(info.value)
    assert errors[0].status == errors[1].status == SimulationStatus.TORQUE_LIMIT
    assert errors[0].time == errors[1].time
    assert str(errors[0]) == str(errors[1]) and 'rollout 2 of 4' in str(errors[0])


def test_three_links_match_solve_ivp():
    arm = ARMS['three-links']
    x0, t, z = _random_case(np.random.default_rng(5), arm, samples=21, span=0.2)
    res = simulate(arm, x0, t, z, backend='numba')
    x = x0
    for k in range(t.size - 1):
        u = (z[k + 1] - z[k]) / (t[k + 1] - t[k])
        sol = solve_ivp(lambda tt, xx: arm.state_derivative(tt, xx, u), (t[k], t[k + 1]), x,
                        method='DOP853', rtol=1e-13, atol=1e-13)
        x = sol.y[:, -1]
        assert np.all(np.abs(res.states[k + 1] - x) < 1e-8 * (1.0 + np.abs(x)))


def test_other_models_take_the_python_loop():
    arm = Arm(hand_force=CallableForce(lambda p, v, t: -30.0 * p))
    t = np.linspace(0.0, 0.05, 6)
    x0 = np.r_[0.3, 1.6, 0.0, 0.0, 0.0, 0.0]
    z = np.zeros((t.size, 2))
    auto = simulate(arm, x0, t, z)
    assert auto.success and np.array_equal(auto.states,
                                           simulate(arm, x0, t, z, backend='numpy').states)
    with pytest.raises(ValueError, match='backend'):
        simulate(arm, x0, t, z, backend='numba')
    with pytest.raises(ValueError, match='backend'):
        ModelPlant(Arm(), backend='fortran')


def test_warmup_then_bad_input_still_names_the_argument():
    warmup()
    arm = ARMS['free']
    t = np.linspace(0.0, 0.01, 3)
    x0 = np.zeros(6)
    with pytest.raises(ValueError, match='^t must be finite'):
        simulate(arm, x0, np.array([0.0, np.inf, 1.0]), np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r'^z\[0\] must equal'):
        simulate(arm, x0, t, np.full((3, 2), 0.5))
    with pytest.raises(ValueError, match='^x0 and z must be finite'):
        simulate(arm, x0, t, np.r_[[[0.0, 0.0]], np.full((2, 2), np.nan)])


def test_read_only_arrays_use_the_warmed_up_kernels():
    # numba compiles a kernel again for a read-only argument, outside the cache that
    # tools/compile_kernels.py fills: a fresh clone's first learning run spent 24 s so.
    from mtc_planner.core import plant
    warmup()
    kernels = (plant._integrate_nb, plant._profile_valid_nb, plant._guarded_nb)
    compiled = [len(k.signatures) for k in kernels]
    arm = ARMS['free']
    x0, t, z = _random_case(np.random.default_rng(7), arm)
    frozen = [a.copy() for a in (x0, t, z)]
    for a in frozen:
        a.flags.writeable = False
    assert np.array_equal(simulate(arm, *frozen, backend='numba').states,
                          simulate(arm, x0, t, z, backend='numba').states)
    assert [len(k.signatures) for k in kernels] == compiled
