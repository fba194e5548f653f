# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
What a viewer gets from a recording: robot_description, markers, hand speeds, the layout.

One short run of the nodes as separate processes (recorder, planner, arm simulator as fast as
possible, learning controller) is recorded for the module: a ``goal`` planned and played on
the simulator, then a learning run of two iterations. The recording is read with two
independent MCAP readers (``mcap`` + mcap-ros2-support, and small-mcap +
mcap-ros2-support-fast), checked against the arm model and the Foxglove layout, and replayed
with ``mtc-replay``.
"""

import io
import json
import math
from pathlib import Path
import re
import sys

from geometry_msgs.msg import PointStamped
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2_support_fast.decoder import DecoderFactory as FastDecoderFactory
from mtc_planner_msgs.msg import IlcIteration, PlanRequest, RecorderStatus, RolloutStatus
import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from small_mcap import read_message_decoded
from std_msgs.msg import String
from visualization_msgs.msg import Marker, MarkerArray
import yaml
import yourdfpy

from mtc_planner.core.arm import Arm
from mtc_planner.ros import markers
from mtc_planner.ros.arm_sim import PARAMETERS as SIM_PARAMETERS
from rosutil import RosHarness

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
LAYOUT = ROOT / 'docs' / 'foxglove' / 'mtc_planner.json'
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
TIMEOUT = 120.0
MARKER_TOPICS = {'/arm_markers': 'arm_sim', '/plan_markers': 'planner',
                 '/ilc_markers': 'ilc'}
#: Topics the run must have recorded, with at least this many messages.
EXPECTED = {'/arm_markers': 3, '/plan_markers': 1, '/ilc_markers': 2, '/robot_description': 1,
            '/planned_hand_speed': 1, '/executed_hand_speed': 2, '/plan_result': 1,
            '/ilc_iteration': 2, '/hand_position': 3, '/joint_states': 3}
GOAL = (0.075, 0.30)  # m, reached from the simulator's initial posture (0.5, 1.7) rad
FIGURE_RATE = next(s.default for s in SIM_PARAMETERS if s.name == 'markers.rate')


def _counts(status):
    return dict(zip(status.topics, status.message_counts))


class _Run(RosHarness):

    def __init__(self, root):
        super().__init__(root, 'viz_test')
        self.status = {}
        self.iterations = []
        self.node.create_subscription(RolloutStatus, 'rollout_status',
                                      lambda m: self.status.setdefault(m.rollout_id, m),
                                      RELIABLE)
        self.node.create_subscription(IlcIteration, 'ilc_iteration', self.iterations.append,
                                      RELIABLE)
        self.goal = self.node.create_publisher(PointStamped, 'goal', 10)
        self.ilc_goal = self.node.create_publisher(PlanRequest, 'ilc_goal', RELIABLE)

    def recorded(self, topic):
        return any(i.node_name == 'recorder'
                   for i in self.node.get_subscriptions_info_by_topic(topic))


@pytest.fixture(scope='module')
def recording(tmp_path_factory):
    """Record one goal played on the simulator and a two-iteration learning run."""
    root = tmp_path_factory.mktemp('viz')
    run = _Run(root)
    try:
        module = run.group.module
        recorder = run.group.start(module(
            'mtc_planner.ros.recorder', output_dir=str(root / 'bags'), bag_name='viz',
            flush_period=0.1, status_period=0.05, discovery_period=0.05), name='recorder')
        run.group.start(module('mtc_planner.ros.planner'), name='planner')
        run.group.start(module('mtc_planner.ros.arm_sim', real_time=False,
                               **{'markers.fast_figures': True}), name='arm_sim')
        run.group.start(module('mtc_planner.ros.ilc', max_iterations=1,
                               measurement='executed_trajectory'), name='ilc')
        graph = run.graph
        graph.spin_until(lambda: all(run.recorded(t) for t in EXPECTED),
                         'the recorder on every topic', TIMEOUT)
        graph.spin_until(lambda: run.goal.get_subscription_count() > 0
                         and run.ilc_goal.get_subscription_count() > 1
                         and run.node.count_publishers('/joint_states') > 0,
                         'the planner and the learning controller', TIMEOUT)
        # A subscription is on the graph before the publishers have matched it: the idle
        # simulator's re-published state reaching the recorder says they have (and the
        # planner plans from the posture of the latest joint_states).
        graph.wait_for_message(
            RecorderStatus, 'recorder_status',
            lambda s: all(_counts(s).get(t, 0) >= 1 for t in (
                '/joint_states', '/hand_position', '/arm_markers', '/robot_description')),
            timeout=TIMEOUT)
        goal = PointStamped()
        goal.point.x, goal.point.y = GOAL
        run.goal.publish(goal)
        graph.spin_until(lambda: 'goal-1' in run.status, 'the goal played', TIMEOUT)
        request = PlanRequest(request_id='viz-learn', duration=0.3)
        request.start.x, request.start.y = GOAL
        request.goal.x, request.goal.y = (-0.05, 0.35)
        run.ilc_goal.publish(request)
        graph.spin_until(lambda: any(i.state != IlcIteration.STATE_RUNNING
                                     for i in run.iterations), 'the learning run', TIMEOUT)
        graph.wait_for_message(
            RecorderStatus, 'recorder_status',
            lambda s: all(_counts(s).get(t, 0) >= n for t, n in EXPECTED.items()),
            timeout=TIMEOUT)
        assert recorder.stop() == 0, recorder.describe()
        (path,) = list((root / 'bags' / 'viz').glob('*.mcap'))
        yield {'mcap': path, 'folder': root / 'bags' / 'viz', 'run': run,
               'goal_status': run.status['goal-1']}
    finally:
        run.close()


def _read_mcap(path):
    """Return {topic: [(log_time, message)]} decoded by mcap + mcap-ros2-support."""
    out = {}
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages():
            out.setdefault(channel.topic, []).append((message.log_time, decoded))
    return out


def _read_small(path, topics):
    """Return {topic: [(log_time, message)]} decoded by small-mcap + ...-support-fast."""
    out = {}
    with open(path, 'rb') as stream:
        for item in read_message_decoded(stream, lambda c, s=None: c.topic in topics,
                                         decoder_factories=[FastDecoderFactory()]):
            out.setdefault(item.channel.topic, []).append(
                (item.message.log_time, item.decoded_message))
    return out


@pytest.fixture(scope='module')
def decoded(recording):
    return _read_mcap(recording['mcap'])


def _marker_fields(marker):
    """Return the fields compared between readers, as plain Python values."""
    return (marker.header.frame_id, marker.header.stamp.sec, marker.header.stamp.nanosec,
            marker.ns, marker.id, marker.type, marker.action, marker.lifetime.sec,
            marker.lifetime.nanosec, marker.pose.position.x, marker.pose.position.y,
            marker.scale.x, marker.color.r, marker.color.g, marker.color.b, marker.color.a,
            [(p.x, p.y, p.z) for p in marker.points])


def test_markers_decode_alike_with_two_independent_readers(recording, decoded):
    other = _read_small(recording['mcap'], set(MARKER_TOPICS))
    for topic in MARKER_TOPICS:
        ours = [[_marker_fields(m) for m in msg.markers] for _, msg in decoded[topic]]
        theirs = [[_marker_fields(m) for m in msg.markers] for _, msg in other[topic]]
        assert ours == theirs and ours, topic


def test_every_marker_has_frame_namespace_id_lifetime_and_finite_coordinates(decoded):
    seen = set()
    figure_lifetime = markers.figure_lifetime(FIGURE_RATE)
    for topic, owner in MARKER_TOPICS.items():
        for _, array in decoded[topic]:
            for marker in array.markers:
                assert marker.header.frame_id == markers.FRAME
                assert markers.NAMESPACES.get(marker.ns) == owner, (topic, marker.ns)
                assert marker.id >= 0
                lifetime = marker.lifetime.sec + 1e-9 * marker.lifetime.nanosec
                if marker.action == Marker.DELETEALL:
                    assert marker.ns in ('plan_points', 'ilc_paths')
                    continue
                assert marker.action == Marker.ADD
                assert lifetime == (pytest.approx(figure_lifetime) if marker.ns == 'arm'
                                    else 0.0), marker.ns
                coordinates = [marker.pose.position.x, marker.pose.position.y,
                               marker.pose.position.z, marker.scale.x]
                coordinates += [c for p in marker.points for c in (p.x, p.y, p.z)]
                assert all(math.isfinite(c) for c in coordinates)
                assert marker.scale.x > 0
                seen.add(marker.ns)
    assert seen == set(markers.NAMESPACES)


def test_stick_figure_hand_equals_hand_position_at_the_same_stamp(decoded):
    # A reset sets a new state at the same simulation time: a stamp may carry several.
    hand = {}
    for _, m in decoded['/hand_position']:
        hand.setdefault((m.header.stamp.sec, m.header.stamp.nanosec), []).append(
            (m.point.x, m.point.y))
    matched = 0
    for _, array in decoded['/arm_markers']:
        links = [m for m in array.markers if m.ns == 'arm' and m.id == 0]
        if not links:
            continue
        (link,) = links
        stamp = (link.header.stamp.sec, link.header.stamp.nanosec)
        if stamp not in hand:
            continue  # that hand_position sample was not recorded (as fast as possible)
        tip = link.points[-1]
        assert min(math.hypot(tip.x - x, tip.y - y) for x, y in hand[stamp]) <= 1e-9
        assert len(link.points) == 3 and (link.points[0].x, link.points[0].y) == (0.0, 0.0)
        matched += 1
    assert matched >= 3


def test_executed_path_and_speeds_match_the_rollout(decoded):
    arm = Arm()
    executed = {m.header.frame_id: m for _, m in decoded['/executed_trajectory']}
    q = np.array([p.positions for p in executed['goal-1'].points])
    t = np.array([p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec
                  for p in executed['goal-1'].points])
    # The executed_hand_speed of the goal's rollout: |J(q) qd| to finite-difference accuracy.
    qd = np.array([p.velocities for p in executed['goal-1'].points])
    exact = np.linalg.norm(arm.hand_velocity(q, qd), axis=1)
    speeds = [np.asarray(m.data) for _, m in decoded['/executed_hand_speed']]
    (speed,) = [s for s in speeds if s.size == t.size and np.allclose(s, exact, atol=2e-3)]
    assert np.max(np.abs(speed[1:-1] - exact[1:-1])) < 1e-4 * max(exact.max(), 1e-3)
    planned = np.asarray(decoded['/planned_hand_speed'][0][1].data)
    assert planned.size == t.size and abs(planned.max() - exact.max()) < 1e-3
    paths = [m for _, a in decoded['/arm_markers'] for m in a.markers
             if m.ns == 'executed_path']
    hands = arm.forward_kinematics(q)
    assert any(math.hypot(p.points[-1].x - hands[-1, 0], p.points[-1].y - hands[-1, 1])
               < 1e-12 for p in paths)


def test_plan_markers_draw_start_and_goal_and_iterations_have_their_colours(decoded):
    (_, array), = decoded['/plan_markers']
    points = {m.id: m for m in array.markers if m.ns == 'plan_points'
              and m.action == Marker.ADD}
    assert math.hypot(points[1].pose.position.x - GOAL[0],
                      points[1].pose.position.y - GOAL[1]) < 1e-6
    ilc = [m for _, a in decoded['/ilc_markers'] for m in a.markers
           if m.action == Marker.ADD]
    assert [m.id for m in ilc] == list(range(len(ilc))) and len(ilc) >= 2
    for marker in ilc:
        colour = (marker.color.r, marker.color.g, marker.color.b, marker.color.a)
        assert colour == pytest.approx(markers.iteration_colour(marker.id))
    assert decoded['/ilc_markers'][0][1].markers[0].action == Marker.DELETEALL


def test_robot_description_is_latched_and_names_the_joint_state_joints(recording, decoded):
    (_, description), = decoded['/robot_description']
    robot = yourdfpy.URDF.load(io.StringIO(description.data), load_meshes=False,
                               build_collision_scene_graph=False, load_collision_meshes=False)
    names = set(tuple(m.name) for _, m in decoded['/joint_states'])
    assert names == {tuple(robot.actuated_joint_names)}
    assert robot.base_link == markers.FRAME
    info = yaml.safe_load((recording['folder'] / 'metadata.yaml').read_text())
    offered = {t['topic_metadata']['name']: t['topic_metadata']['offered_qos_profiles']
               for t in info['rosbag2_bagfile_information']['topics_with_message_count']}
    profiles = offered['/robot_description']
    (profile,) = yaml.safe_load(profiles) if isinstance(profiles, str) else profiles
    # (Discovery does not tell a publisher's history depth: rosbag2 stores 0 too.)
    assert (profile['durability'], profile['reliability']) == ('transient_local', 'reliable')


def _layout_topics(layout):
    """Every topic a panel of the layout reads, from its settings and message paths."""
    topics = set()
    for config in layout['configById'].values():
        topics |= set(config.get('topics', {}))
        if 'topicPath' in config:
            topics.add(config['topicPath'])
        paths = [p['value'] for p in config.get('paths', [])]
        if config.get('xAxisPath'):
            paths.append(config['xAxisPath']['value'])
        topics |= {re.match(r'(/[A-Za-z0-9_/]+?)(\.|$)', p).group(1) for p in paths}
    return topics


def test_layout_topics_and_schemas_occur_in_the_recording(recording):
    layout = json.loads(LAYOUT.read_text())
    assert set(layout) >= {'configById', 'layout', 'globalVariables', 'playbackConfig'}
    with open(recording['mcap'], 'rb') as stream:
        summary = make_reader(stream).get_summary()
    counts = summary.statistics.channel_message_counts
    channels = {c.topic: summary.schemas[c.schema_id].name
                for i, c in summary.channels.items() if counts.get(i, 0) > 0}
    topics = _layout_topics(layout)
    assert topics >= set(MARKER_TOPICS) | {'/plan_result', '/joint_states', '/ilc_iteration',
                                           '/planned_hand_speed', '/executed_hand_speed'}
    assert topics <= set(channels), topics - set(channels)
    # Panel titles name the types they show.
    schemas = set(re.findall(r'\b\w+/msg/\w+', json.dumps(layout)))
    assert schemas and schemas <= set(channels.values()), schemas - set(channels.values())
    # The panels in the tree are the configured ones.
    tree = json.dumps(layout['layout'])
    assert {panel for panel in layout['configById'] if f'"{panel}"' in tree} == \
        set(layout['configById'])
    three_d, = [c for k, c in layout['configById'].items() if k.startswith('3D!')]
    assert three_d['followTf'] == markers.FRAME


def test_replay_republishes_markers_and_the_latched_description(recording, decoded):
    run = recording['run']
    got = {'/robot_description': [], '/arm_markers': [], '/plan_markers': []}
    for topic, kind, qos in (('/robot_description', String, LATCHED),
                             ('/arm_markers', MarkerArray, RELIABLE),
                             ('/plan_markers', MarkerArray, LATCHED)):
        run.node.create_subscription(kind, topic, got[topic].append, qos)
    replay = run.group.start(
        [sys.executable, '-m', 'mtc_planner.cli.replay', str(recording['folder']), '--rate',
         '10', '--clock', '0', '--topics', *got, '--wait-for-subscribers', '--delay', '0.5'],
        name='replay')
    offered = {}

    def latched_publishers_seen():
        for topic in ('/robot_description', '/plan_markers'):
            for info in run.node.get_publishers_info_by_topic(topic):
                if info.node_name == 'replay':
                    offered[topic] = info.qos_profile
        return len(offered) == 2
    run.graph.spin_until(latched_publishers_seen, 'the replay publishers', TIMEOUT)
    for qos in offered.values():
        assert qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
        assert qos.reliability == ReliabilityPolicy.RELIABLE
    # The last recorded figure arrives last (a keep-last reader may skip some on the way).
    last = [_marker_fields(m) for m in decoded['/arm_markers'][-1][1].markers]
    run.graph.spin_until(lambda: got['/arm_markers'] and got['/robot_description']
                         and got['/plan_markers']
                         and [_marker_fields(m) for m in got['/arm_markers'][-1].markers]
                         == last, 'the replayed messages', TIMEOUT)
    assert replay.wait(TIMEOUT) == 0, replay.describe()
    assert got['/robot_description'][0].data == decoded['/robot_description'][0][1].data
    assert [_marker_fields(m) for m in got['/plan_markers'][-1].markers] == \
        [_marker_fields(m) for m in decoded['/plan_markers'][-1][1].markers]
