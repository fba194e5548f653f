# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The redundant arm: a hand goal leaves the final posture free (docs/redundant_arm.md).

Oracles: the free plan against fixed-posture plans at the chosen posture and at postures with
the last link turned either way (local optimality over the goal's posture manifold); the
transversality condition evaluated independently of the solver (SVD tangent basis, finite
differences of the holding torque); an independent direct collocation (CasADi) with the
posture free; the two-link plan from a hand goal against the same plan from joint goals.
"""

import warnings

import numpy as np
import pytest

from mtc_planner.core.arm import Arm, ArmParams
from mtc_planner.core.free_posture import (manifold_gradient, onto_goal, tangent_basis,
                                           transversality)
from mtc_planner.core.mtc import plan_min_torque_change
from mtc_planner.core.problem import MovementProblem

Q0 = (0.3, 1.2, 0.4)
# (gravity m/s^2, hand goal m): a fan of goals in the horizontal plane and under gravity
# (vertical plane, Y up) on the three-link arm, 1 s from Q0.
# (0.1, 0.5) needs the descent over the posture manifold (core/continuation.py).
MOVEMENTS = [((0.0, 0.0), (0.2, 0.45)), ((0.0, 0.0), (0.1, 0.35)),
             ((0.0, 0.0), (-0.1, 0.5)), ((0.0, -9.81), (0.2, 0.45)),
             ((0.0, 0.0), (0.1, 0.5))]
# Turns of the last link away from the chosen posture, rad.
TURNS = (-0.05, -0.01, 0.01, 0.05)


def _arm(gravity):
    return Arm(ArmParams.uno1989_with_hand(), gravity=gravity)


def _fixed(arm, q):
    with warnings.catch_warnings():
        warnings.simplefilter('error', RuntimeWarning)
        return plan_min_torque_change(MovementProblem(arm=arm, duration=1.0, start_joints=Q0,
                                                      goal_joints=q))


@pytest.fixture(scope='module')
def solved():
    out = {}
    for gravity, goal in MOVEMENTS:
        arm = _arm(gravity)
        problem = MovementProblem(arm=arm, duration=1.0, start_joints=Q0, goal=goal)
        assert problem.free_goal
        with warnings.catch_warnings():
            warnings.simplefilter('error', RuntimeWarning)
            out[gravity, goal] = (arm, problem, plan_min_torque_change(problem))
    return out


def _turned(arm, q, delta):
    """Return the posture with the hand where it is and the last link turned by delta."""
    length = arm.params.length
    hand = arm.forward_kinematics(q)
    phi = float(np.sum(q)) + delta
    wrist = hand - length[2] * np.array([np.cos(phi), np.sin(phi)])
    two = Arm(ArmParams(mass=arm.params.mass[:2], length=length[:2], com=arm.params.com[:2],
                        inertia=arm.params.inertia[:2], viscosity=arm.params.viscosity[:2]))
    q12 = two.inverse_kinematics(wrist, elbow='positive' if q[1] > 0 else 'negative')
    out = np.append(q12, phi - q12.sum())
    return q + np.angle(np.exp(1j * (out - q)))


@pytest.mark.parametrize('movement', MOVEMENTS, ids=str)
def test_free_plan_reaches_the_goal_at_rest(solved, movement):
    arm, problem, res = solved[movement]
    assert res.success, res.message
    assert np.linalg.norm(res.hand[-1] - problem.hand_goal) < 1e-9
    assert np.max(np.abs(res.joint_velocities[-1])) < 1e-8
    q_f = res.joint_positions[-1]
    np.testing.assert_allclose(res.torques[-1], arm.holding_torque(q_f), atol=1e-7)


@pytest.mark.parametrize('movement', MOVEMENTS, ids=str)
def test_fixing_the_chosen_posture_costs_the_same(solved, movement):
    arm, _, res = solved[movement]
    fixed = _fixed(arm, res.nodes.y[-1, :3])
    assert fixed.success
    assert abs(fixed.cost_torque_change - res.cost_torque_change) <= 1e-4 * \
        res.cost_torque_change


@pytest.mark.parametrize('movement', MOVEMENTS, ids=str)
def test_turning_the_last_link_never_costs_less(solved, movement):
    arm, problem, res = solved[movement]
    q_f = res.nodes.y[-1, :3]
    costs = []
    for delta in TURNS:
        q = _turned(arm, q_f, delta)
        assert np.linalg.norm(arm.forward_kinematics(q) - problem.hand_goal) < 1e-12
        costs.append(_fixed(arm, q).cost_torque_change)
    assert min(costs) >= res.cost_torque_change * (1.0 - 1e-9), (costs, res.cost_torque_change)
    # The turns are big enough to see: the cost rises, most for the largest turns.
    assert costs[0] > costs[1] > res.cost_torque_change
    assert costs[3] > costs[2] > res.cost_torque_change


@pytest.mark.parametrize('movement', MOVEMENTS, ids=str)
def test_transversality_holds(solved, movement):
    arm, _, res = solved[movement]
    y = res.nodes.y[-1]
    residual = transversality(arm, y, 1.0)
    n = 3
    psi_theta = y[3 * n:4 * n]
    # Solver tolerance 1e-9 on scaled residuals; the check's own differences ~1e-9 N m.
    assert np.max(np.abs(residual)) <= 1e-6 * max(1.0, float(np.max(np.abs(psi_theta))))
    # Not trivially: the costate has a part normal to the manifold.
    assert np.linalg.norm(psi_theta - tangent_basis(arm, y[:n]) @ residual) > 1e-3


def test_two_link_hand_goal_gives_the_joint_goal_plan():
    arm = Arm(gravity=(0.0, -9.81))
    start, goal = np.array([0.1, 0.45]), np.array([-0.15, 0.3])
    by_hand = MovementProblem(arm=arm, duration=0.6, start=start, goal=goal)
    assert not by_hand.free_goal
    by_joints = MovementProblem(arm=arm, duration=0.6, start_joints=by_hand.q0,
                                goal_joints=by_hand.qf)
    a, b = plan_min_torque_change(by_hand), plan_min_torque_change(by_joints)
    assert a.success and b.success
    np.testing.assert_array_equal(a.joint_positions, b.joint_positions)
    np.testing.assert_array_equal(a.torques, b.torques)
    assert a.cost_torque_change == b.cost_torque_change


def test_via_points_constrain_the_hand_only():
    arm = _arm((0.0, 0.0))
    via = (0.12, 0.42)
    problem = MovementProblem(arm=arm, duration=1.0, start_joints=Q0, goal=(0.2, 0.45), via=via)
    res = plan_min_torque_change(problem)
    assert res.success, res.message
    (tv,) = res.via_times
    hand = arm.forward_kinematics(res.nodes.sample(np.array([tv]))['q'][0])
    assert np.linalg.norm(hand - via) < 1e-8
    assert np.linalg.norm(res.hand[-1] - problem.hand_goal) < 1e-9
    assert np.max(np.abs(transversality(arm, res.nodes.y[-1], 1.0))) < 1e-6


@pytest.mark.parametrize('kwargs, field', [
    ({'start_joints': Q0, 'goal': (0.0, 0.9)}, 'goal'),
    ({'start_joints': Q0, 'goal': (0.0, 0.0)}, 'goal'),
    ({'start_joints': (0.3, 1.2), 'goal': (0.1, 0.4)}, 'start_joints'),
    ({'start_joints': Q0, 'goal_joints': (1.0, 0.9)}, 'goal_joints'),
    ({'start': (0.1, 0.4), 'goal': (0.1, 0.35)}, 'start'),
    ({'start_joints': Q0, 'goal': (0.1, 0.4), 'goal_joints': Q0}, 'goal'),
])
def test_bad_input_names_the_field(kwargs, field):
    with pytest.raises(ValueError) as info:
        MovementProblem(arm=_arm((0.0, 0.0)), duration=1.0, **kwargs)
    assert str(info.value).split()[0].rstrip(':') == field or field in str(info.value)
    assert field in str(info.value)


def test_two_link_hand_goal_outside_the_workspace_names_goal():
    with pytest.raises(ValueError, match=r'^goal .*unreachable'):
        MovementProblem(arm=Arm(), duration=1.0, start=(0.1, 0.4), goal=(0.0, 0.7))


def test_paper_shooting_chooses_the_same_posture():
    # The paper's single shooting needs slow distal dynamics (the light hand's 27 /s make
    # its sensitivities overflow over 1 s): a heavy 0.2 m hand, gamma = 0.4 from alpha = 0.
    arm = Arm(ArmParams(mass=(0.9, 1.1, 1.0), length=(0.25, 0.35, 0.2),
                        com=(0.11, 0.15, 0.1), inertia=(0.065, 0.1, 0.04),
                        viscosity=(0.08, 0.08, 0.08)))
    problem = MovementProblem(arm=arm, duration=1.0, start_joints=Q0, goal=(0.2, 0.5))
    fast = plan_min_torque_change(problem)
    paper = plan_min_torque_change(problem, method='shooting', record_paths=False)
    assert fast.success and paper.success, paper.message
    np.testing.assert_allclose(paper.joint_positions[-1], fast.joint_positions[-1], atol=1e-6)
    assert abs(paper.cost_torque_change / fast.cost_torque_change - 1.0) < 1e-6
    assert np.max(np.abs(transversality(arm, paper.nodes.y[-1], 1.0))) < 1e-6


def test_numpy_backend_chooses_the_same_posture(solved):
    arm, problem, res = solved[MOVEMENTS[0]]
    other = plan_min_torque_change(problem, backend='numpy')
    assert other.success
    np.testing.assert_allclose(other.nodes.y[-1, :3], res.nodes.y[-1, :3], atol=1e-6)
    assert abs(other.cost_torque_change - res.cost_torque_change) < 1e-4 * \
        res.cost_torque_change


def test_casadi_collocation_with_the_posture_free_agrees(solved):
    pytest.importorskip('casadi')
    from bench.baselines.casadi_collocation import HermiteSimpson
    arm, problem, res = solved[MOVEMENTS[0]]
    col = HermiteSimpson(problem).solve()
    assert col.success
    hand = arm.forward_kinematics(res.nodes.sample(col.t)['q'])
    assert 1e3 * np.max(np.linalg.norm(hand - col.hand, axis=1)) < 0.01
    np.testing.assert_allclose(col.joint_positions[-1], res.nodes.y[-1, :3], atol=1e-5)
    assert abs(col.cost_torque_change - res.cost_torque_change) < 1e-4 * \
        res.cost_torque_change


def test_manifold_gradient_is_the_slope_of_the_fixed_posture_cost():
    # Central differences of C_T over fixed postures along the manifold's tangent.
    arm = _arm((0.0, -9.81))
    hand = np.array([0.1, 0.5])
    q = MovementProblem(arm=arm, duration=1.0, start_joints=Q0, goal=hand).qf
    grad = manifold_gradient(arm, _fixed(arm, q).nodes.y[-1], 1.0)
    tangent = tangent_basis(arm, q)[:, 0]
    e = 1e-3
    costs = [_fixed(arm, onto_goal(arm, q + s * e * tangent, hand)).cost_torque_change
             for s in (1.0, -1.0)]
    slope = (costs[0] - costs[1]) / (2.0 * e)
    assert abs(grad @ tangent) > 0.05
    assert abs(slope - grad @ tangent) <= 1e-3 * abs(slope)


def test_a_moving_start_with_a_free_posture():
    arm = _arm((0.0, 0.0))
    problem = MovementProblem(arm=arm, duration=1.0, start_joints=Q0, goal=(0.2, 0.45),
                              start_velocity=(0.2, -0.3, 0.5))
    res = plan_min_torque_change(problem)
    assert res.success, res.message
    np.testing.assert_allclose(res.joint_velocities[0], (0.2, -0.3, 0.5), atol=1e-12)
    assert np.linalg.norm(res.hand[-1] - problem.hand_goal) < 1e-9
    assert np.max(np.abs(transversality(arm, res.nodes.y[-1], 1.0))) < 1e-6


def _four_link_arm():
    # The three-link arm and a light finger (0.08 m, 0.3 kg, 0.002 kg m^2): its 58 /s make
    # the condensed Newton system as ill-conditioned as single shooting (exp(58) over 1 s).
    three = ArmParams.uno1989_with_hand()
    return Arm(ArmParams(mass=(*three.mass, 0.3), length=(*three.length, 0.08),
                         com=(*three.com, 0.04), inertia=(*three.inertia, 0.002),
                         viscosity=(*three.viscosity, 0.05)))


def test_four_link_free_posture_converges_and_is_transversal():
    arm = _four_link_arm()
    problem = MovementProblem(arm=arm, duration=1.0, start_joints=(0.3, 1.2, 0.4, 0.2),
                              goal=(0.2, 0.45))
    with warnings.catch_warnings():
        warnings.simplefilter('error', RuntimeWarning)
        res = plan_min_torque_change(problem)
    assert res.success, res.message
    assert np.linalg.norm(res.hand[-1] - problem.hand_goal) < 1e-9
    assert np.max(np.abs(res.joint_velocities[-1])) < 1e-8
    y = res.nodes.y[-1]
    psi_theta = y[12:16]
    residual = transversality(arm, y, 1.0)
    assert residual.shape == (2,)
    assert np.max(np.abs(residual)) <= 1e-6 * max(1.0, float(np.max(np.abs(psi_theta))))
    assert np.linalg.norm(psi_theta - tangent_basis(arm, y[:4]) @ residual) > 1e-3


def test_four_link_joint_movement_converges_to_the_fine_mesh_cost():
    problem = MovementProblem(arm=_four_link_arm(), duration=1.0,
                              start_joints=(0.3, 1.2, 0.4, 0.2),
                              goal_joints=(1.0, 0.9, -0.2, 0.3))
    res = plan_min_torque_change(problem)
    assert res.success, res.message
    np.testing.assert_allclose(res.joint_positions[-1], problem.qf, atol=1e-9)
    fine = plan_min_torque_change(problem, max_step=0.01)
    assert fine.success
    assert abs(res.cost_torque_change / fine.cost_torque_change - 1.0) < 1e-6
    assert 1e3 * np.max(np.linalg.norm(res.hand - fine.hand, axis=1)) < 1e-3
