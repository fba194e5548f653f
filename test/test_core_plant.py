# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""Tests of the fixed-step RK4 arm plant (mtc_planner.core.plant)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mtc_planner.core.arm import Arm, ArmParams
from mtc_planner.core.forces import CallableForce, Spring
from mtc_planner.core.plant import (ArmStepper, ModelPlant, PlantLimits, SimulationError,
                                    SimulationStatus, simulate)

N_JOINTS = 2


def _profile(t, amplitude=(1.5, -1.0), z0=(0.0, 0.0)):
    """Return a smooth torque profile (N, 2), N m, starting at z0."""
    s = t / t[-1]
    shape = np.sin(np.pi * s) * (1.0 + 0.5 * np.cos(3.0 * np.pi * s))
    return np.asarray(z0) + np.outer(shape, amplitude)


def _x0(q=(0.3, 1.6), qd=(0.0, 0.0), z=(0.0, 0.0)):
    return np.r_[q, qd, z].astype(float)


def _reference(arm, x0, t, z):
    """Integrate the piecewise-linear profile interval by interval with solve_ivp (DOP853)."""
    n = arm.n
    out = [np.array(x0, dtype=float)]
    x = out[0]
    for k in range(t.size - 1):
        u = (z[k + 1] - z[k]) / (t[k + 1] - t[k])
        sol = solve_ivp(lambda tt, xx: arm.state_derivative(tt, xx, u), (t[k], t[k + 1]), x,
                        method='DOP853', rtol=1e-13, atol=1e-13)
        assert sol.success
        x = sol.y[:, -1]
        out.append(x)
    states = np.array(out)
    assert np.allclose(states[:, 2 * n:], z, atol=1e-12)
    return states


@pytest.mark.parametrize('arm', [Arm(), Arm(gravity=(0.0, 9.81), payload_mass=0.3),
                                 Arm(hand_force=Spring(70.0, (0.1, 0.2)))],
                         ids=['free', 'gravity-payload', 'spring'])
def test_rk4_matches_solve_ivp(arm):
    t = np.linspace(0.0, 0.4, 41)  # 10 ms samples, 10 RK4 steps each at dt = 1 ms
    x0 = _x0(z=arm.holding_torque(np.array([0.3, 1.6])))
    z = _profile(t, z0=x0[4:])
    res = simulate(arm, x0, t, z, dt=1e-3)
    assert res.success and res.status == SimulationStatus.OK
    assert res.nsteps == 400
    ref = _reference(arm, x0, t, z)
    scale = 1e-9 * (1.0 + np.abs(ref))
    assert np.all(np.abs(res.states - ref) < scale)


def test_rk4_is_fourth_order():
    arm = Arm()
    t = np.linspace(0.0, 0.4, 11)
    x0 = _x0()
    z = _profile(t, amplitude=(4.0, -3.0))
    ref = _reference(arm, x0, t, z)
    errors = [np.max(np.abs(simulate(arm, x0, t, z, dt=h).states - ref)) for h in (4e-3, 2e-3)]
    ratio = errors[0] / errors[1]
    assert 12.0 < ratio < 20.0, (errors, ratio)


def test_torque_is_the_profile_and_samples_are_exact():
    arm = Arm()
    t = np.linspace(0.0, 0.3, 31)
    x0 = _x0()
    z = _profile(t)
    coarse = simulate(arm, x0, t, z, dt=1e-3)
    assert np.array_equal(coarse.states[:, 4:], z)
    # The same steps on the 1 ms grid with the interpolated profile give the same samples.
    fine_t = np.linspace(0.0, 0.3, 301)
    fine_z = np.column_stack([np.interp(fine_t, t, z[:, j]) for j in range(N_JOINTS)])
    fine = simulate(arm, x0, fine_t, fine_z, dt=1e-3)
    assert np.allclose(fine.states[::10], coarse.states, rtol=0, atol=1e-12)


def test_non_uniform_grid_takes_whole_steps():
    arm = Arm()
    t = np.array([0.0, 0.0025, 0.004, 0.01, 0.0101])
    x0 = _x0()
    z = _profile(np.linspace(0, 1, t.size))
    res = simulate(arm, x0, t, z, dt=1e-3)
    # ceil(2.5) + ceil(1.5) + ceil(6) + ceil(0.1) steps.
    assert res.success and res.nsteps == 3 + 2 + 6 + 1
    assert np.allclose(res.states, _reference(arm, x0, t, z), rtol=0, atol=1e-8)


def test_energy_is_conserved_without_viscosity():
    params = ArmParams.uno1989()
    arm = Arm(ArmParams(params.mass, params.length, params.com, params.inertia, (0.0, 0.0)),
              gravity=(0.0, 9.81))
    t = np.linspace(0.0, 1.0, 1001)
    x0 = _x0(q=(0.2, 0.9), qd=(1.0, -2.0), z=(0.0, 0.0))
    res = simulate(arm, x0, t, np.zeros((t.size, N_JOINTS)))
    energy = arm.energy(res.states[:, :2], res.states[:, 2:4])
    assert np.ptp(energy) < 1e-8 * np.max(np.abs(energy))


def test_batch_equals_single_rollouts_and_stepper():
    arm = Arm(hand_force=Spring(70.0, (0.0, 0.3)))
    plant = ModelPlant(arm)
    t = np.linspace(0.0, 0.2, 201)
    x0s = np.array([_x0(), _x0(q=(0.5, 1.2), qd=(0.1, 0.0)), _x0(z=(0.2, 0.1))])
    zs = np.array([_profile(t, z0=x0[4:]) for x0 in x0s])
    batch = plant.rollout_batch(x0s, t, zs)
    assert plant.rollouts == 3
    for x0, z, states in zip(x0s, zs, batch):
        assert np.allclose(plant.rollout(x0, t, z), states, rtol=0, atol=1e-13)
    stepper = ArmStepper(arm, x0s[1], t0=0.0)
    for k in range(1, t.size):
        state = stepper.step(zs[1][k], t[k] - t[k - 1])
        assert np.allclose(state, batch[1][k], rtol=0, atol=1e-12)
    assert stepper.t == pytest.approx(t[-1])


def test_large_batch_matches_single_rollouts():
    # More rollouts than the row-by-row threshold: the model's batched path.
    arm = Arm(gravity=(0.0, 9.81))
    t = np.linspace(0.0, 0.05, 51)
    rng = np.random.default_rng(7)
    x0s = np.array([_x0(q=(0.3, 1.6) + rng.normal(0, 0.1, 2), z=rng.normal(0, 0.5, 2))
                    for _ in range(20)])
    zs = np.array([_profile(t, z0=x0[4:]) for x0 in x0s])
    batch = ModelPlant(arm).rollout_batch(x0s, t, zs)
    single = np.array([simulate(arm, x0, t, z).states for x0, z in zip(x0s, zs)])
    assert np.allclose(batch, single, rtol=0, atol=1e-12)


def _limit_case(limits, z_scale=1.0, arm=None):
    arm = arm or Arm()
    t = np.linspace(0.0, 0.5, 501)
    return simulate(arm, _x0(), t, z_scale * _profile(t), limits=limits), t


@pytest.mark.parametrize('limits, status', [
    (PlantLimits(torque=1.0), SimulationStatus.TORQUE_LIMIT),
    (PlantLimits(velocity=(0.5, 100.0)), SimulationStatus.VELOCITY_LIMIT),
    (PlantLimits(position_lower=(-np.pi, 1.55)), SimulationStatus.POSITION_LIMIT),
    (PlantLimits(position_upper=(0.31, np.pi)), SimulationStatus.POSITION_LIMIT),
    (PlantLimits(divergence=4.0), SimulationStatus.DIVERGED),
])
def test_guards_stop_the_rollout(limits, status):
    res, t = _limit_case(limits)
    assert not res.success and res.status == status
    assert 0.0 < res.t_fail < t[-1]
    reached = t < res.t_fail
    assert np.all(np.isfinite(res.states[reached]))
    assert np.all(np.isnan(res.states[~reached]))
    assert res.message and res.message != 'ok'
    with pytest.raises(SimulationError) as info:
        ModelPlant(Arm(), limits=limits).rollout(_x0(), t, _profile(t))
    assert info.value.status == status and info.value.time == pytest.approx(res.t_fail)


def test_nan_force_is_divergence_not_garbage():
    def force(p, v, t):
        return np.where(np.asarray(t)[..., None] > 0.1, np.nan, 0.0) * np.ones_like(p)
    arm = Arm(hand_force=CallableForce(force))
    res, t = _limit_case(None, arm=arm)
    assert res.status == SimulationStatus.DIVERGED
    assert 0.1 < res.t_fail <= 0.102
    assert np.all(np.isnan(res.states[t > 0.101]))


def test_stepper_guard_keeps_state_and_reset():
    arm = Arm()
    stepper = ArmStepper(arm, _x0(), limits=PlantLimits(torque=2.0))
    stepper.step(np.array([1.0, 0.0]))
    before = stepper.state
    with pytest.raises(SimulationError) as info:
        stepper.step(np.array([3.0, 0.0]))
    assert info.value.status == SimulationStatus.TORQUE_LIMIT
    assert np.array_equal(stepper.state, before) and stepper.t == pytest.approx(1e-3)
    with pytest.raises(SimulationError):
        stepper.reset(_x0(z=(5.0, 0.0)))
    stepper.reset(_x0(q=(0.0, 1.0)), t0=2.0)
    assert stepper.t == 2.0 and stepper.state[0] == 0.0


@pytest.mark.parametrize('kwargs, name', [
    (dict(dt=0.0), 'dt'),
    (dict(dt=np.nan), 'dt'),
    (dict(t=np.array([0.0, 0.1, 0.1])), 't'),
    (dict(t=np.array([0.0])), 't'),
    (dict(z=np.zeros((3, 3))), 'z'),
    (dict(z=np.full((3, 2), 0.5)), 'z'),
    (dict(x0=np.zeros(5)), 'x0'),
    (dict(x0=np.r_[np.nan, np.zeros(5)]), 'x0'),
    (dict(limits=PlantLimits(torque=-1.0)), 'torque'),
    (dict(limits=PlantLimits(position_lower=1.0, position_upper=0.0)), 'position_lower'),
])
def test_bad_input_names_the_argument(kwargs, name):
    args = dict(x0=np.zeros(6), t=np.array([0.0, 0.1, 0.2]), z=np.zeros((3, 2)), dt=1e-3,
                limits=None)
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        simulate(Arm(), args['x0'], args['t'], args['z'], dt=args['dt'], limits=args['limits'])
