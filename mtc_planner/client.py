# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
A Python client of the planner node for scripts: blocking and asynchronous plan requests.

In the manner of nav2_simple_commander's ``BasicNavigator``, in snake_case::

    node = rclpy.create_node('my_script')
    client = PlannerClient(node)
    client.wait_until_ready(timeout=10.0)
    answer = client.plan(start=(0.15, 0.5), goal=(0.15, 0.3), duration=0.5,
                         model='min-torque-change')
    if answer.ok:
        print(answer.t.shape, answer.q.shape, answer.solve_time)

The client publishes ``mtc_planner_msgs/PlanRequest`` on ``plan_request`` and reads
``plan_result`` through a raw subscription, decoded with
:func:`mtc_planner.ros.convert.decode_plan_result` (flat CDR arrays straight into numpy:
0.11 ms for a 501-sample, 44 KB answer, measured by ``bench/client_latency.py``; rclpy's
deserialisation of the flat message costs about the same, 0.03 to 0.13 ms, then a copy into
numpy). Each request gets an id of its own (a random prefix per client and a counter);
answers are matched on it, and answers to unknown ids (another client's, or a request that
already timed out) are ignored.

Waiting rule: the client never needs its node spun. Answers come on a subscription kept out
of every executor (:class:`~mtc_planner.ros.intake.ThreadSubscription`), and the thread that
waits for one (:meth:`PlannerClient.plan`, :meth:`PlanFuture.result`, or a poll with
:meth:`PlanFuture.done`) takes the arrived answers itself, so an answer wakes the waiting
thread directly. It does not matter whether an executor spins the node, in which thread, or
whether ``plan`` is called from one of that executor's callbacks; several threads may wait at
once (one takes the answers and hands the others theirs).
"""

import itertools
import math
import threading
import time
import uuid
from dataclasses import dataclass, fields
from numbers import Real

import numpy as np

from mtc_planner.ros import convert
from mtc_planner.ros.convert import PlanOutcome, STATUS_NAMES

__all__ = ['PlannerClient', 'PlanAnswer', 'PlanFuture', 'PlannerError', 'PlannerTimeout',
           'PlannerUnavailable', 'build_request']

# Longest single wait for answers: bounds how late a cancelled or timed-out wait notices it,
# not the latency (an answer wakes the waiting thread at once).
_WAIT_SLICE = 0.05


class PlannerError(RuntimeError):
    """Base class of the client's errors."""


class PlannerTimeout(PlannerError, TimeoutError):
    """No answer to a request within its timeout."""


class PlannerUnavailable(PlannerTimeout):
    """No planner matched on ``plan_request`` and ``plan_result`` within the timeout."""


@dataclass(frozen=True, eq=False)
class PlanAnswer(PlanOutcome):
    """
    A planner's answer as numpy arrays (the fields of :class:`~convert.PlanOutcome`).

    Attributes
    ----------
    round_trip : float
        Wall time from publishing the request to receiving (and decoding) its answer, s.

    Notes
    -----
    ``t`` (N,) s; ``q``, ``qd``, ``qdd`` (N, n) rad, rad/s, rad/s^2; ``z`` (N, n) N m;
    ``hand`` (N, 2) m; ``via_times`` (m,) s; ``status``, ``status_name``, ``message``, ``ok``,
    ``cost_torque_change``, ``cost_jerk``, ``solve_time``, ``queue_time``, ``iterations``.

    """

    round_trip: float = math.nan

    @classmethod
    def from_outcome(cls, outcome, round_trip):
        """Return ``outcome`` with its round-trip time."""
        values = {f.name: getattr(outcome, f.name) for f in fields(PlanOutcome)}
        return cls(**values, round_trip=float(round_trip))

    @property
    def status_name(self):
        """Return the status as text (``'success'``, ``'invalid request'``, ...)."""
        return STATUS_NAMES.get(self.status, str(self.status))


class PlanFuture:
    """
    The answer to one request, to come.

    Use :meth:`done`, :meth:`result` and :meth:`cancel`. ``cancel`` only stops waiting: the
    planner still plans the request and its answer is then ignored.
    """

    def __init__(self, client, request_id, sent):
        self.request_id = request_id
        self._client = client
        self._sent = sent
        self._event = threading.Event()
        self._answer = None
        self._cancelled = False

    def _set(self, answer):
        self._answer = answer
        self._event.set()

    def done(self):
        """Return whether the answer has arrived (or the wait was cancelled)."""
        if not self._event.is_set():
            self._client._take_answers(0.0)
        return self._event.is_set()

    def cancelled(self):
        """Return whether :meth:`cancel` was called before the answer arrived."""
        return self._cancelled

    def cancel(self):
        """Stop waiting; return False if the answer had already arrived."""
        if self._event.is_set():
            return self._cancelled
        self._client._forget(self.request_id)
        self._cancelled = True
        self._event.set()
        return True

    def result(self, timeout=None):
        """
        Wait for the answer and return it.

        Parameters
        ----------
        timeout : float, optional
            Seconds to wait; None waits for ever.

        Returns
        -------
        PlanAnswer

        Raises
        ------
        PlannerTimeout
            No answer within ``timeout`` (the request is then forgotten: a late answer is
            ignored).
        PlannerError
            The wait was cancelled.

        """
        deadline = None if timeout is None else time.monotonic() + timeout
        while not self._event.is_set():
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                self._client._forget(self.request_id)
                if self._event.is_set():    # answered in the meantime
                    break
                raise PlannerTimeout(
                    f'no answer to plan request {self.request_id!r} on '
                    f'{self._client.result_topic} within {timeout:g} s')
            self._client._wait(self._event, left)
        if self._cancelled:
            raise PlannerError(f'plan request {self.request_id!r} was cancelled')
        return self._answer


# =========================================================================== requests
def _real(name, value):
    if isinstance(value, bool) or not isinstance(value, Real):
        raise TypeError(f'{name}: expected a number, got {type(value).__name__}')
    return float(value)


def _vector(name, value, sizes, dims=1):
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f'{name}: expected numbers, got {value!r}') from None
    if arr.ndim != dims or (sizes and arr.shape[-1] not in sizes):
        want = ' or '.join(str(s) for s in sizes) if sizes else 'any number of'
        shape = f'(m, {want})' if dims == 2 else f'({want},)'
        raise ValueError(f'{name}: expected shape {shape}, got {arr.shape}')
    return arr


def _point(msg, name, value):
    arr = _vector(name, value, (2, 3))
    msg.x, msg.y = float(arr[0]), float(arr[1])
    msg.z = float(arr[2]) if arr.size == 3 else 0.0


def _start_state(msg, value):
    """Fill a JointState from a JointState, or a mapping of position/velocity/effort."""
    from sensor_msgs.msg import JointState

    if isinstance(value, JointState):
        msg.start_state = value
        return
    if not hasattr(value, 'get'):
        raise TypeError('start_state: expected a sensor_msgs/JointState or a mapping with '
                        f"'position', 'velocity', 'effort', got {type(value).__name__}")
    unknown = set(value) - {'position', 'velocity', 'effort'}
    if unknown:
        raise ValueError(f'start_state: unknown keys {sorted(unknown)}')
    for key in ('position', 'velocity', 'effort'):
        if value.get(key) is not None:
            arr = _vector(f'start_state.{key}', value[key], ())
            setattr(msg.start_state, key, arr.tolist())


def _arm(msg, value):
    if hasattr(value, 'to_dict'):
        value = value.to_dict()
    if hasattr(value, 'get_fields_and_field_types'):      # an ArmParameters message
        msg.arm = value
        return
    if not hasattr(value, 'items'):
        raise TypeError(f'arm: expected ArmParams, ArmParameters or a mapping, got '
                        f'{type(value).__name__}')
    for key, values in value.items():
        if key not in ('mass', 'length', 'com', 'inertia', 'viscosity'):
            raise ValueError(f'arm: unknown parameter {key!r}')
        setattr(msg.arm, key, _vector(f'arm.{key}', values, ()).tolist())


def build_request(request_id, start=None, goal=None, duration=0.0, model='', via_points=(),
                  start_state=None, goal_joints=(), spring_stiffness=0.0, spring_anchor=None,
                  gravity=None, payload_mass=0.0, sample_period=0.0, elbow='', method='',
                  arm=None, measurement_noise=()):
    """
    Return the ``PlanRequest`` of the given fields (see PlanRequest.msg for their meaning).

    Only types and shapes are checked here, naming the field; the planner node checks the
    values and answers with a status.

    Parameters
    ----------
    request_id : str
        Identifier echoed in the answer.
    start, goal : array_like, shape (2,) or (3,), optional
        Hand positions, m (z ignored).
    duration : float
        Movement time, s; 0: the node's default.
    model, method, elbow : str
        Planning model, solver method, elbow branch; '': the node's defaults.
    via_points : array_like, shape (m, 2) or (m, 3)
        Hand positions to pass through, m.
    start_state : JointState or dict, optional
        ``{'position': rad, 'velocity': rad/s, 'effort': N m}``, each of length n.
    goal_joints : array_like, shape (n,)
        Final joint angles, rad.
    spring_stiffness : float
        N/m.
    spring_anchor : array_like, shape (2,), optional
        m.
    gravity : array_like, shape (2,), optional
        m/s^2.
    payload_mass : float
        kg.
    sample_period : float
        s; 0: 1 ms.
    arm : ArmParams, ArmParameters or dict, optional
        The arm; None: the node's.
    measurement_noise : array_like
        Learning controller only.

    Raises
    ------
    TypeError, ValueError
        Naming the field.

    """
    from geometry_msgs.msg import Point
    from mtc_planner_msgs.msg import PlanRequest

    msg = PlanRequest(request_id=str(request_id))
    for name, value in (('model', model), ('elbow', elbow), ('method', method)):
        if not isinstance(value, str):
            raise TypeError(f'{name}: expected a string, got {type(value).__name__}')
        setattr(msg, name, value)
    for name, value in (('duration', duration), ('spring_stiffness', spring_stiffness),
                        ('payload_mass', payload_mass), ('sample_period', sample_period)):
        setattr(msg, name, _real(name, value))
    for name, value in (('start', start), ('goal', goal), ('spring_anchor', spring_anchor),
                        ('gravity', gravity)):
        if value is not None:
            _point(getattr(msg, name), name, value)
    if len(via_points):
        vias = _vector('via_points', via_points, (2, 3), dims=2)
        msg.via_points = [Point(x=float(v[0]), y=float(v[1])) for v in vias]
    if start_state is not None:
        _start_state(msg, start_state)
    msg.goal_joints = _vector('goal_joints', goal_joints, ()).tolist()
    msg.measurement_noise = _vector('measurement_noise', measurement_noise, ()).tolist()
    if arm is not None:
        _arm(msg, arm)
    return msg


# =========================================================================== client
class PlannerClient:
    """
    Ask a planner node for plans from an existing rclpy node.

    Parameters
    ----------
    node : rclpy.node.Node
        The user's node; the client adds a publisher and a raw subscription to it.
    namespace : str
        Namespace of the planner's topics relative to the node's ('' : the node's own).
    qos_depth : int
        History depth of both endpoints (reliable, volatile, as the planner's). Answers that
        arrive while no thread waits are kept in the subscription's history, this many at
        most (other clients' answers count too; the oldest go first).

    """

    def __init__(self, node, namespace='', qos_depth=1000):
        from mtc_planner_msgs.msg import PlanRequest, PlanResult
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        from mtc_planner.ros.intake import ThreadSubscription

        self.node = node
        prefix = namespace.rstrip('/') + '/' if namespace else ''
        qos = QoSProfile(depth=qos_depth, reliability=ReliabilityPolicy.RELIABLE)
        self._lock = threading.Lock()
        self._pending = {}
        self._ids = itertools.count(1)
        self._prefix = uuid.uuid4().hex[:12]
        #: Answers received for ids this client does not wait for (late or foreign).
        self.ignored = 0
        #: Total wall time spent decoding answers, s, and their count.
        self.decode_time = 0.0
        self.decoded = 0
        self._pub = node.create_publisher(PlanRequest, prefix + 'plan_request', qos)
        self._results = ThreadSubscription(node, PlanResult, prefix + 'plan_result', qos,
                                           raw=True)
        self._sub = self._results.subscription
        # One waiting thread at a time takes the answers; the others wait on the condition.
        self._taking = threading.Lock()
        self._taken = threading.Condition()

    @property
    def request_topic(self):
        """Return the resolved request topic."""
        return self._pub.topic_name

    @property
    def result_topic(self):
        """Return the resolved result topic."""
        return self._sub.topic_name

    def destroy(self):
        """Destroy the client's publisher and subscription (no thread may be waiting)."""
        self.node.destroy_publisher(self._pub)
        self._results.destroy()

    # ------------------------------------------------------------------ waiting
    def _take_answers(self, timeout):
        """
        Take the answers that arrive within ``timeout`` s, in this thread.

        Returns False at once if another thread is taking them (it hands this thread its
        answer).
        """
        if not self._taking.acquire(blocking=False):
            return False
        try:
            for data in self._results.wait(timeout):
                self._on_result(data)
        finally:
            self._taking.release()
            with self._taken:
                self._taken.notify_all()
        return True

    def _wait(self, event, timeout):
        """Wait up to ``timeout`` s (None: a slice) for ``event``, taking answers if free."""
        slice_ = _WAIT_SLICE if timeout is None else min(timeout, _WAIT_SLICE)
        if not self._take_answers(slice_):
            with self._taken:
                if not event.is_set():
                    self._taken.wait(slice_)

    def _wait_for(self, predicate, timeout):
        deadline = time.monotonic() + timeout
        event = threading.Event()
        while not predicate():
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            # Graph changes wake no wait set: poll in short steps.
            self._wait(event, min(left, 0.01))
        return True

    # ------------------------------------------------------------------ answers
    def _on_result(self, data):
        arrived = time.perf_counter()
        try:
            request_id = convert.plan_result_request_id(data)
        except ValueError as exc:
            self.node.get_logger().warning(f'unreadable PlanResult ignored: {exc}')
            return
        with self._lock:
            future = self._pending.pop(request_id, None)
        if future is None:
            # Another client's answer, or a late one: its id is all that is read.
            self.ignored += 1
            return
        try:
            outcome = convert.decode_plan_result(data)
        except ValueError as exc:
            self.node.get_logger().warning(f'unreadable PlanResult ignored: {exc}')
            with self._lock:
                self._pending[request_id] = future
            return
        self.decode_time += time.perf_counter() - arrived
        self.decoded += 1
        future._set(PlanAnswer.from_outcome(outcome, arrived - future._sent))

    def _forget(self, request_id):
        with self._lock:
            self._pending.pop(request_id, None)

    def next_request_id(self):
        """Return a new request id, unique to this client: ``<12 hex digits>-<counter>``."""
        return f'{self._prefix}-{next(self._ids)}'

    # ------------------------------------------------------------------ public
    def is_ready(self):
        """Return whether a planner subscribes to the requests and publishes the answers."""
        return self._pub.get_subscription_count() > 0 and self._sub.get_publisher_count() > 0

    def wait_until_ready(self, timeout=10.0):
        """
        Wait until a planner's endpoints are matched on both topics.

        Raises
        ------
        PlannerUnavailable
            If none within ``timeout`` seconds.

        """
        if not self._wait_for(self.is_ready, timeout):
            raise PlannerUnavailable(
                f'no planner subscribes to {self.request_topic} and publishes on '
                f'{self.result_topic} (waited {timeout:g} s); is one running on this ROS '
                'domain and namespace?')

    def send(self, request):
        """
        Publish a ``PlanRequest`` message as it is; return its :class:`PlanFuture`.

        The request's ``request_id`` must be unique among those in flight
        (:meth:`next_request_id`).
        """
        future = PlanFuture(self, request.request_id, time.perf_counter())
        with self._lock:
            self._pending[request.request_id] = future
        future._sent = time.perf_counter()
        self._pub.publish(request)
        return future

    def plan_async(self, timeout=10.0, **fields_):
        """
        Send a request and return its :class:`PlanFuture` without waiting for the answer.

        Parameters
        ----------
        timeout : float
            Seconds to wait for a planner to be matched before sending.
        **fields_
            The request's fields (:func:`build_request`).

        Raises
        ------
        PlannerUnavailable
            If no planner is matched within ``timeout``.
        TypeError, ValueError
            A field of the wrong type or shape, named.

        """
        request = build_request(self.next_request_id(), **fields_)
        if not self.is_ready():
            self.wait_until_ready(timeout)
        return self.send(request)

    def plan(self, timeout=10.0, **fields_):
        """
        Plan a movement and return the answer (whatever its status).

        Parameters
        ----------
        timeout : float
            Seconds for the whole call: a planner to be matched and its answer.
        **fields_
            ``start``, ``goal``, ``duration``, ``model``, ``via_points``, ``start_state``,
            ``goal_joints``, ``spring_stiffness``, ``spring_anchor``, ``gravity``,
            ``payload_mass``, ``sample_period``, ``elbow``, ``method``, ``arm`` (see
            :func:`build_request` for types and units).

        Returns
        -------
        PlanAnswer
            ``ok`` False with the planner's ``status`` and ``message`` for a request it
            rejects (the message names the field).

        Raises
        ------
        PlannerUnavailable, PlannerTimeout
            No planner, or no answer within ``timeout``.
        TypeError, ValueError
            A field of the wrong type or shape, named.

        """
        deadline = time.monotonic() + timeout
        future = self.plan_async(timeout=timeout, **fields_)
        return future.result(max(0.0, deadline - time.monotonic()))
