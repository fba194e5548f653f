# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Every conversion between numpy arrays (the core) and ROS messages, in one place.

Requests. :func:`plan_spec_from_request` checks a ``PlanRequest`` field by field and builds the
core :class:`~mtc_planner.core.problem.MovementProblem`; a bad field raises
:class:`RequestError`, which carries the ``PlanResult`` status code (invalid request or
unreachable) and a message naming the field as it is spelled in the message
(``goal.x``, ``arm.mass``, ``via_points[1]``).

Results. :class:`PlanOutcome` holds a plan (or an error) as arrays; it becomes a ``PlanResult``
(flat, sample-major float64 arrays: cheap to decode in any client) and a ``JointTrajectory``
(joints shoulder, elbow, wrist, ... of :func:`joint_names`: positions rad, velocities rad/s,
accelerations rad/s^2, effort = the planned torque z, N m) two ways:

- as rclpy message objects (:func:`plan_result_msg`), for service and action replies;
- as CDR bytes built in bulk with numpy (:func:`encode_plan_result`,
  :func:`encode_joint_trajectory`), published with ``Publisher.publish(bytes)``. rclpy needs
  milliseconds per 500-point trajectory for the objects and their serialisation; the bytes take
  tens of microseconds. :func:`decode_plan_result` and :func:`decode_joint_trajectory` read
  them back as fast (raw subscriptions).

Arm state. ``sensor_msgs/JointState`` to and from arrays, and batch encoders
(:class:`JointStateEncoder`, :class:`PointStampedEncoder`, :class:`ClockEncoder`) with which
the simulator writes a whole block of samples at once, without a message object per sample.

Stamps are (sec, nanosec) pairs; times in s are float64 arrays, samples on axis 0.
"""

from dataclasses import dataclass, field, replace
import math
import struct
import threading

import numpy as np

from mtc_planner.core.arm import Arm, ArmParams, joint_names, link_count
from mtc_planner.core.forces import Spring
from mtc_planner.core.problem import MovementProblem, posture_elbow
from mtc_planner.ros.cdr import ENCAPSULATION, CdrError, CdrReader, CdrWriter, Field

__all__ = [
    'JOINT_NAMES', 'MODELS', 'RequestError', 'PlannerDefaults', 'PlanSpec',
    'plan_spec_from_request', 'PlanOutcome', 'plan_result_msg', 'outcome_from_msg',
    'encode_plan_result', 'decode_plan_result', 'plan_result_stamp',
    'plan_result_request_id', 'joint_names',
    'TrajectoryArrays', 'trajectory_arrays',
    'joint_trajectory_msg', 'encode_joint_trajectory', 'decode_joint_trajectory',
    'joint_state_msg', 'joint_state_arrays', 'decode_joint_state', 'JointStateSample',
    'JointStateEncoder', 'PointStampedEncoder',
    'ClockEncoder', 'stamp_from_seconds', 'seconds_from_stamp',
    'stamps_from_seconds', 'STATUS_NAMES',
]

#: Joint names of the two-link arm, shoulder first (the order of every joint array); an n-link
#: arm's are :func:`joint_names` (n).
JOINT_NAMES = joint_names(2)
#: Model names a PlanRequest may give (PlanRequest.MODEL_*).
MODELS = ('min-jerk', 'min-torque-change')
#: PlanResult status codes (PlanResult.STATUS_*), by name.
STATUS_SUCCESS, STATUS_INVALID_REQUEST, STATUS_UNREACHABLE = 0, 1, 2
STATUS_NOT_CONVERGED, STATUS_INTERNAL_ERROR, STATUS_CANCELLED = 3, 4, 5
STATUS_SUPERSEDED = 6
STATUS_NAMES = {STATUS_SUCCESS: 'success', STATUS_INVALID_REQUEST: 'invalid request',
                STATUS_UNREACHABLE: 'unreachable', STATUS_NOT_CONVERGED: 'not converged',
                STATUS_INTERNAL_ERROR: 'internal error', STATUS_CANCELLED: 'cancelled',
                STATUS_SUPERSEDED: 'superseded'}
_ELBOWS = ('positive', 'negative')
_NS_PER_S = 1_000_000_000
# Shortest movement accepted, s (the planner's duration parameter's lower bound): the closed
# form's cost scales as T^-5 and overflows, or divides by zero, for absurdly short ones.
MIN_DURATION = 1e-3
# Largest environment a request may ask for (the simulator's parameter bounds): beyond them the
# torques overflow to infinity instead of failing with a message.
MAX_STIFFNESS = 1e5   # N/m
MAX_GRAVITY = 100.0   # m/s^2, per component
MAX_PAYLOAD = 100.0   # kg
# Largest arm parameter a request may give (SI units; the planner's arm.* parameter range).
MAX_ARM_VALUE = 1e3
# JointState header: stamp (sec, nanosec) and the frame id's length; a sequence length.
_TIME_AND_LENGTH = struct.Struct('<iII')
_UINT32 = struct.Struct('<I')


# =========================================================================== time stamps
def stamp_from_seconds(t):
    """Return ``(sec, nanosec)`` of a time in s (floor seconds, rounded nanoseconds)."""
    sec, nanosec = stamps_from_seconds(np.array([t], dtype=float))
    return int(sec[0]), int(nanosec[0])


def stamps_from_seconds(t):
    """
    Return the (sec, nanosec) parts of many times.

    Parameters
    ----------
    t : array_like, shape (N,)
        Times, s.

    Returns
    -------
    sec : ndarray of int32, shape (N,)
    nanosec : ndarray of uint32, shape (N,)
        In [0, 1e9).

    """
    t = np.asarray(t, dtype=float)
    total = np.round(t * _NS_PER_S).astype(np.int64)
    sec, nanosec = np.divmod(total, _NS_PER_S)
    return sec.astype(np.int32), nanosec.astype(np.uint32)


def seconds_from_stamp(sec, nanosec):
    """Return a (sec, nanosec) stamp, or arrays of them, as time in s."""
    return np.asarray(sec, dtype=float) + np.asarray(nanosec, dtype=float) * 1e-9


# =========================================================================== requests
class RequestError(ValueError):
    """
    A PlanRequest that cannot be planned.

    Parameters
    ----------
    status : int
        PlanResult status code (``STATUS_INVALID_REQUEST`` or ``STATUS_UNREACHABLE``).
    message : str
        What is wrong, naming the field.

    """

    def __init__(self, status, message):
        super().__init__(message)
        self.status = int(status)
        self.message = message


@dataclass(frozen=True)
class PlannerDefaults:
    """
    What a PlanRequest leaves to the planner, and the limits it must respect.

    Parameters
    ----------
    params : ArmParams
        Arm used when the request's ``arm`` arrays are empty.
    model : str
        Model used when ``model`` is empty.
    duration : float
        Movement time used when ``duration`` is 0, s.
    method : str
        Solver method used when ``method`` is empty (passed to the solver as is).
    sample_period : float
        Output sample period used when ``sample_period`` is 0, s.
    max_duration : float
        Longest movement accepted, s.
    max_samples : int
        Most trajectory samples accepted (duration / sample_period + 1).

    """

    params: ArmParams = field(default_factory=ArmParams.uno1989)
    model: str = 'min-torque-change'
    duration: float = 0.5
    method: str = ''
    sample_period: float = 1e-3
    max_duration: float = 10.0
    max_samples: int = 100_000


@dataclass(frozen=True)
class PlanSpec:
    """
    A checked request: what to plan, with which model and solver method.

    Attributes
    ----------
    request_id : str
    model : str
        One of :data:`MODELS`.
    method : str
        Solver method ('' for the solver's own default).
    problem : MovementProblem

    """

    request_id: str
    model: str
    method: str
    problem: MovementProblem


def _invalid(message):
    return RequestError(STATUS_INVALID_REQUEST, message)


def _finite_number(name, value):
    value = float(value)
    if not math.isfinite(value):
        raise _invalid(f'{name} must be finite, got {value}')
    return value


def _plane(name, vector):
    """Return the x, y components of a Point/Vector3 (z is ignored) as an array."""
    return np.array([_finite_number(f'{name}.x', vector.x),
                     _finite_number(f'{name}.y', vector.y)])


def _arm_params(msg, default):
    """
    Return the request's arm parameters, or `default` when all its arrays are empty.

    The arm may have any number n >= 2 of links, one entry per joint in every array
    (:func:`joint_names`); n is the size most arrays share (:func:`link_count`, the default
    arm's n when they do not say), and an array of another size is named.
    """
    names = ('mass', 'length', 'com', 'inertia', 'viscosity')
    arrays = {name: np.asarray(getattr(msg, name), dtype=float) for name in names}
    if all(a.size == 0 for a in arrays.values()):
        return default
    n = link_count((a.size for a in arrays.values()), default.n)
    for name, arr in arrays.items():
        if arr.size != n:
            raise _invalid(f'arm.{name} must have {n} entries (one per joint: '
                           f'{", ".join(joint_names(n))}) or all arm arrays must be empty, '
                           f'got {arr.size}')
        if not np.all(np.isfinite(arr)):
            raise _invalid(f'arm.{name} must be finite, got {arr.tolist()}')
        if np.any(np.abs(arr) > MAX_ARM_VALUE):
            raise _invalid(f'arm.{name} entries must be at most {MAX_ARM_VALUE:g} in size (the '
                           f'planner parameters\' range), got {arr.tolist()}')
    if np.any(arrays['length'] <= 0):
        raise _invalid(f'arm.length must be positive, got {arrays["length"].tolist()} m')
    try:
        return ArmParams(**arrays)
    except ValueError as error:
        raise _invalid(f'arm.{error}') from None


#: Arm models of recent requests, newest last: (params, gravity, payload, spring) -> Arm.
_ARMS = {}
_ARMS_KEPT = 8
_ARMS_LOCK = threading.Lock()


def _arm_for(params, gravity, payload, stiffness, anchor):
    """
    Return the Arm of these parameters and environment, reused across requests.

    Building one takes 40 us, a tenth of a request's checks, and nearly every request asks
    for the node's arm in the node's environment. An Arm is immutable, so sharing it is
    safe; the entry holds ``params``, so its id cannot be reused while it is kept.
    """
    key = (id(params), float(gravity[0]), float(gravity[1]), float(payload),
           float(stiffness), float(anchor[0]) if stiffness > 0.0 else 0.0,
           float(anchor[1]) if stiffness > 0.0 else 0.0)
    with _ARMS_LOCK:    # the planner's worker and goal threads both build problems
        entry = _ARMS.get(key)
        if entry is None or entry[0] is not params:
            arm = Arm(params, gravity=gravity, payload_mass=payload,
                      hand_force=Spring(stiffness, anchor) if stiffness > 0.0 else None)
            entry = (params, arm)
            _ARMS[key] = entry
            while len(_ARMS) > _ARMS_KEPT:
                del _ARMS[next(iter(_ARMS))]
        return entry[1]


def _check_reachable(name, point, arm):
    rmin, rmax = arm.reach
    r = float(np.hypot(*point))
    if not rmin <= r <= rmax:
        raise RequestError(
            STATUS_UNREACHABLE,
            f'{name} ({point[0]:.6g}, {point[1]:.6g}) m is unreachable: its distance '
            f'{r:.6g} m from the shoulder is outside the workspace [{rmin:.6g}, {rmax:.6g}] m')


def _joint_array(name, values, n, optional=True):
    """Return a request's per-joint array (n,), None when empty and optional, or raise."""
    arr = np.asarray(list(values), dtype=float)
    if arr.size == 0 and optional:
        return None
    if arr.shape != (n,):
        raise _invalid(f'{name} must have {n} values (one per joint), got {arr.size}')
    if not np.all(np.isfinite(arr)):
        raise _invalid(f'{name} must be finite, got {arr.tolist()}')
    return arr


def _start_state(msg, n):
    """
    Return the request's ``start_state`` as (q, qd or None, z or None), or None if unused.

    An empty ``position`` means the start is the hand point ``start`` at rest; then velocity
    and effort must be empty too. Empty velocity: at rest; empty effort: the holding torque.
    """
    state = getattr(msg, 'start_state', None)
    if state is None:
        return None
    q = _joint_array('start_state.position', state.position, n)
    if q is None:
        for name in ('velocity', 'effort'):
            if len(getattr(state, name)):
                raise _invalid(f'start_state.{name} is given without start_state.position')
        return None
    return (q, _joint_array('start_state.velocity', state.velocity, n),
            _joint_array('start_state.effort', state.effort, n))


def plan_spec_from_request(msg, defaults, start_joints=None, start_state=None):
    """
    Check a PlanRequest and build the movement problem it asks for.

    A request's non-empty ``goal_joints`` (rad) replaces its ``goal``; with a hand goal on an
    arm of more than two links the final posture is free (chosen by the criterion).

    Parameters
    ----------
    msg : mtc_planner_msgs.msg.PlanRequest
        The request (any object with its fields).
    defaults : PlannerDefaults
        Values for the fields the request leaves empty, and the limits.
    start_joints : array_like, shape (n,), optional
        Start from these joint angles (rad) at rest instead of the request's ``start`` hand
        position (the planner's ``goal`` topic plans from the arm's current posture); it
        takes precedence over ``start_state``. Otherwise a request whose
        ``start_state.position`` is not empty starts from that moving state (velocity empty:
        zero; effort empty: the holding torque; elbow empty: the posture's branch).
    start_state : array_like, shape (3n,), optional
        Start from this arm state (q rad, qd rad/s, z N m), e.g. the state a node predicts
        at a hand-over time; it takes precedence over ``start_joints`` and over the
        request's ``start`` and ``start_state``.

    Returns
    -------
    PlanSpec

    Raises
    ------
    RequestError
        With ``STATUS_INVALID_REQUEST`` for a malformed field (NaN or infinite values,
        a non-positive or too long duration, a bad sample period, an unknown model or elbow,
        bad arm parameters, a negative spring stiffness or payload, coinciding points) and
        ``STATUS_UNREACHABLE`` for a start, goal or via point outside the workspace; the
        message names the field (``start_state.velocity`` for a wrong length or NaN there,
        and so on).

    """
    model = msg.model or defaults.model
    if model not in MODELS:
        raise _invalid(f'model must be one of {", ".join(MODELS)} (or empty for the '
                       f'default), got {msg.model!r}')
    elbow = msg.elbow or 'positive'
    if elbow not in _ELBOWS:
        raise _invalid(f'elbow must be "positive" or "negative" (or empty), got {msg.elbow!r}')
    duration = _finite_number('duration', msg.duration)
    if duration == 0.0:
        duration = defaults.duration
    if duration < 0.0:
        raise _invalid(f'duration must be positive, got {duration} s')
    if duration < MIN_DURATION:
        raise _invalid(f'duration must be at least {MIN_DURATION} s, got {duration} s')
    if duration > defaults.max_duration:
        raise _invalid(f'duration must be at most {defaults.max_duration} s, got {duration} s')
    dt = _finite_number('sample_period', msg.sample_period)
    if dt == 0.0:
        dt = defaults.sample_period
    if dt < 0.0:
        raise _invalid(f'sample_period must be positive (or 0 for the default), got {dt} s')
    if dt > duration:
        raise _invalid(f'sample_period ({dt} s) must not exceed the duration ({duration} s)')
    samples = duration / dt + 1.0
    if samples > defaults.max_samples:
        raise _invalid(f'sample_period {dt} s would make {samples:.3g} samples over '
                       f'{duration} s (at most {defaults.max_samples})')
    # A goal in joints (goal_joints) instead of the hand position goal.
    goal_q = np.asarray(getattr(msg, 'goal_joints', ()), dtype=float)
    goal = _plane('goal', msg.goal) if goal_q.size == 0 else None
    state = getattr(msg, 'start_state', None)
    from_state = start_state is not None or (
        start_joints is None and state is not None and len(state.position) > 0)
    start = None if start_joints is not None or from_state else _plane('start', msg.start)
    via = [_plane(f'via_points[{k}]', p) for k, p in enumerate(msg.via_points)]
    stiffness = _finite_number('spring_stiffness', msg.spring_stiffness)
    if stiffness < 0.0:
        raise _invalid(f'spring_stiffness must be >= 0, got {stiffness} N/m')
    if stiffness > MAX_STIFFNESS:
        raise _invalid(f'spring_stiffness must be at most {MAX_STIFFNESS:g} N/m, got '
                       f'{stiffness} N/m')
    anchor = _plane('spring_anchor', msg.spring_anchor)
    gravity = _plane('gravity', msg.gravity)
    if np.any(np.abs(gravity) > MAX_GRAVITY):
        raise _invalid(f'gravity components must be at most {MAX_GRAVITY:g} m/s^2 in size, '
                       f'got {gravity.tolist()} m/s^2')
    payload = _finite_number('payload_mass', msg.payload_mass)
    if payload < 0.0:
        raise _invalid(f'payload_mass must be >= 0, got {payload} kg')
    if payload > MAX_PAYLOAD:
        raise _invalid(f'payload_mass must be at most {MAX_PAYLOAD:g} kg, got {payload} kg')
    params = _arm_params(msg.arm, defaults.params)
    if start_state is not None:
        given = np.asarray(start_state, dtype=float).ravel()
        n = params.n
        if given.shape != (3 * n,) or not np.all(np.isfinite(given)):
            raise _invalid(f'the start state must be {3 * n} finite values (q, qd, z), got '
                           f'{given.tolist()}')
        moving = (given[:n], given[n:2 * n], given[2 * n:])
        start_joints = None
    else:
        moving = None if start_joints is not None else _start_state(msg, params.n)
    if moving is not None:
        elbow = msg.elbow or posture_elbow(moving[0])
    arm = _arm_for(params, gravity, payload, stiffness, anchor)
    if goal_q.size and (goal_q.shape != (arm.n,) or not np.all(np.isfinite(goal_q))):
        raise _invalid(f'goal_joints must be {arm.n} finite joint angles (rad), got '
                       f'{goal_q.tolist()}')
    if start is not None:
        _check_reachable('start', start, arm)
    if goal is not None:
        _check_reachable('goal', goal, arm)
    for k, point in enumerate(via):
        _check_reachable(f'via_points[{k}]', point, arm)
    if start is not None and goal is not None and not via and np.array_equal(start, goal):
        raise _invalid(f'goal equals start ({start[0]:.6g}, {start[1]:.6g}) m: '
                       'there is no movement to plan')
    if moving is not None:
        start_joints = moving[0]
    velocity, torque = (None, None) if moving is None else moving[1:]
    try:
        problem = MovementProblem(
            arm=arm, duration=duration, start=start, goal=goal,
            goal_joints=goal_q if goal_q.size else None,
            start_joints=None if start_joints is None else np.asarray(start_joints, float),
            via=np.array(via) if via else None, elbow=elbow, dt=dt,
            start_velocity=velocity, start_torque=torque)
    except ValueError as error:
        # The core spells the via points' and the state's fields its own way; the message
        # names the request's.
        text = str(error).replace('via[', 'via_points[')
        for core, field_name in (('start_velocity', 'start_state.velocity'),
                                 ('start_torque', 'start_state.effort')):
            text = text.replace(core, field_name)
        raise _invalid(text) from None
    return PlanSpec(request_id=msg.request_id, model=model, method=msg.method or defaults.method,
                    problem=problem)


# =========================================================================== results
def _empty(width):
    out = np.zeros((0, width))
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class PlanOutcome:
    """
    The answer to one request as arrays: a sampled plan, or an error status.

    Attributes
    ----------
    request_id : str
    status : int
        PlanResult status code.
    message : str
    model : str
    t : ndarray, shape (N,)
        Sample times from the start of the movement, s.
    q, qd, qdd : ndarray, shape (N, n)
        Joint angles rad, velocities rad/s, accelerations rad/s^2 (shoulder outwards).
    z : ndarray, shape (N, n)
        Planned actuator torque, N m.
    hand : ndarray, shape (N, 2)
        Hand position, m.
    via_times : ndarray, shape (m,)
        Passage times of the via points, s.
    cost_torque_change : float
        C_T, N^2 m^2 / s.
    cost_jerk : float
        C_J, m^2 / s^5.
    solve_time : float
        Wall time spent planning, s.
    iterations : int
        Solver iterations (0 for the closed form).
    queue_time : float
        Wall time from the request's arrival to the start of its planning, s.
    start_stamp : tuple of int
        Arm time (sec, nanosec) at which the movement starts (goals); (0, 0) otherwise.

    """

    request_id: str
    status: int
    message: str
    model: str = ''
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    q: np.ndarray = field(default_factory=lambda: _empty(2))
    qd: np.ndarray = field(default_factory=lambda: _empty(2))
    qdd: np.ndarray = field(default_factory=lambda: _empty(2))
    z: np.ndarray = field(default_factory=lambda: _empty(2))
    hand: np.ndarray = field(default_factory=lambda: _empty(2))
    via_times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cost_torque_change: float = 0.0
    cost_jerk: float = 0.0
    solve_time: float = 0.0
    iterations: int = 0
    queue_time: float = 0.0
    start_stamp: tuple = (0, 0)

    @property
    def joint_names(self):
        """Return the names of the joints of the arrays (:func:`joint_names`)."""
        return joint_names(self.q.shape[1])

    @classmethod
    def failure(cls, request_id, status, message, model='', solve_time=0.0):
        """Return an outcome without a trajectory."""
        return cls(request_id=request_id, status=int(status), message=message, model=model,
                   solve_time=float(solve_time))

    @classmethod
    def from_result(cls, request_id, result, solve_time=None):
        """
        Return the outcome of a core plan (:func:`mtc_planner.core.planner.plan`).

        Parameters
        ----------
        request_id : str
            Identifier of the request answered.
        result : TorqueChangeResult or MinJerkPlan
            The plan; ``success`` False becomes ``STATUS_NOT_CONVERGED`` with the best
            iterate's arrays.
        solve_time : float, optional
            Wall time to report, s; the result's own ``solve_time`` by default.

        """
        return cls(
            request_id=request_id,
            status=STATUS_SUCCESS if result.success else STATUS_NOT_CONVERGED,
            message=str(result.message), model=result.model,
            t=np.asarray(result.t, dtype=float),
            q=np.asarray(result.joint_positions, dtype=float),
            qd=np.asarray(result.joint_velocities, dtype=float),
            qdd=np.asarray(result.joint_accelerations, dtype=float),
            z=np.asarray(result.torques, dtype=float),
            hand=np.asarray(result.hand, dtype=float),
            via_times=np.asarray(result.via_times, dtype=float),
            cost_torque_change=float(result.cost_torque_change),
            cost_jerk=float(result.cost_jerk),
            solve_time=float(result.solve_time if solve_time is None else solve_time),
            iterations=int(result.nit))

    def with_status(self, status, message):
        """Return a copy with another status and message (arrays kept)."""
        return replace(self, status=int(status), message=message)

    @property
    def ok(self):
        """Whether the outcome is a successful plan."""
        return self.status == STATUS_SUCCESS

    def non_finite_field(self):
        """Return the name of the first field holding NaN or infinity, or None."""
        for name in ('t', 'q', 'qd', 'qdd', 'z', 'hand', 'via_times'):
            if not np.all(np.isfinite(getattr(self, name))):
                return name
        for name in ('cost_torque_change', 'cost_jerk', 'solve_time', 'queue_time'):
            if not math.isfinite(getattr(self, name)):
                return name
        return None

    def checked(self):
        """
        Return the outcome, or an internal-error outcome if any field is not finite.

        A published message never carries NaN: a plan that produced one is reported as a
        failure naming the field, without its arrays.
        """
        bad = self.non_finite_field()
        if bad is None:
            return self
        return PlanOutcome.failure(
            self.request_id, STATUS_INTERNAL_ERROR,
            f'the planner produced a non-finite {bad} ({STATUS_NAMES.get(self.status)}: '
            f'{self.message}); no trajectory is returned', self.model, self.solve_time)

    def to_dict(self):
        """Return the outcome as JSON-ready Python values (lists, floats, ints, strings)."""
        return {
            'request_id': self.request_id, 'status': self.status,
            'status_name': STATUS_NAMES.get(self.status, str(self.status)),
            'message': self.message, 'model': self.model, 't': self.t.tolist(),
            'joint_positions': self.q.tolist(), 'joint_velocities': self.qd.tolist(),
            'joint_accelerations': self.qdd.tolist(), 'torques': self.z.tolist(),
            'hand': self.hand.tolist(), 'via_times': self.via_times.tolist(),
            'cost_torque_change': self.cost_torque_change, 'cost_jerk': self.cost_jerk,
            'solve_time': self.solve_time, 'queue_time': self.queue_time,
            'iterations': self.iterations, 'joint_names': list(self.joint_names),
            'start_stamp': list(self.start_stamp),
        }


def _rows(name, value, n_rows, width=2):
    arr = np.asarray(value, dtype=float)
    if arr.shape != (n_rows, width):
        raise ValueError(f'{name} must have shape ({n_rows}, {width}), got {arr.shape}')
    return arr


# --- JointTrajectory ------------------------------------------------------------------
_POINT_KINDS = ('f8seq', 'f8seq', 'f8seq', 'f8seq', 'i4', 'u4')


@dataclass(frozen=True, eq=False)
class TrajectoryArrays:
    """
    A ``trajectory_msgs/JointTrajectory`` as arrays.

    Attributes
    ----------
    frame_id : str
        Header frame (the rollout or request id in this package).
    stamp : tuple of int
        Header stamp (sec, nanosec).
    joint_names : list of str
    t : ndarray, shape (N,)
        time_from_start of each point, s.
    positions, velocities, accelerations, effort : ndarray, shape (N, n) or (N, 0)
        Per point, rad, rad/s, rad/s^2, N m; width 0 when the points leave the field empty.

    """

    frame_id: str
    stamp: tuple
    joint_names: list
    t: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    effort: np.ndarray


def _point_columns(t, q, qd, qdd, z):
    """Return the per-point fields and columns for CdrWriter.structs, and the point count."""
    t = np.asarray(t, dtype=float).reshape(-1)
    count = t.size
    cols = []
    fields = []
    for name, value in (('positions', q), ('velocities', qd), ('accelerations', qdd),
                        ('effort', z)):
        if value is None:
            cols.append(np.zeros((count, 0)))
            fields.append(Field('f8seq', 0))
            continue
        arr = np.asarray(value, dtype=float)
        if arr.ndim != 2 or arr.shape[0] != count:
            raise ValueError(f'{name} must have shape ({count}, n), got {arr.shape}')
        cols.append(arr)
        fields.append(Field('f8seq', arr.shape[1]))
    sec, nanosec = stamps_from_seconds(t)
    return fields + [Field('i4'), Field('u4')], cols + [sec, nanosec], count


def _names_for(names, *arrays):
    """Return `names`, or those of :func:`joint_names` for the arrays' width (n columns)."""
    if names is not None:
        return names
    widths = [np.shape(a)[-1] for a in arrays if a is not None and np.ndim(a) >= 1]
    widths = [w for w in widths if w]
    return joint_names(widths[0]) if widths else JOINT_NAMES


def _write_trajectory(writer, frame_id, stamp, names, t, q, qd, qdd, z):
    names = _names_for(names, q, qd, qdd, z)
    writer.time(*stamp)
    writer.string(frame_id)
    writer.strings(list(names))
    fields, cols, count = _point_columns(t, q, qd, qdd, z)
    writer.structs(fields, cols, count)


def encode_joint_trajectory(t, q=None, qd=None, qdd=None, z=None, frame_id='', stamp=(0, 0),
                            names=None):
    """
    Serialise a ``trajectory_msgs/JointTrajectory`` from arrays, in bulk.

    Parameters
    ----------
    t : array_like, shape (N,)
        time_from_start of each point, s.
    q, qd, qdd, z : array_like, shape (N, n), optional
        Positions rad, velocities rad/s, accelerations rad/s^2 and effort N m; a field left
        out is an empty array in every point.
    frame_id : str
        Header frame id.
    stamp : tuple of int
        Header stamp (sec, nanosec).
    names : sequence of str, optional
        Joint names; default those of an arm with as many joints as the arrays have columns
        (:func:`joint_names`).

    Returns
    -------
    bytes
        CDR, to publish with ``Publisher.publish``.

    """
    writer = CdrWriter()
    _write_trajectory(writer, frame_id, stamp, names, t, q, qd, qdd, z)
    return writer.getvalue()


def _read_trajectory(reader):
    stamp = reader.time()
    frame_id = reader.string()
    names = reader.strings()
    pos, vel, acc, eff, sec, nanosec = reader.structs(_POINT_KINDS)
    return TrajectoryArrays(frame_id=frame_id, stamp=stamp, joint_names=names,
                            t=seconds_from_stamp(sec, nanosec), positions=pos,
                            velocities=vel, accelerations=acc, effort=eff)


def decode_joint_trajectory(data):
    """
    Read a serialised ``JointTrajectory`` (a raw subscription's bytes) into arrays.

    Raises
    ------
    CdrError
        If the data is malformed, or its points do not all have the same field lengths
        (use :func:`trajectory_arrays` on the deserialised message then).

    """
    return _read_trajectory(CdrReader(data))


def _column(points, attr, count):
    """Stack one per-point array field; raise ValueError if lengths differ."""
    lengths = {len(getattr(p, attr)) for p in points}
    if len(lengths) > 1:
        raise ValueError(f'points[].{attr} must have the same length in every point, got '
                         f'lengths {sorted(lengths)}')
    width = lengths.pop() if lengths else 0
    if width == 0:
        return np.zeros((count, 0))
    return np.array([getattr(p, attr) for p in points], dtype=float).reshape(count, width)


def trajectory_arrays(msg):
    """
    Return a ``JointTrajectory`` message object as :class:`TrajectoryArrays`.

    Raises
    ------
    ValueError
        If a per-point field has different lengths in different points.

    """
    points = msg.points
    count = len(points)
    sec = np.array([p.time_from_start.sec for p in points], dtype=float)
    nanosec = np.array([p.time_from_start.nanosec for p in points], dtype=float)
    return TrajectoryArrays(
        frame_id=msg.header.frame_id,
        stamp=(msg.header.stamp.sec, msg.header.stamp.nanosec),
        joint_names=list(msg.joint_names), t=seconds_from_stamp(sec, nanosec),
        positions=_column(points, 'positions', count),
        velocities=_column(points, 'velocities', count),
        accelerations=_column(points, 'accelerations', count),
        effort=_column(points, 'effort', count))


def joint_trajectory_msg(t, q=None, qd=None, qdd=None, z=None, frame_id='', stamp=(0, 0),
                         names=None):
    """
    Build a ``trajectory_msgs/JointTrajectory`` message object from arrays.

    The arguments are those of :func:`encode_joint_trajectory`.
    """
    from array import array

    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    msg = JointTrajectory()
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp[0]), int(stamp[1])
    msg.header.frame_id = frame_id
    msg.joint_names = list(_names_for(names, q, qd, qdd, z))
    _, cols, count = _point_columns(t, q, qd, qdd, z)
    rows = [col.tolist() for col in cols[:4]]
    secs, nanos = cols[4].tolist(), cols[5].tolist()
    empty = array('d')
    points = []
    for k in range(count):
        # check_fields=False: the values are float lists by construction, and the checks
        # triple the cost of a point.
        points.append(JointTrajectoryPoint(
            check_fields=False,
            positions=array('d', rows[0][k]) if rows[0][k] else empty,
            velocities=array('d', rows[1][k]) if rows[1][k] else empty,
            accelerations=array('d', rows[2][k]) if rows[2][k] else empty,
            effort=array('d', rows[3][k]) if rows[3][k] else empty,
            time_from_start=Duration(sec=secs[k], nanosec=nanos[k])))
    msg.points = points
    return msg


# --- PlanResult -------------------------------------------------------------------------
def _result_arrays(outcome):
    """Return the PlanResult's array fields of an outcome, flat, in message order."""
    o = outcome
    return (o.t, o.q, o.qd, o.qdd, o.z, np.asarray(o.hand, dtype=float).reshape(-1, 2))


def encode_plan_result(outcome, stamp=(0, 0)):
    """
    Serialise an outcome as a ``mtc_planner_msgs/PlanResult``, in bulk.

    Parameters
    ----------
    outcome : PlanOutcome
        The answer (check it with :meth:`PlanOutcome.checked` before publishing).
    stamp : tuple of int
        The answer's ``stamp`` (sec, nanosec).

    Returns
    -------
    bytes
        CDR, to publish with ``Publisher.publish``.

    """
    o = outcome
    writer = CdrWriter()
    writer.string(o.request_id)
    writer.uint8(o.status)
    writer.string(o.message)
    writer.string(o.model)
    writer.time(*stamp)
    writer.time(*o.start_stamp)
    writer.strings(list(o.joint_names))
    for values in _result_arrays(o):
        writer.float64s(values)
    writer.float64s(o.via_times)
    writer.float64(o.cost_torque_change)
    writer.float64(o.cost_jerk)
    writer.float64(o.solve_time)
    writer.float64(o.queue_time)
    writer.uint32(o.iterations)
    return writer.getvalue()


def _outcome(request_id, status, message, model, start_stamp, names, arrays, via_times, c_t,
             c_j, solve_time, queue_time, iterations):
    """Build a PlanOutcome from a PlanResult's fields, checking the array lengths."""
    t, q, qd, qdd, z, hand = (np.asarray(a, dtype=float).reshape(-1) for a in arrays)
    count, n = t.size, len(names)
    # An answer without samples names no joints; an old or foreign sender may leave the
    # derivatives out: both give zero-width or zero arrays rather than an error.
    n = n or 2

    def joint(name, arr):
        if arr.size == count * n:
            return arr.reshape(count, n)
        if arr.size == 0:
            return np.zeros((count, n))
        raise CdrError(f'PlanResult.{name} has {arr.size} values, expected {count} samples x '
                       f'{n} joints')

    if hand.size not in (0, 2 * count):
        raise CdrError(f'PlanResult.hand_path has {hand.size} values, expected {count} x 2')
    return PlanOutcome(request_id=request_id, status=int(status), message=message, model=model,
                       t=t, q=joint('positions', q), qd=joint('velocities', qd),
                       qdd=joint('accelerations', qdd), z=joint('torques', z),
                       hand=hand.reshape(-1, 2), via_times=np.asarray(via_times, dtype=float),
                       cost_torque_change=float(c_t), cost_jerk=float(c_j),
                       solve_time=float(solve_time), queue_time=float(queue_time),
                       iterations=int(iterations), start_stamp=tuple(start_stamp))


def decode_plan_result(data):
    """
    Read a serialised ``PlanResult`` (a raw subscription's bytes) into a :class:`PlanOutcome`.

    Returns
    -------
    PlanOutcome
        The answer (the message's own ``stamp`` is read by :func:`plan_result_stamp`).

    Raises
    ------
    CdrError
        If the data is malformed or its arrays do not fit its sample and joint counts.

    """
    reader = CdrReader(data)
    request_id = reader.string()
    status = reader.uint8()
    message = reader.string()
    model = reader.string()
    reader.time()
    start_stamp = reader.time()
    names = reader.strings()
    arrays = [reader.float64s() for _ in range(6)]
    via_times = reader.float64s()
    c_t, c_j, solve_time, queue_time = (reader.float64() for _ in range(4))
    iterations = reader.uint32()
    return _outcome(request_id, status, message, model, start_stamp, names, arrays, via_times,
                    c_t, c_j, solve_time, queue_time, iterations)


def plan_result_request_id(data):
    """
    Return the ``request_id`` of a serialised ``PlanResult`` without decoding the rest.

    It is the message's first field, so a client that shares ``plan_result`` with others
    reads a few bytes of each answer to skip theirs (decoding one costs 0.1 to 0.2 ms).
    """
    return CdrReader(data).string()


def plan_result_stamp(data):
    """Return the ``stamp`` (sec, nanosec) of a serialised ``PlanResult``."""
    reader = CdrReader(data)
    reader.string()
    reader.uint8()
    reader.string()
    reader.string()
    return reader.time()


def plan_result_msg(outcome, stamp=(0, 0)):
    """Build a ``mtc_planner_msgs/PlanResult`` message object (service and action replies)."""
    from array import array

    from mtc_planner_msgs.msg import PlanResult

    o = outcome
    msg = PlanResult(request_id=o.request_id, status=o.status, message=o.message,
                     model=o.model, cost_torque_change=float(o.cost_torque_change),
                     cost_jerk=float(o.cost_jerk), solve_time=float(o.solve_time),
                     queue_time=float(o.queue_time), iterations=int(o.iterations),
                     joint_names=list(o.joint_names))
    msg.stamp.sec, msg.stamp.nanosec = int(stamp[0]), int(stamp[1])
    msg.start_stamp.sec, msg.start_stamp.nanosec = (int(v) for v in o.start_stamp)
    for name, values in zip(('time', 'positions', 'velocities', 'accelerations', 'torques',
                             'hand_path'), _result_arrays(o)):
        flat = array('d')
        flat.frombytes(np.ascontiguousarray(values, dtype=float).tobytes())
        setattr(msg, name, flat)
    msg.via_times = array('d', np.asarray(o.via_times, dtype=float).tolist())
    return msg


def outcome_from_msg(msg):
    """Return a ``PlanResult`` message object as a :class:`PlanOutcome`."""
    arrays = [msg.time, msg.positions, msg.velocities, msg.accelerations, msg.torques,
              msg.hand_path]
    return _outcome(msg.request_id, msg.status, msg.message, msg.model,
                    (msg.start_stamp.sec, msg.start_stamp.nanosec), list(msg.joint_names),
                    arrays, msg.via_times, msg.cost_torque_change, msg.cost_jerk,
                    msg.solve_time, msg.queue_time, msg.iterations)


# =========================================================================== joint states
def joint_state_msg(q, qd, z, stamp=(0, 0), frame_id='', names=None):
    """
    Build a ``sensor_msgs/JointState``.

    Parameters
    ----------
    q, qd, z : array_like, shape (n,)
        Joint angles rad, velocities rad/s and actuator torques N m.
    stamp : tuple of int
        (sec, nanosec).
    frame_id : str
        Header frame id (the rollout id for the simulator's samples).
    names : sequence of str, optional
        Joint names; default :func:`joint_names` (n).

    """
    from sensor_msgs.msg import JointState

    names = _names_for(names, q, qd, z)
    msg = JointState(name=list(names), position=np.asarray(q, float).tolist(),
                     velocity=np.asarray(qd, float).tolist(),
                     effort=np.asarray(z, float).tolist())
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp[0]), int(stamp[1])
    msg.header.frame_id = frame_id
    return msg


def joint_state_arrays(msg, names=JOINT_NAMES, require=('position',)):
    """
    Return a JointState's position, velocity and effort in the order of `names`.

    Parameters
    ----------
    msg : sensor_msgs.msg.JointState
        The message.
    names : sequence of str
        Wanted joint order. A message without names is taken to be in this order.
    require : sequence of str
        Fields that must be present ('position', 'velocity', 'effort'); the others may be
        empty and then come back as None.

    Returns
    -------
    q, qd, z : ndarray, shape (n,) or None

    Raises
    ------
    ValueError
        Naming the field: unknown or missing joints, lengths that do not match the names,
        a missing required field, or non-finite values.

    """
    given = list(msg.name)
    if given:
        missing = [n for n in names if n not in given]
        if missing:
            raise ValueError(f'name must include {list(names)}, got {given}')
        order = [given.index(n) for n in names]
        width = len(given)
    else:
        order = list(range(len(names)))
        width = len(names)
    out = []
    for attr in ('position', 'velocity', 'effort'):
        values = np.asarray(getattr(msg, attr), dtype=float)
        if values.size == 0:
            if attr in require:
                raise ValueError(f'{attr} must not be empty')
            out.append(None)
            continue
        if values.size != width:
            raise ValueError(f'{attr} must have {width} entries, got {values.size}')
        values = values[order]
        if not np.all(np.isfinite(values)):
            raise ValueError(f'{attr} must be finite, got {values.tolist()}')
        out.append(values)
    return tuple(out)


@dataclass(frozen=True, eq=False)
class JointStateSample:
    """
    A serialised ``sensor_msgs/JointState`` read back as arrays (:func:`decode_joint_state`).

    Attributes
    ----------
    frame_id : str
        Header frame id (the rollout id for the simulator's samples).
    stamp_ns : int
        Header stamp, ns.
    names : list of str
    position, velocity, effort : ndarray, shape (m,)
        As sent (rad, rad/s, N m), in the order of `names`; empty when the field is.

    """

    frame_id: str
    stamp_ns: int
    names: list
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


def decode_joint_state(data, frame_id=None):
    """
    Read a serialised ``JointState`` (a raw subscription's bytes) into arrays.

    Read with ``struct`` at the offsets the CDR alignment rules give (a few microseconds, for
    1 kHz streams read in Python).

    Parameters
    ----------
    data : bytes
        CDR bytes.
    frame_id : str, optional
        Only this header frame id is wanted: any other returns None after reading the header
        alone (a cheap filter).

    Returns
    -------
    JointStateSample or None

    Raises
    ------
    CdrError
        If the data is malformed.

    """
    if bytes(data[:4]) != ENCAPSULATION:
        raise CdrError('not little-endian plain CDR (encapsulation header '
                       f'{bytes(data[:4]).hex()})')
    try:
        sec, nanosec, length = _TIME_AND_LENGTH.unpack_from(data, 4)
        at = 16 + length
        frame = bytes(data[16:at - 1])
        if frame_id is not None and frame != frame_id.encode('utf-8'):
            return None
        # Offsets below count from the payload start (byte 4), where CDR alignment applies.
        at += -(at - 4) % 4
        (count,) = _UINT32.unpack_from(data, at)
        at += 4
        names = []
        for _ in range(count):
            at += -(at - 4) % 4
            (length,) = _UINT32.unpack_from(data, at)
            names.append(bytes(data[at + 4:at + 3 + length]).decode('utf-8'))
            at += 4 + length
        arrays = []
        for _ in range(3):
            at += -(at - 4) % 4
            (count,) = _UINT32.unpack_from(data, at)
            at += 4
            if count:
                at += -(at - 4) % 8
            arrays.append(np.frombuffer(data, dtype='<f8', count=count, offset=at).copy())
            at += 8 * count
    except (struct.error, ValueError) as error:
        raise CdrError(f'malformed JointState: {error}') from None
    return JointStateSample(frame_id=frame.decode('utf-8'), stamp_ns=sec * _NS_PER_S + nanosec,
                            names=names, position=arrays[0], velocity=arrays[1],
                            effort=arrays[2])


class _BatchEncoder:
    """
    Serialise many messages of one fixed layout at once by patching a template.

    A template message is encoded once with marker values; each numeric field's offset is
    found from its marker, and a batch of K messages is a (K, L) byte array filled column by
    column through strided views.
    """

    def __init__(self, template, slots):
        self._template = np.frombuffer(template, dtype=np.uint8)
        self._slots = slots
        self.size = self._template.size

    def encode(self, columns):
        """
        Return K serialised messages for per-slot columns of length K.

        Parameters
        ----------
        columns : sequence of ndarray
            One per slot (in the order of the slots), shape (K,).

        Returns
        -------
        list of bytes

        """
        count = len(columns[0])
        block = np.empty((count, self.size), dtype=np.uint8)
        block[:] = self._template
        for (dtype, offset), col in zip(self._slots, columns):
            view = np.ndarray((count,), dtype=dtype, buffer=block, offset=offset,
                              strides=(self.size,))
            view[:] = col
        blob = block.tobytes()
        step = self.size
        return [blob[i:i + step] for i in range(0, count * step, step)]


def _header(writer, frame_id):
    """Write a std_msgs/Header with a zero stamp; return the stamp's offsets."""
    sec_at = writer.offset + 4
    writer.time(0, 0)
    writer.string(frame_id)
    return [('<i4', sec_at), ('<u4', sec_at + 4)]


class JointStateEncoder(_BatchEncoder):
    """
    Serialise blocks of ``sensor_msgs/JointState`` samples.

    Parameters
    ----------
    frame_id : str
        Header frame id of every sample.
    names : sequence of str
        Joint names.

    """

    def __init__(self, frame_id='', names=JOINT_NAMES):
        n = len(names)
        writer = CdrWriter()
        slots = _header(writer, frame_id)
        writer.strings(list(names))
        for _ in range(3):
            writer.uint32(n)
            if n:
                writer.align(8)
                at = writer.offset + 4
                slots += [('<f8', at + 8 * j) for j in range(n)]
                writer.raw(bytes(8 * n))
        super().__init__(writer.getvalue(), slots)
        self.n = n

    def encode_block(self, sec, nanosec, q, qd, z):
        """
        Return one serialised JointState per sample.

        Parameters
        ----------
        sec, nanosec : ndarray, shape (K,)
            Stamps.
        q, qd, z : ndarray, shape (K, n)
            Position rad, velocity rad/s, effort N m.

        Returns
        -------
        list of bytes

        """
        cols = [sec, nanosec]
        for arr in (q, qd, z):
            cols += [arr[:, j] for j in range(self.n)]
        return self.encode(cols)


class PointStampedEncoder(_BatchEncoder):
    """Serialise blocks of ``geometry_msgs/PointStamped`` (z = 0) with one frame id."""

    def __init__(self, frame_id=''):
        writer = CdrWriter()
        slots = _header(writer, frame_id)
        writer.align(8)
        at = writer.offset + 4
        slots += [('<f8', at), ('<f8', at + 8)]
        writer.raw(bytes(24))
        super().__init__(writer.getvalue(), slots)

    def encode_block(self, sec, nanosec, points):
        """Return one serialised PointStamped per row of `points` (K, 2), m."""
        return self.encode([sec, nanosec, points[:, 0], points[:, 1]])


class ClockEncoder(_BatchEncoder):
    """Serialise blocks of ``rosgraph_msgs/Clock``."""

    def __init__(self):
        writer = CdrWriter()
        at = writer.offset + 4
        writer.time(0, 0)
        super().__init__(writer.getvalue(), [('<i4', at), ('<u4', at + 4)])

    def encode_block(self, sec, nanosec):
        """Return one serialised Clock per stamp."""
        return self.encode([sec, nanosec])
