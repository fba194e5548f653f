# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The arm simulator node as a process: rollouts, guards, the reset service, lifecycle, timing.

Planned torques (planned here, in the test process, with the core) are played on the
simulator from the planned initial state; the executed hand path must reproduce the planned
one within 1 mm. The streamed joint_states of a rollout are checked against its single
executed_trajectory message and its RolloutStatus.
"""

import math
import signal

from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from mtc_planner_msgs.msg import RolloutStatus
from mtc_planner_msgs.srv import ResetArm
import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from mtc_planner.core.arm import Arm
from mtc_planner.core.forces import Spring
from mtc_planner.core.planner import plan
from mtc_planner.core.plant import simulate
from mtc_planner.core.problem import MovementProblem
from mtc_planner.ros import convert
from rosutil import RosHarness

pytestmark = pytest.mark.ros

RELIABLE = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
TIMEOUT = 60.0
# The simulated plant of the module's simulator: a spring and gravity, so that the check
# covers the plant's environment, not only the free arm.
SPRING = (70.0, (-0.034, 0.253))
GRAVITY = (0.0, 2.0)


class Sim(RosHarness):
    """One simulator process and a node of the test process talking to it."""

    def __init__(self, root, name, namespace='', **parameters):
        super().__init__(root, f'{name}_test', namespace)
        args = ['--ros-args', '-r', f'__ns:={namespace}'] if namespace else []
        self.proc = self.group.start(self.group.module('mtc_planner.ros.arm_sim', *args,
                                                       node_name=name, **parameters),
                                     name=name)
        self.name = name
        self.states = []
        self._decoded = []
        self.statuses = []
        self.executed = []
        self.node.create_subscription(JointState, 'joint_states', self.states.append, RELIABLE,
                                      raw=True)
        self.node.create_subscription(RolloutStatus, 'rollout_status', self.statuses.append,
                                      RELIABLE)
        self.node.create_subscription(JointTrajectory, 'executed_trajectory',
                                      self.executed.append, RELIABLE, raw=True)
        self.profiles = self.node.create_publisher(JointTrajectory, 'torque_profile', RELIABLE)
        self.commands = self.node.create_publisher(JointState, 'torque_command', 10)

    def wait_active(self):
        self.graph.wait_for_service(ResetArm, 'reset', timeout=TIMEOUT)
        for topic in ('rollout_status', 'executed_trajectory', 'joint_states'):
            self.graph.spin_until(lambda t=topic: self.node.count_publishers(t) > 0,
                                  f'the simulator on {topic}', TIMEOUT)
        self.graph.spin_until(lambda: self.profiles.get_subscription_count() > 0,
                              'the simulator on torque_profile', TIMEOUT)

    def reset(self, position=(), velocity=(), effort=()):
        return self.graph.call(ResetArm, 'reset', ResetArm.Request(
            position=list(position), velocity=list(velocity), effort=list(effort)))

    def play(self, rollout_id, t, z, **arrays):
        self.profiles.publish(convert.encode_joint_trajectory(t, z=z, frame_id=rollout_id,
                                                              **arrays))
        return self.wait_status(rollout_id)

    def wait_status(self, rollout_id, timeout=TIMEOUT):
        return self.graph.spin_until(
            lambda: next((s for s in self.statuses if s.rollout_id == rollout_id), None),
            f'the end of rollout {rollout_id}', timeout)

    def executed_of(self, rollout_id):
        data = self.graph.spin_until(
            lambda: next((d for d in self.executed
                          if convert.decode_joint_trajectory(d).frame_id == rollout_id), None),
            f'the executed trajectory of {rollout_id}', TIMEOUT)
        return convert.decode_joint_trajectory(data)

    def states_of(self, rollout_id):
        """Return the received joint_states of a rollout (decoded once, cached)."""
        return [m for m in self.states_from(0) if m.header.frame_id == rollout_id]

    def states_from(self, index):
        """Return the joint_states received from the index-th on, decoded (cached)."""
        for data in self.states[len(self._decoded):]:
            self._decoded.append(deserialize_message(data, JointState))
        return self._decoded[index:]


@pytest.fixture(scope='module')
def sim(tmp_path_factory):
    sim = Sim(tmp_path_factory.mktemp('sim'), 'arm_sim', real_time=False,
              gravity=list(GRAVITY), **{'spring.stiffness': SPRING[0],
                                        'spring.anchor': list(SPRING[1])})
    try:
        sim.wait_active()
        yield sim
    finally:
        sim.close()


def _stamp_ns(msg):
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def plant_arm():
    return Arm(gravity=GRAVITY, hand_force=Spring(SPRING[0], SPRING[1]))


@pytest.mark.parametrize('model, via, duration', [
    ('min-torque-change', None, 0.6),
    ('min-torque-change', [(-0.0336, 0.4134)], 1.0),
    ('min-jerk', None, 0.5),
], ids=['mtc', 'mtc-via', 'min-jerk'])
def test_planned_torques_reproduce_the_planned_hand_path(sim, model, via, duration):
    problem = MovementProblem(arm=plant_arm(), duration=duration, start=(0.075, 0.45),
                              goal=(-0.05, 0.3) if via else (-0.175, 0.3), via=via)
    result = plan(problem, model=model)
    assert result.success
    x0 = problem.x0
    assert sim.reset(x0[:2], x0[2:4], result.torques[0]).success
    rollout_id = f'reproduce-{model}-{len(via or ())}'
    status = sim.play(rollout_id, result.t, result.torques, q=result.joint_positions)
    assert status.status == RolloutStatus.STATUS_DONE, status.message
    executed = sim.executed_of(rollout_id)
    assert status.samples == result.t.size == executed.t.size
    np.testing.assert_allclose(executed.t, result.t, atol=1e-9)
    hand = plant_arm().forward_kinematics(executed.positions)
    assert np.max(np.linalg.norm(hand - result.hand, axis=1)) < 1e-3
    np.testing.assert_allclose(executed.effort, result.torques, atol=1e-9)
    # The streamed joint_states of the rollout are the same states, one per step.
    sim.graph.spin_until(lambda: len(sim.states_of(rollout_id)) >= status.samples,
                         'the rollout\'s joint_states')
    streamed = sim.states_of(rollout_id)
    assert len(streamed) == status.samples
    assert np.array_equal(np.array([m.position for m in streamed]), executed.positions)
    stamps = np.array([_stamp_ns(m) for m in streamed])
    assert np.all(np.diff(stamps) == 1_000_000)


def _hold(sim, q=(0.5, 1.7), arm=None):
    """Reset the arm at rest at posture q with its holding torque; return that torque."""
    z0 = (arm or plant_arm()).holding_torque(np.array(q))
    assert sim.reset(q, (0.0, 0.0), z0).success
    return z0


def test_a_torque_beyond_its_limit_aborts_and_halts_the_arm(sim):
    z0 = _hold(sim)
    t = np.arange(0, 0.5001, 1e-3)
    # A ramp to 1000 N m crosses limits.torque (100 N m) about a tenth of the way.
    z = z0 + np.outer(t / t[-1], [1000.0, 0.0])
    status = sim.play('too-strong', t, z)
    assert status.status == RolloutStatus.STATUS_ABORTED
    assert 'torque 1 out of limits' in status.message and 'halted' in status.message
    executed = sim.executed_of('too-strong')
    assert 0 < executed.t.size < t.size and np.all(np.isfinite(executed.positions))
    assert np.all(np.abs(executed.effort) <= 100.0)
    assert status.samples == executed.t.size
    streamed = sim.graph.spin_until(
        lambda: (lambda got: got if len(got) >= status.samples else None)(
            sim.states_of('too-strong')), 'the rollout\'s joint_states')
    assert len(streamed) == status.samples
    assert all(np.all(np.isfinite(m.position)) and np.all(np.isfinite(m.effort))
               for m in streamed)
    refused = sim.play('while-halted', t, np.tile(executed.effort[-1], (t.size, 1)))
    assert refused.status == RolloutStatus.STATUS_REJECTED and 'halted' in refused.message
    z0 = _hold(sim)
    assert sim.play('after-reset', t, np.tile(z0, (t.size, 1))).status == \
        RolloutStatus.STATUS_DONE


def test_profiles_that_cannot_be_played_are_rejected(sim):
    z0 = _hold(sim)
    t = np.arange(0, 0.1001, 1e-3)
    status = sim.play('jump', t, np.tile(z0 + [1.0, 0.0], (t.size, 1)))
    assert status.status == RolloutStatus.STATUS_REJECTED and 'differs from' in status.message
    bad = np.tile(z0, (t.size, 1))
    bad[5, 0] = math.nan
    status = sim.play('nan', t, bad)
    assert status.status == RolloutStatus.STATUS_REJECTED and 'finite' in status.message
    status = sim.play('backwards', t[::-1].copy(), np.tile(z0, (t.size, 1)))
    assert status.status == RolloutStatus.STATUS_REJECTED and 'increase' in status.message
    status = sim.play('one-joint', t, z0[None, :1].repeat(t.size, axis=0))
    assert status.status == RolloutStatus.STATUS_REJECTED and 'both joints' in status.message


def test_a_reset_preempts_a_rollout(sim):
    z0 = _hold(sim)
    # Long enough to be running when the reset lands, even at a few hundred times real time.
    t = np.arange(0, 300.0001, 1e-3)
    sim.profiles.publish(convert.encode_joint_trajectory(t, z=np.tile(z0, (t.size, 1)),
                                                         frame_id='long'))
    sim.graph.spin_until(lambda: sim.states_of('long'), 'the long rollout to start')
    assert sim.reset((0.4, 1.5), (0.0, 0.0), plant_arm().holding_torque(
        np.array([0.4, 1.5]))).success
    status = sim.wait_status('long')
    assert status.status == RolloutStatus.STATUS_PREEMPTED and 'reset' in status.message
    assert 0 < status.samples < t.size


@pytest.mark.parametrize('fields, reason', [
    ({'position': (0.1,)}, 'position must have 2 entries'),
    ({'velocity': (math.nan, 0.0)}, 'velocity must be finite'),
    ({'position': (0.5, 4.0)}, 'outside the position limits'),
    ({'effort': (500.0, 0.0)}, 'exceeds limits.torque'),
])
def test_reset_rejects_bad_states(sim, fields, reason):
    response = sim.reset(**fields)
    assert not response.success and reason in response.message


def test_a_streamed_setpoint_advances_one_step_per_command_when_not_real_time(sim):
    posture = (0.45, 1.65)  # used by no other test
    # Only the samples from here on are searched: the module's earlier tests leave tens of
    # thousands, and scanning them all on every spin made this test take 18 to 33 s.
    first = len(sim.states)
    z0 = _hold(sim, posture)
    scanned = [first]

    def reset_sample():
        # The stream may still deliver older samples: wait for the reset state itself.
        start = scanned[0]
        for k, msg in enumerate(sim.states_from(start)):
            if msg.header.frame_id == '' and np.array_equal(msg.position, posture):
                return start + k + 1, _stamp_ns(msg)
        scanned[0] = len(sim.states)
        return None

    count, start_ns = sim.graph.spin_until(reset_sample, 'the reset state')
    for _ in range(3):
        sim.commands.publish(convert.joint_state_msg([0.0, 0.0], [0.0, 0.0], z0 + 0.1))

    def steps():
        later = [m for m in sim.states_from(count)
                 if m.header.frame_id == '' and _stamp_ns(m) != start_ns]
        return later if len({_stamp_ns(m) for m in later}) >= 3 else None

    later = sim.graph.spin_until(steps, 'three steps')
    expected = [start_ns + k * 1_000_000 for k in (1, 2, 3)]
    assert sorted({_stamp_ns(m) for m in later})[:3] == expected
    np.testing.assert_allclose(later[-1].effort, z0 + 0.1, atol=1e-12)


def _set(sim, *params):
    return sim.graph.call(SetParameters, f'{sim.name}/set_parameters', SetParameters.Request(
        parameters=[p.to_parameter_msg() for p in params])).results


@pytest.mark.parametrize('param, reason', [
    (Parameter('rate', value=-5.0), ''),
    (Parameter('limits.position_lower', value=[4.0, 4.0]), 'must be below'),
    (Parameter('arm.com', value=[0.11]), 'arm.com must have 2 entries'),
    (Parameter('initial_position', value=[0.5, 3.5]), 'within the position limits'),
    (Parameter('autostart', value=False), ''),
    (Parameter('noise.position', value=-1e-3), ''),
    (Parameter('noise.velocity', value=math.nan), 'noise.velocity'),
], ids=['range', 'limits', 'arm', 'initial', 'read-only', 'noise-negative', 'noise-nan'])
def test_parameter_validation_rejects_bad_values(sim, param, reason):
    result = _set(sim, param)[0]
    assert not result.successful and reason in result.reason


def test_sigterm_stops_the_simulator(sim):
    assert sim.proc.stop(signal.SIGTERM, timeout=2.0) == 0, sim.proc.describe()


def test_lifecycle_and_real_time(tmp_path):
    """Unconfigured at start; configure and activate by service; a rollout in real time."""
    other = Sim(tmp_path, 'lifecycle_sim', namespace='/lc', autostart=False, real_time=True)
    try:
        state = other.graph.call(GetState, 'lifecycle_sim/get_state', GetState.Request(),
                                 timeout=TIMEOUT)
        assert state.current_state.label == 'unconfigured'
        assert other.node.count_publishers('joint_states') == 0
        for transition in (Transition.TRANSITION_CONFIGURE, Transition.TRANSITION_ACTIVATE):
            assert other.graph.call(ChangeState, 'lifecycle_sim/change_state',
                                    ChangeState.Request(transition=Transition(id=transition)))\
                .success
        other.wait_active()
        z0 = _hold(other, arm=Arm())
        # In real time the arm runs on its own: joint_states flow without a command.
        other.graph.spin_until(lambda: len(other.states) > 50, 'idle joint_states')
        t = np.arange(0, 0.2001, 1e-3)
        status = other.play('rt', t, np.tile(z0, (t.size, 1)) + 0.01 * t[:, None])
        assert status.status == RolloutStatus.STATUS_DONE and status.samples == t.size
        assert other.graph.call(ChangeState, 'lifecycle_sim/change_state', ChangeState.Request(
            transition=Transition(id=Transition.TRANSITION_DEACTIVATE))).success
        refused = other.reset((0.5, 1.7))
        assert not refused.success and 'not active' in refused.message
        assert other.graph.call(ChangeState, 'lifecycle_sim/change_state', ChangeState.Request(
            transition=Transition(id=Transition.TRANSITION_CLEANUP))).success
        other.graph.spin_until(lambda: other.node.count_publishers('joint_states') == 0,
                               'the publishers to go')
        assert other.proc.stop(timeout=2.0) == 0, other.proc.describe()
    finally:
        other.close()


def test_every_kth_joint_state_as_fast_as_possible(tmp_path):
    """With fast.joint_states_every = 7: rollout samples 0, 7, 14, ... and the last one."""
    every = 7
    other = Sim(tmp_path, 'decimated_sim', namespace='/dec', real_time=False,
                **{'fast.joint_states_every': every, 'fast.block_steps': 50})
    try:
        other.wait_active()
        t = np.arange(0, 1.0001, 1e-3)  # 1001 samples: the last, 1000, is no multiple of 7
        z = 0.05 * np.column_stack([np.sin(2 * np.pi * t), np.sin(np.pi * t) ** 2])
        assert other.reset((0.5, 1.7), (0.0, 0.0), z[0]).success
        status = other.play('decimated', t, z)
        assert status.status == RolloutStatus.STATUS_DONE, status.message
        executed = other.executed_of('decimated')
        assert executed.t.size == t.size  # the record keeps every step
        wanted = sorted(set(range(0, t.size, every)) | {t.size - 1})
        assert status.samples == len(wanted)
        streamed = other.graph.spin_until(
            lambda: (lambda got: got if len(got) >= status.samples else None)(
                other.states_of('decimated')), 'the rollout\'s joint_states')
        assert len(streamed) == status.samples
        stamps = np.array([_stamp_ns(m) for m in streamed])
        assert ((stamps - stamps[0]) // 1_000_000).tolist() == wanted
        assert np.array_equal(np.array([m.position for m in streamed]),
                              executed.positions[wanted])
        # An aborted rollout still ends its stream with the last valid state.
        ramp = np.outer(t / t[-1], [1000.0, 0.0])
        assert other.reset((0.5, 1.7), (0.0, 0.0), (0.0, 0.0)).success
        aborted = other.play('decimated-abort', t, ramp)
        assert aborted.status == RolloutStatus.STATUS_ABORTED, aborted.message
        record = other.executed_of('decimated-abort')
        last = record.t.size - 1
        wanted = sorted(set(range(0, last + 1, every)) | {last})
        assert aborted.samples == len(wanted)
        streamed = other.graph.spin_until(
            lambda: (lambda got: got if len(got) >= aborted.samples else None)(
                other.states_of('decimated-abort')), 'the aborted rollout\'s joint_states')
        assert np.array_equal(streamed[-1].effort, record.effort[-1])
        assert other.proc.stop(timeout=2.0) == 0, other.proc.describe()
    finally:
        other.close()


def test_noise_parameters_give_noisy_measurements_and_the_applied_torque(tmp_path):
    """noise.*: joint_states and executed_trajectory carry what the core noise model says."""
    sigma, fraction = 1e-3, 0.05
    noisy = Sim(tmp_path, 'noisy_sim', namespace='/noisy', real_time=False, **{
        'noise.position': sigma, 'noise.velocity': 2 * sigma,
        'noise.torque_fraction': fraction, 'noise.seed': 5})
    try:
        noisy.wait_active()
        t = np.arange(0, 0.5001, 1e-3)
        z = np.column_stack([0.3 + 0.2 * np.sin(np.pi * t), -0.4 + 0 * t])
        runs = []
        for k in range(2):
            assert noisy.reset((0.5, 1.7), (0.0, 0.0), z[0]).success
            status = noisy.play(f'noisy-{k}', t, z)
            assert status.status == RolloutStatus.STATUS_DONE, status.message
            runs.append(noisy.executed_of(f'noisy-{k}'))
        streamed = noisy.graph.spin_until(
            lambda: (lambda got: got if len(got) >= t.size else None)(
                noisy.states_of('noisy-0')), 'the rollout\'s joint_states')
        # The stream and the record are the same measurement.
        assert np.array_equal(np.array([m.position for m in streamed]), runs[0].positions)
        # The effort is the torque applied: the command with 5 % motor noise, row 0 the state.
        effort = runs[0].effort
        assert np.array_equal(effort[0], z[0])
        rel = (effort[1:] - z[1:]) / np.abs(z[1:])
        assert np.std(rel, axis=0) == pytest.approx([fraction] * 2, rel=0.15)
        # Sensor noise: against the same applied torque played on the noise-free model.
        noise = []
        for run in runs:
            exact = simulate(Arm(), np.r_[0.5, 1.7, 0.0, 0.0, z[0]], t, run.effort).states
            noise.append(np.hstack([run.positions, run.velocities])[1:] - exact[1:, :4])
        assert np.std(noise[0], axis=0) == pytest.approx([sigma] * 2 + [2 * sigma] * 2,
                                                         rel=0.15)
        # Independent between rollouts, and of the motor noise between them.
        assert abs(np.corrcoef(noise[0][:, 0], noise[1][:, 0])[0, 1]) < 5 / np.sqrt(t.size)
        assert not np.allclose(runs[0].effort, runs[1].effort)
    finally:
        noisy.close()
