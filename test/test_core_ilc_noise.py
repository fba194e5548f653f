# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Tests of learning on a noisy arm (``learn(..., measurement_noise=sigma)``, issue 16).

Oracle: the planner's minimum torque-change movement; the learned command is played on the
noise-free arm. A few seeds of one movement here; every free movement over five seeds is
``bench/learning.py:learning_under_noise``.
"""

import warnings

import numpy as np
import pytest

from mtc_planner.core.arm import Arm
from mtc_planner.core.ilc import IlcLearner, IlcProblem, IlcStatus, learn
from mtc_planner.core.mtc import plan_min_torque_change
from mtc_planner.core.noise import NoiseConfig
from mtc_planner.core.plant import ModelPlant, simulate
from mtc_planner.core.problem import MovementProblem
from mtc_planner.core.targets import MOVEMENTS

SEEDS = (0, 1, 2)


def _rest(arm, p):
    q = arm.inverse_kinematics(np.asarray(p, dtype=float))
    return np.r_[q, np.zeros(arm.n), arm.holding_torque(q)]


@pytest.fixture(scope='module')
def sagittal():
    task = MOVEMENTS['fig3b']
    arm = Arm()
    plan = plan_min_torque_change(MovementProblem(arm=arm, duration=task.duration,
                                                  start=task.start, goal=task.goal))
    problem = IlcProblem(plan.t, _rest(arm, task.start), _rest(arm, task.goal),
                         arm.forward_kinematics)
    return arm, plan, problem


def _learn_noisy(arm, problem, sigma, seed, **noise):
    plant = ModelPlant(arm, noise=NoiseConfig(position=sigma, velocity=sigma, **noise),
                       seed=seed)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)
        result = learn(plant, problem, measurement_noise=sigma)
    return result, plant


def _on_perfect_arm(arm, problem, plan, torque):
    states = simulate(arm, problem.x0, problem.t, torque).states
    hand = arm.forward_kinematics(states[:, :2])
    goal = arm.forward_kinematics(problem.xf[None, :2])[0]
    return (float(np.linalg.norm(hand[-1] - goal)),
            float(np.max(np.linalg.norm(hand - plan.hand, axis=1))))


def test_sensor_noise_1e4_reaches_the_targets(sagittal):
    arm, plan, problem = sagittal
    terminal, path = [], []
    for seed in SEEDS:
        result, plant = _learn_noisy(arm, problem, 1e-4, seed)
        assert result.nrollouts == plant.rollouts <= 300
        # The result says what it was learned under and what it measured.
        assert np.array_equal(result.measurement_noise, [1e-4] * 4 + [0.0] * 2)
        assert result.tolerance == 1e-4
        assert 0 < result.position_error_std < 1e-4
        assert result.status in (IlcStatus.CONVERGED, IlcStatus.NOISE_LIMITED)
        assert result.success == (result.status == IlcStatus.CONVERGED)
        if result.success:
            assert result.position_error + 2 * result.position_error_std <= 1e-4
        e, p = _on_perfect_arm(arm, problem, plan, result.x)
        terminal.append(e)
        path.append(p)
    assert np.median(terminal) < 0.2e-3
    assert np.median(path) < 0.5e-3


def test_the_noise_free_learner_fails_under_the_same_noise(sagittal):
    # The observation, the reason for measurement_noise: eps = 1e-6 on a noisy arm.
    arm, plan, problem = sagittal
    plant = ModelPlant(arm, noise=NoiseConfig(position=1e-4, velocity=1e-4), seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)
        result = learn(plant, problem, max_iter=5)
    assert not result.success
    assert _on_perfect_arm(arm, problem, plan, result.x)[0] > 10e-3


def test_heavy_noise_never_claims_convergence(sagittal):
    arm, plan, problem = sagittal
    result, _ = _learn_noisy(arm, problem, 1e-2, 0)
    assert result.status == IlcStatus.NOISE_LIMITED and not result.success
    assert 'mm' in result.message and 'tolerance' in result.message
    assert result.nrollouts <= 300


def test_motor_noise_reports_its_spread(sagittal):
    arm, plan, problem = sagittal
    result, _ = _learn_noisy(arm, problem, 1e-4, 0, torque_fraction=0.05)
    # Motor noise moves the arm itself: the verified spread exceeds the sensor's share.
    assert result.position_error_std > 0
    assert np.isfinite(result.position_error)
    e, _ = _on_perfect_arm(arm, problem, plan, result.x)
    assert e < 2e-3


def test_noise_free_runs_are_unchanged(sagittal):
    arm, _, problem = sagittal
    a = learn(ModelPlant(arm), problem)
    b = learn(ModelPlant(arm), problem, measurement_noise=0.0)
    assert a.success and b.success and a.nrollouts == b.nrollouts == 7 * a.nit + 1
    assert np.array_equal(a.x, b.x)
    assert np.all(a.measurement_noise == 0) and a.position_error_std == 0


@pytest.mark.parametrize('value, text', [
    (-1e-4, '>= 0'), (np.nan, 'finite'), ([1e-4] * 3, '1, 4 or 6 entries'),
])
def test_bad_measurement_noise_names_the_option(sagittal, value, text):
    arm, _, problem = sagittal
    with pytest.raises(ValueError, match=f'measurement_noise.*{text}'):
        IlcLearner(ModelPlant(arm), problem, measurement_noise=value)
