# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The nodes on a three-link arm: planner, simulator, learning controller and recorder.

Every node runs in a process of its own with ``config/three_link.yaml`` (the redundant arm of
``config/arm_three_link.yaml``: Table 1 and a light hand). Oracles: ``mtc-plan`` (the core)
for the same problem, to 1e-9; the core plant (:func:`mtc_planner.core.plant.simulate`) for
the simulator's rollout, to 1e-9; the hand goal for the free final posture; the learning
scheme's 3n + 1 = 10 rollouts per iteration (eq. A.7, forward differences) and its falling
terminal error; an independent MCAP reader for the recording.
"""

import json
from pathlib import Path

from mtc_planner_msgs.msg import IlcIteration, PlanRequest, RolloutStatus
from mtc_planner_msgs.srv import ComputePlan, ResetArm
import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
import yaml

from mtc_planner.bag import reader
from mtc_planner.core.arm import Arm, ArmParams
from mtc_planner.core.plant import simulate
from mtc_planner.ros import convert
from rosutil import RosHarness

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
NODE_PARAMS = str(ROOT / 'config' / 'three_link.yaml')
ARM_FILE = str(ROOT / 'config' / 'arm_three_link.yaml')
RELIABLE = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
TIMEOUT = 60.0
# The planner compiles its kernels before it is on the graph (tens of seconds, cold cache).
START_TIMEOUT = 300.0
NAMES = ('shoulder', 'elbow', 'wrist')
# The bench's three-link start posture (rad) and the free-posture hand goal (m).
START = (0.3, 1.2, 0.4)
HAND_GOAL = (0.2, 0.45)
# A hand goal sent on the planner's goal topic, m.
GOAL_TOPIC_POINT = (0.1, 0.5)
# The learning controller's movement: joint goal, rad, in 0.5 s.
LEARN_GOAL = (0.6, 1.0, 0.1)
# Rollouts per iteration: the nominal one and 3n = 9 perturbed ones (n = 3).
PER_ITERATION = 3 * 3 + 1


def three_link_arm():
    return Arm(ArmParams.from_dict(yaml.safe_load(Path(ARM_FILE).read_text())))


class System(RosHarness):
    """The module's four node processes and a node of the test process."""

    def __init__(self, root):
        super().__init__(root, 'three_link_test')
        self.root = Path(root)
        self.states = []
        self.statuses = {}
        self.executed = {}
        self.iterations = {}
        self.learned = {}
        self.node.create_subscription(JointState, 'joint_states', self.states.append, RELIABLE,
                                      raw=True)
        self.node.create_subscription(RolloutStatus, 'rollout_status',
                                      lambda m: self.statuses.setdefault(m.rollout_id, m),
                                      RELIABLE)
        self.node.create_subscription(
            JointTrajectory, 'executed_trajectory',
            lambda d: self.executed.setdefault(convert.decode_joint_trajectory(d).frame_id, d),
            RELIABLE, raw=True)
        self.node.create_subscription(
            IlcIteration, 'ilc_iteration',
            lambda m: self.iterations.setdefault(m.goal_id, []).append(m), RELIABLE)
        self.node.create_subscription(
            JointTrajectory, 'learned_trajectory',
            lambda d: (lambda t: self.learned.__setitem__(t.frame_id, t))(
                convert.decode_joint_trajectory(d)), LATCHED, raw=True)
        self.profiles = self.node.create_publisher(JointTrajectory, 'torque_profile', RELIABLE)
        self.ilc_goals = self.node.create_publisher(PlanRequest, 'ilc_goal', RELIABLE)

    def start(self):
        module = self.group.module
        params = ('--ros-args', '--params-file', NODE_PARAMS)
        self.recorder = self.group.start(module(
            'mtc_planner.ros.recorder', output_dir=str(self.root / 'bags'), bag_name='three',
            flush_period=0.1, status_period=0.05, discovery_period=0.05,
            topics=['/joint_states', '/executed_trajectory']), name='recorder')
        self.group.start(module('mtc_planner.ros.planner', *params), name='planner')
        self.group.start(module('mtc_planner.ros.arm_sim', *params, real_time=False),
                         name='arm_sim')
        self.group.start(module('mtc_planner.ros.ilc', *params,
                                measurement='executed_trajectory'), name='ilc')
        self.graph.wait_for_service(ComputePlan, 'compute_plan', timeout=START_TIMEOUT)
        self.graph.wait_for_service(ResetArm, 'reset', timeout=TIMEOUT)
        self.graph.spin_until(lambda: self.profiles.get_subscription_count() > 0
                              and self.ilc_goals.get_subscription_count() > 0
                              and self.node.count_publishers('ilc_iteration') > 0
                              and self.node.count_publishers('executed_trajectory') > 0,
                              'the simulator and the learning controller', TIMEOUT)
        self.graph.spin_until(
            lambda: all(any(i.node_name == 'recorder' for i in
                            self.node.get_subscriptions_info_by_topic(t))
                        for t in ('/joint_states', '/executed_trajectory')),
            'the recorder on joint_states and executed_trajectory', TIMEOUT)

    def plan(self, request):
        response = self.graph.call(ComputePlan, 'compute_plan',
                                   ComputePlan.Request(request=request), timeout=TIMEOUT)
        return convert.outcome_from_msg(response.result)

    def reset(self, position=(), velocity=(), effort=()):
        return self.graph.call(ResetArm, 'reset', ResetArm.Request(
            position=list(position), velocity=list(velocity), effort=list(effort)))

    def play(self, rollout_id, t, z, names=None):
        self.profiles.publish(convert.encode_joint_trajectory(t, z=z, frame_id=rollout_id,
                                                              names=names))
        return self.graph.spin_until(lambda: self.statuses.get(rollout_id),
                                     f'the end of rollout {rollout_id}', TIMEOUT)

    def set(self, node, **parameters):
        return self.graph.call(SetParameters, f'{node}/set_parameters', SetParameters.Request(
            parameters=[Parameter(k, value=v).to_parameter_msg()
                        for k, v in parameters.items()]), timeout=TIMEOUT).results


@pytest.fixture(scope='module')
def system(tmp_path_factory):
    system = System(tmp_path_factory.mktemp('three_link'))
    try:
        system.start()
        yield system
    finally:
        system.close()


def hand_goal_request(request_id, duration=1.0, **fields):
    msg = PlanRequest(request_id=request_id, model=PlanRequest.MODEL_MIN_TORQUE_CHANGE,
                      duration=duration, **fields)
    msg.start_state.position = list(START)
    msg.goal.x, msg.goal.y = HAND_GOAL
    return msg


@pytest.fixture(scope='module')
def hand_plan(system):
    """Return the planner's answer to the hand goal from START (its default arm: the file's)."""
    return system.plan(hand_goal_request('hand-goal'))


# ============================================================================ planner
def test_planner_answers_a_hand_goal_with_a_free_posture_as_mtc_plan(system, hand_plan,
                                                                     tmp_path):
    from mtc_planner.cli import plan as cli

    outcome = hand_plan
    assert outcome.ok, outcome.message
    assert tuple(outcome.joint_names) == NAMES and outcome.q.shape[1] == 3
    arm = three_link_arm()
    np.testing.assert_allclose(arm.forward_kinematics(outcome.q[-1]), HAND_GOAL, atol=1e-9)
    np.testing.assert_allclose(outcome.q[0], START, atol=1e-12)
    np.testing.assert_allclose(outcome.qd[[0, -1]], 0.0, atol=1e-9)
    # The same problem through mtc-plan (the core, in this process).
    out = tmp_path / 'plan.json'
    assert cli.main(['--arm', ARM_FILE, '--start-joints', *map(str, START), '--goal',
                     *map(str, HAND_GOAL), '--duration', '1', '--output', str(out)]) == 0
    doc = json.loads(out.read_text())
    for ours, key in ((outcome.q, 'joint_positions'), (outcome.z, 'torques'),
                      (outcome.hand, 'hand')):
        np.testing.assert_allclose(ours, doc[key], rtol=0.0, atol=1e-9, err_msg=key)
    assert outcome.cost_torque_change == pytest.approx(doc['cost_torque_change'], rel=1e-9)
    # The final posture is the criterion's, not the start's wrist angle carried along.
    assert abs(outcome.q[-1, 2] - START[2]) > 1e-3


def test_a_request_giving_the_three_link_arm_gets_the_same_plan(system, hand_plan):
    msg = hand_goal_request('with-arm')
    for name, values in ArmParams.uno1989_with_hand().to_dict().items():
        setattr(msg.arm, name, values)
    outcome = system.plan(msg)
    assert outcome.ok, outcome.message
    np.testing.assert_allclose(outcome.q, hand_plan.q, rtol=0.0, atol=1e-12)


@pytest.mark.parametrize('fields, needle', [
    ({'goal_joints': [1.0, 0.9]}, 'goal_joints must be 3'),
    ({'start_state.position': [0.3, 1.2]}, 'start_state.position must have 3'),
    ({'arm.mass': [0.9, 1.1]}, 'arm.mass must have 3 entries'),
], ids=['goal_joints', 'start_state', 'arm.mass'])
def test_wrong_lengths_get_a_status_naming_the_field(system, fields, needle):
    msg = hand_goal_request('bad')
    if 'arm.mass' in fields:
        for name, values in ArmParams.uno1989_with_hand().to_dict().items():
            setattr(msg.arm, name, values)
    for path, value in fields.items():
        owner = msg
        *parents, leaf = path.split('.')
        for part in parents:
            owner = getattr(owner, part)
        setattr(owner, leaf, value)
    outcome = system.plan(msg)
    assert outcome.status == convert.STATUS_INVALID_REQUEST and needle in outcome.message, \
        outcome.message
    # The planner goes on serving.
    assert system.plan(hand_goal_request('after-bad')).ok


def test_a_two_entry_arm_mass_among_three_entry_arrays_is_refused(system):
    for node in ('planner', 'arm_sim', 'ilc'):
        (result,) = system.set(node, **{'arm.mass': [0.9, 1.1]})
        assert not result.successful and 'arm.mass must have 3 entries' in result.reason, \
            (node, result.reason)


def test_a_simulator_started_with_a_bad_arm_exits_2_naming_the_parameter(system):
    # In a namespace of its own: the node is arm_sim, which the parameter file addresses.
    proc = system.group.start(system.group.module(
        'mtc_planner.ros.arm_sim', '--ros-args', '--params-file', NODE_PARAMS, '-r',
        '__ns:=/bad', **{'arm.mass': [0.9, 1.1]}), name='bad_sim')
    proc.stopping = True  # its exit is expected: the module's waits must not end on it
    assert proc.wait(timeout=TIMEOUT) == 2, proc.describe()
    assert 'arm.mass must have 3 entries' in proc.output(), proc.describe()


# ============================================================================ simulator
def test_simulator_names_its_three_joints_and_plays_as_the_core_plant(system, hand_plan):
    def named():
        for data in system.states[-50:]:
            sample = convert.decode_joint_state(data)
            if sample.position.size:
                return sample
        return None

    sample = system.graph.spin_until(named, 'a joint_states sample', TIMEOUT)
    assert tuple(sample.names) == NAMES and sample.position.size == 3
    assert sample.velocity.size == 3 and sample.effort.size == 3
    plan = hand_plan
    x0 = np.r_[plan.q[0], plan.qd[0], plan.z[0]]
    assert system.reset(x0[:3], x0[3:6], x0[6:]).success
    # Named, and in another order than the simulator's: it sorts them by name.
    status = system.play('three-by-name', plan.t, plan.z[:, ::-1], names=NAMES[::-1])
    assert status.status == RolloutStatus.STATUS_DONE, status.message
    executed = convert.decode_joint_trajectory(system.graph.spin_until(
        lambda: system.executed.get('three-by-name'), 'its executed trajectory', TIMEOUT))
    assert tuple(executed.joint_names) == NAMES
    core = simulate(three_link_arm(), x0, plan.t, plan.z, dt=1e-3)
    assert core.success
    got = np.hstack([executed.positions, executed.velocities, executed.effort])
    np.testing.assert_allclose(got, core.states, rtol=0.0, atol=1e-9)
    # The plan reaches its hand goal on the simulated arm.
    hand = three_link_arm().forward_kinematics(executed.positions[-1])
    assert np.linalg.norm(hand - HAND_GOAL) < 1e-3


def test_simulator_describes_its_three_links_and_their_limits(system):
    from xml.etree import ElementTree

    from std_msgs.msg import String

    from mtc_planner.core.urdf import arm_urdf

    msg = system.graph.wait_for_message(String, 'robot_description', qos=LATCHED,
                                        timeout=TIMEOUT)
    robot = ElementTree.fromstring(msg.data)
    revolute = [j for j in robot.iter('joint') if j.get('type') == 'revolute']
    assert [j.get('name') for j in revolute] == list(NAMES)
    upper = [float(j.find('limit').get('upper')) for j in revolute]
    np.testing.assert_allclose(upper, [2 * np.pi, np.pi, np.pi])
    # The core's URDF of the same arm and limits, independently of the node.
    assert msg.data == arm_urdf(ArmParams.uno1989_with_hand(),
                                position_lower=[-2 * np.pi, -np.pi, -np.pi],
                                position_upper=[2 * np.pi, np.pi, np.pi], velocity=50.0,
                                effort=100.0)


def test_simulator_refuses_two_joint_commands_and_goes_on(system):
    response = system.reset((0.3, 1.2))
    assert not response.success and 'position must have 3 entries' in response.message
    assert system.reset(START, (0.0,) * 3, (0.0,) * 3).success
    t = np.arange(0.0, 0.0101, 1e-3)
    status = system.play('two-joints', t, np.zeros((t.size, 2)))
    assert status.status == RolloutStatus.STATUS_REJECTED
    assert 'all 3 joints' in status.message, status.message
    status = system.play('unnamed-three', t, np.zeros((t.size, 3)), names=[])
    assert status.status == RolloutStatus.STATUS_DONE, status.message


# ============================================================================ learning
def _learn(system, request):
    system.ilc_goals.publish(request)
    return system.graph.spin_until(
        lambda: (lambda msgs: msgs if msgs and msgs[-1].state != IlcIteration.STATE_RUNNING
                 else None)(system.iterations.get(request.request_id)),
        f'the end of learning {request.request_id}', 180.0)


def test_learning_controller_learns_a_three_link_movement(system):
    request = PlanRequest(request_id='learn-three', duration=0.5,
                          goal_joints=list(LEARN_GOAL))
    request.start_state.position = list(START)
    msgs = _learn(system, request)
    final = msgs[-1]
    assert final.state == IlcIteration.STATE_CONVERGED, final.message
    assert [m.rollouts for m in msgs[:-1]] == [PER_ITERATION * (k + 1)
                                               for k in range(len(msgs) - 1)]
    assert final.rollouts == PER_ITERATION * final.iteration + 1
    errors = [m.terminal_position_error for m in msgs]
    # Newton's steps: the terminal error falls at every iteration until it is within the
    # tolerance (1e-4 m).
    falling = errors[:next(k for k, e in enumerate(errors) if e < 1e-4) + 1]
    assert all(b < a for a, b in zip(falling, falling[1:])) and len(falling) >= 3, errors
    assert final.terminal_position_error < 1e-4
    learned = system.graph.spin_until(lambda: system.learned.get('learn-three'),
                                      'the learned trajectory', TIMEOUT)
    assert tuple(learned.joint_names) == NAMES and learned.positions.shape[1] == 3
    np.testing.assert_allclose(learned.positions[-1], LEARN_GOAL, atol=1e-3)
    np.testing.assert_allclose(learned.positions[0], START, atol=1e-9)


def test_learning_controller_refuses_a_free_posture_goal_without_a_plan(system):
    request = PlanRequest(request_id='learn-hand', duration=0.5)
    request.start_state.position = list(START)
    request.goal.x, request.goal.y = HAND_GOAL
    (final,) = _learn(system, request)
    assert final.state == IlcIteration.STATE_FAILED and 'goal_joints' in final.message, \
        final.message


def test_learning_controller_learns_a_hand_goal_towards_the_planners_posture(system):
    """initial_command min-torque-change: the free posture is the plan's; 0.6 s movement."""
    (result,) = system.set('ilc', initial_command='min-torque-change')
    assert result.successful, result.reason
    try:
        request = PlanRequest(request_id='learn-free', duration=0.6)
        request.start_state.position = list(START)
        request.goal.x, request.goal.y = HAND_GOAL
        msgs = _learn(system, request)
    finally:
        system.set('ilc', initial_command='rest')
    final = msgs[-1]
    assert final.state == IlcIteration.STATE_CONVERGED, final.message
    assert final.rollouts == PER_ITERATION * final.iteration + 1
    planned = system.plan(hand_goal_request('free-0.6', duration=0.6))
    assert planned.ok, planned.message
    learned = system.graph.spin_until(lambda: system.learned.get('learn-free'),
                                      'the learned trajectory', TIMEOUT)
    # The learned movement ends in the posture the planner chose, its hand on the goal.
    np.testing.assert_allclose(learned.positions[-1], planned.q[-1], atol=1e-3)
    hand = three_link_arm().forward_kinematics(learned.positions[-1])
    assert np.linalg.norm(hand - HAND_GOAL) < 1e-4


# ============================================================================ goal stream
def test_goal_topic_takes_the_three_link_arm_over(system):
    """A hand goal on ``goal``: planned from the measured three-joint state, played, reached."""
    from geometry_msgs.msg import PointStamped

    publisher = system.node.create_publisher(PointStamped, 'goal', 10)
    system.graph.spin_until(lambda: publisher.get_subscription_count() > 0,
                            'the planner on goal', TIMEOUT)
    msg = PointStamped()
    msg.point.x, msg.point.y = GOAL_TOPIC_POINT
    publisher.publish(msg)
    status = system.graph.spin_until(lambda: system.statuses.get('goal-1'),
                                     'the goal played', TIMEOUT)
    assert status.status == RolloutStatus.STATUS_DONE, status.message
    executed = convert.decode_joint_trajectory(system.graph.spin_until(
        lambda: system.executed.get('goal-1'), 'its executed trajectory', TIMEOUT))
    assert tuple(executed.joint_names) == NAMES
    hand = three_link_arm().forward_kinematics(executed.positions[-1])
    assert np.linalg.norm(hand - GOAL_TOPIC_POINT) < 1e-3


# ============================================================================ recorder
def test_recorder_records_the_three_joint_arrays(system):
    """Last: stops the recording and reads it back (mtc_planner.bag.reader, mcap-ros2)."""
    response = system.graph.call(Trigger, 'stop_recording', Trigger.Request(), timeout=TIMEOUT)
    assert response.success, response.message
    (path,) = list((system.root / 'bags' / 'three').glob('*.mcap'))
    states = reader.read_topic(path, '/joint_states')
    names = {tuple(m.name) for m in states.messages}
    assert names == {NAMES}
    assert states.fields['position'].shape[1:] == (3,)
    executed = reader.read_topic(path, '/executed_trajectory')
    by_id = {m.header.frame_id: m for m in executed.messages}
    record = by_id['three-by-name']
    assert tuple(record.joint_names) == NAMES
    ours = convert.decode_joint_trajectory(system.executed['three-by-name'])
    np.testing.assert_array_equal([p.positions for p in record.points], ours.positions)
