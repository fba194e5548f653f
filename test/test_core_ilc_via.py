# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Tests of learning via-point movements (mtc_planner.core.ilc_via, issue 16).

Oracle: the planner's minimum torque-change via-point movement (Uno Fig. 5, T3 -> P1 -> T5
and T3 -> P2 -> T5 of core/targets.py), its hand path and its optimal passage time; and
for the Gram system, the point-to-point update computed by QR in core/ilc.py.
"""

import functools
import warnings

import numpy as np
import pytest

from mtc_planner.core.arm import Arm
from mtc_planner.core.ilc import IlcProblem, IlcStatus, learn
from mtc_planner.core.ilc_via import ViaUpdate, hand_jacobian
from mtc_planner.core.mtc import plan_min_torque_change
from mtc_planner.core.noise import NoiseConfig
from mtc_planner.core.plant import ModelPlant, simulate
from mtc_planner.core.problem import MovementProblem
from mtc_planner.core.targets import MOVEMENTS


def _rest(arm, p):
    q = arm.inverse_kinematics(np.asarray(p, dtype=float))
    return np.r_[q, np.zeros(arm.n), arm.holding_torque(q)]


@functools.lru_cache(maxsize=None)
def _case(name):
    task = MOVEMENTS[name]
    arm = Arm()
    plan = plan_min_torque_change(MovementProblem(arm=arm, duration=task.duration,
                                                  start=task.start, goal=task.goal,
                                                  via=task.via_array))
    assert plan.success, plan.message
    problem = IlcProblem(plan.t, _rest(arm, task.start), _rest(arm, task.goal),
                         arm.forward_kinematics, via=task.via_array)
    return arm, plan, problem


def _path_on_perfect_arm(arm, problem, plan, torque):
    states = simulate(arm, problem.x0, problem.t, torque).states
    return float(np.max(np.linalg.norm(arm.forward_kinematics(states[:, :2]) - plan.hand,
                                       axis=1)))


@pytest.mark.parametrize('name', ['fig5b', 'fig5c'])
def test_via_point_movement_learns_the_planners_optimum(name):
    arm, plan, problem = _case(name)
    plant = ModelPlant(arm)
    result = learn(plant, problem)
    assert result.success, result.message
    assert result.nrollouts == plant.rollouts <= 60
    assert _path_on_perfect_arm(arm, problem, plan, result.x) < 0.1e-3
    assert abs(result.via_times[0] - plan.via_times[0]) < 2e-3
    assert result.via_error < 1e-4 and result.position_error < 1e-4
    assert result.history[-1].via_times == tuple(result.via_times)


def test_fixed_passage_time_is_kept():
    arm, plan, problem = _case('fig5b')
    fixed = IlcProblem(problem.t, problem.x0, problem.xf, problem.hand, via=problem.via,
                       via_times=[0.5])
    result = learn(ModelPlant(arm), fixed)
    assert result.success, result.message
    assert all(h.via_times == (0.5,) for h in result.history)
    # A passage at 0.5 s instead of the optimal 0.571 s costs more than the optimum.
    assert result.cost > plan.cost_torque_change * 1.001


def test_via_point_under_sensor_noise_1e4():
    arm, plan, problem = _case('fig5b')
    paths = []
    for seed in (0, 1, 2):
        plant = ModelPlant(arm, noise=NoiseConfig(position=1e-4, velocity=1e-4), seed=seed)
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', RuntimeWarning)
            result = learn(plant, problem, measurement_noise=1e-4)
        assert result.nrollouts <= 300
        assert result.status in (IlcStatus.CONVERGED, IlcStatus.NOISE_LIMITED)
        assert abs(result.via_times[0] - plan.via_times[0]) < 5e-3
        paths.append(_path_on_perfect_arm(arm, problem, plan, result.x))
    assert np.median(paths) < 1e-3


def test_gram_system_without_via_points_is_the_point_to_point_update():
    rng = np.random.default_rng(4)
    k, n = 50, 2
    q_mid = rng.standard_normal((k, 3 * n, n))
    dt = np.full(k, 1e-2)
    u = rng.standard_normal((k, n))
    c = rng.standard_normal(3 * n)
    update = ViaUpdate(q_mid, dt, np.tile(np.eye(3 * n), (k + 1, 1, 1)), u, c,
                       np.zeros((k + 1, 2)), np.zeros((k + 1, 2, n)), np.zeros((1, 2)), 1.0)
    lam, cost = update.solve([])
    # core/ilc.py: alpha = W^-1 (int Q u dt + c) by QR of the rows sqrt(dt) Q^T.
    a = (np.sqrt(dt)[:, None, None] * np.transpose(q_mid, (0, 2, 1))).reshape(-1, 3 * n)
    w = a.T @ a
    alpha = np.linalg.solve(w, np.einsum('kin,kn,k->i', q_mid, u, dt) + c)
    np.testing.assert_allclose(lam, alpha, rtol=1e-10)
    command = update.command([], lam)
    np.testing.assert_allclose(command, np.einsum('kin,i->kn', q_mid, alpha), rtol=1e-10)
    assert cost == pytest.approx(np.sum(command ** 2 * dt[:, None]), rel=1e-10)


def test_hand_jacobian_matches_the_arm():
    arm = Arm()
    theta = np.array([[0.5, 1.7], [0.2, 2.0]])
    np.testing.assert_allclose(hand_jacobian(arm.forward_kinematics, theta),
                               arm.jacobian(theta), atol=1e-8)


@pytest.mark.parametrize('change, text', [
    (dict(via=[[0.1, 0.2, 0.3]]), 'via must have shape'),
    (dict(via=[[np.nan, 0.2]]), 'via must be finite'),
    (dict(via=None, via_times=[0.5]), 'via_times needs via points'),
    (dict(via_times=[1.5]), 'via_times must be increasing and strictly inside'),
    (dict(via_times=[0.2, 0.4]), 'via_times must have shape'),
])
def test_bad_via_points_name_the_field(change, text):
    _, _, problem = _case('fig5b')
    fields = dict(t=problem.t, x0=problem.x0, xf=problem.xf, hand=problem.hand,
                  via=problem.via)
    fields.update(change)
    with pytest.raises(ValueError, match=text):
        IlcProblem(**fields)
