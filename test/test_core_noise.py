# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Tests of the simulated arm's noise (mtc_planner.core.noise) and the noisy ModelPlant.

Oracle: the noise-free plant run on the same command; the noise must have the standard
deviation its parameters state, be independent between rollouts and between seeds, repeat
for a seed, and be off by default.
"""

import numpy as np
import pytest

from mtc_planner.core.arm import Arm
from mtc_planner.core.noise import NoiseConfig, TorqueChannel, apply_torque
from mtc_planner.core.plant import ModelPlant

T = np.arange(1001) * 1e-3
X0 = np.r_[0.5, 1.7, 0.0, 0.0, 0.0, 0.0]
# A smooth command with large and small torques (N m), starting from the arm's torque 0.
Z = np.column_stack([0.8 * np.sin(np.pi * T), -0.5 * np.sin(2 * np.pi * T)])
# Samples per component; the standard deviation's relative standard error is 1/sqrt(2 N).
N = T.size - 1
STD_RTOL = 6.0 / np.sqrt(2 * N)
CORR_MAX = 5.0 / np.sqrt(N)


def _true_states():
    return ModelPlant(Arm()).rollout(X0, T, Z)


def test_off_by_default_and_with_zero_noise():
    exact = _true_states()
    assert np.array_equal(ModelPlant(Arm(), noise=NoiseConfig(), seed=3).rollout(X0, T, Z),
                          exact)
    assert ModelPlant(Arm(), noise=NoiseConfig()).noise is None


@pytest.mark.parametrize('position, velocity', [(1e-3, 2e-3), (1e-4, 1e-4), ((1e-3, 3e-4),
                                                                             (2e-3, 5e-4))])
def test_sensor_noise_has_the_stated_std_and_leaves_the_torque(position, velocity):
    exact = _true_states()
    plant = ModelPlant(Arm(), noise=NoiseConfig(position=position, velocity=velocity), seed=1)
    measured = plant.rollout(X0, T, Z)
    noise = (measured - exact)[1:]
    stated = np.r_[np.broadcast_to(position, 2), np.broadcast_to(velocity, 2)]
    assert np.std(noise[:, :4], axis=0) == pytest.approx(stated, rel=STD_RTOL)
    assert np.abs(np.mean(noise[:, :4], axis=0)).max() < 6 * stated.max() / np.sqrt(N)
    # The effort is the torque applied, which sensor noise does not touch.
    assert np.array_equal(measured[:, 4:], exact[:, 4:])


def test_noise_is_independent_between_rollouts_and_seeds_and_repeats_per_seed():
    exact = _true_states()
    cfg = NoiseConfig(position=1e-3, velocity=1e-3)
    plant = ModelPlant(Arm(), noise=cfg, seed=7)
    first, second = (plant.rollout(X0, T, Z) - exact for _ in range(2))
    other = ModelPlant(Arm(), noise=cfg, seed=8).rollout(X0, T, Z) - exact
    again = ModelPlant(Arm(), noise=cfg, seed=7).rollout(X0, T, Z) - exact
    assert np.array_equal(again, first)
    for a, b in ((first, second), (first, other)):
        for j in range(4):
            corr = np.corrcoef(a[1:, j], b[1:, j])[0, 1]
            assert abs(corr) < CORR_MAX
    # And between the rollouts of one batch.
    batch = plant.rollout_batch(np.stack([X0, X0]), T, np.stack([Z, Z])) - exact
    assert abs(np.corrcoef(batch[0, 1:, 0], batch[1, 1:, 0])[0, 1]) < CORR_MAX
    # White from sample to sample.
    assert abs(np.corrcoef(first[1:-1, 0], first[2:, 0])[0, 1]) < CORR_MAX


@pytest.mark.parametrize('fraction, floor', [(0.05, 0.0), (0.0, 0.01), (0.05, 0.02)])
def test_motor_noise_is_signal_dependent_with_a_floor(fraction, floor):
    z = np.vstack([np.zeros((1, 2)), np.tile([1.0, -2.0], (T.size - 1, 1))])
    model = NoiseConfig(torque_fraction=fraction, torque_floor=floor).resolved(2)
    applied = apply_torque(model, z, np.random.default_rng(2))
    assert np.array_equal(applied[0], z[0])
    stated = np.sqrt((fraction * np.abs(z[1])) ** 2 + floor ** 2)
    assert np.std(applied[1:] - z[1:], axis=0) == pytest.approx(stated, rel=STD_RTOL)
    # Through the plant, the effort reports the torque actually applied.
    plant = ModelPlant(Arm(), noise=NoiseConfig(torque_fraction=fraction,
                                                torque_floor=floor), seed=2)
    measured = plant.rollout(X0, T, Z)
    expected = apply_torque(model, Z, np.random.default_rng(2))
    assert np.allclose(measured[:, 4:], expected, rtol=0, atol=1e-12)
    assert not np.allclose(measured[:, 4:], Z)


def test_command_delay_and_the_streaming_channel():
    model = NoiseConfig(delay_steps=5).resolved(2)
    applied = apply_torque(model, Z, np.random.default_rng(0))
    assert np.array_equal(applied[5:], Z[:-5])
    assert np.array_equal(applied[:5], np.tile(Z[0], (5, 1)))
    # In blocks of 20 with the delay line kept between them: the same torques.
    channel = TorqueChannel(model, Z[0], np.random.default_rng(0))
    streamed = np.vstack([channel.play(Z[k:k + 20]) for k in range(1, T.size, 20)])
    assert np.array_equal(streamed, applied[1:])
    exact = _true_states()
    delayed = ModelPlant(Arm(), noise=NoiseConfig(delay_steps=5)).rollout(X0, T, Z)
    assert np.array_equal(delayed[:, 4:], applied)
    assert np.max(np.abs(delayed[:, :2] - exact[:, :2])) > 1e-4


@pytest.mark.parametrize('field, value', [
    ('position', -1e-3), ('velocity', np.nan), ('position', [1e-3, 1e-3, 1e-3]),
    ('torque_fraction', -0.1), ('torque_floor', np.inf), ('delay_steps', -1),
    ('delay_steps', 1.5),
])
def test_bad_noise_parameters_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        NoiseConfig(**{field: value}).resolved(2)
    with pytest.raises(ValueError, match=f'noise.{field}'):
        NoiseConfig(**{field: value}).resolved(2, prefix='noise.')
    with pytest.raises(ValueError, match=field):
        ModelPlant(Arm(), noise=NoiseConfig(**{field: value}))
