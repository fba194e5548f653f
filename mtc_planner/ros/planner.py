# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
``planner_node``: plan arm movements on request, with either model, in order, never dropping one.

Interface (names relative to the node's namespace, so namespaces and remaps apply):

- subscribes ``plan_request`` (mtc_planner_msgs/PlanRequest, reliable, depth ``max_queue``) and
  publishes every answer on ``plan_result`` (mtc_planner_msgs/PlanResult, reliable, depth
  ``qos.result_depth``), whatever the request came by;
- publishes the latest successful plan on ``planned_trajectory`` (trajectory_msgs/
  JointTrajectory: joints shoulder, elbow; positions rad, velocities rad/s, accelerations
  rad/s^2, effort = planned torque z N m; reliable, transient local, depth 1; the header's
  frame_id is the request id), once no request waits in the queue: of a burst, the newest;
- serves ``compute_plan`` (mtc_planner_msgs/ComputePlan) and the ``plan_movement`` action
  (mtc_planner_msgs/PlanMovement: feedback with the solver's iterations and residuals, and
  cancellation). The compiled solver iterates without calling back, so the feedback is sent
  when the solve ends, just before the result; rclpy's ActionClient drops a goal's feedback
  that it takes with or after the result, so a client that wants the feedback asks for the
  result once the feedback is in (as test_ros_planner does);
- subscribes ``goal`` (geometry_msgs/PointStamped, hand position m, z ignored), ``joint_states``
  (sensor_msgs/JointState, the measured arm) and ``rollout_status``
  (mtc_planner_msgs/RolloutStatus), and publishes ``torque_profile`` (JointTrajectory,
  effort = z N m, header stamp = the hand-over time, frame_id = the goal's id ``goal-<n>``):
  each goal is taken over from the moving arm at a hand-over time a lead ahead, planned from
  the arm's predicted state there with the default model and duration, and sent stamped to
  start then; goals are coalesced to the newest, and the arm is never reset
  (:mod:`mtc_planner.ros.goal_stream`);
- with ``markers.enabled``, publishes for the latest successful plan ``plan_markers``
  (visualization_msgs/MarkerArray, frame ``shoulder``, namespaces ``planned_path`` and
  ``plan_points``: start, goal and via points; :mod:`mtc_planner.ros.markers`) and
  ``planned_hand_speed`` (std_msgs/Float64MultiArray, m/s, one value a sample), both
  reliable, transient local, depth 1, from a timer at ``markers.rate`` at most: a viewer
  needs the latest plan, and building and serialising the markers of every answer took
  1.4 to 1.6 ms of the worker's time (sequential requests: p50 6.1 -> 8.4 ms with them).

Every request, whatever its source, goes into one FIFO queue served by one worker thread, so
answers come in the order requests arrived, a slow solve delays but never loses the requests
behind it, and a request the planner cannot plan gets a PlanResult with an error status and a
message naming the field. No published message carries NaN (:meth:`PlanOutcome.checked`); a
"success" whose trajectory misses its end points by more than ``goal_tolerance`` is reported
as not converged. Results are published as CDR bytes built in bulk
(:func:`~mtc_planner.ros.convert.encode_plan_result`), so conversion costs tens of
microseconds, not milliseconds.

The solvers have no progress callback: the action's feedback is the solver's iteration
history, sent when the solve ends (solves take milliseconds), and a cancel takes effect
before the solve starts or, during one, when it ends (the result then says cancelled).

Compiled kernels are loaded (``mtc_planner.core.mtc.warmup``) before any interface is created,
so the node is on the graph only once no request will pay for compilation.
"""

from dataclasses import dataclass, replace
import queue
import threading
import time
import traceback
import warnings

from geometry_msgs.msg import PointStamped
from mtc_planner_msgs.action import PlanMovement
from mtc_planner_msgs.msg import PlanRequest, PlanResult, RolloutStatus
from mtc_planner_msgs.srv import ComputePlan
import numpy as np
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.qos_overriding_options import QoSOverridingOptions
from rclpy.task import Future
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from mtc_planner.core.mtc import DEFAULT_METHOD, METHODS, warmup
from mtc_planner.core.planner import plan
from mtc_planner.ros import convert, markers
from mtc_planner.ros.convert import (
    PlannerDefaults,
    PlanOutcome,
    RequestError,
)
from mtc_planner.ros.goal_stream import GoalStream, STRATEGIES
from mtc_planner.ros.intake import ThreadSubscription
from mtc_planner.ros.params import (
    ParamSpec,
    arm_params_from,
    arm_specs,
    declare,
    install_validation,
    values,
)
from mtc_planner.ros.runner import run_node

__all__ = ['PlannerConfig', 'PlannerNode', 'PARAMETERS', 'config_from_values', 'main']

NODE_NAME = 'planner'

#: Largest history depth of plan_request (max_queue may be larger; the queue still bounds it).
REQUEST_DEPTH_MAX = 100_000

PARAMETERS = [
    ParamSpec('model', 'min-torque-change', 'model used when a request leaves model empty',
              choices=convert.MODELS),
    ParamSpec('duration', 0.5, 'movement time used when a request gives 0, s',
              low=1e-3, high=600.0),
    ParamSpec('sample_period', 1e-3, 'output sample period used when a request gives 0, s',
              low=1e-5, high=1.0),
    ParamSpec('method', DEFAULT_METHOD, 'minimum torque-change solver used when a request '
              'leaves method empty', choices=tuple(sorted(METHODS))),
    ParamSpec('solver.tol', 1e-9, 'convergence threshold of the torque-change solvers '
              '(largest scaled boundary residual, rad for joint angles)', low=1e-14, high=1e-2),
    ParamSpec('solver.maxiter', 0, 'iteration limit of the torque-change solvers; 0 keeps each '
              "method's own default", low=0, high=100_000),
    ParamSpec('goal_tolerance', 1e-6, 'largest distance between a successful plan\'s end '
              'points and the requested ones, m', low=1e-12, high=1e-2),
    ParamSpec('max_duration', 10.0, 'longest movement accepted, s', low=1e-3, high=3600.0),
    ParamSpec('max_samples', 100_000, 'most trajectory samples a request may ask for',
              low=2, high=10_000_000),
    ParamSpec('max_queue', 10_000, 'requests waiting beyond this many are answered at once '
              'with an internal error instead of being queued; also the depth of plan_request '
              '(at least 1000, at most 100000; from the next start)', low=1, high=10_000_000),
    ParamSpec('service_timeout', 60.0, 'longest wait of a service or action caller for its '
              'answer, s', low=0.1, high=3600.0),
    ParamSpec('goal.lead', 0.06, 'goal topic: hand-over this long after the arm\'s time '
              'when the goal arrives (planning plus transport), s', low=0.0, high=10.0),
    ParamSpec('goal.transport', 0.025, 'goal topic: time a profile needs to reach the '
              'arm and be taken up (DDS plus the simulator\'s block_steps lag); a plan ready '
              'later than the hand-over minus this is logged as late, s', low=0.0, high=10.0),
    ParamSpec('goal.min_jerk_strategy', 'replan', 'goal topic, model min-jerk: replan from '
              'the arm\'s state (Hoff & Arbib) or superpose a second movement on the '
              'executing one (Flash & Henis)', choices=STRATEGIES),
    ParamSpec('goal.state_timeout', 0.5, 'goal topic: without joint_states for this long the '
              'arm counts as down and goals are refused, s', low=0.001, high=3600.0),
    ParamSpec('goal.real_time_arm', True, 'goal topic: the arm runs in real time (its time '
              'is the latest joint_states stamp plus the wall time since); false: the stamp '
              'alone (a simulator as fast as possible)'),
    ParamSpec('qos.result_depth', 1000, 'history depth of plan_result (reliable): answers a '
              'slow subscriber may fall behind by without losing one', low=1, high=1_000_000,
              read_only=True),
    ParamSpec('markers.enabled', True, 'publish plan_markers and planned_hand_speed for '
              'the latest successful plan'),
    ParamSpec('markers.rate', 10.0, 'most publications of plan_markers and '
              'planned_hand_speed per second, Hz (each the latest plan; a plan is shown at '
              'most 1 / rate after its answer)', low=0.1, high=1000.0, read_only=True),
    *arm_specs('arm', 'planning model'),
]


@dataclass(frozen=True)
class GoalConfig:
    """
    The goal topic's parameters (``goal.*``, see :data:`PARAMETERS`).

    Attributes
    ----------
    lead : float
        s.
    transport : float
        s.
    min_jerk_strategy : str
    state_timeout : float
        s.
    real_time_arm : bool

    """

    lead: float
    transport: float
    min_jerk_strategy: str
    state_timeout: float
    real_time_arm: bool


@dataclass(frozen=True)
class PlannerConfig:
    """
    The planner's parameters, checked (see :data:`PARAMETERS` for units and meaning).

    Attributes
    ----------
    defaults : PlannerDefaults
        What requests leave to the node, and the limits.
    tol : float
    maxiter : int
    goal_tolerance : float
    max_queue : int
    service_timeout : float
    goal : GoalConfig
    result_depth : int
    markers : bool
    markers_rate : float
        Hz.

    """

    defaults: PlannerDefaults
    tol: float
    maxiter: int
    goal_tolerance: float
    max_queue: int
    service_timeout: float
    goal: 'GoalConfig'
    result_depth: int
    markers: bool = True
    markers_rate: float = 10.0

    def solver_options(self, model, method):
        """Return the keyword options of :func:`~mtc_planner.core.planner.plan` for a model."""
        if model != 'min-torque-change':
            return {}
        options = {'method': method, 'tol': self.tol}
        if self.maxiter:
            options['maxiter'] = self.maxiter
        return options


def config_from_values(vals):
    """
    Build a :class:`PlannerConfig` from parameter values.

    Raises
    ------
    ValueError
        Naming the parameter.

    """
    if vals['sample_period'] > vals['duration']:
        raise ValueError(f'sample_period ({vals["sample_period"]} s) must not exceed duration '
                         f'({vals["duration"]} s)')
    if vals['duration'] > vals['max_duration']:
        raise ValueError(f'duration ({vals["duration"]} s) must not exceed max_duration '
                         f'({vals["max_duration"]} s)')
    defaults = PlannerDefaults(
        params=arm_params_from(vals, 'arm'), model=vals['model'],
        duration=float(vals['duration']), method=vals['method'],
        sample_period=float(vals['sample_period']), max_duration=float(vals['max_duration']),
        max_samples=int(vals['max_samples']))
    return PlannerConfig(
        defaults=defaults, tol=float(vals['solver.tol']), maxiter=int(vals['solver.maxiter']),
        goal_tolerance=float(vals['goal_tolerance']), max_queue=int(vals['max_queue']),
        service_timeout=float(vals['service_timeout']),
        goal=GoalConfig(lead=float(vals['goal.lead']),
                        transport=float(vals['goal.transport']),
                        min_jerk_strategy=vals['goal.min_jerk_strategy'],
                        state_timeout=float(vals['goal.state_timeout']),
                        real_time_arm=bool(vals['goal.real_time_arm'])),
        result_depth=int(vals['qos.result_depth']), markers=bool(vals['markers.enabled']),
        markers_rate=float(vals['markers.rate']))


class _Job:
    """One request waiting for, or holding, its answer."""

    __slots__ = ('request', 'source', 'start_joints', 'is_cancelled', 'feedback', 'done',
                 'outcome', 'stamp', 'arrived', 'future', 'plan_options', 'result')

    def __init__(self, request, source, start_joints=None, is_cancelled=None, feedback=None):
        self.request = request
        self.source = source
        self.start_joints = start_joints
        self.is_cancelled = is_cancelled or (lambda: False)
        self.feedback = feedback
        # Goals: extra options of core plan() (the minimum-jerk take-over) and the core
        # result kept for the next goal's superposition.
        self.plan_options = {}
        self.result = None
        self.done = threading.Event()
        self.outcome = None
        self.stamp = (0, 0)
        self.arrived = time.perf_counter()
        # Service and action callers await this (rclpy coroutines on the executor thread).
        self.future = None

    def finish(self, outcome, stamp=(0, 0)):
        """Store the answer and release whoever waits for it (any thread)."""
        self.stamp = stamp
        self.outcome = outcome
        self.done.set()
        if self.future is not None and not self.future.done():
            self.future.set_result(outcome)


class PlannerNode(Node):
    """
    The planner node (see the module docstring for its interface).

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``namespace``, ``parameter_overrides``).

    """

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        declare(self, PARAMETERS)
        self._config = config_from_values(values(self, PARAMETERS))
        install_validation(self, PARAMETERS, config_from_values, self._set_config)
        elapsed = warmup()
        self.get_logger().info(f'solver kernels ready in {elapsed:.2f} s')
        self._queue = queue.Queue()
        self._stopping = threading.Event()
        overrides = QoSOverridingOptions.with_default_policies()
        self._result_pub = self.create_publisher(
            PlanResult, 'plan_result',
            QoSProfile(depth=self._config.result_depth, reliability=ReliabilityPolicy.RELIABLE,
                       history=HistoryPolicy.KEEP_LAST),
            qos_overriding_options=overrides)
        self._trajectory_pub = self.create_publisher(
            JointTrajectory, 'planned_trajectory',
            QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL),
            qos_overriding_options=overrides)
        self._profile_pub = self.create_publisher(
            JointTrajectory, 'torque_profile',
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE),
            qos_overriding_options=overrides)
        self._marker_pub = self.create_publisher(MarkerArray, 'plan_markers',
                                                 markers.latched_qos())
        self._speed_pub = self.create_publisher(Float64MultiArray, 'planned_hand_speed',
                                                markers.latched_qos())
        self._shown_lock = threading.Lock()
        self._latest_plan = None   # (outcome, stamp) not yet on planned_trajectory
        self._to_show = None   # (hand, t, via_times, stamp) of the latest plan not yet shown
        self.create_timer(1.0 / self._config.markers_rate, self._show_latest_plan)
        # A thread of its own takes the topic's requests into the queue
        # (:mod:`~mtc_planner.ros.intake`): through the executor a request waited 0.9 ms for
        # its callback and 0.6 ms more for the worker. It is not the worker, so requests leave
        # the subscription's history while the worker solves. The history holds as many as
        # the queue (``max_queue``, at most REQUEST_DEPTH_MAX): with depth 1000 a burst of
        # 4,000 requests from 4 clients lost 2,451 (2,994 with the executor) before the
        # planner saw them; with 10,000, none.
        self._requests = ThreadSubscription(
            self, PlanRequest, 'plan_request',
            QoSProfile(depth=min(max(self._config.max_queue, 1000), REQUEST_DEPTH_MAX),
                       reliability=ReliabilityPolicy.RELIABLE))
        self._worker = threading.Thread(target=self._serve, name='planner-worker', daemon=True)
        self._worker.start()
        self._intake = threading.Thread(target=self._take_requests, name='planner-intake',
                                        daemon=True)
        self._intake.start()
        self._goals = GoalStream(self, _Job)
        self.create_subscription(PointStamped, 'goal', self._goals.on_goal, 10)
        self.create_subscription(RolloutStatus, 'rollout_status',
                                 self._goals.on_rollout_status,
                                 QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        self.create_service(ComputePlan, 'compute_plan', self._on_compute)
        self._action = ActionServer(
            self, PlanMovement, 'plan_movement', self._on_action,
            goal_callback=lambda _: GoalResponse.ACCEPT,
            cancel_callback=lambda _: CancelResponse.ACCEPT)

    # ------------------------------------------------------------------ configuration
    def _set_config(self, config):
        if config.result_depth != self._config.result_depth:
            self.get_logger().warn('qos.result_depth takes effect at the next start')
        self._config = config

    @property
    def config(self):
        """Return the current :class:`PlannerConfig`."""
        return self._config

    # ------------------------------------------------------------------ entry points
    def _submit(self, job):
        """Queue a job; answer at once when the queue is full (nothing is silently lost)."""
        if self._queue.qsize() >= self._config.max_queue:
            outcome = PlanOutcome.failure(job.request.request_id, convert.STATUS_INTERNAL_ERROR,
                                          f'the planner has {self._queue.qsize()} requests '
                                          f'waiting (max_queue); request not queued')
            self._publish(job, outcome)
            return job
        self._queue.put(job)
        return job

    def _awaitable(self, job):
        """
        Return a future of the job's outcome, for a service or action callback to await.

        The callbacks are coroutines on the executor's one thread, so a solve never blocks
        the executor (a blocked executor thread was what made answers on plan_result wait
        behind service callers); the worker sets the result and wakes the executor. A job
        not answered within ``service_timeout`` resolves to an internal error.
        """
        # Done callbacks of a future with an executor run as tasks on that executor: setting
        # the result from the worker thread wakes the executor, and the timer is destroyed on
        # the executor's own thread.
        future = Future(executor=self.executor)
        job.future = future
        timeout = self._config.service_timeout

        def expire():
            if not future.done():
                future.set_result(PlanOutcome.failure(
                    job.request.request_id, convert.STATUS_INTERNAL_ERROR,
                    f'no answer within service_timeout ({timeout} s)'))

        timer = self.create_timer(timeout, expire)
        future.add_done_callback(lambda _: self.destroy_timer(timer))
        return future

    async def _on_compute(self, request, response):
        job = _Job(request.request, 'service')
        future = self._awaitable(job)
        self._submit(job)
        outcome = await future
        # Built here, in the executor thread: message objects take milliseconds, which the
        # worker spends on the next request instead.
        response.result = convert.plan_result_msg(outcome, job.stamp)
        return response

    async def _on_action(self, goal_handle):
        def feedback(iteration, residual):
            goal_handle.publish_feedback(PlanMovement.Feedback(
                iteration=int(iteration), residual=float(residual)))

        job = _Job(goal_handle.request.request, 'action',
                   is_cancelled=lambda: goal_handle.is_cancel_requested, feedback=feedback)
        future = self._awaitable(job)
        self._submit(job)
        outcome = await future
        result = PlanMovement.Result(
            result=convert.plan_result_msg(outcome, job.stamp))
        if outcome.status == convert.STATUS_CANCELLED:
            goal_handle.canceled()
        elif outcome.ok:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return result

    # ------------------------------------------------------------------ the worker
    def _take_requests(self):
        """Queue the topic's requests as they arrive, until the node closes."""
        while not self._stopping.is_set() and self.context.ok():
            for msg in self._requests.wait(None):
                self._submit(_Job(msg, 'topic'))

    def _serve(self):
        while True:
            job = self._queue.get()
            if job is None:
                return
            started = time.perf_counter()
            try:
                outcome = self._answer(job)
            except Exception:  # noqa: B902 - the worker must survive anything a job does
                self.get_logger().error(f'planning failed:\n{traceback.format_exc()}')
                outcome = PlanOutcome.failure(job.request.request_id,
                                              convert.STATUS_INTERNAL_ERROR,
                                              'unexpected planner failure (see its log)')
            outcome = replace(outcome, queue_time=started - job.arrived)
            self._publish(job, outcome)

    def _answer(self, job):
        """Plan one job and return its checked outcome (never raises for a bad request)."""
        request_id = job.request.request_id
        config = self._config
        if job.is_cancelled():
            return PlanOutcome.failure(request_id, convert.STATUS_CANCELLED,
                                       'cancelled before planning started')
        start = time.perf_counter()
        try:
            spec = convert.plan_spec_from_request(job.request, config.defaults,
                                                  start_joints=job.start_joints)
            options = config.solver_options(spec.model, spec.method)
            with warnings.catch_warnings():
                # Non-convergence is the result's status, not a warning on the node's log.
                warnings.simplefilter('ignore', RuntimeWarning)
                result = plan(spec.problem, model=spec.model, **job.plan_options, **options)
            job.result = result
        except RequestError as error:
            return PlanOutcome.failure(request_id, error.status, error.message,
                                       solve_time=time.perf_counter() - start)
        except ValueError as error:
            # The solver rejected what the checks let through (an unknown method, a hand path
            # through a singularity): still the request's fault.
            return PlanOutcome.failure(request_id, convert.STATUS_INVALID_REQUEST, str(error),
                                       solve_time=time.perf_counter() - start)
        outcome = PlanOutcome.from_result(request_id, result,
                                          solve_time=time.perf_counter() - start)
        if job.feedback is not None:
            for k, record in enumerate(getattr(result, 'history', None) or []):
                residual = record.get('max_residual', np.nan)
                if np.isfinite(residual):
                    job.feedback(k, residual)
        if job.is_cancelled():
            return outcome.with_status(convert.STATUS_CANCELLED,
                                       f'cancelled during planning ({outcome.message})')
        # A superposition starts where the ongoing plan is, not at the predicted start.
        superposed = getattr(result, 'takeover', '') == 'superpose'
        return self._check_ends(spec.problem, outcome, check_start=not superposed).checked()

    def _check_ends(self, problem, outcome, check_start=True):
        """Downgrade a success whose hand path misses the requested end points."""
        if not outcome.ok or not outcome.hand.size:
            return outcome
        miss = float(np.linalg.norm(outcome.hand[-1] - problem.hand_goal))
        if check_start:
            miss = max(miss, float(np.linalg.norm(outcome.hand[0] - problem.hand_start)))
        if not miss <= self._config.goal_tolerance:
            return outcome.with_status(
                convert.STATUS_NOT_CONVERGED,
                f'{outcome.message}; but the hand path misses its end points by {miss:.3g} m '
                f'(goal_tolerance {self._config.goal_tolerance:.3g} m)')
        return outcome

    def _publish(self, job, outcome):
        stamp = self._stamp()
        self._result_pub.publish(convert.encode_plan_result(outcome, stamp))
        with self._shown_lock:
            if outcome.ok:
                self._latest_plan = (outcome, stamp)
            latest = self._latest_plan if self._queue.empty() else None
            if latest is not None:
                self._latest_plan = None
        if latest is not None:
            # Only the newest plan of a burst: encoding and sending this trajectory took
            # a tenth of a request's time in the worker, for a topic that keeps one sample.
            plan_, plan_stamp = latest
            self._trajectory_pub.publish(convert.encode_joint_trajectory(
                plan_.t, plan_.q, plan_.qd, plan_.qdd, plan_.z,
                frame_id=plan_.request_id, stamp=plan_stamp))
        job.finish(outcome, stamp)
        if outcome.ok and self._config.markers and outcome.t.size >= 2:
            with self._shown_lock:
                self._to_show = (outcome.hand, outcome.t, outcome.via_times, stamp)

    def _show_latest_plan(self):
        """Publish the markers and hand speed of the latest plan, if not yet shown."""
        with self._shown_lock:
            plan, self._to_show = self._to_show, None
        if plan is None:
            return
        hand, t, via_times, stamp = plan
        self._marker_pub.publish(markers.plan_markers(hand, t, via_times, stamp))
        dt = float(t[1] - t[0])
        self._speed_pub.publish(markers.hand_speed_msg(
            t, hand, f'planned hand speed, m/s, one value every {dt:g} s'))

    def _stamp(self):
        sec, nanosec = self.get_clock().now().seconds_nanoseconds()
        return int(sec), int(nanosec)

    # ------------------------------------------------------------------ shutdown
    def close(self):
        """Stop the worker after the job it is on (queued jobs get no answer)."""
        self._stopping.set()
        self._goals.close()
        while True:
            try:
                job = self._queue.get_nowait()
            except queue.Empty:
                break
            if job is not None:
                job.finish(PlanOutcome.failure(job.request.request_id,
                                               convert.STATUS_INTERNAL_ERROR,
                                               'the planner is shutting down'))
        self._requests.wake()
        self._intake.join(timeout=5.0)
        self._queue.put(None)
        self._worker.join(timeout=5.0)
        if not self._intake.is_alive():
            self._requests.destroy()


def main(argv=None):
    """
    Run the planner node until SIGINT or SIGTERM.

    Parameters
    ----------
    argv : list of str, optional
        Command line (ROS arguments included); default ``sys.argv``.

    Returns
    -------
    int
        0 on a clean stop, 2 on invalid parameters.

    """
    # One executor thread and the worker: the planner's measured answer latency under a
    # four-thread MultiThreadedExecutor was p99 60 ms, max 181 ms, against p99 8 ms, max 13 ms
    # with this one (300 sequential requests at load 9, README "Latency").
    return run_node('planner_node', PlannerNode, argv,
                    executor=SingleThreadedExecutor,
                    stop=lambda node: node.close())


if __name__ == '__main__':
    raise SystemExit(main())
