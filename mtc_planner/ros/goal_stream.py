# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The planner's ``goal`` topic: a stream of targets taken over from the moving arm, never a reset.

On each goal (geometry_msgs/PointStamped, hand position m) the planner

1. takes the hand-over time t_h = arm time now + ``goal.lead`` on the arm's step grid (arm
   time: the latest ``joint_states`` stamp, advanced by the wall time since its receipt when
   ``goal.real_time_arm``);
2. predicts the arm's state X(t_h) = (theta, theta_dot, z) from that measured state under
   the torques it plays until then (:func:`mtc_planner.core.handover.predict_handover`: the
   profile the measurement belongs to and the ones scheduled after it, or the held torque);
3. plans from X(t_h) to the goal with the node's default model and duration (minimum jerk
   with ``goal.min_jerk_strategy``: replan from the state, or superpose on the executing
   minimum-jerk plan, Flash & Henis 1991);
4. publishes the PlanResult (``start_stamp`` = t_h) and the torques on ``torque_profile``
   stamped t_h (frame_id = the goal's id ``goal-<n>``), which the simulator starts exactly at
   t_h, ending the current profile there.

Goals arriving while one is planned are coalesced to the newest: the skipped ones are answered
``STATUS_SUPERSEDED``. A goal that cannot be planned (unreachable, not converged) is answered
with its status and nothing is sent: the current movement goes on. Without an arm (no
``joint_states`` for ``goal.state_timeout``, or nothing subscribed to ``torque_profile``) the
goal is answered ``STATUS_INTERNAL_ERROR``. A plan ready later than t_h - ``goal.transport``
is logged as late (the simulator refuses a start already past); ``rollout_status`` reports
of refused goal profiles are logged and dropped from the prediction.

Everything here runs on the goal thread or in subscription callbacks; the planning itself is
the node's (:meth:`PlannerNode._answer`), so goals are checked like every request.
"""

from dataclasses import replace
import itertools
import threading
import time

from mtc_planner_msgs.msg import PlanRequest, RolloutStatus
import numpy as np
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from mtc_planner.core.arm import Arm
from mtc_planner.core.handover import (
    NS_PER_S,
    ScheduledProfile,
    handover_time,
    plays_after,
    predict_handover,
)
from mtc_planner.ros import convert
from mtc_planner.ros.convert import PlanOutcome

__all__ = ['GoalStream', 'STRATEGIES']

STRATEGIES = ('replan', 'superpose')
# A plan's first torque is set to the predicted one when they differ by less than this (N m,
# round-off of the inverse dynamics); the simulator accepts 1e-6.
_PIN_ATOL = 1e-7
# Goal profiles kept for the prediction (the playing one and the ones scheduled after it).
_KEEP = 8


class _Executing:
    """A goal profile sent to the arm: its schedule and the core plan it came from."""

    __slots__ = ('profile', 'result', 'model')

    def __init__(self, profile, result, model):
        self.profile = profile
        self.result = result
        self.model = model


class GoalStream:
    """
    The goal flow of a :class:`~mtc_planner.ros.planner.PlannerNode`.

    Parameters
    ----------
    node : PlannerNode
        Gives the configuration (``config.goal``), the planning (``_answer``), the answer's
        publication (``_publish``), the profile publisher and the logger.
    job_type : type
        The node's job class (request, source, ...).

    """

    def __init__(self, node, job_type):
        self._node = node
        self._job_type = job_type
        self._ids = itertools.count(1)
        self._cond = threading.Condition()
        self._pending = None      # the newest goal job not yet planned
        self._stopping = False
        self._measured = None     # (JointStateSample, publication time ns, receipt time ns)
        self._executing = []      # _Executing, oldest first
        self._lock = threading.Lock()
        # The arm's state is taken when a goal needs it, from a node no executor spins: the
        # planner spends nothing on the 1 kHz stream between goals.
        self._reader = rclpy.create_node(f'{node.get_name()}_arm_state',
                                         namespace=node.get_namespace(), context=node.context,
                                         start_parameter_services=False)
        self._states = self._reader.create_subscription(
            JointState, 'joint_states', lambda _: None,
            QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE), raw=True)
        # Warmed up on the goal thread: the node serves requests meanwhile.
        self._thread = threading.Thread(target=self._run, name='planner-goals', daemon=True)
        self._thread.start()

    def _warm_up(self):
        """
        Plan a goal from a moving state once with each model and strategy.

        The first such plan of a process costs up to a few hundred milliseconds more (imports,
        first calls); paid here, it does not make the first goal late.
        """
        ongoing = None
        # The simulator's default posture, the further joints straight.
        n = self._node.config.defaults.params.n
        q0 = [0.5, 1.7] + [0.0] * (n - 2)
        # Minimum jerk plans two-link arms only (inverse kinematics).
        models = (('min-torque-change', ''), ('min-jerk', 'replan'),
                  ('min-jerk', 'superpose'))[:3 if n == 2 else 1]
        for model, takeover in models:
            request = PlanRequest(request_id='warm-up', model=model, duration=0.5)
            request.goal.x, request.goal.y = -0.1, 0.32
            request.start_state.position = q0
            request.start_state.velocity = [0.3, -0.2] + [0.0] * (n - 2)
            job = self._job_type(request, 'goal')
            if takeover == 'superpose' and ongoing is not None:
                job.plan_options = {'min_jerk_takeover': 'superpose', 'ongoing': ongoing,
                                    'ongoing_time': 0.1}
            elif takeover:
                job.plan_options = {'min_jerk_takeover': takeover}
            self._node._answer(job)
            ongoing = job.result if model == 'min-jerk' else None
        # The prediction's compiled plant (loaded from numba's cache on first use).
        predict_handover(self._arm(self._node.config),
                         np.r_[q0, 0.3, -0.2, np.zeros(2 * n - 2)], 0, 20 * NS_PER_S // 1000)

    # ------------------------------------------------------------------ callbacks
    def on_goal(self, msg):
        """Queue a goal, superseding one that waits (``goal`` callback)."""
        request = PlanRequest(request_id=f'goal-{next(self._ids)}')
        request.goal.x, request.goal.y = msg.point.x, msg.point.y
        job = self._job_type(request, 'goal')
        with self._cond:
            skipped, self._pending = self._pending, job
            self._cond.notify()
        if skipped is not None:
            rid = skipped.request.request_id
            self._node.get_logger().info(
                f'{rid} superseded by {request.request_id} before it was planned (goals '
                'arriving faster than plans complete are coalesced to the newest)')
            self._node._publish(skipped, PlanOutcome.failure(
                rid, convert.STATUS_SUPERSEDED,
                f'superseded by {request.request_id} before it was planned'))

    def _take_state(self):
        """Take the newest ``joint_states`` sample, if one came since the last take."""
        sub = self._states
        taken = None
        with sub.handle:
            while True:
                got = sub.handle.take_message(sub.msg_type, True)
                if got is None:
                    break
                taken = got
        if taken is None:
            return
        data, info = taken
        try:
            sample = convert.decode_joint_state(data)
        except ValueError:
            return
        n = self._node.config.defaults.params.n
        if sample.position.size == n and sample.velocity.size == n and \
                sample.effort.size == n:
            now = time.time_ns()
            self._measured = (sample, int(info.get('source_timestamp') or now),
                              int(info.get('received_timestamp') or now))

    def on_rollout_status(self, msg):
        """Log refused goal profiles and forget them (``rollout_status`` callback)."""
        with self._lock:
            mine = [e for e in self._executing if e.profile.profile_id == msg.rollout_id]
        if not mine:
            return
        refused = msg.status == RolloutStatus.STATUS_REJECTED
        unplayed = msg.status == RolloutStatus.STATUS_PREEMPTED and msg.samples == 0
        if refused:
            self._node.get_logger().error(
                f'{msg.rollout_id}: the simulator refused its torque profile: {msg.message}; '
                'the arm goes on with its previous movement')
        if refused or unplayed:
            with self._lock:
                self._executing = [e for e in self._executing if e not in mine]

    def close(self):
        """Stop the goal thread after the goal it is on."""
        with self._cond:
            self._stopping = True
            self._cond.notify()
        self._thread.join(timeout=5.0)
        self._reader.destroy_node()

    # ------------------------------------------------------------------ the goal thread
    def _run(self):
        started = time.perf_counter()
        try:
            self._warm_up()
        except Exception as error:  # noqa: B902 - a failed warm-up costs time, not goals
            self._node.get_logger().warn(f'goal stream warm-up failed: {error!r}')
        self._node.get_logger().info(
            f'goal stream ready in {time.perf_counter() - started:.2f} s')
        while True:
            with self._cond:
                while self._pending is None and not self._stopping:
                    self._cond.wait()
                if self._stopping:
                    return
                job, self._pending = self._pending, None
            try:
                self._serve(job)
            except Exception as error:  # noqa: B902 - the goal thread must survive a goal
                self._node.get_logger().error(f'{job.request.request_id} failed: {error!r}')
                self._node._publish(job, PlanOutcome.failure(
                    job.request.request_id, convert.STATUS_INTERNAL_ERROR,
                    'unexpected planner failure (see its log)'))

    def arm_time_ns(self, measured=None):
        """
        Return the estimated arm time now, ns, or None without a measurement.

        In real time the simulator publishes each sample at its wall time, so the arm's time
        is the sample's stamp plus the system time elapsed since its publication (the DDS
        source timestamp): no transport delay enters.
        """
        measured = measured or self._measured
        if measured is None:
            return None
        sample, published, _ = measured
        if not self._node.config.goal.real_time_arm:
            return sample.stamp_ns
        return sample.stamp_ns + max(0, time.time_ns() - published)

    def _no_arm(self):
        """Return why the goal cannot go to an arm now, or ''."""
        cfg = self._node.config.goal
        self._take_state()
        measured = self._measured
        if measured is None:
            return 'no joint_states received from the arm yet'
        age = (time.time_ns() - measured[2]) / NS_PER_S
        if age > cfg.state_timeout:
            return (f'no joint_states from the arm for {age:.2f} s (goal.state_timeout '
                    f'{cfg.state_timeout:g} s)')
        if self._node._profile_pub.get_subscription_count() == 0:
            return 'nothing subscribes to torque_profile'
        return ''

    def _serve(self, job):
        node, log = self._node, self._node.get_logger()
        rid = job.request.request_id
        cfg = node.config
        down = self._no_arm()
        if down:
            log.error(f'{rid}: {down}: is the simulator running? The goal is not planned')
            node._publish(job, PlanOutcome.failure(
                rid, convert.STATUS_INTERNAL_ERROR, f'no arm to move: {down}'))
            return
        outcome, hand_over, margin, frame = self._plan(job, cfg)
        if outcome.ok and margin < cfg.goal.transport:
            # Once: a solve slowed down by the machine should not cost the goal.
            log.warn(f'{rid}: plan late ({margin * 1e3:.1f} ms before its hand-over); '
                     'replanning once from a later hand-over')
            outcome, hand_over, margin, frame = self._plan(job, cfg)
        t_h = hand_over.time_ns
        if not outcome.ok:
            log.warn(f'{rid} not planned ({convert.STATUS_NAMES.get(outcome.status)}: '
                     f'{outcome.message}); the arm goes on with its current movement')
            node._publish(job, outcome)
            return
        if margin < cfg.goal.transport:
            log.warn(f'{rid}: plan late: ready {margin * 1e3:.1f} ms before its hand-over at '
                     f't = {t_h / NS_PER_S:.6f} s, less than goal.transport '
                     f'({cfg.goal.transport * 1e3:g} ms); the simulator refuses a start '
                     f'already past: raise goal.lead (now {cfg.goal.lead * 1e3:g} ms)')
        profile = ScheduledProfile(t_h, outcome.t, outcome.z, rid)
        with self._lock:
            # A profile replaces those scheduled from its start on, as in the simulator.
            self._executing = [e for e in self._executing
                               if e.profile.start_ns < t_h][-_KEEP:] + \
                [_Executing(profile, job.result, outcome.model)]
        # The arm's profile first (its lead is running), then the log line, then the result:
        # whoever holds the result can find the line in the log.
        node._profile_pub.publish(convert.encode_joint_trajectory(
            outcome.t, outcome.q, outcome.qd, outcome.qdd, outcome.z, frame_id=rid,
            stamp=outcome.start_stamp))
        takeover = job.plan_options.get('min_jerk_takeover', '') \
            if outcome.model == 'min-jerk' else ''
        log.info(f'{rid}: hand-over at t = {t_h / NS_PER_S:.6f} s '
                 f'({hand_over.horizon * 1e3:.1f} ms after the state measured'
                 f'{" in " + repr(frame) if frame else ""}), '
                 f'{outcome.model}{" " + takeover if takeover else ""}, plan ready '
                 f'{margin * 1e3:.1f} ms before it; sent {outcome.t.size} torque samples '
                 f'({outcome.t[-1]:.3f} s)')
        node._publish(job, outcome)

    def _plan(self, job, cfg):
        """
        Pick the hand-over, predict the state there and plan.

        Returns (outcome, hand-over, s from the plan's completion to the hand-over, frame id
        of the measured state).
        """
        log = self._node.get_logger()
        self._take_state()
        sample = self._measured[0]
        now_ns = self.arm_time_ns()
        dt = cfg.defaults.sample_period
        t_h = handover_time(sample.stamp_ns, now_ns, cfg.goal.lead, dt)
        x_m = np.concatenate([sample.position, sample.velocity, sample.effort])
        with self._lock:
            executing = list(self._executing)
        # What the arm plays from the measurement on: the profile it belongs to, then those
        # scheduled from its time on (one starting at that very sample included).
        relevant = [e for e in executing
                    if plays_after(e.profile, sample.frame_id, sample.stamp_ns)]
        arm = self._arm(cfg)
        try:
            hand_over = predict_handover(arm, x_m, sample.stamp_ns, t_h,
                                         [e.profile for e in relevant], dt=dt)
        except ValueError as error:
            log.warn(f'{job.request.request_id}: the goal profiles do not describe the arm '
                     f'({error}); predicting it with its measured torque held')
            relevant = []
            hand_over = predict_handover(arm, x_m, sample.stamp_ns, t_h, dt=dt)
        state = hand_over.state
        request = job.request
        request.model = cfg.defaults.model
        n = arm.n
        request.start_state.position = state[:n].tolist()
        request.start_state.velocity = state[n:2 * n].tolist()
        request.start_state.effort = state[2 * n:].tolist()
        playing = next((e for e in relevant if e.profile.profile_id == hand_over.playing),
                       None)
        job.plan_options = self._takeover(cfg, playing, t_h)
        if job.plan_options.get('min_jerk_takeover') == 'superpose':
            # Flash & Henis: the hand goes on along the ongoing plan, so the movement starts
            # from that plan's posture and velocity at t_h (the torque is the arm's, exactly
            # the plan's there).
            ongoing, t_s = playing.result, job.plan_options['ongoing_time']
            request.start_state.position, request.start_state.velocity = (
                [float(np.interp(t_s, ongoing.t, column)) for column in values.T]
                for values in (ongoing.joint_positions, ongoing.joint_velocities))
        outcome = self._node._answer(job)
        if outcome.ok:
            outcome = self._pinned(outcome, state[2 * n:])
        outcome = replace(outcome, start_stamp=divmod(t_h, NS_PER_S))
        return outcome, hand_over, (t_h - self.arm_time_ns()) / NS_PER_S, sample.frame_id

    def _arm(self, cfg):
        """Return the planning arm of a goal (the node's arm parameters, free plane)."""
        return Arm(cfg.defaults.params)

    def _takeover(self, cfg, playing, t_h):
        """Return the plan options of the minimum-jerk strategy for a goal."""
        if cfg.defaults.model != 'min-jerk':
            return {}
        if cfg.goal.min_jerk_strategy == 'superpose' and playing is not None and \
                playing.model == 'min-jerk' and playing.result is not None:
            return {'min_jerk_takeover': 'superpose', 'ongoing': playing.result,
                    'ongoing_time': (t_h - playing.profile.start_ns) / NS_PER_S}
        return {'min_jerk_takeover': 'replan'}

    @staticmethod
    def _pinned(outcome, z0):
        """Return the outcome with its first torque the arm's, if they agree to round-off."""
        if outcome.z.shape[0] and np.all(np.abs(outcome.z[0] - z0) <= _PIN_ATOL):
            z = np.array(outcome.z)
            z[0] = z0
            return replace(outcome, z=z)
        return outcome
