# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Double-step movements: the target jumps while the hand moves, and each model takes over.

The double-step experiments (Flash & Henis 1991, J. Cogn. Neurosci. 3:220-230) start a
movement A -> B and move the target to C at a time t_s into it. Three ways of taking over the
moving arm are compared here, all from the state the first movement reaches at t_s, all
ending at rest at C at t_s + T2:

* ``min-torque-change``: the torque-change movement from the measured state X(t_s) =
  (q, qd, z) to C (:class:`~mtc_planner.core.problem.MovementProblem` from a state), after a
  torque-change first movement;
* ``min-jerk replan``: the minimum-jerk movement from the hand's position, velocity and
  acceleration at t_s (Hoff & Arbib 1993), after a minimum-jerk first movement;
* ``min-jerk superpose``: Flash & Henis's superposition, the first minimum-jerk movement plus
  a second one from 0 to C - B started at t_s
  (:func:`~mtc_planner.core.planner.plan_min_jerk_superposed`).

The experiment is a movement of the target set (:mod:`~mtc_planner.core.targets`): T4 -> T6
(0.6 s, lateral) with the target jumping to T2 (forward, between them) at 50, 100 and 200 ms;
the second movement takes T2 = 0.6 s, as long as a movement of the set. Everything here is
numbers; :mod:`~mtc_planner.core.figures_flash` turns them into claims and ``mtc-reproduce``
draws them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional
import warnings

import numpy as np

from mtc_planner.core.arm import Arm
from mtc_planner.core.metrics import hand_speed, number_of_speed_peaks
from mtc_planner.core.planner import plan
from mtc_planner.core.problem import MovementProblem
from mtc_planner.core.targets import TARGETS

__all__ = ['DoubleStep', 'DOUBLE_STEP', 'STRATEGIES', 'Trial', 'run_double_step',
           'REACH_TOL']

TC, MJ = 'min-torque-change', 'min-jerk'
STRATEGIES = ('min-torque-change', 'min-jerk replan', 'min-jerk superpose')
# The hand has reached the new goal when it stays within this distance of it, m.
REACH_TOL = 1e-3


@dataclass(frozen=True)
class DoubleStep:
    """
    A double-step experiment on the target set.

    Parameters
    ----------
    start, goal, new_goal : str
        Target names of A, B and C (:data:`~mtc_planner.core.targets.TARGETS`).
    first_duration : float
        T1, duration of the first movement, s.
    second_duration : float
        T2, time from the jump to rest at C, s.
    switch_times : tuple of float
        Jump times t_s into the first movement, s (multiples of the sampling period).

    """

    start: str = 'T4'
    goal: str = 'T6'
    new_goal: str = 'T2'
    first_duration: float = 0.6
    second_duration: float = 0.6
    switch_times: tuple = (0.05, 0.1, 0.2)

    @property
    def label(self) -> str:
        """Return 'A -> B, jump to C'."""
        return f'{self.start} -> {self.goal}, target jumps to {self.new_goal}'


DOUBLE_STEP = DoubleStep()
"""The experiment of ``mtc-reproduce``'s double-step figure."""


@dataclass(frozen=True, eq=False)
class Trial:
    """
    One double-step movement: a strategy, a jump time, the whole hand movement and its numbers.

    Attributes
    ----------
    strategy : str
        One of :data:`STRATEGIES`.
    switch_time : float
        t_s, s.
    first, second : TorqueChangeResult or MinJerkPlan
        The first movement's plan (from 0) and the plan from the jump (t = 0 at t_s).
    t : ndarray, shape (N,)
        Times of the whole movement, s (the first plan up to t_s, then the second).
    position, velocity : ndarray, shape (N, 2)
        Hand samples, m, m/s.
    numbers : dict
        ``peak_speed`` m/s, ``path_length`` m, ``speed_peaks``, ``reach_time_s`` (from then on
        within :data:`REACH_TOL` of C), ``end_time_s``, ``final_error_m``, the jumps at the
        hand-over ``jump_position_m``, ``jump_velocity_m_s``, ``jump_acceleration_m_s2``,
        ``jump_torque_Nm``, and the second plan's ``cost_jerk`` and ``cost_torque_change``.

    """

    strategy: str
    switch_time: float
    first: object
    second: object
    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    numbers: dict


def _state(res, k: int) -> np.ndarray:
    """Return the plan's state (q, qd, z) at sample k, shape (3n,)."""
    return np.concatenate([res.joint_positions[k], res.joint_velocities[k], res.torques[k]])


def _hand_acceleration(res, k: int) -> np.ndarray:
    """Return the plan's hand acceleration at sample k from its joint motion, m/s^2."""
    return res.problem.arm.hand_acceleration(res.joint_positions[k], res.joint_velocities[k],
                                             res.joint_accelerations[k])


def _trial(strategy, switch, first, second, goal) -> Trial:
    """Join the first plan up to the jump and the second after it; measure the whole."""
    k = int(round(switch / first.problem.dt))
    t = np.concatenate([first.t[:k], first.t[k] + second.t])
    position = np.concatenate([first.hand[:k], second.hand])
    velocity = np.concatenate([first.hand_velocity[:k], second.hand_velocity])
    speed = hand_speed(velocity)
    far = np.linalg.norm(position - goal, axis=1) > REACH_TOL
    reach = float(t[np.flatnonzero(far)[-1] + 1]) if far.any() else 0.0
    numbers = {
        'peak_speed': float(speed.max()),
        'path_length': float(np.sum(np.linalg.norm(np.diff(position, axis=0), axis=1))),
        'speed_peaks': number_of_speed_peaks(speed),
        'reach_time_s': reach,
        'end_time_s': float(t[-1]),
        'final_error_m': float(np.linalg.norm(position[-1] - goal)),
        'jump_position_m': float(np.linalg.norm(second.hand[0] - first.hand[k])),
        'jump_velocity_m_s': float(np.linalg.norm(second.hand_velocity[0]
                                                  - first.hand_velocity[k])),
        'jump_acceleration_m_s2': float(np.linalg.norm(_hand_acceleration(second, 0)
                                                       - _hand_acceleration(first, k))),
        'jump_torque_Nm': float(np.max(np.abs(second.torques[0] - first.torques[k]))),
        'cost_jerk': float(second.cost_jerk),
        'cost_torque_change': float(second.cost_torque_change),
        'converged': bool(first.success and second.success),
    }
    return Trial(strategy, float(switch), first, second, t, position, velocity, numbers)


def run_double_step(spec: DoubleStep = DOUBLE_STEP, arm: Optional[Arm] = None,
                    dt: float = 1e-3) -> list:
    """
    Plan the double-step movements of ``spec`` with every strategy.

    Parameters
    ----------
    spec : DoubleStep
        The experiment.
    arm : Arm, optional
        Arm and environment (Table 1, horizontal plane, by default).
    dt : float
        Sampling period, s.

    Returns
    -------
    list of Trial
        Switch time by switch time, :data:`STRATEGIES` in order.

    """
    arm = Arm() if arm is None else arm
    a, b, c = (np.array(TARGETS[name]) for name in (spec.start, spec.goal, spec.new_goal))
    first_problem = MovementProblem(arm=arm, duration=spec.first_duration, start=a, goal=b,
                                    dt=dt)
    with warnings.catch_warnings():
        # Non-convergence is reported in the numbers ('converged'), not as a warning.
        warnings.simplefilter('ignore', RuntimeWarning)
        firsts = {TC: plan(first_problem, model=TC), MJ: plan(first_problem, model=MJ)}
        trials = []
        for switch in spec.switch_times:
            k = int(round(switch / dt))
            for strategy in STRATEGIES:
                model = TC if strategy == TC else MJ
                first = firsts[model]
                problem = MovementProblem.from_state(arm, _state(first, k),
                                                     duration=spec.second_duration, goal=c,
                                                     dt=dt)
                if strategy == 'min-jerk superpose':
                    second = plan(problem, model=MJ, min_jerk_takeover='superpose',
                                  ongoing=first, ongoing_time=first.t[k])
                else:
                    second = plan(problem, model=model)
                trials.append(_trial(strategy, first.t[k], first, second, c))
    return trials
