# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
``planner_node``: plan arm movements on request, with either model, in order, never dropping one.

Interface (names relative to the node's namespace, so namespaces and remaps apply):

- subscribes ``plan_request`` (mtc_planner_msgs/PlanRequest, reliable, depth 1000) and
  publishes every answer on ``plan_result`` (mtc_planner_msgs/PlanResult, reliable, depth
  ``qos.result_depth``), whatever the request came by;
- publishes the latest successful plan on ``planned_trajectory`` (trajectory_msgs/
  JointTrajectory: joints shoulder, elbow; positions rad, velocities rad/s, accelerations
  rad/s^2, effort = planned torque z N m; reliable, transient local, depth 1; the header's
  frame_id is the request id);
- serves ``compute_plan`` (mtc_planner_msgs/ComputePlan) and the ``plan_movement`` action
  (mtc_planner_msgs/PlanMovement: feedback with the solver's iterations and residuals, and
  cancellation);
- subscribes ``goal`` (geometry_msgs/PointStamped, hand position m, z ignored): plans from
  the arm's current posture (latest ``joint_states``) with the default model and duration,
  publishes the plan, resets the simulator to the plan's initial state (service ``reset``,
  mtc_planner_msgs/ResetArm) and sends the planned torques to it on ``torque_profile``
  (JointTrajectory, frame_id = the request id ``goal-<n>``), which the simulator plays;
- with ``markers.enabled``, publishes for the latest successful plan ``plan_markers``
  (visualization_msgs/MarkerArray, frame ``shoulder``, namespaces ``planned_path`` and
  ``plan_points``: start, goal and via points; :mod:`mtc_planner.ros.markers`) and
  ``planned_hand_speed`` (std_msgs/Float64MultiArray, m/s, one value a sample), both
  reliable, transient local, depth 1, after the answer is out.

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
import itertools
import queue
import threading
import time
import traceback
import warnings

from geometry_msgs.msg import PointStamped
from mtc_planner_msgs.action import PlanMovement
from mtc_planner_msgs.msg import PlanRequest, PlanResult
from mtc_planner_msgs.srv import ComputePlan, ResetArm
import numpy as np
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from rclpy.qos_overriding_options import QoSOverridingOptions
from rclpy.task import Future
from sensor_msgs.msg import JointState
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
              'with an internal error instead of being queued', low=1, high=10_000_000),
    ParamSpec('service_timeout', 60.0, 'longest wait of a service or action caller for its '
              'answer, s', low=0.1, high=3600.0),
    ParamSpec('simulator_timeout', 2.0, 'longest wait for the simulator\'s reset service '
              '(goal topic), s', low=0.01, high=60.0),
    ParamSpec('qos.result_depth', 1000, 'history depth of plan_result (reliable): answers a '
              'slow subscriber may fall behind by without losing one', low=1, high=1_000_000,
              read_only=True),
    ParamSpec('markers.enabled', True, 'publish plan_markers and planned_hand_speed for '
              'every successful plan (about 1 ms of the worker\'s time a plan)'),
    *arm_specs('arm', 'planning model'),
]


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
    simulator_timeout : float
    result_depth : int

    """

    defaults: PlannerDefaults
    tol: float
    maxiter: int
    goal_tolerance: float
    max_queue: int
    service_timeout: float
    simulator_timeout: float
    result_depth: int
    markers: bool = True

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
        simulator_timeout=float(vals['simulator_timeout']),
        result_depth=int(vals['qos.result_depth']), markers=bool(vals['markers.enabled']))


class _Job:
    """One request waiting for, or holding, its answer."""

    __slots__ = ('request', 'source', 'start_joints', 'is_cancelled', 'feedback', 'done',
                 'outcome', 'stamp', 'execute', 'arrived', 'future')

    def __init__(self, request, source, start_joints=None, is_cancelled=None, feedback=None,
                 execute=False):
        self.request = request
        self.source = source
        self.start_joints = start_joints
        self.is_cancelled = is_cancelled or (lambda: False)
        self.feedback = feedback
        self.execute = execute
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
        self._goal_ids = itertools.count(1)
        self._joint_state = None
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
        self._reset_client = self.create_client(ResetArm, 'reset')
        self._worker = threading.Thread(target=self._serve, name='planner-worker', daemon=True)
        self._worker.start()
        self.create_subscription(
            PlanRequest, 'plan_request', self._on_request,
            QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        self.create_subscription(PointStamped, 'goal', self._on_goal, 10)
        self.create_subscription(JointState, 'joint_states',
                                 self._on_joint_state, qos_profile_sensor_data)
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

    def _on_request(self, msg):
        self._submit(_Job(msg, 'topic'))

    def _on_joint_state(self, msg):
        self._joint_state = msg

    def _on_goal(self, msg):
        posture = self._current_posture()
        request = PlanRequest(request_id=f'goal-{next(self._goal_ids)}')
        request.goal.x, request.goal.y = msg.point.x, msg.point.y
        # The goal's inverse kinematics keeps the elbow on the side the arm is on.
        if posture is not None and posture[1] < 0.0:
            request.elbow = 'negative'
        self._submit(_Job(request, 'goal', start_joints=posture, execute=True))

    def _current_posture(self):
        """Return the latest joint angles (rad, shoulder and elbow), or None."""
        msg = self._joint_state
        if msg is None:
            return None
        try:
            q, _, _ = convert.joint_state_arrays(msg)
        except ValueError as error:
            self.get_logger().warn(f'ignoring joint_states: {error}')
            return None
        return q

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
            if job.execute and outcome.ok and not self._stopping.is_set():
                self._execute(outcome)

    def _answer(self, job):
        """Plan one job and return its checked outcome (never raises for a bad request)."""
        request_id = job.request.request_id
        config = self._config
        if job.is_cancelled():
            return PlanOutcome.failure(request_id, convert.STATUS_CANCELLED,
                                       'cancelled before planning started')
        if job.source == 'goal' and job.start_joints is None:
            return PlanOutcome.failure(
                request_id, convert.STATUS_INVALID_REQUEST,
                'start: the arm\'s current posture is unknown (no valid joint_states received '
                'yet), so a goal cannot be planned from it')
        start = time.perf_counter()
        try:
            spec = convert.plan_spec_from_request(job.request, config.defaults,
                                                  start_joints=job.start_joints)
            options = config.solver_options(spec.model, spec.method)
            with warnings.catch_warnings():
                # Non-convergence is the result's status, not a warning on the node's log.
                warnings.simplefilter('ignore', RuntimeWarning)
                result = plan(spec.problem, model=spec.model, **options)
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
        return self._check_ends(spec.problem, outcome).checked()

    def _check_ends(self, problem, outcome):
        """Downgrade a success whose hand path misses the requested end points."""
        if not outcome.ok or not outcome.hand.size:
            return outcome
        miss = max(float(np.linalg.norm(outcome.hand[0] - problem.hand_start)),
                   float(np.linalg.norm(outcome.hand[-1] - problem.hand_goal)))
        if not miss <= self._config.goal_tolerance:
            return outcome.with_status(
                convert.STATUS_NOT_CONVERGED,
                f'{outcome.message}; but the hand path misses its end points by {miss:.3g} m '
                f'(goal_tolerance {self._config.goal_tolerance:.3g} m)')
        return outcome

    def _publish(self, job, outcome):
        stamp = self._stamp()
        self._result_pub.publish(convert.encode_plan_result(outcome, stamp))
        if outcome.ok:
            self._trajectory_pub.publish(convert.encode_joint_trajectory(
                outcome.t, outcome.q, outcome.qd, outcome.qdd, outcome.z,
                frame_id=outcome.request_id, stamp=stamp))
        job.finish(outcome, stamp)
        if outcome.ok and self._config.markers and outcome.t.size >= 2:
            self._marker_pub.publish(markers.plan_markers(outcome.hand, outcome.t,
                                                          outcome.via_times, stamp))
            dt = float(outcome.t[1] - outcome.t[0])
            self._speed_pub.publish(markers.hand_speed_msg(
                outcome.t, outcome.hand, f'planned hand speed, m/s, one value every {dt:g} s'))

    def _stamp(self):
        sec, nanosec = self.get_clock().now().seconds_nanoseconds()
        return int(sec), int(nanosec)

    def _execute(self, outcome):
        """Reset the simulator to the plan's initial state and send it the planned torques."""
        log = self.get_logger()
        timeout = self._config.simulator_timeout
        if not self._reset_client.wait_for_service(timeout_sec=timeout):
            log.error(f'goal {outcome.request_id}: no simulator reset service within '
                      f'{timeout} s; the plan is not executed')
            return
        request = ResetArm.Request(
            position=outcome.q[0].tolist(), velocity=[0.0, 0.0], effort=outcome.z[0].tolist())
        done = threading.Event()
        future = self._reset_client.call_async(request)
        future.add_done_callback(lambda _: done.set())
        if not done.wait(timeout) or future.result() is None:
            log.error(f'goal {outcome.request_id}: the simulator did not answer the reset '
                      f'within {timeout} s; the plan is not executed')
            return
        if not future.result().success:
            log.error(f'goal {outcome.request_id}: the simulator refused the reset: '
                      f'{future.result().message}')
            return
        if self._profile_pub.get_subscription_count() == 0:
            log.error(f'goal {outcome.request_id}: nothing subscribes to torque_profile; the '
                      'plan is not executed')
            return
        self._profile_pub.publish(convert.encode_joint_trajectory(
            outcome.t, outcome.q, outcome.qd, outcome.qdd, outcome.z,
            frame_id=outcome.request_id, stamp=self._stamp()))
        log.info(f'goal {outcome.request_id}: sent {outcome.t.size} torque samples '
                 f'({outcome.t[-1]:.3f} s) to the simulator')

    # ------------------------------------------------------------------ shutdown
    def close(self):
        """Stop the worker after the job it is on (queued jobs get no answer)."""
        self._stopping.set()
        while True:
            try:
                job = self._queue.get_nowait()
            except queue.Empty:
                break
            if job is not None:
                job.finish(PlanOutcome.failure(job.request.request_id,
                                               convert.STATUS_INTERNAL_ERROR,
                                               'the planner is shutting down'))
        self._queue.put(None)
        self._worker.join(timeout=5.0)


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
