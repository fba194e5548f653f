# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Tests of the iterative learning controller (mtc_planner.core.ilc).

The learner sees plants only through rollouts. Oracles: the analytic minimum-energy control
of a linear plant; the planner's minimum torque-change solution (multiple shooting),
itself checked here against scipy's solve_bvp on the Euler-Lagrange equations (eq. 5.6);
and the issue's numbers (iterations, rollouts, errors).
"""

import ast
import functools
import math
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad_vec, solve_bvp
from scipy.linalg import expm

from mtc_planner.core import ilc
from mtc_planner.core.arm import Arm, ArmParams
from mtc_planner.core.ilc import IlcLearner, IlcProblem, IlcStatus, learn, torque_change_cost
from mtc_planner.core.minjerk import joint_trajectory, minimum_jerk, sample_times
from mtc_planner.core.mtc import plan_min_torque_change
from mtc_planner.core.plant import ModelPlant, simulate
from mtc_planner.core.problem import MovementProblem
from mtc_planner.core.targets import MOVEMENTS

ROOT = Path(__file__).resolve().parents[1]


def _task(name):
    """Return (start m, goal m, duration s) of a movement of the project's target set."""
    task = MOVEMENTS[name]
    return task.start, task.goal, task.duration


# Fig. 9's free movement T3 -> T6 in front of the body.
FRONT = _task('fig3b')
# Fig. 4's large movement T7 -> T8, from the arm stretched sideways to the front.
LARGE = _task('fig4')
# Sampling of commands and measurements: the simulator's 1 kHz.
DT = 1e-3
# solve_bvp tolerance of the reference optimum (relative residual of eq. 5.6).
BVP_TOL = 1e-8


def _grid(duration, dt=DT):
    return sample_times(duration, dt)


def _rest_state(arm, p):
    q = arm.inverse_kinematics(np.asarray(p, dtype=float))
    return np.r_[q, np.zeros(arm.n), arm.holding_torque(q)]


def _problem(arm, movement, initial_torque=None, hand_arm=None):
    p0, pf, duration = movement
    return IlcProblem(_grid(duration), _rest_state(arm, p0), _rest_state(arm, pf),
                      (hand_arm or arm).forward_kinematics, initial_torque)


def _min_jerk_states(arm, movement, dt=DT):
    """Return the minimum-jerk movement (Flash & Hogan) as states (N, 6) with its torques."""
    p0, pf, duration = movement
    joints = joint_trajectory(minimum_jerk(p0, pf, duration, dt=dt), arm)
    return np.hstack([joints.q, joints.qd, joints.torque])


@functools.lru_cache(maxsize=None)
def _optimum(payload_mass, movement, params=None):
    """Return the planner's minimum torque-change movement: t, states (N, 6), C_T."""
    arm = Arm(params, payload_mass=payload_mass)
    plan = plan_min_torque_change(MovementProblem(arm=arm, duration=movement[2],
                                                  start=movement[0], goal=movement[1]))
    assert plan.success, plan.message
    states = np.hstack([plan.joint_positions, plan.joint_velocities, plan.torques])
    return plan.t, states, plan.cost_torque_change


def _bvp_optimum(movement):
    """Return Table 1's optimum (t, states, C_T) by scipy's solve_bvp on eq. 5.6."""
    arm = Arm()
    n3 = 3 * arm.n
    t_guess = _grid(movement[2], movement[2] / 50)
    guess = _min_jerk_states(arm, movement, movement[2] / 50)
    costate = np.zeros_like(guess)
    costate[:, 4:] = np.gradient(guess[:, 4:], t_guess, axis=0)
    x0, xf = _rest_state(arm, movement[0]), _rest_state(arm, movement[1])

    def fun(t, y):
        x, psi = y[:n3].T, y[n3:].T
        jac = arm.state_jacobian(t, x)
        return np.vstack([arm.state_derivative(t, x, psi[:, 4:]).T,
                          -np.einsum('mji,mj->mi', jac, psi).T])

    def bc(ya, yb):
        return np.r_[ya[:n3] - x0, yb[:n3] - xf]

    sol = solve_bvp(fun, bc, t_guess, np.hstack([guess, costate]).T, tol=BVP_TOL,
                    max_nodes=100000)
    assert sol.status == 0, sol.message
    t = _grid(movement[2])
    y = sol.sol(t)
    return t, y[:n3].T, 0.5 * np.trapezoid(np.sum(y[n3 + 4:] ** 2, axis=0), t)


def _path_deviation(arm, hand, states):
    return float(np.max(np.linalg.norm(hand - arm.forward_kinematics(states[:, :2]), axis=1)))


# --------------------------------------------------------------------------- plants


class LinearPlant:
    """A linear two-joint plant (mass-spring-damper) played exactly (zero-order hold on u)."""

    def __init__(self):
        mass = np.array([[2.0, 0.3], [0.3, 1.0]])
        stiffness = np.diag([3.0, 1.0])
        damping = np.diag([0.5, 0.2])
        minv = np.linalg.inv(mass)
        self.a = np.zeros((6, 6))
        self.a[:2, 2:4] = np.eye(2)
        self.a[2:4, :2] = -minv @ stiffness
        self.a[2:4, 2:4] = -minv @ damping
        self.a[2:4, 4:] = minv
        self.b = np.zeros((6, 2))
        self.b[4:] = np.eye(2)
        self.calls = 0

    def transition(self, h):
        """Return (Phi, Gamma) of one step h with u constant."""
        aug = np.zeros((8, 8))
        aug[:6, :6], aug[:6, 6:] = self.a * h, self.b * h
        e = expm(aug)
        return e[:6, :6], e[:6, 6:]

    def rollout(self, x0, t, z):
        self.calls += 1
        h = t[1] - t[0]
        phi, gamma = self.transition(h)
        out = [np.array(x0, dtype=float)]
        for k in range(t.size - 1):
            out.append(phi @ out[-1] + gamma @ ((z[k + 1] - z[k]) / h))
        return np.array(out)

    def optimum(self, x0, xf, duration, t):
        """Return the analytic minimum-energy control u*(t) of [0, duration], shape (N, 2)."""
        def integrand(s):
            m = expm(self.a * (duration - s)) @ self.b
            return m @ m.T
        gramian, _ = quad_vec(integrand, 0.0, duration, epsabs=1e-13, epsrel=1e-12)
        nu = np.linalg.solve(gramian, xf - expm(self.a * duration) @ x0)
        return np.array([self.b.T @ expm(self.a * (duration - s)).T @ nu for s in t])


class HiddenArm:
    """
    A two-joint arm the learner cannot see: eq. 3.1 written out here, own parameters.

    Independent of mtc_planner.core.arm (a second implementation of the same equations),
    rollouts one by one as the ROS node will run them, RK4 at 1 kHz.
    """

    def __init__(self, mass, length, com, inertia, viscosity):
        self.m, self.l, self.s, self.i, self.b = mass, length, com, inertia, viscosity
        self.calls = 0

    def derivative(self, x, u):
        """Return dX/dt for X = (q1, q2, qd1, qd2, z1, z2) and u, on Python floats."""
        (_, m2), (l1, _), (_, s2), (i1, i2), (b1, b2) = self.m, self.l, self.s, self.i, self.b
        q2, qd1, qd2, z1, z2 = x[1], x[2], x[3], x[4], x[5]
        c2, sn2 = math.cos(q2), math.sin(q2)
        h = m2 * l1 * s2
        m11 = i1 + i2 + 2 * h * c2 + m2 * l1 * l1
        m12 = i2 + h * c2
        r1 = z1 + h * (2 * qd1 + qd2) * qd2 * sn2 - b1 * qd1
        r2 = z2 - h * qd1 * qd1 * sn2 - b2 * qd2
        det = m11 * i2 - m12 * m12
        return (qd1, qd2, (i2 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det, u[0], u[1])

    def hand(self, q):
        q = np.asarray(q)
        l1, l2 = self.l
        return np.stack([l1 * np.cos(q[:, 0]) + l2 * np.cos(q[:, 0] + q[:, 1]),
                         l1 * np.sin(q[:, 0]) + l2 * np.sin(q[:, 0] + q[:, 1])], axis=-1)

    def rollout(self, x0, t, z):
        self.calls += 1
        f = self.derivative
        out = [tuple(float(v) for v in x0)]
        for k in range(t.size - 1):
            h = float(t[k + 1] - t[k])
            u = ((z[k + 1, 0] - z[k, 0]) / h, (z[k + 1, 1] - z[k, 1]) / h)
            x = out[-1]
            k1 = f(x, u)
            k2 = f([a + 0.5 * h * b for a, b in zip(x, k1)], u)
            k3 = f([a + 0.5 * h * b for a, b in zip(x, k2)], u)
            k4 = f([a + h * b for a, b in zip(x, k3)], u)
            out.append(tuple(a + h / 6 * (b + 2 * c + 2 * d + e)
                             for a, b, c, d, e in zip(x, k1, k2, k3, k4)))
        return np.array(out)


# Parameters of the hidden arm: Table 1 with a heavier forearm and more viscosity.
HIDDEN = dict(mass=(0.9, 1.4), length=(0.25, 0.35), com=(0.11, 0.17), inertia=(0.065, 0.13),
              viscosity=(0.2, 0.15))


# --------------------------------------------------------------------------- the scheme


def test_linear_plant_reaches_the_analytic_optimum_in_one_update():
    plant = LinearPlant()
    t = _grid(0.5)
    x0 = np.r_[0.2, -0.1, 0.0, 0.0, 0.0, 0.0]
    xf = np.r_[-0.3, 0.4, 0.0, 0.0, 0.5, -0.2]
    problem = IlcProblem(t, x0, xf, lambda q: np.asarray(q))
    result = learn(plant, problem)
    assert result.success and result.status == IlcStatus.CONVERGED
    # One update is exact Newton on a linear plant; the second only confirms it.
    assert result.nit == 2 and result.nrollouts == 15 == plant.calls
    assert result.history[1].state_error < 1e-6 * result.history[0].state_error
    u = np.diff(result.x, axis=0) / np.diff(t)[:, None]
    u_star = plant.optimum(x0, xf, t[-1], 0.5 * (t[1:] + t[:-1]))
    # The trapezoidal quadrature of the Gramian over the samples is O(dt^2) accurate:
    # measured 2.2e-5 (u) and 4.0e-5 (C_T) at 1 ms, a quarter of that at 0.5 ms.
    assert np.max(np.abs(u - u_star)) < 5e-5 * np.max(np.abs(u_star))
    assert result.cost == pytest.approx(0.5 * np.sum(u_star**2 * DT), rel=1e-4)


def test_reference_optimum_agrees_with_solve_bvp():
    t, states, cost = _optimum(0.0, FRONT)
    t_bvp, states_bvp, cost_bvp = _bvp_optimum(FRONT)
    assert np.array_equal(t, t_bvp)
    assert _path_deviation(Arm(), Arm().forward_kinematics(states[:, :2]), states_bvp) < 1e-6
    assert cost == pytest.approx(cost_bvp, rel=1e-4)


@pytest.fixture(scope='module')
def free_from_zero():
    arm = Arm()
    plant = ModelPlant(arm)
    start = time.monotonic()
    result = learn(plant, _problem(arm, FRONT), gamma=1.0)
    return result, plant, time.monotonic() - start


def test_free_movement_from_zero_learns_within_six_iterations(free_from_zero):
    result, plant, _ = free_from_zero
    assert result.success, result.message
    assert result.nit <= 6 and result.nrollouts <= 43
    assert result.nrollouts == plant.rollouts == 7 * result.nit + 1
    assert result.position_error < 1e-4
    history = result.history
    assert [h.iteration for h in history] == list(range(result.nit + 1))
    # Iteration 0 holds the arm at rest: zero C_T, the whole distance still to go.
    distance = np.linalg.norm(np.subtract(FRONT[1], FRONT[0]))
    assert history[0].cost == 0.0
    assert history[0].position_error == pytest.approx(distance, rel=1e-9)
    assert [h.rollouts for h in history] == [7 * k + 1 for k in range(len(history))]
    assert all(a.wall_time <= b.wall_time for a, b in zip(history, history[1:]))


def test_free_movement_converges_to_the_torque_change_optimum(free_from_zero):
    result, _, _ = free_from_zero
    t, states, cost = _optimum(0.0, FRONT)
    assert np.array_equal(result.t, t)
    assert _path_deviation(Arm(), result.hand, states) < 0.5e-3
    assert result.cost == pytest.approx(cost, rel=5e-3)
    assert result.position_error < 1e-4
    # The learned command is the measured costate's z part (eq. A.3, u = psi_z) and beats
    # the minimum-jerk command on C_T.
    jerk = _min_jerk_states(Arm(), FRONT)
    assert result.cost < torque_change_cost(t, jerk[:, 4:])
    assert np.all(np.isfinite(result.alpha))


def test_free_movement_from_min_jerk_command():
    arm = Arm()
    jerk = _min_jerk_states(arm, FRONT)
    result = learn(ModelPlant(arm), _problem(arm, FRONT, initial_torque=jerk[:, 4:]))
    assert result.success and result.nit <= 6 and result.nrollouts <= 43
    assert result.position_error < 1e-4
    # The min-jerk command already hits the goal: the updates are about optimality.
    assert result.history[0].position_error < 1e-4
    assert result.history[0].cost > 1.02 * result.cost
    _, states, cost = _optimum(0.0, FRONT)
    assert _path_deviation(arm, result.hand, states) < 0.5e-3
    assert result.cost == pytest.approx(cost, rel=5e-3)


@pytest.mark.slow
def test_slowdown_gamma_04_error_falls_as_in_fig9():
    arm = Arm()
    result = learn(ModelPlant(arm), _problem(arm, FRONT), gamma=0.4, max_iter=40)
    assert result.success, result.message
    errors = np.array([h.position_error for h in result.history])
    assert np.all(np.diff(errors) < 0)
    # Each slowed-down step removes about gamma of the remaining error (Fig. 9's steady
    # approach): the error ratio settles at 1 - gamma.
    ratios = errors[1:] / errors[:-1]
    assert np.allclose(ratios[-5:], 0.6, atol=0.02)
    assert 12 <= result.nit <= 25 and result.nrollouts == 7 * result.nit + 1
    # Costs rise monotonically from the resting command towards the optimum.
    costs = np.array([h.cost for h in result.history])
    assert np.all(np.diff(costs) > 0)
    _, states, cost = _optimum(0.0, FRONT)
    assert _path_deviation(arm, result.hand, states) < 0.5e-3
    assert result.cost == pytest.approx(cost, rel=5e-3)


def test_large_movement_from_zero():
    arm = Arm()
    result = learn(ModelPlant(arm), _problem(arm, LARGE))
    assert result.success and result.nit <= 6 and result.position_error < 1e-4
    _, states, cost = _optimum(0.0, LARGE)
    assert _path_deviation(arm, result.hand, states) < 0.5e-3
    assert result.cost == pytest.approx(cost, rel=5e-3)


def test_payload_unknown_to_the_learner():
    payload = 0.5  # kg in the hand, known to the plant only
    model, plant_arm = Arm(), Arm(payload_mass=payload)
    t, plan, _ = _optimum(0.0, FRONT)
    problem = IlcProblem(t, plan[0], plan[-1], model.forward_kinematics, plan[:, 4:])
    # The wrong model's plan played open loop on the plant misses the goal.
    open_loop = simulate(plant_arm, plan[0], t, plan[:, 4:])
    goal = model.forward_kinematics(plan[-1, :2])
    miss = np.linalg.norm(model.forward_kinematics(open_loop.states[-1, :2]) - goal)
    assert miss > 0.02
    result = learn(ModelPlant(plant_arm), problem)
    assert result.success and result.nit <= 6
    assert result.history[0].position_error == pytest.approx(miss, rel=1e-9)
    assert result.position_error < 0.5e-3
    _, true_states, true_cost = _optimum(payload, FRONT)
    assert _path_deviation(model, result.hand, true_states) < 1e-3
    assert result.cost == pytest.approx(true_cost, rel=5e-3)
    # It left the wrong model's path for the true optimum's (1.3 mm apart).
    assert _path_deviation(model, result.hand, plan) > 1e-3
    assert _path_deviation(model, result.hand, true_states) < 0.01 * \
        _path_deviation(model, result.hand, plan)


@pytest.mark.slow
def test_carrying_alpha_over_is_the_slow_variant():
    # Eq. 5.11 read literally (alpha carried from one iteration to the next) on the large
    # movement: within the 6 iterations in which the least-squares costate start converges,
    # its error jumps around (up by more than 0.5 m once) and is still centimetres.
    arm = Arm()
    problem = _problem(arm, LARGE)
    fresh = learn(ModelPlant(arm), problem)
    assert fresh.success and fresh.nit <= 6
    with pytest.warns(RuntimeWarning, match='maximum number of iterations'):
        carried = learn(ModelPlant(arm), problem, alpha_start='previous', max_iter=6)
    errors = np.array([h.position_error for h in carried.history])
    assert carried.status == IlcStatus.MAX_ITERATIONS
    assert np.any(np.diff(errors) > 0.5) and errors[-1] > 0.01


def test_learner_never_calls_the_arm_model(monkeypatch):
    plant = HiddenArm(**HIDDEN)
    arm = Arm(ArmParams(**HIDDEN))

    def forbidden(*args, **kwargs):
        raise AssertionError('the learner called the arm model')
    problem = _problem(arm, FRONT, hand_arm=None)
    problem = IlcProblem(problem.t, problem.x0, problem.xf, plant.hand)
    for name in ('state_derivative', 'state_jacobian', 'forward_dynamics', 'inverse_dynamics',
                 'forward_kinematics', 'inertia_matrix'):
        monkeypatch.setattr(Arm, name, forbidden)
    result = learn(plant, problem)
    monkeypatch.undo()
    assert result.success and result.nit <= 6 and result.position_error < 1e-4
    assert plant.calls == result.nrollouts
    # The learned movement is the hidden arm's own optimum, not Table 1's.
    _, states, cost = _optimum(0.0, FRONT, ArmParams(**HIDDEN))
    _, table1_states, table1_cost = _optimum(0.0, FRONT)
    assert _path_deviation(arm, result.hand, states) < 0.5e-3
    assert result.cost == pytest.approx(cost, rel=5e-3)
    assert abs(result.cost / table1_cost - 1.0) > 0.2
    assert np.max(np.abs(result.x - table1_states[:, 4:])) > 0.1


def test_ilc_module_imports_no_model():
    allowed = {'__future__', 'enum', 'time', 'warnings', 'dataclasses', 'typing', 'numpy',
               'scipy'}
    # The learner and its via-point update (which it imports, and nothing else of the
    # package).
    for name in ('ilc.py', 'ilc_via.py'):
        tree = ast.parse((ROOT / 'mtc_planner' / 'core' / name).read_text())
        imported = {alias.name.split('.')[0] for node in ast.walk(tree)
                    if isinstance(node, ast.Import) for alias in node.names}
        imported |= {node.module if node.module.startswith('mtc_planner')
                     else node.module.split('.')[0] for node in ast.walk(tree)
                     if isinstance(node, ast.ImportFrom) and node.module}
        assert imported <= allowed | {'mtc_planner.core.ilc_via'}, name
    # And at run time: learning on a closure plant loads neither the arm nor the plant module.
    script = textwrap.dedent('''
        import sys
        import numpy as np
        from mtc_planner.core.ilc import IlcProblem, learn

        def rollout(x0, t, z):
            # A unit-mass joint: theta'' = z - theta'.
            out = [x0]
            for k in range(t.size - 1):
                h = t[k + 1] - t[k]
                th, om, _ = out[-1]
                om2 = om + h * (z[k, 0] - om)
                out.append(np.array([th + h * om2, om2, z[k + 1, 0]]))
            return np.array(out)

        class Plant:
            pass
        plant = Plant()
        plant.rollout = rollout
        t = np.linspace(0.0, 1.0, 201)
        res = learn(plant, IlcProblem(t, [0, 0, 0], [1, 0, 0], lambda q: q))
        loaded = [m for m in ('mtc_planner.core.arm', 'mtc_planner.core.plant',
                              'mtc_planner.core.forces', 'rclpy') if m in sys.modules]
        print(res.success, res.position_error < 1e-4, loaded)
    ''')
    out = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                         cwd=ROOT, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ['True', 'True', '[]']


def test_central_differences_remove_the_eps_bias():
    plant = HiddenArm(**HIDDEN)
    arm = Arm(ArmParams(**HIDDEN))
    base = _problem(arm, FRONT)
    problem = IlcProblem(base.t, base.x0, base.xf, plant.hand)
    fine = learn(plant, problem, eps=1e-6)
    coarse = learn(plant, problem, eps=1e-2)
    central = learn(plant, problem, eps=1e-2, difference='central')
    assert central.success and central.nrollouts == 13 * central.nit + 1

    def dev(res):
        return float(np.max(np.linalg.norm(res.hand - fine.hand, axis=1)))
    assert dev(coarse) > 0.05e-3
    assert dev(central) < 0.1 * dev(coarse)


# --------------------------------------------------------------------------- interface


def _small_problem():
    """Return the hidden arm and a short movement on a 5 ms grid (fast interface tests)."""
    plant = HiddenArm(**HIDDEN)
    arm = Arm(ArmParams(**HIDDEN))
    base = _problem(arm, ((-0.1, 0.3), (0.0, 0.4), 0.3))
    t = np.linspace(0.0, 0.3, 61)
    return plant, IlcProblem(t, base.x0, base.xf, plant.hand)


class FailingPlant:
    """Delegates to a plant and fails at rollout number ``fail_at`` (1-based)."""

    def __init__(self, plant, fail_at, how):
        self.plant, self.fail_at, self.how, self.calls = plant, fail_at, how, 0

    def rollout(self, x0, t, z):
        self.calls += 1
        out = self.plant.rollout(x0, t, z)
        if self.calls == self.fail_at:
            if self.how == 'raise':
                raise TimeoutError('simulator did not answer within 2 s')
            if self.how == 'nan':
                out[5, 1] = np.nan
            if self.how == 'shape':
                out = out[:-1]
        return out


@pytest.mark.parametrize('how, text', [('raise', 'TimeoutError: simulator did not answer'),
                                       ('nan', 'non-finite'), ('shape', 'shape')])
@pytest.mark.parametrize('fail_at', [1, 10])
def test_rollout_failure_ends_the_run(how, text, fail_at):
    plant, problem = _small_problem()
    failing = FailingPlant(plant, fail_at, how)
    with pytest.warns(RuntimeWarning, match='did not converge'):
        result = learn(failing, problem)
    assert not result.success and result.status == IlcStatus.ROLLOUT_FAILED
    assert text in result.message
    assert failing.calls == fail_at
    # Rollout 10 is a perturbed one of iteration 1: iterations 0 and 1 were measured.
    assert len(result.history) == (0 if fail_at == 1 else 2)
    if fail_at == 10:
        assert np.array_equal(result.x, result.history[-1].torque)


def test_wall_time_limit():
    plant, problem = _small_problem()

    class SlowPlant:
        def rollout(self, x0, t, z):
            time.sleep(0.02)
            return plant.rollout(x0, t, z)
    result = IlcLearner(SlowPlant(), problem, max_wall_time=0.01)
    records = list(result)
    res = result.result()
    assert res.status == IlcStatus.TIMEOUT and not res.success
    assert len(records) == 1 and res.nrollouts == 1


def test_step_by_step_and_abort():
    plant, problem = _small_problem()
    learner = IlcLearner(plant, problem)
    first = learner.step()
    assert first.iteration == 0 and first.rollouts == 1 and not learner.done
    assert first.states.shape == (61, 6) and first.hand.shape == (61, 2)
    assert learner.rollouts == 7
    second = next(iter(learner))
    assert second.iteration == 1 and second.rollouts == 8 and learner.rollouts == 14
    learner.abort('goal cancelled')
    assert learner.done and learner.step() is None and list(learner) == []
    res = learner.result()
    assert res.status == IlcStatus.ABORTED and 'goal cancelled' in res.message
    # Iteration 1 was measured and its perturbations run before the abort.
    assert res.nit == 1 and res.nrollouts == 14 and len(res.history) == 2
    # The iterator runs a fresh learner to convergence, one record per iteration.
    records = list(IlcLearner(plant, problem))
    assert records[-1].position_error < 1e-4 and len(records) <= 7


def test_max_iterations_warns_and_keeps_the_last_command():
    plant, problem = _small_problem()
    with pytest.warns(RuntimeWarning, match='maximum number of iterations'):
        result = learn(plant, problem, max_iter=1)
    assert result.status == IlcStatus.MAX_ITERATIONS and result.nit == 1
    assert result.nrollouts == 8 and len(result.history) == 2


def test_initial_command_is_given_torque_or_rest():
    plant, problem = _small_problem()
    assert np.array_equal(problem.first_command(), np.tile(problem.x0[4:], (61, 1)))
    z = np.outer(np.sin(np.pi * problem.t / 0.3), [0.5, -0.2])
    given = IlcProblem(problem.t, problem.x0, problem.xf, plant.hand, z)
    first = IlcLearner(plant, given).step()
    assert np.array_equal(first.torque, z)
    assert first.cost == pytest.approx(torque_change_cost(problem.t, z))


@pytest.mark.parametrize('change, name', [
    (dict(t=np.array([0.0, 0.2, 0.1])), 't'),
    (dict(t=np.array([0.0])), 't'),
    (dict(x0=np.zeros(5)), 'x0'),
    (dict(xf=np.zeros(3)), 'xf'),
    (dict(xf=np.full(6, np.nan)), 'xf'),
    (dict(hand=None), 'hand'),
    (dict(hand=lambda q: np.zeros(3)), 'hand'),
    (dict(initial_torque=np.zeros((60, 2))), 'initial_torque'),
    (dict(initial_torque=np.ones((61, 2))), 'initial_torque'),
])
def test_bad_problem_names_the_field(change, name):
    plant, problem = _small_problem()
    fields = dict(t=problem.t, x0=problem.x0, xf=problem.xf, hand=plant.hand,
                  initial_torque=None)
    fields.update(change)
    with pytest.raises(ValueError, match=name):
        IlcProblem(**fields)


@pytest.mark.parametrize('option, value', [
    ('gamma', 0.0), ('gamma', 1.5), ('eps', -1e-6), ('eps', np.ones(5)),
    ('difference', 'backward'), ('alpha_start', 'zero'), ('max_iter', 0), ('max_iter', 2.5),
    ('tol_position', 0.0), ('tol_state', -1.0), ('tol_step', np.nan), ('max_wall_time', 0.0),
])
def test_bad_option_names_the_option(option, value):
    plant, problem = _small_problem()
    with pytest.raises(ValueError, match=option):
        IlcLearner(plant, problem, **{option: value})
    with pytest.raises(TypeError):
        learn(plant, problem, learning_rate=0.5)
    with pytest.raises(ValueError, match='plant'):
        IlcLearner(object(), problem)


def test_plant_protocols():
    assert isinstance(ModelPlant(Arm()), ilc.BatchPlant)
    assert isinstance(HiddenArm(**HIDDEN), ilc.Plant)
    assert not isinstance(HiddenArm(**HIDDEN), ilc.BatchPlant)
