# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
``arm_sim_node``: the simulated n-link arm, a lifecycle node over :mod:`mtc_planner.core.plant`.

The arm (Uno et al. 1989 eq. 3.1 with its own spring, gravity and payload parameters, which
may differ from the planner's on purpose) is integrated by the core plant's fixed-step RK4 at
``rate`` Hz, with its guards (torque, joint angle and velocity limits, NaN and divergence).

Interface (names relative to the node's namespace):

- publishes ``joint_states`` (sensor_msgs/JointState: position rad, velocity rad/s, effort =
  actuator torque z N m), ``hand_position`` (geometry_msgs/PointStamped, m) and ``/clock``
  (rosgraph_msgs/Clock) at every integration step (as fast as possible, hand_position and
  /clock every ``fast.aux_every`` steps, and joint_states every ``fast.joint_states_every``
  steps of a rollout, 1 by default), stamped with simulation time; the
  header.frame_id of joint_states and hand_position is the id of the rollout being played
  (empty otherwise);
- subscribes ``torque_profile`` (trajectory_msgs/JointTrajectory): a whole feed-forward
  torque profile, the points' effort giving z(t) at their time_from_start (the arm's joints
  by name, or unnamed in the order of ``joint_states``), with z interpolated linearly onto
  the step grid. The header's frame_id is the *rollout id*; its stamp says when the profile starts:

  * zero: on arrival, from the arm's state then (usually just set by ``reset``: the
    learning controller's rollouts);
  * non-zero: at that simulation time (the hand-over). The simulator keeps playing the
    current profile, or holds the idle arm (as fast as possible too: it integrates the idle
    arm up to the stamp at once), exactly up to the stamp, ends the current profile there
    with ``STATUS_PREEMPTED`` (its executed_trajectory up to the hand-over) and plays the new
    one from the state reached, with no gap. A profile scheduled later replaces those
    scheduled from its start on (they end ``STATUS_PREEMPTED`` with no sample). A start
    already past by more than one step is refused at once with ``STATUS_REJECTED``, and the
    current movement continues.

  Either way the first torque must equal the arm's torque at the start (within 1e-6 N m),
  since z is a state, otherwise the profile is refused (``STATUS_REJECTED``, the current
  movement continues), as are malformed profiles and profiles for a halted arm;
- subscribes ``torque_command`` (sensor_msgs/JointState, effort only): a streamed torque
  setpoint, reached by a linear ramp over one step and then held;
- serves ``reset`` (mtc_planner_msgs/ResetArm): sets (theta, theta_dot, z); empty arrays keep
  that part of the state;
- publishes ``executed_trajectory`` (JointTrajectory: the states the rollout went through,
  positions, velocities and effort at every step, time from the rollout's start, header
  stamp = the simulation time of its start, frame_id = rollout id) and then
  ``rollout_status`` (mtc_planner_msgs/RolloutStatus) when a profile ends: done, aborted by
  a guard (the states are published up to the last valid one; the arm then stays halted
  there until a reset) or preempted by a reset, a setpoint or a newer profile;
- publishes ``robot_description`` (std_msgs/String, reliable, transient local, depth 1, as
  robot_state_publisher does): the URDF of the simulated arm with its limits
  (:func:`robot_description`, :mod:`mtc_planner.core.urdf`), once at configure; the joint
  names of joint_states are its joints;
- publishes ``arm_markers`` (visualization_msgs/MarkerArray, frame ``shoulder``): the arm as a
  stick figure (namespace ``arm``) up to ``markers.rate`` times a second of wall time, from
  the simulation thread right after the block it draws from (the block's last sample that
  went out on both joint_states and hand_position, with its stamp), and the hand
  path of each rollout as it ends (``executed_path``); with it ``executed_hand_speed``
  (std_msgs/Float64MultiArray, m/s, one value a step of the rollout). ``markers.rate`` 0 turns
  all three off. Namespaces and lifetimes: :mod:`mtc_planner.ros.markers`.

The protocol for a learning controller: call ``reset``, publish a profile with a fresh
rollout id, then read either the ``joint_states`` whose header.frame_id is that id (one per
step, the first at the initial state, or every ``fast.joint_states_every``-th; empty
frame_id when no rollout plays) or, robust to
any message loss, the single ``executed_trajectory`` with that id; ``rollout_status`` with the
id says how it ended and how many joint_states it published.

Timing (parameter ``real_time``): in real time the arm is integrated continuously and every
sample is published at its wall time. Otherwise the simulation runs only when commanded, as
fast as it can: a profile is played at once, each setpoint advances the arm by one step, and
an idle arm is re-published ``idle_publish_rate`` times a second with its unchanged stamp.
Samples are integrated in blocks of ``block_steps`` steps (as fast as possible,
``fast.block_steps``) and serialised in bulk
(:class:`~mtc_planner.ros.convert.JointStateEncoder`), so publishing costs one raw publish
of bytes per message.

Speed as fast as possible (1 kHz, measured by ``bench/ros_bench.py:simulator_speed`` on two
shared cores): the plant and the serialisation cost about 2 us a step, but one joint_states
publish to a matched reliable subscriber in another process costs 10 to 40 us in Fast DDS
(2 to 5 us with none), so publishing every step caps the node near 30 to 50 times real
time. ``fast.joint_states_every`` = k > 1 publishes only every k-th sample of a rollout
(from its first, and always its last), which lifts it beyond 100 times real time; the
rollout's full-resolution record is its ``executed_trajectory``, and ``rollout_status``
counts the samples actually published. No subscriber keeps up with the every-step stream
as fast as possible anyway (a Python subscriber receives a few per cent of it); consumers
that need every state should read ``executed_trajectory`` (the learning controller's
``measurement: executed_trajectory``). In real time every sample is published.

Noise (parameters ``noise.*``, off by default, seeded by ``noise.seed``;
:mod:`mtc_planner.core.noise`): sensor noise on the published (and recorded) joint angles and
velocities, motor noise on the applied torque (signal-dependent, after Harris & Wolpert 1998,
plus a floor) and a command delay in steps. ``joint_states`` and ``executed_trajectory``
carry the noisy measurement, their ``effort`` the torque actually applied; the arm's own
state stays true.

Links: the ``arm.*`` parameters set the number of links n (any n >= 2, every array of the
same length); ``initial_position`` and ``limits.position_lower``/``upper`` then have n entries
too, and the joints are named shoulder, elbow, wrist, joint4, ...
(:func:`mtc_planner.core.arm.joint_names`) in ``joint_states``, ``executed_trajectory`` and
``robot_description``. Profiles, setpoints and resets of another number of joints are refused
naming the field (a status or a log line), and the simulator goes on.

Lifecycle: ``on_configure`` reads the parameters and creates the publishers, subscriptions and
the service; ``on_activate`` starts the simulation thread; ``on_deactivate`` stops it;
``on_cleanup`` destroys what configure created. With ``autostart`` (default) the node
configures and activates itself at start.
"""

from dataclasses import dataclass
import math
import queue
import threading
import time

from geometry_msgs.msg import PointStamped
from mtc_planner_msgs.msg import RolloutStatus
from mtc_planner_msgs.srv import ResetArm
import numpy as np
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from mtc_planner.core.arm import Arm, ArmParams
from mtc_planner.core.forces import Spring
from mtc_planner.core.noise import NoiseConfig, NoiseModel, TorqueChannel
from mtc_planner.core.plant import PlantLimits, simulate, warmup
from mtc_planner.core.urdf import arm_urdf
from mtc_planner.ros import convert, markers
from mtc_planner.ros.params import (
    ParamSpec,
    arm_params_from,
    arm_specs,
    declare,
    install_validation,
    values,
)
from mtc_planner.ros.runner import autostart_lifecycle, run_node

__all__ = ['SimConfig', 'ArmSimNode', 'PARAMETERS', 'config_from_values', 'main',
           'robot_description']

NODE_NAME = 'arm_sim'
# A profile's first torque may differ from the arm's by this much (N m, solver round-off); the
# arm's torque is then set to it.
PROFILE_TORQUE_ATOL = 1e-6
_NS_PER_S = 1_000_000_000
# Real time: a simulation this far behind the wall clock (s) restarts its pacing instead of
# publishing a burst to catch up.
_MAX_LAG = 0.1

PARAMETERS = [
    ParamSpec('rate', 1000.0, 'integration and publishing rate, Hz (RK4 step 1/rate)',
              low=1.0, high=100_000.0),
    ParamSpec('real_time', True, 'run in real time (true) or as fast as possible when '
              'commanded (false)'),
    ParamSpec('block_steps', 20, 'real time: steps integrated and serialised together, '
              'also the lag of a command, in steps', low=1, high=100_000),
    ParamSpec('fast.block_steps', 200, 'as fast as possible: steps integrated and serialised '
              'together (a command waits for the block in progress)', low=1, high=100_000),
    ParamSpec('fast.joint_states_every', 1, 'as fast as possible: publish joint_states for '
              'every k-th sample of a rollout only (its first and last always; its '
              'executed_trajectory has every step); in real time every step',
              low=1, high=100_000),
    ParamSpec('fast.aux_every', 20, 'as fast as possible: publish hand_position and /clock '
              'for every k-th step only (joint_states always every step); in real time both '
              'go out every step', low=1, high=100_000),
    ParamSpec('idle_publish_rate', 20.0, 'as fast as possible: rate of re-publishing an idle '
              'arm\'s state, Hz', low=0.1, high=1000.0),
    ParamSpec('initial_position', [0.5, 1.7], 'joint angles at start, rad, one per link (the '
              'arm starts at rest with its holding torque)', low=-2 * math.pi, high=2 * math.pi),
    ParamSpec('gravity', [0.0, 0.0], 'gravity in the arm\'s plane, m/s^2 (Uno Fig. 7: 0 9.81)',
              low=-100.0, high=100.0),
    ParamSpec('payload_mass', 0.0, 'point mass held in the hand, kg', low=0.0, high=100.0),
    ParamSpec('spring.stiffness', 0.0, 'hand spring stiffness k, N/m (0: none)',
              low=0.0, high=1e5),
    ParamSpec('spring.anchor', [0.0, 0.0], 'fixed end of the hand spring, m',
              low=-10.0, high=10.0),
    ParamSpec('limits.torque', 100.0, 'largest allowed |z_i|, N m', low=1e-6, high=1e6),
    ParamSpec('limits.velocity', 50.0, 'largest allowed |theta_dot_i|, rad/s',
              low=1e-6, high=1e6),
    ParamSpec('limits.position_lower', [-2 * math.pi, -math.pi], 'smallest allowed joint '
              'angles, rad, one per link', low=-1e3, high=1e3),
    ParamSpec('limits.position_upper', [2 * math.pi, math.pi], 'largest allowed joint '
              'angles, rad, one per link', low=-1e3, high=1e3),
    ParamSpec('markers.rate', 30.0, 'arm_markers: stick figures a second of wall time, Hz; '
              '0 turns the figure, the executed path and executed_hand_speed off',
              low=0.0, high=1000.0),
    ParamSpec('markers.fast_figures', False, 'as fast as possible: publish the stick figure '
              'too (a rollout then lasts milliseconds of wall time; its executed path is '
              'published either way)'),
    ParamSpec('qos.depth', 1000, 'history depth of joint_states, hand_position and clock '
              '(reliable)', low=1, high=1_000_000, read_only=True),
    ParamSpec('autostart', True, 'configure and activate at start', read_only=True),
    ParamSpec('noise.position', 0.0, 'sensor noise: standard deviation of the measured joint '
              'angles (joint_states.position), rad', low=0.0, high=1.0),
    ParamSpec('noise.velocity', 0.0, 'sensor noise: standard deviation of the measured joint '
              'velocities (joint_states.velocity), rad/s', low=0.0, high=100.0),
    ParamSpec('noise.torque_fraction', 0.0, 'motor noise: standard deviation of the applied '
              'torque per unit |z| (Harris & Wolpert 1998), 1', low=0.0, high=10.0),
    ParamSpec('noise.torque_floor', 0.0, 'motor noise: constant standard deviation of the '
              'applied torque, N m', low=0.0, high=100.0),
    ParamSpec('noise.delay_steps', 0, 'command delay: a torque is applied this many steps '
              'after it is commanded, steps', low=0, high=100_000),
    ParamSpec('noise.seed', 0, 'seed of the noise generator (np.random.default_rng), reset at '
              'every configure', low=0, high=2 ** 31 - 1),
    *arm_specs('arm', 'simulated plant'),
]


@dataclass(frozen=True)
class SimConfig:
    """
    The simulator's parameters, checked (see :data:`PARAMETERS` for units).

    Attributes
    ----------
    dt_ns : int
        Integration step, ns.
    real_time : bool
    block_steps : int
        Steps a block: ``block_steps`` in real time, ``fast.block_steps`` otherwise.
    joint_states_every : int
        As fast as possible: joint_states go out for every k-th sample of a rollout (and its
        last).
    aux_every : int
        As fast as possible: hand_position and /clock go out every `aux_every` steps.
    idle_period : float
        s.
    arm : Arm
        The plant.
    x0 : ndarray, shape (3n,)
        Initial state (theta rad, theta_dot rad/s, z N m) of the n-link arm.
    limits : PlantLimits
    depth : int
    autostart : bool
    noise : NoiseModel
        Sensor noise, motor noise and command delay (:mod:`mtc_planner.core.noise`).
    noise_seed : int
    marker_rate : float
        Hz; 0: no markers.
    fast_figures : bool
        As fast as possible: stick figures too.

    """

    dt_ns: int
    real_time: bool
    block_steps: int
    joint_states_every: int
    aux_every: int
    idle_period: float
    arm: Arm
    x0: np.ndarray
    limits: PlantLimits
    depth: int
    autostart: bool
    noise: NoiseModel = NoiseConfig().resolved(2)
    noise_seed: int = 0
    marker_rate: float = 0.0
    fast_figures: bool = False

    @property
    def dt(self):
        """Integration step, s."""
        return self.dt_ns / _NS_PER_S


def _pair(vals, name, n=2, what=''):
    value = [float(v) for v in vals[name]]
    if len(value) != n:
        raise ValueError(f'{name} must have {n} entries{what}, got {len(value)}')
    return np.array(value)


def _per_joint(vals, name, n):
    """Return a per-joint parameter (n,), or raise ValueError naming it."""
    return _pair(vals, name, n, f' (one per joint: {", ".join(convert.joint_names(n))}, as '
                 'the arm.* arrays)')


def _parts(n):
    """Return the slices of theta, theta_dot and z in a state row (3n,)."""
    return slice(0, n), slice(n, 2 * n), slice(2 * n, 3 * n)


def config_from_values(vals):
    """
    Build a :class:`SimConfig` from parameter values.

    Raises
    ------
    ValueError
        Naming the parameter.

    """
    params: ArmParams = arm_params_from(vals, 'arm')
    stiffness = float(vals['spring.stiffness'])
    spring = Spring(stiffness, _pair(vals, 'spring.anchor')) if stiffness > 0 else None
    arm = Arm(params, gravity=_pair(vals, 'gravity'),
              payload_mass=float(vals['payload_mass']), hand_force=spring)
    n = params.n
    lower = _per_joint(vals, 'limits.position_lower', n)
    upper = _per_joint(vals, 'limits.position_upper', n)
    if np.any(lower >= upper):
        raise ValueError(f'limits.position_lower {lower.tolist()} must be below '
                         f'limits.position_upper {upper.tolist()}')
    limits = PlantLimits(torque=float(vals['limits.torque']),
                         velocity=float(vals['limits.velocity']),
                         position_lower=lower, position_upper=upper)
    q0 = _per_joint(vals, 'initial_position', n)
    if np.any(q0 < lower) or np.any(q0 > upper):
        raise ValueError(f'initial_position {q0.tolist()} must lie within the position limits')
    z0 = arm.holding_torque(q0)
    if np.any(np.abs(z0) > limits.torque):
        raise ValueError(f'initial_position {q0.tolist()} needs a holding torque '
                         f'{z0.tolist()} N m beyond limits.torque')
    dt_ns = int(round(_NS_PER_S / float(vals['rate'])))
    real_time = bool(vals['real_time'])
    return SimConfig(dt_ns=dt_ns, real_time=real_time,
                     block_steps=int(vals['block_steps' if real_time else 'fast.block_steps']),
                     joint_states_every=1 if real_time else int(vals['fast.joint_states_every']),
                     aux_every=int(vals['fast.aux_every']),
                     idle_period=1.0 / float(vals['idle_publish_rate']), arm=arm,
                     x0=np.concatenate([q0, np.zeros(n), z0]), limits=limits,
                     depth=int(vals['qos.depth']), autostart=bool(vals['autostart']),
                     noise=NoiseConfig(*(vals[f'noise.{name}'] for name in (
                         'position', 'velocity', 'torque_fraction', 'torque_floor',
                         'delay_steps'))).resolved(n, prefix='noise.'),
                     noise_seed=int(vals['noise.seed']),
                     marker_rate=float(vals['markers.rate']),
                     fast_figures=bool(vals['markers.fast_figures']))


def robot_description(cfg):
    """Return the URDF of the simulated arm (its parameters, payload and limits)."""
    arm = cfg.arm
    torque, velocity, lower, upper, _ = cfg.limits.resolved(arm.n)
    return arm_urdf(arm.params, position_lower=lower, position_upper=upper, velocity=velocity,
                    effort=torque, payload_mass=arm.payload_mass, names=convert.joint_names(arm.n))


class _Rollout:
    """A torque profile being played: its grid, progress and the states it went through."""

    def __init__(self, rollout_id, t_ns, z, start_ns=0):
        self.id = rollout_id
        self.t_ns = t_ns          # (N,) int64, from the rollout's start
        self.z = z                # (N, n) N m
        self.k = 0                # index of the last sample reached
        self.start_ns = start_ns  # simulation time of sample 0 (the stamp of a scheduled one)
        self.states = []          # blocks of (m, 3n) states, sample 0 first
        self.published = 0        # joint_states published for this rollout

    def split_at(self, t_ns):
        """Make the simulation time `t_ns` (after sample k, before the end) a grid point."""
        rel = t_ns - self.start_ns
        idx = int(np.searchsorted(self.t_ns, rel))
        if idx < self.t_ns.size and self.t_ns[idx] == rel:
            return
        z = [np.interp(rel, self.t_ns, self.z[:, j]) for j in range(self.z.shape[1])]
        self.t_ns = np.insert(self.t_ns, idx, rel)
        self.z = np.insert(self.z, idx, z, axis=0)


class ArmSimNode(LifecycleNode):
    """
    The arm simulator (see the module docstring for its interface).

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
        self._thread = None
        self._commands = queue.Queue()
        self._entities = []
        # Simulation state, owned by the simulation thread once it runs.
        self._x = self._config.x0.copy()
        self._set_parts(self._config)
        self._t_ns = 0
        self._halted = ''
        self._setpoint = None
        self._rollout = None
        self._scheduled = []      # _Rollouts waiting for their start, by start time

    @property
    def config(self):
        """Return the parameters as a :class:`SimConfig` (the active one is set at configure)."""
        return self._config

    def _set_parts(self, cfg):
        """Take the number of joints and the state's parts from a config."""
        self._n = cfg.arm.n
        self._names = convert.joint_names(self._n)
        self._pos, self._vel, self._eff = _parts(self._n)

    def _set_config(self, config):
        self._config = config
        self.get_logger().info('parameters changed; they take effect at the next configure')

    # ================================================================ lifecycle
    def on_configure(self, state):
        """Read the parameters and create the publishers, subscriptions and service."""
        try:
            self._active_config = config_from_values(values(self, PARAMETERS))
        except ValueError as error:
            self.get_logger().error(f'cannot configure: {error}')
            return TransitionCallbackReturn.FAILURE
        cfg = self._active_config
        warmup()  # compile (or load) the plant's kernel now, not on the first rollout
        self._x = cfg.x0.copy()
        self._set_parts(cfg)
        self._rng = np.random.default_rng(cfg.noise_seed)
        self._channel = TorqueChannel(cfg.noise, self._x[self._eff], self._rng)
        self._t_ns = 0
        self._halted = ''
        self._setpoint = None
        self._rollout = None
        self._scheduled = []
        self._commands = queue.Queue()
        stream = QoSProfile(depth=cfg.depth, reliability=ReliabilityPolicy.RELIABLE)
        overrides = QoSOverridingOptions.with_default_policies()
        self._js_pub = self.create_lifecycle_publisher(
            JointState, 'joint_states', stream, qos_overriding_options=overrides)
        self._hand_pub = self.create_lifecycle_publisher(
            PointStamped, 'hand_position', stream, qos_overriding_options=overrides)
        self._clock_pub = self.create_lifecycle_publisher(Clock, '/clock', stream)
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._executed_pub = self.create_lifecycle_publisher(
            JointTrajectory, 'executed_trajectory', reliable)
        self._status_pub = self.create_lifecycle_publisher(
            RolloutStatus, 'rollout_status', QoSProfile(depth=100,
                                                        reliability=ReliabilityPolicy.RELIABLE))
        self._create_viewer_entities(cfg)
        self._entities = [
            self.create_subscription(JointTrajectory, 'torque_profile', self._on_profile,
                                     QoSProfile(depth=10,
                                                reliability=ReliabilityPolicy.RELIABLE),
                                     raw=True),
            self.create_subscription(JointState, 'torque_command', self._on_setpoint, 10),
            self.create_service(ResetArm, 'reset', self._on_reset),
        ]
        self._encoders = {}
        self.get_logger().info(
            f'configured: {1e9 / cfg.dt_ns:g} Hz, '
            f'{"real time" if cfg.real_time else "as fast as possible"}')
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state):
        """Start the simulation thread (publishers are enabled by the base class)."""
        result = super().on_activate(state)
        self._running = True
        self._thread = threading.Thread(target=self._run, name='arm-sim', daemon=True)
        self._thread.start()
        return result

    def on_deactivate(self, state):
        """Stop the simulation thread, preempting a rollout in progress."""
        self._stop_thread()
        return super().on_deactivate(state)

    def on_cleanup(self, state):
        """Destroy what on_configure created."""
        self._destroy_entities()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state):
        """Stop and destroy everything."""
        self._stop_thread()
        self._destroy_entities()
        return TransitionCallbackReturn.SUCCESS

    def _destroy_entities(self):
        for entity in self._entities:
            if hasattr(entity, 'srv_type'):
                self.destroy_service(entity)
            else:
                self.destroy_subscription(entity)
        self._entities = []
        for name in ('_js_pub', '_hand_pub', '_clock_pub', '_executed_pub', '_status_pub',
                     '_marker_pub', '_speed_pub'):
            pub = getattr(self, name, None)
            if pub is not None:
                self.destroy_lifecycle_publisher(pub)
                setattr(self, name, None)
        if getattr(self, '_description_pub', None) is not None:
            self.destroy_publisher(self._description_pub)
            self._description_pub = None

    # ================================================================ viewer data
    def _create_viewer_entities(self, cfg):
        """Publish robot_description; create the marker publishers and the figure timer."""
        # A plain publisher: a lifecycle one drops what is published before activation.
        self._description_pub = self.create_publisher(String, 'robot_description',
                                                      markers.latched_qos())
        self._description_pub.publish(markers.robot_description_msg(robot_description(cfg)))
        self._next_figure = 0.0
        self._marker_pub = self._speed_pub = None
        if cfg.marker_rate > 0:
            reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
            self._marker_pub = self.create_lifecycle_publisher(MarkerArray, 'arm_markers',
                                                               reliable)
            self._speed_pub = self.create_lifecycle_publisher(
                Float64MultiArray, 'executed_hand_speed', reliable)
            # The first message of each type loads its type support (tens of ms): here, not
            # in the first rollout.
            q0 = cfg.x0[:cfg.arm.n]
            self._figure = markers.StickFigure(cfg.arm.n, markers.figure_lifetime(cfg.marker_rate))
            markers.path_marker('executed_path', 0, cfg.arm.joint_positions(q0), (0, 0))
            markers.hand_speed_msg([0.0, cfg.dt], np.zeros((2, 2)), '')

    def _publish_figure(self, stamp_ns, q):
        """Draw joint angles q (rad) published at `stamp_ns`, if a figure is due (wall time)."""
        now = time.monotonic()
        if now < self._next_figure or not self._marker_pub.is_activated:
            return
        cfg = self._active_config
        period = 1.0 / cfg.marker_rate
        # Due times on the rate's grid; a late figure restarts the grid instead of bursting.
        self._next_figure = max(self._next_figure + period, now)
        self._marker_pub.publish(self._figure.serialized(cfg.arm.joint_positions(q),
                                                         divmod(stamp_ns, _NS_PER_S)))

    def _publish_executed(self, t, states):
        """Publish a finished rollout's hand path and speed (states (N, 3n) at t (N,) s)."""
        if self._marker_pub is None or not self._marker_pub.is_activated:
            return
        hand = self._active_config.arm.forward_kinematics(states[:, self._pos])
        stamp = divmod(self._t_ns, _NS_PER_S)
        self._marker_pub.publish(MarkerArray(markers=[
            markers.path_marker('executed_path', 0, hand, stamp)]))
        self._speed_pub.publish(markers.hand_speed_msg(
            t, hand, f'executed hand speed, m/s, one value every {self._active_config.dt:g} s'))

    def _stop_thread(self):
        thread, self._thread = self._thread, None
        if thread is None:
            return
        self._running = False
        self._commands.put(('stop', None, None))
        # A node must exit within 2 s of SIGINT/SIGTERM: the thread is a daemon and ends
        # with the process if a block in progress keeps it longer.
        thread.join(timeout=0.5)
        if thread.is_alive():
            self.get_logger().warn('simulation thread still busy at stop; leaving it')

    # ================================================================ callbacks
    def _on_profile(self, data):
        try:
            traj = convert.decode_joint_trajectory(data)
        except ValueError:
            # Points with differing field lengths: fall back to rclpy's decoder.
            from rclpy.serialization import deserialize_message
            try:
                traj = convert.trajectory_arrays(deserialize_message(data, JointTrajectory))
            except ValueError as error:
                self._commands.put(('bad_profile', ('', str(error)), None))
                return
        self._commands.put(('profile', traj, None))

    def _on_setpoint(self, msg):
        try:
            _, _, z = convert.joint_state_arrays(msg, names=self._names, require=('effort',))
        except ValueError as error:
            self.get_logger().warn(f'ignoring torque_command: {error}')
            return
        self._commands.put(('setpoint', z, None))

    def _on_reset(self, request, response):
        if self._thread is None:
            response.success = False
            response.message = 'the simulator is not active'
            return response
        reply = {}
        done = threading.Event()
        self._commands.put(('reset', request, (reply, done)))
        if not done.wait(2.0):
            response.success, response.message = False, 'the simulator did not answer in 2 s'
            return response
        response.success, response.message = reply['success'], reply['message']
        return response

    # ================================================================ simulation thread
    def _run(self):
        cfg = self._active_config
        self._wall0 = None
        self._publish_block(self._measure(self._x[None]), [self._t_ns], '')
        try:
            while self._running:
                self._loop_once(cfg)
        except Exception as error:  # noqa: B902 - the thread must report, not vanish
            # Publishing fails once the context shuts down (SIGINT): that is a normal end.
            if self._running and self.context.ok():
                self.get_logger().error(f'simulation thread failed: {error!r}')
            self._running = False

    def _loop_once(self, cfg):
        # A scheduled profile makes even an idle arm as fast as possible advance to its start.
        advancing = self._rollout is not None or (not self._halted and (
            cfg.real_time or bool(self._scheduled)))
        timeout = 0.0 if advancing else cfg.idle_period
        try:
            command = self._commands.get(timeout=timeout) if timeout else \
                self._commands.get_nowait()
        except queue.Empty:
            command = None
        if command is not None:
            self._handle(cfg, *command)
            return
        if self._rollout is not None:
            self._advance_rollout(cfg)
        elif advancing:
            self._advance_idle(cfg, cfg.block_steps)
        else:
            # As fast as possible and idle (or halted): re-publish the state as it is.
            self._publish_block(self._measure(self._x[None]), [self._t_ns], '')
        self._hand_over(cfg)

    def _handle(self, cfg, kind, payload, reply):
        if kind == 'stop':
            self._drop_scheduled('the simulator stopped')
            if self._rollout is not None:
                self._end_rollout(RolloutStatus.STATUS_PREEMPTED, 'the simulator stopped')
            return
        if kind == 'reset':
            ok, message = self._reset(cfg, payload)
            reply[0]['success'], reply[0]['message'] = ok, message
            reply[1].set()
            return
        if kind == 'setpoint':
            self._drop_scheduled('preempted by a torque_command setpoint')
            if self._rollout is not None:
                self._end_rollout(RolloutStatus.STATUS_PREEMPTED,
                                  'preempted by a torque_command setpoint')
            self._setpoint = payload
            if not cfg.real_time and not self._halted:
                self._advance_idle(cfg, 1)
            return
        if kind == 'bad_profile':
            self._publish_status(payload[0], RolloutStatus.STATUS_REJECTED,
                                 f'torque_profile rejected: {payload[1]}', 0)
            return
        self._receive_profile(cfg, payload)

    def _reset(self, cfg, request):
        parts = []
        for name, current in (('position', self._x[self._pos]), ('velocity', self._x[self._vel]),
                              ('effort', self._x[self._eff])):
            value = np.asarray(getattr(request, name), dtype=float)
            if value.size == 0:
                parts.append(current)
                continue
            if value.shape != (self._n,):
                return False, f'{name} must have {self._n} entries ' \
                    f'({", ".join(self._names)}) or none, got {value.size}'
            if not np.all(np.isfinite(value)):
                return False, f'{name} must be finite, got {value.tolist()}'
            parts.append(value)
        x = np.concatenate(parts)
        torque, velocity, lower, upper, _ = cfg.limits.resolved(self._n)
        q, qd, z = x[self._pos], x[self._vel], x[self._eff]
        if np.any(q < lower) or np.any(q > upper):
            return False, f'position {q.tolist()} rad is outside the position limits'
        if np.any(np.abs(qd) > velocity):
            return False, f'velocity {qd.tolist()} rad/s exceeds limits.velocity'
        if np.any(np.abs(z) > torque):
            return False, f'effort {z.tolist()} N m exceeds limits.torque'
        self._drop_scheduled('preempted by a reset')
        if self._rollout is not None:
            self._end_rollout(RolloutStatus.STATUS_PREEMPTED, 'preempted by a reset')
        self._x = x
        self._channel.reset(x[self._eff])
        self._halted = ''
        self._setpoint = None
        self._wall0 = None
        self._publish_block(self._measure(self._x[None]), [self._t_ns], '')
        return True, 'reset'

    def _reject(self, rollout_id, message):
        self._publish_status(rollout_id, RolloutStatus.STATUS_REJECTED,
                             f'torque_profile rejected: {message}', 0)

    def _receive_profile(self, cfg, traj):
        """Play a profile now (zero stamp), schedule it (a future stamp) or refuse it."""
        rollout_id = traj.frame_id
        try:
            t_ns, z = self._profile_grid(cfg, traj)
        except ValueError as error:
            self._reject(rollout_id, str(error))
            return
        if self._halted:
            self._reject(rollout_id, f'the arm is halted ({self._halted}); reset it first')
            return
        start_ns = traj.stamp[0] * _NS_PER_S + traj.stamp[1]
        if start_ns == 0:
            # Play on arrival: what was scheduled is replaced as well.
            self._drop_scheduled(f'preempted by torque_profile {rollout_id!r}')
            self._start_rollout(_Rollout(rollout_id, t_ns, z, self._t_ns))
            return
        if start_ns < self._t_ns - cfg.dt_ns:
            self._reject(rollout_id, f'its start t = {start_ns / _NS_PER_S:.6f} s is already '
                         f'past by {(self._t_ns - start_ns) / 1e6:.3f} ms (more than one '
                         f'{cfg.dt_ns / 1e6:g} ms step; simulation time '
                         f'{self._t_ns / _NS_PER_S:.6f} s); the current movement continues')
            return
        # Within one step of now: start now. A profile replaces those scheduled from its start.
        rollout = _Rollout(rollout_id, t_ns, z, max(start_ns, self._t_ns))
        keep = [r for r in self._scheduled if r.start_ns < rollout.start_ns]
        self._drop_scheduled(f'replaced by torque_profile {rollout_id!r} starting earlier',
                             [r for r in self._scheduled if r.start_ns >= rollout.start_ns])
        self._scheduled = keep + [rollout]
        self._hand_over(cfg)

    def _drop_scheduled(self, reason, rollouts=None):
        """End scheduled profiles (default all) that will not start, with no sample."""
        rollouts = self._scheduled if rollouts is None else rollouts
        for rollout in rollouts:
            self._publish_status(rollout.id, RolloutStatus.STATUS_PREEMPTED,
                                 f'{reason} before its start', 0)
        self._scheduled = [r for r in self._scheduled if r not in rollouts]

    def _hand_over(self, cfg):
        """Start the first scheduled profile if the simulation has reached its start."""
        if self._halted:
            for rollout in self._scheduled:
                self._reject(rollout.id, f'the arm halted ({self._halted}) before its start')
            self._scheduled = []
        if not self._scheduled or self._scheduled[0].start_ns > self._t_ns:
            return
        self._start_rollout(self._scheduled.pop(0), preempt='at its hand-over')

    def _start_rollout(self, rollout, preempt='on arrival'):
        z0 = rollout.z[0]
        if np.any(np.abs(z0 - self._x[self._eff]) > PROFILE_TORQUE_ATOL):
            # z is a state: the current movement goes on.
            self._reject(rollout.id, f'its first effort {z0.tolist()} N m differs from the '
                         f'arm\'s torque {self._x[self._eff].tolist()} N m at its start t = '
                         f'{self._t_ns / _NS_PER_S:.6f} s (z is a state)')
            return
        if self._rollout is not None:
            self._end_rollout(RolloutStatus.STATUS_PREEMPTED,
                              f'preempted by torque_profile {rollout.id!r} {preempt} '
                              f't = {self._t_ns / _NS_PER_S:.6f} s', executed=True)
        self._x[self._eff] = z0
        rollout.start_ns = self._t_ns
        rollout.states.append(self._measure(self._x[None].copy()))
        self._rollout = rollout
        self._setpoint = None
        self._publish_block(rollout.states[0], [self._t_ns], rollout.id)
        rollout.published += 1

    def _profile_grid(self, cfg, traj):
        """Return the step grid (ns from the start) and the torques on it, from a profile."""
        names = traj.joint_names
        effort = traj.effort
        joints, n = list(self._names), self._n
        if effort.shape[0] < 2 or effort.shape[1] != n:
            every = 'both joints' if n == 2 else f'all {n} joints'
            raise ValueError(f'points must give effort for {every} in at least two points, '
                             f'got {effort.shape[0]} points of {effort.shape[1]} efforts')
        if names and list(names) != joints:
            if sorted(names) != sorted(joints):
                raise ValueError(f'joint_names must be {joints}, got {list(names)}')
            effort = effort[:, [list(names).index(name) for name in joints]]
        if not np.all(np.isfinite(effort)):
            raise ValueError('points[].effort must be finite')
        t = traj.t - traj.t[0]
        if np.any(np.diff(t) <= 0):
            raise ValueError('points[].time_from_start must increase strictly')
        end_ns = int(round(t[-1] * _NS_PER_S))
        grid = np.arange(0, end_ns + 1, cfg.dt_ns, dtype=np.int64)
        if end_ns - grid[-1] > cfg.dt_ns // 1000:
            grid = np.append(grid, end_ns)
        else:
            grid[-1] = end_ns
        tg = grid / _NS_PER_S
        z = np.column_stack([np.interp(tg, t, effort[:, j]) for j in range(n)])
        return grid, z

    def _block_end(self, t_ns):
        """Return the simulation time a block may reach: `t_ns`, or an earlier hand-over."""
        if self._scheduled and self._scheduled[0].start_ns < t_ns:
            return self._scheduled[0].start_ns
        return t_ns

    def _advance_rollout(self, cfg):
        rollout = self._rollout
        k0 = rollout.k
        k1 = min(k0 + cfg.block_steps, rollout.t_ns.size - 1)
        end_ns = self._block_end(rollout.start_ns + int(rollout.t_ns[k1]))
        if end_ns < rollout.start_ns + rollout.t_ns[k1]:
            # Stop exactly at the next profile's start, a grid point from now on.
            rollout.split_at(end_ns)
            k1 = int(np.searchsorted(rollout.t_ns, end_ns - rollout.start_ns))
            if k1 <= k0:
                return
        t_rel = rollout.t_ns[k0:k1 + 1]
        res = simulate(cfg.arm, self._x, t_rel / _NS_PER_S, self._applied(rollout.z[k0:k1 + 1]),
                       dt=cfg.dt, limits=cfg.limits)
        states = res.states[1:]
        valid = states if res.success else states[np.all(np.isfinite(states), axis=1)]
        stamps = rollout.start_ns + t_rel[1:1 + valid.shape[0]]
        if valid.shape[0]:
            self._x = valid[-1].copy()
            self._t_ns = int(stamps[-1])
            valid = self._measure(valid)
            rollout.states.append(valid)
            # Samples k0 + 1 ... of the rollout; its last one (the end or the last valid
            # state) is always published, so a reader sees where the arm stopped.
            rows = np.arange(valid.shape[0])
            ends = not res.success or k0 + valid.shape[0] == rollout.t_ns.size - 1 or \
                self._block_end(self._t_ns + 1) == self._t_ns
            if cfg.joint_states_every > 1:
                keep = (k0 + 1 + rows) % cfg.joint_states_every == 0
                keep[-1] |= ends
                rows = rows[keep]
            self._publish_block(valid, stamps, rollout.id, rows)
            rollout.published += rows.size
        rollout.k = k0 + valid.shape[0]
        if not res.success:
            self._halted = res.message
            self._end_rollout(RolloutStatus.STATUS_ABORTED,
                              f'{res.message} at t = {res.t_fail:.6g} s of the profile; the '
                              'arm is halted until a reset', executed=True)
        elif rollout.k == rollout.t_ns.size - 1:
            self._end_rollout(RolloutStatus.STATUS_DONE, 'profile played', executed=True)

    def _advance_idle(self, cfg, steps):
        z_now = self._x[self._eff].copy()
        target = z_now if self._setpoint is None else self._setpoint
        t_rel = np.arange(steps + 1, dtype=np.int64) * cfg.dt_ns
        # Up to a scheduled start at most (the last step shorter if it is off the grid).
        end_rel = self._block_end(self._t_ns + int(t_rel[-1])) - self._t_ns
        if end_rel <= 0:
            return
        if end_rel < t_rel[-1]:
            t_rel = np.append(t_rel[t_rel < end_rel], end_rel)
            steps = t_rel.size - 1
        z = np.vstack([z_now, np.repeat(target[None], steps, axis=0)])
        res = simulate(cfg.arm, self._x, t_rel / _NS_PER_S, self._applied(z), dt=cfg.dt,
                       limits=cfg.limits)
        states = res.states[1:]
        valid = states if res.success else states[np.all(np.isfinite(states), axis=1)]
        if valid.shape[0]:
            stamps = self._t_ns + t_rel[1:1 + valid.shape[0]]
            self._x = valid[-1].copy()
            self._t_ns = int(stamps[-1])
            self._publish_block(self._measure(valid), stamps, '')
        if not res.success:
            self._halted = res.message
            self.get_logger().error(f'{res.message}; the arm is halted until a reset')

    def _applied(self, z):
        """
        Return the torque applied for the commands z (k + 1, n), row 0 the arm's own torque.

        Delay and motor noise (``noise.*``) act on the commands after row 0, which is the
        torque state itself; without them z is returned as it is.
        """
        if not self._active_config.noise.motor:
            return z
        return np.vstack([self._x[self._eff], self._channel.play(z[1:])])

    def _measure(self, states):
        """Return the measurement of true states (m, 3n): sensor noise on angles, velocities."""
        return self._active_config.noise.measure(states, self._rng)

    def _end_rollout(self, status, message, executed=False):
        rollout, self._rollout = self._rollout, None
        if executed:
            states = np.vstack(rollout.states)
            t = rollout.t_ns[:states.shape[0]] / _NS_PER_S
            self._executed_pub.publish(convert.encode_joint_trajectory(
                t, states[:, self._pos], states[:, self._vel], None, states[:, self._eff],
                frame_id=rollout.id, stamp=divmod(rollout.start_ns, _NS_PER_S),
                names=self._names))
        self._publish_status(rollout.id, status, message, rollout.published)
        if executed:
            # Viewer data after the status: a controller waiting for it is not delayed.
            self._publish_executed(t, states)

    def _publish_status(self, rollout_id, status, message, samples):
        msg = RolloutStatus(rollout_id=rollout_id, status=status, message=message,
                            samples=samples)
        msg.stamp.sec, msg.stamp.nanosec = divmod(self._t_ns, _NS_PER_S)
        self._status_pub.publish(msg)
        if status in (RolloutStatus.STATUS_ABORTED, RolloutStatus.STATUS_REJECTED):
            kind = 'aborted' if status == RolloutStatus.STATUS_ABORTED else 'rejected'
            self.get_logger().warn(f'rollout {rollout_id!r} {kind}: {message}')

    def _encoders_for(self, frame_id):
        enc = self._encoders.get(frame_id)
        if enc is None:
            if len(self._encoders) > 16:
                self._encoders.clear()
            enc = (convert.JointStateEncoder(frame_id, self._names),
                   convert.PointStampedEncoder(frame_id),
                   convert.ClockEncoder())
            self._encoders[frame_id] = enc
        return enc

    def _publish_block(self, states, stamps_ns, frame_id, js_rows=None):
        """
        Publish joint_states, hand_position and clock for states (m, 3n).

        joint_states go out for the rows `js_rows` (default all). As fast as possible,
        hand_position and /clock, derived or pacing data, go out every ``fast.aux_every``
        steps and for single-state blocks. The messages are published through the
        publishers' handles, one guard for the block: ``LifecyclePublisher.publish`` costs
        1.5 to 3 us more a message (its enabled check, the handle guard and the type test),
        and the thread runs only while the node is active.
        """
        cfg = self._active_config
        stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
        sec = (stamps_ns // _NS_PER_S).astype(np.int32)
        nanosec = (stamps_ns % _NS_PER_S).astype(np.uint32)
        js_enc, hand_enc, clock_enc = self._encoders_for(frame_id)
        if js_rows is None:
            js_rows = np.arange(len(states))
        js = js_enc.encode_block(sec[js_rows], nanosec[js_rows], states[js_rows, self._pos],
                                 states[js_rows, self._vel], states[js_rows, self._eff])
        pace = cfg.real_time
        if pace or cfg.aux_every == 1 or len(states) == 1:
            aux = np.arange(len(states))
        else:
            aux = np.flatnonzero((stamps_ns // cfg.dt_ns) % cfg.aux_every == 0)
        js_at = dict(zip(js_rows.tolist(), js))
        aux_at = {}
        if aux.size:
            hand = hand_enc.encode_block(sec[aux], nanosec[aux],
                                         cfg.arm.forward_kinematics(states[aux, self._pos]))
            clock = clock_enc.encode_block(sec[aux], nanosec[aux])
            aux_at = dict(zip(aux.tolist(), zip(hand, clock)))
        if not self._js_pub.is_activated:
            return
        handles = (self._js_pub.handle, self._hand_pub.handle, self._clock_pub.handle)
        publish_js, publish_hand, publish_clock = (h.publish_raw for h in handles)
        with handles[0], handles[1], handles[2]:
            for k in sorted(js_at.keys() | aux_at.keys()):
                if pace:
                    self._pace(int(stamps_ns[k]))
                message = js_at.get(k)
                if message is not None:
                    publish_js(message)
                pair = aux_at.get(k)
                if pair is not None:
                    publish_hand(pair[0])
                    publish_clock(pair[1])
        # As fast as possible the figures are off unless asked for: with them on, a joint
        # state in the streamed-setpoint test reached its subscriber up to 30 s late in 4 of
        # 6 runs (19 of 19 tests passed with them off); the cause is not found yet.
        if self._marker_pub is not None and (cfg.real_time or cfg.fast_figures):
            # The stick figure draws a sample published on both joint_states and hand_position.
            both = js_at.keys() & aux_at.keys()
            if both:
                k = max(both)
                self._publish_figure(int(stamps_ns[k]), states[k, self._pos])

    def _pace(self, stamp_ns):
        """Sleep until the wall time of simulation time `stamp_ns` (real-time mode)."""
        now = time.monotonic()
        if self._wall0 is None or now - (self._wall0 + (stamp_ns - self._sim0) / 1e9) > \
                _MAX_LAG:
            self._wall0, self._sim0 = now, stamp_ns
            return
        delay = self._wall0 + (stamp_ns - self._sim0) / 1e9 - now
        if delay > 0:
            time.sleep(delay)


def main(argv=None):
    """
    Run the simulator node until SIGINT or SIGTERM.

    Parameters
    ----------
    argv : list of str, optional
        Command line (ROS arguments included); default ``sys.argv``.

    Returns
    -------
    int
        0 on a clean stop, 2 on invalid parameters or a failed start-up transition.

    """
    return run_node('arm_sim_node', ArmSimNode, argv, start=autostart_lifecycle,
                    stop=lambda node: node._stop_thread())


if __name__ == '__main__':
    raise SystemExit(main())
