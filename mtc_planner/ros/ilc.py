# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
``ilc_node``: learn the minimum torque-change command by moving the simulated arm (issue 6).

A lifecycle node over :mod:`mtc_planner.core.ilc` (the scheme of Uno, Kawato & Suzuki 1989,
section 5 and Appendix; derivation in ``docs/ilc.md``). The learner never evaluates a
dynamics model: :class:`SimulatorPlant`, its :class:`~mtc_planner.core.ilc.Plant`, moves the
``arm_sim_node`` and measures it. The node's own arm model serves only to turn a goal's hand
positions into joint angles and to give the holding torque of X_f.

Interface (names relative to the node's namespace):

- subscribes ``ilc_goal`` (mtc_planner_msgs/PlanRequest: start (or start_state.position),
  goal (or goal_joints), duration,
  sample_period, environment and arm of the *model*, via points passed at free passage
  times, ``measurement_noise`` overriding the parameter of that name). Goals are
  queued and learned one at a time, in order; a goal that cannot be queued or learned is
  reported, never dropped;
- publishes ``ilc_iteration`` (mtc_planner_msgs/IlcIteration, reliable) after every iteration
  (``STATE_RUNNING``) and once when the run ends (``STATE_CONVERGED``, ``STATE_FAILED`` with
  the reason, ``STATE_CANCELLED``). A run that fails after an iteration was reported repeats
  that iteration's figures with the failure; one that fails before any measurement reports
  zeros. ``rollouts`` counts every movement of the arm for the goal, ``wall_time`` runs from
  the goal's arrival;
- with ``markers.enabled``, publishes ``ilc_markers`` (visualization_msgs/MarkerArray,
  reliable, frame ``shoulder``) with every iteration: the measured hand path of its nominal
  rollout (namespace ``ilc_paths``, id = iteration, coloured by iteration; the paths of the
  previous goal are cleared with DELETEALL at a goal's first iteration;
  :mod:`mtc_planner.ros.markers`);
- publishes ``learned_trajectory`` (trajectory_msgs/JointTrajectory, reliable, transient
  local, depth 1; frame_id = goal id) when a run converges or reaches ``max_iterations``: the
  measured positions rad and velocities rad/s of the last command, effort = that command
  z, N m, time from the movement's start;
- calls ``compute_plan`` (mtc_planner_msgs/ComputePlan) for the first command when
  ``initial_command`` is ``min-jerk`` or ``min-torque-change`` (:func:`request_plan`);
- moves the simulator: ``reset`` (mtc_planner_msgs/ResetArm), ``torque_profile``
  (JointTrajectory, effort = z, frame_id = rollout id), and reads ``rollout_status`` and,
  by the ``measurement`` parameter, the ``joint_states`` samples (default) or the
  ``executed_trajectory`` record of each rollout (:class:`SimulatorPlant`).

Links: the ``arm.*`` parameters (the model) may describe any n >= 2 links, as may a goal's
``arm``; the simulator must have as many. Every iteration then takes 3n + 1 rollouts (forward
differences; 6n + 1 central). A hand goal on a redundant arm (n > 2) leaves the final posture
free: the learner moves towards the posture of the planner's minimum torque-change plan
(``initial_command: min-torque-change``); with another first command such a goal fails, and
goals give ``goal_joints`` instead.

A simulator that stops answering makes the rollout in progress fail after
``rollout_timeout`` s: the run is reported ``STATE_FAILED`` naming the cause, and the next goal
waits up to ``simulator_timeout`` s for a simulator on the graph.

Parameters are declared with ranges and validated on every change (a rejected change names
the parameter); a change applies from the next goal, except ``measurement`` (next configure)
and the read-only ``qos.depth`` and ``autostart``.

Lifecycle: ``on_configure`` reads the parameters and creates the publishers, the planner
client and the plant's endpoints; ``on_activate`` starts the learning thread;
``on_deactivate`` cancels the run in progress (reported cancelled) and stops the thread;
``on_cleanup`` destroys what configure created. The ``ilc_goal`` subscription lives as long as
the node: goals sent while it is inactive or being reconfigured wait in the queue for the
next activation. With ``autostart`` (default) the node configures and activates itself.
"""

from dataclasses import dataclass
import itertools
import queue
import threading
import time
import traceback

from mtc_planner_msgs.msg import IlcIteration, PlanRequest, RolloutStatus
from mtc_planner_msgs.srv import ComputePlan, ResetArm
import numpy as np
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from mtc_planner.core.ilc import IlcLearner, IlcProblem, IlcStatus, measurement_std
from mtc_planner.ros import convert, markers
from mtc_planner.ros.convert import PlannerDefaults, RequestError
from mtc_planner.ros.params import (
    ParamSpec,
    arm_params_from,
    arm_specs,
    declare,
    install_validation,
    values,
)
from mtc_planner.ros.runner import autostart_lifecycle, run_node

__all__ = [
    'IlcConfig', 'IlcNode', 'PARAMETERS', 'INITIAL_COMMANDS', 'MEASUREMENTS',
    'config_from_values',
    'SimulatorPlant', 'SimulatorError', 'SimulatorUnavailable', 'RolloutTimeout',
    'ServiceUnavailableError', 'ServiceTimeoutError', 'CallAborted', 'PlanError',
    'call_service',
    'request_plan', 'main',
]

NODE_NAME = 'ilc'
#: First commands: torque held at rest (alpha = 0), or a plan of the planner by that model.
INITIAL_COMMANDS = ('rest', 'min-jerk', 'min-torque-change')
#: Where a rollout's states are read from: the streamed samples, or the simulator's record.
MEASUREMENTS = ('joint_states', 'executed_trajectory')
_NS_PER_S = 1_000_000_000
# A plan starting this far from the goal's initial state (rad, N m) was made for another arm.
_PLAN_START_ATOL = 1e-6
# Period of the bounded waits on the graph (matched endpoints, service readiness), s.
_POLL = 0.005
# Calls of the simulator's reset within one rollout's time.
_RESET_ATTEMPTS = 3
# Readiness probe: its length (one simulator step at 1 kHz), s, and the wait for each, s.
_PROBE_STEP = 1e-3
_PROBE_TIMEOUT = 0.5
# Period of the checks for joint_states lost on the way, while a rollout is awaited, s.
_STALL_PERIOD = 0.02

PARAMETERS = [
    ParamSpec('gamma', 1.0, 'slowdown factor gamma of the Newton correction, 0 < gamma <= 1 '
              '(Uno et al. 1989 Fig. 9: 0.4)', low=1e-3, high=1.0),
    ParamSpec('eps', 1e-6, 'initial-state perturbation eps_j of eq. A.7, the same for every '
              'component (rad, rad/s, N m)', low=1e-12, high=1.0),
    ParamSpec('difference', 'forward', 'finite differences of the fundamental matrix: forward '
              '(3n + 1 rollouts per iteration) or central (6n + 1)',
              choices=('forward', 'central')),
    ParamSpec('max_iterations', 20, 'most command updates per goal', low=1, high=100_000),
    ParamSpec('measurement_noise', [0.0], 'standard deviation of the measured joint angles '
              '(rad) and velocities (rad/s): 1 value, or 2n (angles then velocities); above 0 '
              'the learner chooses eps, the differences, smoothing and averaging itself '
              '(docs/ilc.md section 6) and eps, difference and max_iterations do not apply; a '
              'goal\'s PlanRequest.measurement_noise overrides it', low=0.0, high=1.0),
    ParamSpec('tolerance.position', 1e-4, 'terminal hand position tolerance, m',
              low=1e-12, high=1.0),
    ParamSpec('tolerance.state', 1e-3, 'tolerance on |X_f - X(t_f)| (norm over rad, rad/s, '
              'N m)', low=1e-12, high=1e3),
    ParamSpec('tolerance.step', 1e-3, 'tolerance on the relative L2 change of u = dz/dt '
              'between consecutive commands', low=1e-12, high=1e3),
    ParamSpec('initial_command', 'rest', 'first command: rest (alpha = 0, the torque held), '
              'or the planner\'s min-jerk or min-torque-change plan', choices=INITIAL_COMMANDS),
    ParamSpec('rollout_timeout', 5.0, 'longest wall time of one rollout (reset, play, '
              'samples), s; must exceed the movement time for a real-time simulator',
              low=0.01, high=3600.0),
    ParamSpec('simulator_timeout', 10.0, 'longest wait for a simulator on the graph when a '
              'goal starts (reset service, topics matched; discovery of a process that has just '
              'started can take a few seconds), s', low=0.01, high=3600.0),
    ParamSpec('max_wall_time', 0.0, 'wall-time budget of one learning run, s; 0: none',
              low=0.0, high=1e6),
    ParamSpec('planner.timeout', 30.0, 'longest wait for one compute_plan answer, s',
              low=0.01, high=3600.0),
    ParamSpec('planner.attempts', 2, 'compute_plan calls made before giving up on timeouts',
              low=1, high=100),
    ParamSpec('duration', 0.5, 'movement time used when a goal gives 0, s', low=1e-3,
              high=600.0),
    ParamSpec('sample_period', 1e-3, 'command and measurement period used when a goal gives 0, '
              's (the simulator\'s step or a multiple of it)', low=1e-5, high=1.0),
    ParamSpec('max_duration', 10.0, 'longest movement accepted, s', low=1e-3, high=3600.0),
    ParamSpec('max_queue', 100, 'goals waiting beyond this many are reported failed at once',
              low=1, high=1_000_000),
    ParamSpec('measurement', 'joint_states', 'what a rollout\'s states are read from: the '
              'streamed joint_states samples, or the simulator\'s executed_trajectory record '
              '(the same states in one message); applies at the next configure',
              choices=MEASUREMENTS),
    ParamSpec('qos.depth', 20_000, 'history depth of the joint_states subscription (reliable): '
              'samples of a rollout that may wait unread', low=10, high=10_000_000,
              read_only=True),
    ParamSpec('markers.enabled', True, 'publish ilc_markers: the hand path of every '
              'iteration'),
    ParamSpec('autostart', True, 'configure and activate at start', read_only=True),
    *arm_specs('arm', 'model of the goals (inverse kinematics, holding torque)'),
]


# =========================================================================== errors
class SimulatorError(RuntimeError):
    """The simulator refused, aborted or did not finish a rollout."""


class SimulatorUnavailable(SimulatorError):
    """No simulator on the graph (reset service or topics not matched) within the timeout."""


class RolloutTimeout(SimulatorError, TimeoutError):
    """A rollout did not end within its timeout: the simulator stopped answering."""


class ServiceUnavailableError(RuntimeError):
    """A service was not available within the wait timeout."""


class ServiceTimeoutError(TimeoutError):
    """A service did not answer within the call timeout, on every attempt."""


class PlanError(RuntimeError):
    """The planner answered with an error status, or a plan that does not fit the goal."""


class CallAborted(RuntimeError):
    """A service call given up on request of another thread (deactivation, shutdown)."""


# =========================================================================== services
def _wait_until(context, predicate, timeout, abort=None):
    """Return True once `predicate()` holds; False after `timeout` s, at shutdown or abort."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() >= deadline or not context.ok() or \
                (abort is not None and abort.is_set()):
            return False
        time.sleep(_POLL)
    return True


def call_service(node, client, request, *, wait_timeout, call_timeout, attempts=1,
                 abort=None):
    """
    Call a service from a thread other than the executor's, with bounded waits and retries.

    Parameters
    ----------
    node : rclpy.node.Node
        The node owning `client`, spun by an executor in another thread.
    client : rclpy.client.Client
        The client.
    request : object
        The request message.
    wait_timeout : float
        Longest wait for the service to be available, s.
    call_timeout : float
        Longest wait for an answer to one call, s.
    attempts : int
        Calls made before giving up; a call that timed out is withdrawn before the next.
    abort : threading.Event, optional
        Set by another thread to give up at once (the waits look at it every few ms).

    Returns
    -------
    object
        The response.

    Raises
    ------
    ServiceUnavailableError
        If the service is not available within `wait_timeout`.
    ServiceTimeoutError
        If no call is answered within `call_timeout`.
    CallAborted
        If `abort` was set.

    """
    name = node.resolve_service_name(client.srv_name)
    if not _wait_until(node.context, client.service_is_ready, wait_timeout, abort):
        if abort is not None and abort.is_set():
            raise CallAborted(f'call of {name} aborted')
        raise ServiceUnavailableError(f'service {name} not available within {wait_timeout:g} s')
    for attempt in range(1, attempts + 1):
        future = client.call_async(request)
        if _wait_until(node.context, future.done, call_timeout, abort) and \
                future.result() is not None:
            return future.result()
        client.remove_pending_request(future)
        if abort is not None and abort.is_set():
            raise CallAborted(f'call of {name} aborted')
        if attempt < attempts:
            node.get_logger().debug(f'{name}: no answer within {call_timeout:g} s, calling '
                                    f'again ({attempt + 1} of {attempts})')
    raise ServiceTimeoutError(f'service {name} did not answer within {call_timeout:g} s '
                              f'({attempts} attempt{"s" if attempts > 1 else ""})')


def request_plan(node, client, goal, model, *, wait_timeout, call_timeout, attempts,
                 abort=None):
    """
    Ask the planner for a plan of a goal by `model`, as a first command.

    Parameters
    ----------
    node : rclpy.node.Node
        Node owning `client`.
    client : rclpy.client.Client
        ComputePlan client.
    goal : mtc_planner_msgs.msg.PlanRequest
        The goal (its model field is replaced by `model`).
    model : str
        ``'min-jerk'`` or ``'min-torque-change'``.
    wait_timeout, call_timeout : float
        Bounds of the service wait and of each call, s.
    attempts : int
        Calls made before giving up on timeouts.
    abort : threading.Event, optional
        Set by another thread to give up at once.

    Returns
    -------
    mtc_planner.ros.convert.PlanOutcome
        The successful plan.

    Raises
    ------
    ServiceUnavailableError, ServiceTimeoutError, CallAborted
        From :func:`call_service`.
    PlanError
        If the planner answered with an error status.

    """
    request = PlanRequest()
    for name in request.get_fields_and_field_types():
        setattr(request, name, getattr(goal, name))
    request.model = model
    request.request_id = f'{goal.request_id}/initial-{model}'
    response = call_service(node, client, ComputePlan.Request(request=request),
                            wait_timeout=wait_timeout, call_timeout=call_timeout,
                            attempts=attempts, abort=abort)
    outcome = convert.outcome_from_msg(response.result)
    if not outcome.ok:
        raise PlanError(f'the planner could not plan the {model} first command '
                        f'({convert.STATUS_NAMES.get(outcome.status, outcome.status)}): '
                        f'{outcome.message}')
    return outcome


# =========================================================================== the plant
class _Collection:
    """What has arrived of the rollout being measured: samples, its record, its status."""

    def __init__(self, rollout_id, measurement):
        self.id = rollout_id
        self.measurement = measurement
        self.samples = []          # JointStateSample in arrival order (joint_states)
        self.executed = None       # TrajectoryArrays, the simulator's record of the rollout
        self.status = None         # RolloutStatus
        self.error = ''
        self.filled = 0            # samples taken from the record (lost joint_states)
        self.latest_ns = -1        # latest stamp of any joint_states received, ns
        self.done = threading.Event()

    def received(self):
        """Return how much of the measurement has arrived, for messages."""
        if self.measurement == 'joint_states':
            return f'{len(self.samples)} joint_states'
        return 'the executed_trajectory' if self.executed is not None else \
            'no executed_trajectory'

    def check_done(self):
        status = self.status
        if self.error:
            self.done.set()
        elif status is None:
            return
        elif self.measurement == 'joint_states':
            if len(self.samples) >= status.samples:
                self.done.set()
        elif self.executed is not None or status.status != RolloutStatus.STATUS_DONE:
            # A refused profile has a status only; a played one, its record first.
            self.done.set()

    def stream_passed_end(self):
        """
        Return whether the joint_states missing now will not come: the stream is past the end.

        The end is reported and the record is in, and a joint_states message stamped at or
        after the rollout's last sample has arrived (its own last sample, or the idle arm's
        re-published state). A reliable stream delivers in order, so an earlier sample still
        missing has been lost.
        """
        traj = self.executed
        if self.status is None or traj is None or not traj.t.size:
            return False
        end_ns = traj.stamp[0] * _NS_PER_S + traj.stamp[1] + int(round(traj.t[-1] * _NS_PER_S))
        return self.latest_ns >= end_ns

    def rows_by_offset(self):
        """Return {time from the rollout's start, ns: state row (q, qd, z)}."""
        rows = {}
        traj = self.executed
        if traj is not None:
            offsets = np.round(traj.t * _NS_PER_S).astype(np.int64).tolist()
            record = np.hstack([_joint_order(traj.joint_names, a) for a in
                                (traj.positions, traj.velocities, traj.effort)])
            rows = dict(zip(offsets, record))
        if self.measurement == 'executed_trajectory':
            return rows
        if not self.samples:
            self.filled = len(rows)
            return rows
        # The record's stamp is the rollout's start; without it, the first sample's.
        start = traj.stamp[0] * _NS_PER_S + traj.stamp[1] if traj is not None else \
            min(s.stamp_ns for s in self.samples)
        streamed = {s.stamp_ns - start: np.concatenate(
            [_joint_order(s.names, a) for a in (s.position, s.velocity, s.effort)])
            for s in self.samples}
        self.filled = len(set(rows) - set(streamed))
        rows.update(streamed)
        return rows


def _joint_order(names, values):
    """Return per-joint values (..., n) in the order of ``joint_names(n)`` (names may be empty)."""
    names = list(names)
    wanted = list(convert.joint_names(values.shape[-1])) if values.shape[-1] else []
    if not names or names == wanted:
        return values
    return values[..., [names.index(name) for name in wanted]]


class SimulatorPlant:
    """
    A :class:`~mtc_planner.core.ilc.Plant` over ``arm_sim_node``: reset, play, measure.

    ``rollout(x0, t, z)`` resets the simulator to ``x0`` (``reset``), publishes ``z`` as one
    feed-forward torque profile with a fresh rollout id (points at ``t - t[0]``, effort = z),
    collects the rollout's measurement until ``rollout_status`` reports its end, and returns
    the states at ``t`` as rows (position rad, velocity rad/s, effort N m), shape (N, 3n) for
    an n-link arm (n from the state's length; joints named by :func:`convert.joint_names`).

    The measurement is either the ``joint_states`` samples whose frame_id is the rollout id
    (one per simulator step, the first at the reset state; complete once ``rollout_status``
    has come and as many samples as it counts), or the simulator's single
    ``executed_trajectory`` message of the rollout: the same states, and one message to read
    instead of one per millisecond (Python subscribers pay about 0.2 ms of executor time per
    message on this machine's class of CPU). With joint_states, the record is read too and
    stands in for samples lost on the way: once the status and the record are in and the
    stream has passed the rollout's last sample, the missing states are taken from the record
    (``filled`` says how many, ``lost`` how many of them the simulator published, with a
    warning; a simulator publishing every k-th sample, ``fast.joint_states_every``, leaves
    the others to the record without a loss).

    Parameters
    ----------
    node : rclpy.lifecycle.LifecycleNode
        The node whose endpoints the plant creates (spun by an executor in another thread).
    timeout : float
        Longest wall time of one rollout, s.
    depth : int
        History depth of the joint_states subscription.
    measurement : {'joint_states', 'executed_trajectory'}
        What the states are read from.

    Raises
    ------
    SimulatorError
        From ``rollout``: reset refused, rollout aborted or preempted, a sample missing.
    RolloutTimeout
        From ``rollout``, when the rollout does not end within `timeout`.

    """

    def __init__(self, node, timeout, depth, measurement='joint_states'):
        if measurement not in MEASUREMENTS:
            raise ValueError(f'measurement must be one of {list(MEASUREMENTS)}, got '
                             f'{measurement!r}')
        self._node = node
        self.timeout = float(timeout)
        self.measurement = measurement
        self._ids = itertools.count(1)
        self._lock = threading.Lock()
        self._current = None
        self._cancelled = ''
        self._abort = threading.Event()
        # Rollout ids are '<prefix>.<k>'; the node sets a prefix per run.
        self.prefix = 'rollout'
        #: States of the last rollout taken from its record instead of joint_states.
        self.filled = 0
        #: Of those, samples the simulator published that did not arrive.
        self.lost = 0
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._reset = node.create_client(ResetArm, 'reset')
        self._profile_pub = node.create_lifecycle_publisher(JointTrajectory, 'torque_profile',
                                                            reliable)
        # The record of each rollout is read in both modes: with joint_states, it stands in
        # for samples lost on the way (a reliable stream still drops samples its writer's
        # history no longer holds when the reader lags, as a Python reader does under load).
        self._subs = [node.create_subscription(
            JointTrajectory, 'executed_trajectory', self._on_executed, reliable, raw=True)]
        if measurement == 'joint_states':
            self._subs.append(node.create_subscription(
                JointState, 'joint_states', self._on_joint_state,
                QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE), raw=True))
        self._status_sub = node.create_subscription(
            RolloutStatus, 'rollout_status', self._on_status,
            QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))

    def destroy(self):
        """Destroy the plant's endpoints."""
        node = self._node
        node.destroy_client(self._reset)
        for sub in self._subs:
            node.destroy_subscription(sub)
        node.destroy_subscription(self._status_sub)
        node.destroy_lifecycle_publisher(self._profile_pub)

    # ------------------------------------------------------------------ callbacks
    def _on_joint_state(self, data):
        current = self._current
        if current is None:
            return
        try:
            sample = convert.decode_joint_state(data)
        except ValueError as error:
            sample, current.error = None, f'unreadable joint_states: {error}'
        with self._lock:
            if sample is not None:
                current.latest_ns = max(current.latest_ns, sample.stamp_ns)
                if sample.frame_id == current.id:
                    current.samples.append(sample)
            current.check_done()

    def _on_executed(self, data):
        current = self._current
        if current is None:
            return
        try:
            traj = convert.decode_joint_trajectory(data)
        except ValueError as error:
            traj, current.error = None, f'unreadable executed_trajectory: {error}'
        with self._lock:
            if traj is not None and traj.frame_id == current.id:
                current.executed = traj
            current.check_done()

    def _on_status(self, msg):
        current = self._current
        if current is None or msg.rollout_id != current.id:
            return
        with self._lock:
            current.status = msg
            current.check_done()

    # ------------------------------------------------------------------ readiness
    def _endpoints(self):
        """Return (topic, endpoints on the graph, endpoints matched) of the plant's topics."""
        node = self._node
        return [(self._profile_pub.topic_name,
                 node.count_subscribers(self._profile_pub.topic_name),
                 self._profile_pub.get_subscription_count())] + [
            (sub.topic_name, node.count_publishers(sub.topic_name), sub.get_publisher_count())
            for sub in (*self._subs, self._status_sub)]

    def _topics_matched(self):
        # Matched by every endpoint on the graph, so a simulator that has just appeared has
        # matched too (a killed one may linger on the graph, matched, until its lease ends).
        return all(0 < on_graph <= matched for _, on_graph, matched in self._endpoints())

    def _matched(self):
        return self._reset.service_is_ready() and self._topics_matched()

    def wait_ready(self, timeout, x0):
        """
        Wait until a simulator answers: on the graph, matched, and a short probe played.

        DDS matching is seen from one side only: a simulator whose endpoints this plant has
        matched may not have matched this plant's yet, and would not deliver the first
        status or samples. So the plant plays a probe (one step at rest from `x0`) until one
        comes back complete.

        Parameters
        ----------
        timeout : float
            Longest wait, s.
        x0 : ndarray, shape (3n,)
            State the probe starts from (theta rad, theta_dot rad/s, z N m).

        Raises
        ------
        SimulatorUnavailable
            After `timeout` s, naming what is missing.
        SimulatorError
            If the simulator refuses the probe (for example `x0` outside its limits).

        """
        deadline = time.monotonic() + timeout
        if not _wait_until(self._node.context, self._matched, timeout, self._abort):
            if self._abort.is_set():
                raise SimulatorUnavailable(self._cancelled)
            missing = [] if self._reset.service_is_ready() else \
                [f'service {self._node.resolve_service_name(self._reset.srv_name)}']
            missing += [f'topic {topic}' for topic, _, matched in self._endpoints()
                        if not matched]
            if missing:
                raise SimulatorUnavailable(f'no simulator within {timeout:g} s: '
                                           f'{", ".join(missing)} not available')
            # Some endpoint on the graph has not matched (a stale or incompatible one): the
            # probe tells whether the matched simulator answers.
        x0 = np.asarray(x0, dtype=float)
        t = np.array([0.0, _PROBE_STEP])
        z = np.tile(x0[2 * (x0.size // 3):], (2, 1))
        while True:
            try:
                self._play(x0, t, z, min(_PROBE_TIMEOUT, deadline - time.monotonic()),
                           f'{self.prefix}.probe{next(self._ids)}')
                return
            except RolloutTimeout as error:
                if time.monotonic() >= deadline or self._abort.is_set():
                    raise SimulatorUnavailable(
                        self._cancelled or f'no simulator answered within {timeout:g} s '
                        f'({error})') from None

    def cancel(self, reason):
        """Make the rollout in progress, and every later one, fail with `reason`."""
        self._cancelled = reason
        self._abort.set()
        current = self._current
        if current is not None:
            with self._lock:
                current.error = reason
                current.done.set()

    def resume(self):
        """Allow rollouts again after :meth:`cancel`."""
        self._cancelled = ''
        self._abort.clear()

    # ------------------------------------------------------------------ the Plant
    def rollout(self, x0, t, z):
        """
        Move the simulated arm from `x0` under the torque profile `z`; return the states.

        Parameters
        ----------
        x0 : ndarray, shape (3n,)
            Initial state (theta rad, theta_dot rad/s, z N m) of the n-link arm.
        t : ndarray, shape (N,)
            Sample times, s, on the simulator's step grid (from ``t[0]``).
        z : ndarray, shape (N, n)
            Torque at `t`, N m (``z[0] == x0[2n:]``).

        Returns
        -------
        ndarray, shape (N, 3n)
            Measured (position, velocity, effort) at `t`.

        """
        if self._cancelled:
            raise SimulatorError(self._cancelled)
        t = np.asarray(t, dtype=float)
        rollout_id = f'{self.prefix}.{next(self._ids)}'
        current = self._play(np.asarray(x0, dtype=float), t, np.asarray(z, dtype=float),
                             self.timeout, rollout_id)
        rows = current.rows_by_offset()
        self.filled = current.filled
        # Samples the simulator published but this node did not receive; a simulator that
        # publishes every k-th sample (fast.joint_states_every) leaves the others to its
        # record by design, which is not a loss.
        lost = current.status.samples - len(current.samples)
        self.lost = max(lost, 0) if current.measurement == 'joint_states' else 0
        if self.lost:
            self._node.get_logger().warn(
                f'rollout {rollout_id}: {self.lost} of {current.status.samples} published '
                'joint_states not received by the end of the rollout; the missing sample '
                'times are taken from its executed_trajectory record')
        wanted = np.round((t - t[0]) * _NS_PER_S).astype(np.int64).tolist()
        missing = [k for k, offset in enumerate(wanted) if offset not in rows]
        if missing:
            others = len(set(rows) - set(wanted))
            raise SimulatorError(
                f'rollout {rollout_id}: no sample at t = {t[missing[0]] - t[0]:.6g} s '
                f'({len(missing)} of {t.size} sample times missing, {others} samples at other '
                'times): sample times must lie on the simulator\'s step grid, and one '
                'simulator only may play this controller\'s profiles')
        return np.array([rows[offset] for offset in wanted])

    def _play(self, x0, t, z, timeout, rollout_id):
        """Reset, play, wait for the measurement; return it, or raise as ``rollout``."""
        n = x0.size // 3
        deadline = time.monotonic() + timeout
        current = _Collection(rollout_id, self.measurement)
        self._current = current
        try:
            try:
                # A reset is idempotent: calls are repeated, within the rollout's time, in
                # case a request or answer is lost to a simulator that has only just matched
                # (a stale server of a killed one makes the service look ready meanwhile).
                response = call_service(
                    self._node, self._reset, ResetArm.Request(
                        position=x0[:n].tolist(), velocity=x0[n:2 * n].tolist(),
                        effort=x0[2 * n:].tolist()),
                    wait_timeout=max(0.0, deadline - time.monotonic()),
                    call_timeout=max(1e-3, deadline - time.monotonic()) / _RESET_ATTEMPTS,
                    attempts=_RESET_ATTEMPTS, abort=self._abort)
            except CallAborted:
                raise SimulatorError(f'rollout {rollout_id}: {self._cancelled}') from None
            except (ServiceUnavailableError, ServiceTimeoutError) as error:
                raise RolloutTimeout(f'rollout {rollout_id}: the simulator did not answer the '
                                     f'reset: {error}') from None
            if not response.success:
                raise SimulatorError(f'rollout {rollout_id}: the simulator refused the reset: '
                                     f'{response.message}')
            # The simulator that answered has been discovered: wait until its topics match,
            # or the profile or samples would be lost to it.
            _wait_until(self._node.context, self._topics_matched,
                        max(0.0, deadline - time.monotonic()), self._abort)
            self._profile_pub.publish(convert.encode_joint_trajectory(
                t - t[0], z=z, frame_id=rollout_id, names=convert.joint_names(n)))
            while not current.done.wait(
                    min(_STALL_PERIOD, max(0.0, deadline - time.monotonic()))):
                with self._lock:
                    if current.measurement == 'joint_states' and \
                            current.stream_passed_end():
                        break
                if time.monotonic() >= deadline:
                    with self._lock:
                        status = current.status
                        what = 'no rollout_status' if status is None else \
                            f'{current.received()} of the {status.samples} samples reported'
                    raise RolloutTimeout(f'rollout {rollout_id}: {what} within {timeout:g} s; '
                                         'the simulator stopped answering')
        finally:
            self._current = None
        if current.error:
            raise SimulatorError(f'rollout {rollout_id}: {current.error}')
        status = current.status
        if status.status != RolloutStatus.STATUS_DONE:
            kind = {RolloutStatus.STATUS_ABORTED: 'aborted',
                    RolloutStatus.STATUS_REJECTED: 'rejected'}.get(status.status, 'preempted')
            raise SimulatorError(f'rollout {rollout_id} {kind} by the simulator: '
                                 f'{status.message}')
        return current


# =========================================================================== configuration
@dataclass(frozen=True)
class IlcConfig:
    """
    The learning controller's parameters, checked (see :data:`PARAMETERS` for units).

    Attributes
    ----------
    learner : dict
        Keyword options of :class:`~mtc_planner.core.ilc.IlcLearner`.
    measurement_noise : ndarray, shape (1,) or (2n,)
        The default noise level of a goal, rad and rad/s.
    initial_command : str
        One of :data:`INITIAL_COMMANDS`.
    rollout_timeout, simulator_timeout, planner_timeout : float
        s.
    planner_attempts : int
    defaults : PlannerDefaults
        The goal fields' defaults and limits, and the model arm.
    max_queue : int
    measurement : str
        One of :data:`MEASUREMENTS`.
    depth : int
    autostart : bool

    """

    learner: dict
    measurement_noise: np.ndarray
    initial_command: str
    rollout_timeout: float
    simulator_timeout: float
    planner_timeout: float
    planner_attempts: int
    defaults: PlannerDefaults
    max_queue: int
    measurement: str
    depth: int
    autostart: bool
    markers: bool = True


def config_from_values(vals):
    """
    Build an :class:`IlcConfig` from parameter values.

    Raises
    ------
    ValueError
        Naming the parameter.

    """
    if not 0.0 < vals['gamma'] <= 1.0:
        raise ValueError(f'gamma must be in (0, 1], got {vals["gamma"]}')
    if vals['sample_period'] > vals['duration']:
        raise ValueError(f'sample_period ({vals["sample_period"]} s) must not exceed duration '
                         f'({vals["duration"]} s)')
    if vals['duration'] > vals['max_duration']:
        raise ValueError(f'duration ({vals["duration"]} s) must not exceed max_duration '
                         f'({vals["max_duration"]} s)')
    max_wall_time = float(vals['max_wall_time'])
    learner = dict(gamma=float(vals['gamma']), eps=float(vals['eps']),
                   difference=vals['difference'], max_iter=int(vals['max_iterations']),
                   tol_position=float(vals['tolerance.position']),
                   tol_state=float(vals['tolerance.state']),
                   tol_step=float(vals['tolerance.step']),
                   max_wall_time=max_wall_time if max_wall_time > 0 else None)
    defaults = PlannerDefaults(params=arm_params_from(vals, 'arm'),
                               duration=float(vals['duration']),
                               sample_period=float(vals['sample_period']),
                               max_duration=float(vals['max_duration']))
    noise = np.array(vals['measurement_noise'], dtype=float)
    try:
        measurement_std(noise, defaults.params.n)
    except ValueError as error:
        raise ValueError(str(error).replace('measurement_noise', 'measurement_noise '
                                            '(parameter)', 1)) from None
    return IlcConfig(learner=learner, measurement_noise=noise,
                     initial_command=vals['initial_command'],
                     rollout_timeout=float(vals['rollout_timeout']),
                     simulator_timeout=float(vals['simulator_timeout']),
                     planner_timeout=float(vals['planner.timeout']),
                     planner_attempts=int(vals['planner.attempts']), defaults=defaults,
                     max_queue=int(vals['max_queue']), measurement=vals['measurement'],
                     depth=int(vals['qos.depth']),
                     autostart=bool(vals['autostart']), markers=bool(vals['markers.enabled']))


# =========================================================================== the node
class _Goal:
    """A goal waiting or being learned."""

    __slots__ = ('msg', 'goal_id', 'received')

    def __init__(self, msg, goal_id, received):
        self.msg = msg
        self.goal_id = goal_id
        self.received = received


class _GoalFailed(Exception):
    """A goal that cannot be learned; the message says why."""


_STATE_OF = {IlcStatus.CONVERGED: IlcIteration.STATE_CONVERGED,
             IlcStatus.ABORTED: IlcIteration.STATE_CANCELLED}


class IlcNode(LifecycleNode):
    """
    The learning controller (see the module docstring for its interface).

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.lifecycle.LifecycleNode`.

    """

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        declare(self, PARAMETERS)
        self._config = config_from_values(values(self, PARAMETERS))
        install_validation(self, PARAMETERS, config_from_values, self._set_config)
        self._goals = queue.Queue()
        self._unnamed = itertools.count(1)
        self._runs = itertools.count(1)
        self._worker = None
        self._running = False
        self._learner = None
        self._cancel_reason = ''
        self._plant = None
        self._iteration_pub = None
        self._abort = threading.Event()
        # Goals are taken whatever the lifecycle state, so that none is lost while the node
        # is being reconfigured: they wait in the queue until the node is active.
        self.create_subscription(PlanRequest, 'ilc_goal', self._on_goal,
                                 QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))

    @property
    def config(self):
        """Return the parameters as an :class:`IlcConfig` (the active one is set at configure)."""
        return self._config

    def _set_config(self, config):
        self._config = config
        self.get_logger().info('parameters changed; they apply from the next goal')

    # ================================================================ lifecycle
    def on_configure(self, state):
        """Read the parameters and create the publishers, the planner client and the plant."""
        try:
            cfg = config_from_values(values(self, PARAMETERS))
        except ValueError as error:
            self.get_logger().error(f'cannot configure: {error}')
            return TransitionCallbackReturn.FAILURE
        self._config = cfg
        overrides = QoSOverridingOptions.with_default_policies()
        self._iteration_pub = self.create_lifecycle_publisher(
            IlcIteration, 'ilc_iteration',
            QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE),
            qos_overriding_options=overrides)
        self._learned_pub = self.create_lifecycle_publisher(
            JointTrajectory, 'learned_trajectory',
            QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL),
            qos_overriding_options=overrides)
        self._marker_pub = self.create_lifecycle_publisher(
            MarkerArray, 'ilc_markers',
            QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        self._drawn_goal = None
        self._plan_client = self.create_client(ComputePlan, 'compute_plan')
        self._plant = SimulatorPlant(self, cfg.rollout_timeout, cfg.depth, cfg.measurement)
        self.get_logger().info(
            f'configured: gamma {cfg.learner["gamma"]:g}, eps {cfg.learner["eps"]:g}, first '
            f'command {cfg.initial_command}, measured from {cfg.measurement}')
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state):
        """Start the learning thread (publishers are enabled by the base class)."""
        result = super().on_activate(state)
        self._plant.resume()
        self._abort.clear()
        self._cancel_reason = ''
        self._running = True
        self._worker = threading.Thread(target=self._serve, name='ilc-worker', daemon=True)
        self._worker.start()
        return result

    def on_deactivate(self, state):
        """Cancel the run in progress (reported) and stop the learning thread."""
        self._stop_worker('the learning controller was deactivated')
        return super().on_deactivate(state)

    def on_cleanup(self, state):
        """Destroy what on_configure created."""
        self._destroy_entities()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state):
        """Stop and destroy everything."""
        self._stop_worker('the learning controller is shutting down')
        self._destroy_entities()
        return TransitionCallbackReturn.SUCCESS

    def _destroy_entities(self):
        if self._plant is not None:
            self._plant.destroy()
            self._plant = None
            self.destroy_client(self._plan_client)
            self.destroy_lifecycle_publisher(self._iteration_pub)
            self.destroy_lifecycle_publisher(self._learned_pub)
            self.destroy_lifecycle_publisher(self._marker_pub)
            self._iteration_pub = None

    def stop(self):
        """Cancel the run in progress and stop the learning thread (before destroy_node)."""
        self._stop_worker('the learning controller is shutting down')

    def _stop_worker(self, reason):
        worker, self._worker = self._worker, None
        if worker is None:
            return
        self._running = False
        self._cancel_reason = reason
        self._abort.set()
        learner = self._learner
        if learner is not None:
            learner.abort(reason)
        self._plant.cancel(reason)
        worker.join(timeout=5.0)

    # ================================================================ goals
    def _on_goal(self, msg):
        goal_id = msg.request_id or f'goal-{next(self._unnamed)}'
        goal = _Goal(msg, goal_id, time.monotonic())
        waiting = self._goals.qsize()
        if waiting >= self._config.max_queue:
            self._report(goal, IlcIteration.STATE_FAILED,
                         f'{waiting} goals are waiting (max_queue); goal not queued')
            return
        self._goals.put(goal)
        if waiting or self._learner is not None:
            self.get_logger().info(f'goal {goal_id} queued behind {waiting} other(s)')

    def _serve(self):
        while self._running:
            try:
                goal = self._goals.get(timeout=0.1)
            except queue.Empty:
                continue
            try:
                self._learn(goal)
            except Exception:  # noqa: B902 - the worker must survive anything a goal does
                self.get_logger().error(f'goal {goal.goal_id}:\n{traceback.format_exc()}')
                self._report(goal, IlcIteration.STATE_FAILED,
                             'unexpected failure of the learning controller (see its log)')

    def _report(self, goal, state, message, record=None, rollouts=0, learning=None):
        publisher = self._iteration_pub
        if not self.context.ok():
            # A signal shut the context down: the process is ending.
            return
        if publisher is None:
            self.get_logger().error(f'goal {goal.goal_id}: {message} (not published: the node '
                                    'is not configured)')
            return
        msg = IlcIteration(goal_id=goal.goal_id, state=state, message=message,
                           rollouts=int(rollouts),
                           wall_time=time.monotonic() - goal.received)
        if record is not None:
            msg.iteration = int(record.iteration)
            msg.terminal_position_error = float(record.position_error)
            msg.terminal_state_error = float(record.state_error)
            msg.cost_torque_change = float(record.cost)
            msg.via_times = [float(v) for v in record.via_times]
        if learning is not None:
            n = learning.problem.n
            msg.measurement_noise = learning.measurement_noise[:2 * n].tolist()
            msg.tolerance = float(learning.tol_position)
        msg.stamp = self.get_clock().now().to_msg()
        publisher.publish(msg)
        if record is not None and self._config.markers:
            first, self._drawn_goal = self._drawn_goal is not goal, goal
            self._marker_pub.publish(markers.ilc_iteration_markers(
                record.iteration, record.hand, (msg.stamp.sec, msg.stamp.nanosec), first))

    def _problem(self, goal, cfg):
        """Return the goal's IlcProblem, with its first command."""
        try:
            spec = convert.plan_spec_from_request(goal.msg, cfg.defaults)
        except RequestError as error:
            raise _GoalFailed(f'invalid goal: {error.message}') from None
        problem = spec.problem
        t = problem.sample_times()
        initial = None
        if cfg.initial_command != 'rest':
            try:
                plan = request_plan(self, self._plan_client, goal.msg, cfg.initial_command,
                                    wait_timeout=cfg.planner_timeout,
                                    call_timeout=cfg.planner_timeout,
                                    attempts=cfg.planner_attempts, abort=self._abort)
            except (ServiceUnavailableError, ServiceTimeoutError, CallAborted,
                    PlanError) as error:
                raise _GoalFailed(f'initial command: {error}') from None
            initial = self._fit_plan(plan, t, problem.x0)
        xf = problem.xf
        if problem.free_goal:
            # A hand goal on a redundant arm: the learner needs a final posture, the one the
            # planner's criterion chose.
            if cfg.initial_command != 'min-torque-change':
                raise _GoalFailed(
                    f'invalid goal: a hand goal on a {problem.n}-link arm leaves the final '
                    'posture free: give goal_joints, or set initial_command to '
                    'min-torque-change to learn towards the posture the planner chooses')
            qf = plan.q[-1]
            xf = np.concatenate([qf, np.zeros(problem.n), problem.arm.holding_torque(qf)])
        return IlcProblem(t, problem.x0, xf, problem.arm.forward_kinematics,
                          initial, via=problem.via if problem.n_via else None)

    @staticmethod
    def _learner_options(goal, cfg, problem):
        """Return the learner's options for a goal: its noise level, or the parameter's."""
        noise = np.asarray(goal.msg.measurement_noise, dtype=float)
        if noise.size == 0:
            noise = cfg.measurement_noise
        elif noise.size not in (1, 2 * problem.n):
            raise ValueError(f'measurement_noise must have 1 or {2 * problem.n} entries, got '
                             f'{noise.size}')
        sigma = measurement_std(noise, problem.n)
        options = dict(cfg.learner)
        if np.any(sigma > 0):
            # The learner chooses these from the noise level.
            for name in ('eps', 'difference', 'max_iter'):
                options.pop(name, None)
            options['measurement_noise'] = sigma
        return options

    @staticmethod
    def _fit_plan(plan, t, x0):
        """Return the plan's torques as a first command from `x0` on the grid `t`."""
        if plan.t.shape != t.shape or not np.allclose(plan.t, t, rtol=0.0, atol=1e-9):
            raise _GoalFailed(f'initial command: the plan has {plan.t.size} samples, not on '
                              f'the goal\'s {t.size}-sample grid')
        n = plan.q.shape[1]
        start = np.concatenate([plan.q[0], plan.qd[0], plan.z[0]])
        if np.max(np.abs(start - x0)) > _PLAN_START_ATOL:
            raise _GoalFailed(f'initial command: the plan starts at {start.tolist()}, not at the '
                              f'goal\'s initial state {x0.tolist()} (another arm model?)')
        # z is a state: shift the whole profile onto x0's torque, keeping u = dz/dt.
        return plan.z + (x0[2 * n:] - plan.z[0])

    def _learn(self, goal):
        """Learn one goal, reporting every iteration and the end."""
        cfg = self._config
        log = self.get_logger()
        plant = self._plant
        plant.timeout = cfg.rollout_timeout
        # Reports published before a subscriber has matched a newly configured publisher
        # would be lost to it.
        pub = self._iteration_pub
        _wait_until(self.context, lambda: self.count_subscribers(pub.topic_name)
                    <= pub.get_subscription_count(), cfg.simulator_timeout, self._abort)
        plant.prefix = f'{goal.goal_id}#{next(self._runs)}'
        try:
            problem = self._problem(goal, cfg)
            plant.wait_ready(cfg.simulator_timeout, problem.x0)
        except (_GoalFailed, SimulatorError) as error:
            if self._cancel_reason:
                self._report(goal, IlcIteration.STATE_CANCELLED,
                             f'cancelled: {self._cancel_reason}')
                return
            log.error(f'goal {goal.goal_id}: {error}')
            self._report(goal, IlcIteration.STATE_FAILED, str(error))
            return
        try:
            learner = IlcLearner(plant, problem, **self._learner_options(goal, cfg, problem))
        except ValueError as error:
            log.error(f'goal {goal.goal_id}: {error}')
            self._report(goal, IlcIteration.STATE_FAILED, f'invalid goal: {error}')
            return
        self._learner = learner
        if not self._running:
            learner.abort(self._cancel_reason)
        log.info(f'goal {goal.goal_id}: learning {problem.t[-1]:g} s, {problem.t.size} samples')
        try:
            while not learner.done:
                record = learner.step()
                if record is not None and not learner.done:
                    self._report(goal, IlcIteration.STATE_RUNNING,
                                 f'iteration {record.iteration}: command change '
                                 f'{record.step:.3g}', record, learner.rollouts, learner)
        finally:
            self._learner = None
        result = learner.result()
        record = result.history[-1] if result.history else None
        if self._cancel_reason and result.status != IlcStatus.CONVERGED:
            state, message = IlcIteration.STATE_CANCELLED, f'cancelled: {self._cancel_reason}'
        else:
            state = _STATE_OF.get(result.status, IlcIteration.STATE_FAILED)
            message = result.message
        if record is not None and self.context.ok() and \
                result.status in (IlcStatus.CONVERGED, IlcStatus.MAX_ITERATIONS,
                                  IlcStatus.NOISE_LIMITED):
            n = problem.n
            self._learned_pub.publish(convert.encode_joint_trajectory(
                result.t - result.t[0], result.states[:, :n], result.states[:, n:2 * n], None,
                result.x, frame_id=goal.goal_id,
                stamp=self.get_clock().now().seconds_nanoseconds(),
                names=convert.joint_names(n)))
        self._report(goal, state, message, record, result.nrollouts, learner)
        if self.context.ok():
            log.info(f'goal {goal.goal_id}: {message} after {result.nit} iterations, '
                     f'{result.nrollouts} rollouts, {result.wall_time:.2f} s')


def main(argv=None):
    """
    Run the learning controller node until SIGINT or SIGTERM.

    Parameters
    ----------
    argv : list of str, optional
        Command line (ROS arguments included); default ``sys.argv``.

    Returns
    -------
    int
        0 on a clean stop, 2 on invalid parameters or a failed start-up transition.

    """
    return run_node('ilc_node', IlcNode, argv, start=autostart_lifecycle,
                    stop=lambda node: node.stop())


if __name__ == '__main__':
    raise SystemExit(main())
