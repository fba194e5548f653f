# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
A planning problem: which movement to plan, on which arm, in which environment.

One :class:`MovementProblem` feeds both models (:func:`mtc_planner.core.planner.plan`). For
the minimum torque-change model (Uno, Kawato & Suzuki 1989, section 5) it fixes the boundary
conditions of eq. 5.4: the arm is at rest at both ends (zero velocity and acceleration), so the
torque there is the static holding torque z = g(q) - J^T F(p, 0, t) (zero in a free horizontal
plane; gravity and spring torque otherwise), and X_0 = (q_0, 0, z_0), X_f = (q_f, 0, z_f).
Gravity, payload and hand force belong to the :class:`~mtc_planner.core.arm.Arm`.

A movement may also start from a *moving* arm (taking over an ongoing movement when the goal
changes): ``start_velocity`` and ``start_torque`` give the measured joint velocity and actuator
torque, so X_0 = (q_0, qd_0, z_0) as measured (z is a state of the model, so the torque stays
continuous), and :meth:`MovementProblem.from_state` builds the problem from a full state vector.
The start acceleration follows from the arm's forward dynamics at X_0. The movement still ends
at rest at the goal. Time-dependent hand forces see t = 0 at the start of the new movement.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from mtc_planner.core.arm import Arm

__all__ = ['MovementProblem', 'DEFAULT_DT', 'ELBOWS', 'posture_elbow']

# Default sampling period of planned trajectories, s (1 kHz, the project's control rate).
DEFAULT_DT = 1e-3
ELBOWS = ('positive', 'negative')
# Via points closer than this to an end point or to the next via point make the passage
# time degenerate (m).
_COINCIDENT_TOL = 1e-6


def _finite(name: str, value, shape) -> np.ndarray:
    """Return ``value`` as a finite float array of ``shape``, or raise naming ``name``."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be numeric, got {value!r}') from None
    if arr.shape != shape:
        raise ValueError(f'{name} must have shape {shape}, got {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise ValueError(f'{name} must be finite, got {arr.tolist()}')
    arr.setflags(write=False)
    return arr


def posture_elbow(q) -> str:
    """
    Return the elbow branch of a posture: 'negative' when pi < theta_2 mod 2 pi < 2 pi.

    Any other posture (two-link or not, stretched or folded) is 'positive'.
    """
    q = np.asarray(q, dtype=float)
    return 'negative' if q.size == 2 and np.mod(q[1], 2.0 * np.pi) > np.pi else 'positive'


def _positive(name: str, value) -> float:
    """Return ``value`` as a positive finite float, or raise naming ``name``."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be a positive number, got {value!r}') from None
    if not (np.isfinite(out) and out > 0.0):
        raise ValueError(f'{name} must be positive and finite, got {value!r}')
    return out


@dataclass(frozen=True, eq=False)
class MovementProblem:
    """
    A movement to rest at a goal, from rest or from a moving state, optionally through via points.

    Give each end either as a hand position or as joint angles. On a two-link arm a hand
    position is solved by inverse kinematics with the ``elbow`` branch; on a redundant arm
    (n > 2) the start must be joint angles and a hand goal leaves the final posture free
    (:attr:`free_goal`). The start is at rest with the holding torque unless
    ``start_velocity`` or ``start_torque`` is given.

    Parameters
    ----------
    arm : Arm
        Arm model with its environment (gravity, payload, hand force).
    duration : float
        Movement time t_f, s (> 0).
    start, goal : array_like, shape (2,), optional
        Hand positions at t = 0 and t = t_f, m (shoulder at the origin); ``start`` for
        two-link arms only.
    start_joints, goal_joints : array_like, shape (n,), optional
        Joint angles at the ends, rad (instead of ``start`` / ``goal``).
    via : array_like, shape (m, 2) or (2,), optional
        Hand via points, m, passed in order at free (optimal) passage times.
    elbow : {'positive', 'negative'}
        Inverse-kinematics branch for hand positions: 'positive' is 0 < theta_2 < pi.
    dt : float
        Sampling period of the planned trajectory, s (default 1 ms).
    start_velocity : array_like, shape (n,), optional
        Joint velocities at t = 0, rad/s; None (the default) is zero.
    start_torque : array_like, shape (n,), optional
        Actuator torque z at t = 0, N m; None (the default) is the holding torque at the
        start posture, g(q_0) - J^T F(p_0, 0, 0).

    Raises
    ------
    ValueError
        Naming the field: a missing or doubly given end, wrong shapes, NaN or infinite
        values, an unreachable hand position, a non-positive duration or dt, ``dt`` larger
        than the duration, an unknown elbow, or a via point coinciding with an end point or
        with the next via point.

    """

    arm: Arm
    duration: float
    start: Optional[np.ndarray] = None
    goal: Optional[np.ndarray] = None
    start_joints: Optional[np.ndarray] = None
    goal_joints: Optional[np.ndarray] = None
    via: Optional[np.ndarray] = None
    elbow: str = 'positive'
    dt: float = DEFAULT_DT
    start_velocity: Optional[np.ndarray] = None
    start_torque: Optional[np.ndarray] = None
    _derived: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self):
        """Validate every field and derive the joint-space boundary conditions."""
        if not isinstance(self.arm, Arm):
            raise ValueError(f'arm must be an Arm, got {type(self.arm).__name__}')
        n = self.arm.n
        set_ = object.__setattr__
        set_(self, 'duration', _positive('duration', self.duration))
        set_(self, 'dt', _positive('dt', self.dt))
        if self.dt > self.duration:
            raise ValueError(f'dt ({self.dt} s) must not exceed duration ({self.duration} s)')
        if self.elbow not in ELBOWS:
            raise ValueError(f'elbow must be one of {ELBOWS}, got {self.elbow!r}')
        joints = {}
        for end in ('start', 'goal'):
            hand, q = getattr(self, end), getattr(self, end + '_joints')
            if (hand is None) == (q is None):
                raise ValueError(f'give exactly one of {end} (hand position, m) and '
                                 f'{end}_joints (rad)')
            if hand is not None:
                hand = _finite(end, hand, (2,))
                if n != 2 and end == 'start':
                    raise ValueError(f'start: a hand position needs a two-link arm (this arm '
                                     f'has n={n}); give start_joints instead')
                try:
                    if n == 2:
                        q = self.arm.inverse_kinematics(hand, elbow=self.elbow)
                    else:
                        # A redundant arm's final posture is free (chosen by the solver);
                        # this is its starting guess.
                        q = _free_goal_guess(self.arm, joints['start'], hand,
                                             self.duration)
                except ValueError as exc:
                    raise ValueError(f'{end} {hand.tolist()} m: {exc}') from None
                set_(self, end, hand)
            else:
                q = _finite(end + '_joints', q, (n,))
                set_(self, end + '_joints', q)
                set_(self, end, None)
            q = np.array(q, dtype=float)
            q.setflags(write=False)
            joints[end] = q
        # A start at theta_1 near +pi and a goal near -pi are the same direction: unwrap the
        # goal so the arm does not swing the long way round (also from a moving state, whose
        # theta_1 may have left (-pi, pi]).
        moving = self.start_velocity is not None or self.start_torque is not None
        if self.goal_joints is None and (self.start_joints is None or moving):
            q0, qf = joints['start'], joints['goal'].copy()
            qf[0] = q0[0] + np.angle(np.exp(1j * (qf[0] - q0[0])))
            qf.setflags(write=False)
            joints['goal'] = qf
        if self.via is None:
            via = np.zeros((0, 2))
        else:
            try:
                via = np.array(self.via, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f'via must be numeric, got {self.via!r}') from None
            if via.ndim == 1:
                via = via[None, :]
            if via.ndim != 2 or via.shape[1] != 2 or via.shape[0] == 0:
                raise ValueError('via must have shape (m, 2) or (2,) with m >= 1, got '
                                 f'{np.shape(self.via)}')
            if not np.all(np.isfinite(via)):
                raise ValueError(f'via must be finite, got {via.tolist()}')
        via = np.array(via)
        via.setflags(write=False)
        set_(self, 'via', via)
        hand0 = self.arm.forward_kinematics(joints['start'])
        handf = self.arm.forward_kinematics(joints['goal'])
        rmin, rmax = self.arm.reach
        for k, v in enumerate(via):
            r = float(np.hypot(*v))
            if r > rmax or r < rmin:
                raise ValueError(f'via[{k}] {v.tolist()} m is unreachable: hand distance '
                                 f'{r:.6g} m from the shoulder is outside '
                                 f'[{rmin:.6g}, {rmax:.6g}] m')
            for name, end in (('start', hand0), ('goal', handf)):
                if np.linalg.norm(v - end) <= _COINCIDENT_TOL:
                    raise ValueError(f'via[{k}] coincides with the {name} point '
                                     f'{end.tolist()}; its passage time is degenerate')
            if k + 1 < len(via) and np.linalg.norm(v - via[k + 1]) <= _COINCIDENT_TOL:
                raise ValueError(f'via[{k}] and via[{k + 1}] coincide; their passage times '
                                 'are degenerate')
        zeros = np.zeros(n)
        self._derived['free_goal'] = n > 2 and self.goal_joints is None
        hold = self.arm.holding_torque(joints['start'], 0.0)
        qd0, z0 = zeros, hold
        if self.start_velocity is not None:
            qd0 = _finite('start_velocity', self.start_velocity, (n,))
            set_(self, 'start_velocity', qd0)
        if self.start_torque is not None:
            z0 = _finite('start_torque', self.start_torque, (n,))
            set_(self, 'start_torque', z0)
        # At rest with the holding torque (given or not) the start acceleration is exactly
        # zero, so such a problem is the rest-to-rest problem bit for bit.
        if np.array_equal(qd0, zeros) and np.array_equal(z0, hold):
            qdd0 = zeros.copy()
        else:
            qdd0 = np.asarray(self.arm.forward_dynamics(joints['start'], qd0, z0, 0.0),
                              dtype=float)
            if not np.all(np.isfinite(qdd0)):
                raise ValueError('start_velocity and start_torque give a non-finite start '
                                 f'acceleration {qdd0.tolist()} rad/s^2')
        zf = self.arm.holding_torque(joints['goal'], self.duration)
        derived = {'q0': joints['start'], 'qf': joints['goal'], 'hand0': hand0,
                   'handf': handf, 'qd0': np.array(qd0, dtype=float), 'qdd0': qdd0,
                   'x0': np.concatenate([joints['start'], qd0, z0]),
                   'xf': np.concatenate([joints['goal'], zeros, zf])}
        for value in derived.values():
            value.setflags(write=False)
        self._derived.update(derived)
        # Read on every plan (the minimum-jerk planner asks twice): computed once.
        self._derived['at_rest'] = not (np.any(qd0) or np.any(qdd0))

    @classmethod
    def from_state(cls, arm: Arm, state, *, duration: float, goal=None, goal_joints=None,
                   via=None, elbow: Optional[str] = None,
                   dt: float = DEFAULT_DT) -> 'MovementProblem':
        """
        Return the movement from a full arm state X_0 = (q, qd, z) to rest at a goal.

        Parameters
        ----------
        arm : Arm
            Arm model with its environment.
        state : array_like, shape (3n,)
            Joint angles (rad), joint velocities (rad/s) and actuator torques (N m).
        duration : float
            Time from this state to the goal, s.
        goal, goal_joints, via, dt
            As for the class.
        elbow : {'positive', 'negative'}, optional
            Branch for the goal (and via) hand positions; by default that of the state's
            posture on a two-link arm ('positive' when 0 <= theta_2 mod 2 pi < pi).

        Raises
        ------
        ValueError
            As the class, naming ``state`` for a wrong length or non-finite values.

        """
        if not isinstance(arm, Arm):
            raise ValueError(f'arm must be an Arm, got {type(arm).__name__}')
        n = arm.n
        x = _finite('state', state, (3 * n,))
        if elbow is None:
            elbow = posture_elbow(x[:n])
        return cls(arm=arm, duration=duration, start_joints=x[:n], goal=goal,
                   goal_joints=goal_joints, via=via, elbow=elbow, dt=dt,
                   start_velocity=x[n:2 * n], start_torque=x[2 * n:])

    # ------------------------------------------------------------------ derived quantities
    @property
    def n(self) -> int:
        """Return the number of joints."""
        return self.arm.n

    @property
    def q0(self) -> np.ndarray:
        """Return the start joint angles, rad, shape (n,)."""
        return self._derived['q0']

    @property
    def qf(self) -> np.ndarray:
        """Return the goal joint angles, rad, shape (n,) (theta_1 unwrapped to the start's)."""
        return self._derived['qf']

    @property
    def free_goal(self) -> bool:
        """
        Return whether the final posture is free (a hand goal on an arm with n > 2).

        Then the solver chooses the final posture on the goal's posture manifold
        (:mod:`~mtc_planner.core.free_posture`), :attr:`qf` and :attr:`xf` are only its
        starting guess, and the chosen posture is the result's last sample.
        """
        return self._derived['free_goal']

    @property
    def hand_start(self) -> np.ndarray:
        """Return the start hand position, m, shape (2,)."""
        return self._derived['hand0']

    @property
    def hand_goal(self) -> np.ndarray:
        """Return the goal hand position, m, shape (2,)."""
        return self._derived['handf']

    @property
    def qd0(self) -> np.ndarray:
        """Return the start joint velocities, rad/s, shape (n,) (zero at rest)."""
        return self._derived['qd0']

    @property
    def qdd0(self) -> np.ndarray:
        """Return the start joint accelerations (forward dynamics at X_0), rad/s^2, (n,)."""
        return self._derived['qdd0']

    @property
    def z0(self) -> np.ndarray:
        """Return the start actuator torque, N m, shape (n,)."""
        return self._derived['x0'][2 * self.n:]

    @property
    def at_rest(self) -> bool:
        """Return whether the start is at rest with its holding torque (zero acceleration)."""
        return self._derived['at_rest']

    @property
    def hand_start_velocity(self) -> np.ndarray:
        """Return the hand velocity at the start, J(q_0) qd_0, m/s, shape (2,)."""
        return np.asarray(self.arm.hand_velocity(self.q0, self.qd0), dtype=float)

    @property
    def hand_start_acceleration(self) -> np.ndarray:
        """Return the hand acceleration at the start, J qdd_0 + Jdot qd_0, m/s^2, (2,)."""
        return np.asarray(self.arm.hand_acceleration(self.q0, self.qd0, self.qdd0),
                          dtype=float)

    @property
    def x0(self) -> np.ndarray:
        """Return the initial state X_0 = (q_0, qd_0, z_0) of eq. 5.4, shape (3n,)."""
        return self._derived['x0']

    @property
    def xf(self) -> np.ndarray:
        """Return the final state X_f = (q_f, 0, z_f) of eq. 5.4, shape (3n,)."""
        return self._derived['xf']

    @property
    def n_via(self) -> int:
        """Return the number of via points."""
        return int(self.via.shape[0])

    def sample_times(self) -> np.ndarray:
        """
        Return the output sample times, s, shape (N,).

        t_i = i dt while i dt < t_f, plus a last sample at exactly t_f (the last interval is
        shorter when t_f is not a multiple of dt).
        """
        T, dt = self.duration, self.dt
        count = int(np.floor(T / dt * (1.0 + 1e-12))) + 1
        t = np.arange(count) * dt
        if T - t[-1] > 1e-9 * dt:
            t = np.append(t, T)
        else:
            t[-1] = T
        return t


def _free_goal_guess(arm: Arm, q0: np.ndarray, hand: np.ndarray,
                     duration: float) -> np.ndarray:
    """Return the starting guess of a free final posture (checked reach first)."""
    # Imported here: free_posture loads the kernels (numba), which message conversion and
    # the command-line clients that build problems for two-link arms do not need.
    from mtc_planner.core.free_posture import posture_guess
    rmin, rmax = arm.reach
    r = float(np.hypot(*hand))
    # The workspace's edge is a singular posture: its manifold has no tangent.
    if not rmin < r < rmax:
        raise ValueError(f'p is unreachable: hand distance {r:.6g} m from the shoulder is '
                         f'outside ({rmin:.6g}, {rmax:.6g}) m')
    return posture_guess(arm, q0, hand, duration)
