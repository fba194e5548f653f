# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""Tests of the planning problem, the front doors and the solvers' option handling."""

import numpy as np
import pytest

from mtc_planner.core.arm import Arm, ArmParams
from mtc_planner.core.forces import CallableForce, Spring
from mtc_planner.core.mtc import METHODS, plan_min_torque_change, solver_for, warmup
from mtc_planner.core.planner import MinJerkPlan, plan
from mtc_planner.core.problem import MovementProblem
from mtc_planner.core.result import Status, TorqueChangeResult

START, GOAL = (0.075, 0.45), (0.075, 0.30)


def _problem(**kw):
    args = dict(arm=Arm(), duration=0.5, start=START, goal=GOAL)
    args.update(kw)
    return MovementProblem(**args)


@pytest.mark.parametrize('kwargs, field', [
    (dict(duration=0.0), 'duration'),
    (dict(duration=-1.0), 'duration'),
    (dict(duration=float('nan')), 'duration'),
    (dict(dt=0.0), 'dt'),
    (dict(dt=2.0), 'dt'),
    (dict(start=(0.9, 0.3)), 'start'),
    (dict(goal=(0.0, 0.05)), 'goal'),
    (dict(start=(np.nan, 0.3)), 'start'),
    (dict(start=(0.1, 0.2, 0.3)), 'start'),
    (dict(start=None), 'start'),
    (dict(start_joints=(0.1, 1.0)), 'start'),
    (dict(elbow='up'), 'elbow'),
    (dict(via=[(0.7, 0.0)]), r'via\[0\]'),
    (dict(via=[GOAL]), r'via\[0\]'),
    (dict(via=[(0.0, 0.4), (0.0, 0.4)]), r'via\[0\]'),
    (dict(via=[(0.0, np.inf)]), 'via'),
    (dict(via=np.zeros((2, 3))), 'via'),
    (dict(arm='Table 1'), 'arm'),
])
def test_invalid_problems_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        _problem(**kwargs)


def test_three_link_arm_needs_joint_ends():
    params = ArmParams(mass=(0.9, 1.1, 0.4), length=(0.25, 0.35, 0.12), com=(0.11, 0.15, 0.06),
                       inertia=(0.065, 0.1, 0.003), viscosity=(0.08, 0.08, 0.05))
    with pytest.raises(ValueError, match='start: a hand position needs a two-link arm'):
        MovementProblem(arm=Arm(params), duration=0.5, start=START, goal=GOAL)
    with pytest.raises(ValueError, match=r'start_joints must have shape \(3,\)'):
        MovementProblem(arm=Arm(params), duration=0.5, start_joints=(0.1, 1.0),
                        goal_joints=(0.2, 1.0, 0.1))


def test_boundary_states_hold_the_arm_at_rest():
    arm = Arm(gravity=(0.0, 9.81), hand_force=Spring(70.0, (0.0, 0.2)))
    prob = _problem(arm=arm)
    n = 2
    for x, q in ((prob.x0, prob.q0), (prob.xf, prob.qf)):
        np.testing.assert_array_equal(x[:n], q)
        np.testing.assert_array_equal(x[n:2 * n], 0.0)
        np.testing.assert_allclose(x[2 * n:], arm.holding_torque(q))
        # At rest with the holding torque the arm does not accelerate (qdd = 0 at both ends).
        np.testing.assert_allclose(arm.forward_dynamics(q, np.zeros(n), x[2 * n:]), 0.0,
                                   atol=1e-12)
    np.testing.assert_allclose(arm.forward_kinematics(prob.q0), START, atol=1e-12)
    np.testing.assert_allclose(prob.hand_goal, GOAL, atol=1e-12)
    assert np.all(_problem().x0[2 * n:] == 0.0)   # free horizontal plane: zero torque


def test_sample_times():
    t = _problem(duration=0.5).sample_times()
    assert t.size == 501 and t[0] == 0.0 and t[-1] == 0.5
    np.testing.assert_allclose(np.diff(t), 1e-3, rtol=1e-9)
    t = _problem(duration=0.5005).sample_times()
    assert t[-1] == 0.5005 and t.size == 502


def test_unknown_method_and_options_are_rejected():
    prob = _problem()
    with pytest.raises(ValueError, match='method must be one of'):
        plan_min_torque_change(prob, method='ipopt')
    with pytest.raises(ValueError, match=r"unknown option\(s\) \['gama'\]"):
        plan_min_torque_change(prob, method='shooting', gama=0.4)
    with pytest.raises(ValueError, match=r"unknown option\(s\) \['gamma'\]"):
        plan_min_torque_change(prob, method='msn', gamma=0.4)
    with pytest.raises(ValueError, match='unknown option'):
        plan(prob, model='min-jerk', backend='numba')
    with pytest.raises(ValueError, match='model must be one of'):
        plan(prob, model='min-energy')


@pytest.mark.parametrize('method, kwargs, field', [
    ('msn', dict(max_step=0.0), 'max_step'),
    ('msn', dict(min_steps=0), 'min_steps'),
    ('msn', dict(tol=-1.0), 'tol'),
    ('msn', dict(integrator='euler'), 'integrator'),
    ('msn', dict(reference='spline'), 'reference'),
    ('msn', dict(backend='gpu'), 'backend'),
    ('shooting', dict(gamma=0.0), 'gamma'),
    ('shooting', dict(gamma=1.5), 'gamma'),
    ('shooting', dict(epsilon=0.0), 'epsilon'),
    ('shooting', dict(alpha0=np.zeros(5)), 'alpha0'),
    ('shooting', dict(maxiter=0), 'maxiter'),
])
def test_invalid_solver_options(method, kwargs, field):
    with pytest.raises(ValueError, match=field):
        solver_for(_problem(), method, **kwargs)


def test_paper_scheme_refuses_via_points():
    with pytest.raises(ValueError, match="use method 'msn'"):
        solver_for(_problem(via=[(0.1, 0.38)]), 'shooting')


def test_front_door_returns_both_models_with_the_same_fields():
    prob = _problem(via=[(0.1, 0.38)])
    mtc = plan(prob)
    mj = plan(prob, model='min-jerk')
    assert isinstance(mtc, TorqueChangeResult) and isinstance(mj, MinJerkPlan)
    assert mtc.model == 'min-torque-change' and mj.model == 'min-jerk'
    keys = ['t', 'joint_positions', 'joint_velocities', 'joint_accelerations', 'torques',
            'torque_rates', 'hand', 'hand_velocity', 'cost_torque_change', 'cost_jerk',
            'via_times', 'success', 'converged', 'status', 'message', 'nit', 'nfev',
            'solve_time', 'history', 'method', 'backend']
    for res in (mtc, mj):
        for key in keys:
            assert key in res, key
        assert res.t.shape == (501,) and res.hand.shape == (501, 2)
        assert res.joint_positions.shape == res.torques.shape == (501, 2)
        assert res.via_times.shape == (1,)
        assert res.success and res.converged and res.status == Status.CONVERGED
    assert mtc.costate.shape == (501, 6)
    # Min-jerk C_J of the spline is exact; the torque-change plan's C_J comes from samples.
    assert mtc.cost_jerk > mj.cost_jerk


def test_non_convergence_warns_and_reports():
    with pytest.warns(RuntimeWarning, match='iteration limit'):
        res = plan_min_torque_change(_problem(), maxiter=1)
    assert not res.success and not res.converged and res.status == Status.MAXITER
    assert res.nit == 1 and 'iteration limit' in res.message
    with pytest.warns(RuntimeWarning, match='iteration limit'):
        res = plan_min_torque_change(_problem(), method='shooting', maxiter=3, max_step=0.01)
    assert not res.success and len(res.history) == 4


def test_warmup_runs_every_kernel_and_is_cheap_afterwards():
    first = warmup()
    second = warmup()
    assert first >= 0.0 and second < 5.0
    assert set(METHODS) == {'msn', 'shooting'}


@pytest.mark.parametrize('force', [Spring(70.0, (0.1, 0.2)),
                                   CallableForce(lambda p, v, t: -3.0 * v + np.r_[0.0, 1.0])])
def test_min_jerk_torques_are_the_arms_inverse_dynamics(force):
    # The planner takes them from the compiled kernels (the numpy model for a callable
    # force): the same model as Arm.inverse_dynamics.
    arm = Arm(gravity=(0.0, 9.81), payload_mass=0.4, hand_force=force)
    res = plan(MovementProblem(arm=arm, duration=0.5, start=(0.0, 0.35), goal=(0.15, 0.45),
                               via=[(0.1, 0.42)]), model='min-jerk')
    expected = arm.inverse_dynamics(res.joint_positions, res.joint_velocities,
                                    res.joint_accelerations, res.t)
    np.testing.assert_allclose(res.torques, expected, rtol=1e-12, atol=1e-12)
