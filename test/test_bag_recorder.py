# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The recorder node as a process, recording publishers of other processes over DDS.

A talker process publishes a latched PlanResult and three streams (reliable and best effort);
``recorder_node`` records them; the bag is read back with mcap-ros2-support and with rclpy's
``deserialize_message`` and compared with the published values. Further tests kill the recorder
with SIGKILL, drive it through its services, and give it an output it cannot write.
"""

from dataclasses import dataclass
import hashlib
from pathlib import Path
import resource
import signal
import sys
import textwrap

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from mtc_planner_msgs.msg import RecorderStatus
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger
import yaml

from mcap_check import assert_same_values, check_indexes, pymcap_cli, pymcap_doctor
from mtc_planner.bag import reader, schema
from mtc_planner.ros.dds_env import local_ros_env
from rosutil import Graph, ProcessGroup

pytestmark = pytest.mark.ros

RECORDER = 'mtc_planner.ros.recorder'
RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)

# The messages, shared by the talker process (exec'd there) and the checks here.
SAMPLES = textwrap.dedent('''
    from geometry_msgs.msg import Point, PointStamped
    from mtc_planner_msgs.msg import PlanResult
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    COUNT = 40
    STREAMS = {'/chatter': (String, 'reliable'), '/joint_states': (JointState, 'reliable'),
               '/hand_position': (PointStamped, 'best_effort')}

    def plan_result():
        k = list(range(9))
        return PlanResult(request_id='recorded plan', status=PlanResult.STATUS_SUCCESS,
                          message='ok', model='min-jerk', joint_names=['shoulder', 'elbow'],
                          time=[0.25 * i for i in k],
                          positions=[v for i in k for v in (0.1 * i, 1.2 - 0.05 * i)],
                          velocities=[v for i in k for v in (0.01 * i, -0.02)],
                          torques=[v for i in k for v in (0.3, -0.1 * i)],
                          hand_path=[v for i in k for v in (0.01 * i, 0.3 + 0.02 * i)],
                          via_times=[0.75], cost_torque_change=1.5, cost_jerk=2.5e3,
                          solve_time=0.01, iterations=3)

    def stream_message(topic, i):
        if topic == '/chatter':
            return String(data=f'chatter {i}')
        if topic == '/joint_states':
            message = JointState(name=['shoulder', 'elbow'], position=[0.1 * i, -0.05 * i],
                                 velocity=[float(i), -float(i)])
        else:
            message = PointStamped(point=Point(x=0.001 * i, y=0.3 - 0.002 * i))
            message.header.frame_id = 'hand'
        message.header.stamp.sec, message.header.stamp.nanosec = i, 7 * i
        return message

    def index_of(topic, message):
        return int(message.data.split()[1]) if topic == '/chatter' else message.header.stamp.sec
''')

# The talker stops the way the package's nodes do (ros/runner.py: a flag set by SIGINT, a
# watchdog ending the process 1.7 s later whatever its clean-up does): with rclpy's own
# signal handling, one fresh-clone run saw it not stop within 10 s of SIGINT.
TALKER = SAMPLES + textwrap.dedent('''
    import time
    import rclpy
    from rclpy.qos import (DurabilityPolicy, QoSProfile, ReliabilityPolicy,
                           qos_profile_sensor_data)
    from mtc_planner.ros.runner import run_node

    publishers = {}

    def make_node():
        node = rclpy.create_node('bag_talker')
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_publisher(PlanResult, 'plan_result', latched).publish(plan_result())
        publishers.update({topic: node.create_publisher(
            kind, topic,
            qos_profile_sensor_data if mode == 'best_effort' else QoSProfile(depth=COUNT))
            for topic, (kind, mode) in STREAMS.items()})
        return node

    def start(node):
        # Every stream once its subscriber (the recorder) has matched; False: exit code 2.
        deadline = time.monotonic() + 30.0
        while any(p.get_subscription_count() == 0 for p in publishers.values()):
            if time.monotonic() > deadline:
                return False
            time.sleep(0.02)    # discovery runs in DDS's threads: nothing to spin
        for i in range(COUNT):
            for topic, publisher in publishers.items():
                publisher.publish(stream_message(topic, i))
            time.sleep(0.005)
        return True

    run_node('bag_talker', make_node, start=start)
''')

samples = {}
exec(SAMPLES, samples)  # noqa: S102 - the test's own message definitions


def _counts(status):
    return dict(zip(status.topics, status.message_counts))


@dataclass
class Recording:
    """A finished recording and what the graph said while it was made."""

    path: Path
    recorder_code: int
    talker_code: int
    publishers: dict
    recorder_output: str


@pytest.fixture(scope='module')
def recording(tmp_path_factory):
    """Record the talker with recorder_node once for the module's tests."""
    root = tmp_path_factory.mktemp('recording')
    group = ProcessGroup(root, local_ros_env())
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node('recording_test', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    graph = Graph(node, executor, group.processes)
    try:
        talker = group.start([sys.executable, '-c', TALKER], name='talker')
        graph.wait_for_publishers('plan_result')
        recorder = group.start(group.module(
            RECORDER, output_dir=str(root / 'bags'), bag_name='run', flush_period=0.1,
            status_period=0.05, discovery_period=0.05), name='recorder')
        count = samples['COUNT']
        graph.wait_for_message(
            RecorderStatus, 'recorder_status',
            lambda s: _counts(s).get('/chatter') == count
            and _counts(s).get('/joint_states') == count and _counts(s).get('/plan_result') == 1
            and '/hand_position' in _counts(s))
        publishers = {topic: node.get_publishers_info_by_topic(topic)
                      for topic in ['/plan_result', *samples['STREAMS']]}
        recorder_code = recorder.stop()
        talker_code = talker.stop()
        yield Recording(root / 'bags' / 'run', recorder_code, talker_code, publishers,
                        recorder.output())
    finally:
        group.stop_all()
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)


def test_processes_exit_cleanly(recording):
    assert (recording.recorder_code, recording.talker_code) == (0, 0), \
        recording.recorder_output


def test_recorded_values_decode_to_what_was_published(recording):
    expected_types = {'/plan_result': samples['PlanResult'],
                      **{t: kind for t, (kind, _) in samples['STREAMS'].items()}}
    found = {topic: [] for topic in expected_types}
    with open(reader.bag_files(recording.path)[0], 'rb') as stream:
        for _, channel, message, decoded in make_reader(
                stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            if channel.topic not in expected_types:
                continue
            original = deserialize_message(message.data, expected_types[channel.topic])
            if channel.topic == '/plan_result':
                expected = samples['plan_result']()
            else:
                index = samples['index_of'](channel.topic, original)
                expected = samples['stream_message'](channel.topic, index)
                found[channel.topic].append(index)
            assert original == expected
            assert_same_values(decoded, expected)
            if channel.topic == '/plan_result':
                found['/plan_result'].append(0)
    count = samples['COUNT']
    assert found['/plan_result'] == [0]
    assert found['/chatter'] == found['/joint_states'] == list(range(count))
    hand = found['/hand_position']  # best effort: in order, without repeats, nearly all
    assert hand == sorted(set(hand)) and len(hand) >= count // 2


def test_schemas_and_channel_metadata(recording):
    with open(reader.bag_files(recording.path)[0], 'rb') as stream:
        summary = make_reader(stream).get_summary()
    channels = {c.topic: c for c in summary.channels.values()}
    for topic, publishers in recording.publishers.items():
        channel = channels[topic]
        recorded_schema = summary.schemas[channel.schema_id]
        assert recorded_schema.name == publishers[0].topic_type
        assert recorded_schema.encoding == 'ros2msg'
        text = recorded_schema.data.decode()
        assert text == schema.message_definition(recorded_schema.name)
        package, _, name = recorded_schema.name.split('/')
        installed = Path(sys.prefix) / 'share' / package / 'msg' / f'{name}.msg'
        assert text.startswith(installed.read_text())
        assert channel.metadata['topic_type_hash'] == str(publishers[0].topic_type_hash)
        offered = yaml.safe_load(channel.metadata['offered_qos_profiles'])
        assert [(p['reliability'], p['durability']) for p in offered] == [
            (info.qos_profile.reliability.name.lower(), info.qos_profile.durability.name.lower())
            for info in publishers]
    assert yaml.safe_load(channels['/plan_result'].metadata['offered_qos_profiles'])[0][
        'durability'] == 'transient_local'
    assert yaml.safe_load(channels['/hand_position'].metadata['offered_qos_profiles'])[0][
        'reliability'] == 'best_effort'


def test_metadata_yaml_agrees_with_the_mcap_summary(recording):
    info = yaml.safe_load((recording.path / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information']
    summary = reader.bag_info(recording.path)
    assert summary.complete
    assert info['message_count'] == summary.message_count
    assert {t['topic_metadata']['name']: t['message_count']
            for t in info['topics_with_message_count']} == \
        {t.name: t.message_count for t in summary.topics}
    assert info['starting_time']['nanoseconds_since_epoch'] == summary.start_time
    assert info['duration']['nanoseconds'] == summary.duration
    assert info['relative_file_paths'] == ['run_0.mcap']


def test_log_and_publish_times(recording):
    for topic in samples['STREAMS']:
        messages = [m for m in reader.iter_messages(recording.path, [topic], decode=False)]
        log_times = [m.log_time for m in messages]
        assert log_times == sorted(log_times)
        # Same host clock: a message is received after it was sent, and soon after.
        assert all(0 <= m.log_time - m.publish_time < 1_000_000_000 for m in messages)


def test_recording_passes_the_index_consistency_check(recording):
    assert check_indexes(reader.bag_files(recording.path)[0]) == []


@pytest.mark.skipif(pymcap_cli() is None, reason='pymcap-cli not installed: pin '
                    'pymcap-cli==0.34.0 in requirements.txt')
def test_recording_passes_pymcap_cli_doctor(recording):
    code, findings = pymcap_doctor(reader.bag_files(recording.path)[0])
    problems = [f for f in findings if f['severity'] != 'info']
    assert code == 0 and not problems, problems


def _metadata_count(folder):
    try:
        info = yaml.safe_load((folder / 'metadata.yaml').read_text())
    except (OSError, yaml.YAMLError):
        return -1
    return (info or {}).get('rosbag2_bagfile_information', {}).get('message_count', -1)


def test_sigkill_loses_at_most_the_open_chunk_and_restart_never_overwrites(
        ros_processes, ros_graph, tmp_path):
    publisher = ros_graph.node.create_publisher(String, 'kill_test', RELIABLE)
    recorder = ros_processes.start(ros_processes.module(
        RECORDER, output_dir=str(tmp_path), bag_name='killed', topics=['/kill_test'],
        flush_period=1.0, status_period=0.05, discovery_period=0.05), name='recorder')
    ros_graph.spin_until(lambda: publisher.get_subscription_count() > 0, 'the recorder')
    folder = tmp_path / 'killed'
    for i in range(50):
        publisher.publish(String(data=str(i)))
    # The first 50 are in the file once metadata.yaml, rewritten on each flush, counts them.
    ros_graph.spin_until(lambda: _metadata_count(folder) == 50, 'a flush of 50 messages')
    for i in range(50, 80):
        publisher.publish(String(data=str(i)))
    ros_graph.wait_for_message(RecorderStatus, 'recorder_status',
                               lambda s: _counts(s).get('/kill_test') == 80)
    assert recorder.kill() == -signal.SIGKILL

    info = reader.bag_info(folder)
    recovered = [int(m.message.data) for m in reader.iter_messages(folder, ['/kill_test'])]
    assert not info.complete
    assert recovered == list(range(len(recovered))), 'not a gap-free prefix'
    assert 50 <= len(recovered) <= 80, 'lost more than the open chunk (messages 50..79)'
    killed_file = reader.bag_files(folder)[0]
    digest = hashlib.sha256(killed_file.read_bytes()).hexdigest()

    restarted = ros_processes.start(ros_processes.module(
        RECORDER, output_dir=str(tmp_path), bag_name='killed', topics=['/kill_test'],
        status_period=0.05), name='restarted')
    status = ros_graph.wait_for_message(
        RecorderStatus, 'recorder_status',
        lambda s: s.state == RecorderStatus.STATE_RECORDING and s.path.endswith('killed_1'))
    assert status.path == str(tmp_path / 'killed_1')
    assert restarted.stop(signal.SIGTERM) == 0, restarted.describe()
    assert hashlib.sha256(killed_file.read_bytes()).hexdigest() == digest
    assert reader.bag_info(tmp_path / 'killed_1').complete
    assert check_indexes(reader.bag_files(tmp_path / 'killed_1')[0]) == []


def _state(graph, state):
    return graph.wait_for_message(RecorderStatus, 'recorder_status', lambda s: s.state == state)


def _publish(publisher, indices):
    for i in indices:
        publisher.publish(String(data=str(i)))


def test_services_start_pause_resume_stop(ros_processes, ros_graph, tmp_path):
    first = ros_graph.node.create_publisher(String, 'service_test', RELIABLE)
    recorder = ros_processes.start(ros_processes.module(
        RECORDER, output_dir=str(tmp_path), bag_name='svc', autostart=False,
        topics=['/service_test', '/service_test_2'], status_period=0.05,
        discovery_period=0.05), name='recorder')
    _state(ros_graph, RecorderStatus.STATE_IDLE)
    started = ros_graph.call(Trigger, 'start_recording', Trigger.Request())
    assert started.success, started.message
    ros_graph.spin_until(lambda: first.get_subscription_count() > 0, 'the recorder')
    _publish(first, range(10))
    ros_graph.wait_for_message(RecorderStatus, 'recorder_status',
                               lambda s: _counts(s).get('/service_test') == 10)

    paused = ros_graph.call(SetBool, 'pause_recording', SetBool.Request(data=True))
    assert paused.success and _state(ros_graph, RecorderStatus.STATE_PAUSED)
    resumed = ros_graph.call(SetBool, 'pause_recording', SetBool.Request(data=False))
    assert resumed.success and _state(ros_graph, RecorderStatus.STATE_RECORDING)
    _publish(first, range(20, 30))
    ros_graph.wait_for_message(RecorderStatus, 'recorder_status',
                               lambda s: _counts(s).get('/service_test') == 20)
    assert ros_graph.call(SetBool, 'pause_recording', SetBool.Request(data=True)).success
    # Published while paused; processed while paused or after the stop, never written.
    _publish(first, range(30, 40))
    stopped = ros_graph.call(Trigger, 'stop_recording', Trigger.Request())
    assert stopped.success and _state(ros_graph, RecorderStatus.STATE_IDLE)
    recorded = [int(m.message.data) for m in reader.iter_messages(tmp_path / 'svc')]
    assert recorded == [*range(10), *range(20, 30)]
    assert reader.bag_info(tmp_path / 'svc').complete

    # A new start opens a new bag; a publisher created now is matched afresh.
    assert ros_graph.call(Trigger, 'start_recording', Trigger.Request()).success
    second = ros_graph.node.create_publisher(String, 'service_test_2', RELIABLE)
    ros_graph.spin_until(lambda: second.get_subscription_count() > 0, 'the new subscription')
    _publish(second, range(40, 45))
    ros_graph.wait_for_message(RecorderStatus, 'recorder_status',
                               lambda s: _counts(s).get('/service_test_2') == 5)
    assert recorder.stop() == 0, recorder.describe()
    assert [int(m.message.data) for m in reader.iter_messages(tmp_path / 'svc_1')] == \
        list(range(40, 45))


def test_unwritable_output_is_reported_and_the_node_keeps_serving(
        ros_processes, ros_graph, tmp_path):
    blocker = tmp_path / 'a_file'
    blocker.write_text('not a folder')
    recorder = ros_processes.start(ros_processes.module(
        RECORDER, output_dir=str(blocker / 'bags'), status_period=0.05), name='recorder')
    status = _state(ros_graph, RecorderStatus.STATE_ERROR)
    assert 'cannot create a bag' in status.message and str(blocker) in status.message
    again = ros_graph.call(Trigger, 'start_recording', Trigger.Request())
    assert not again.success and str(blocker) in again.message
    assert recorder.running()
    assert recorder.stop() == 0, recorder.describe()
    assert 'cannot create a bag' in recorder.output()


def _limit_file_size(limit):
    def apply():
        # Writes past `limit` bytes fail with EFBIG, as writes to a full disk fail with ENOSPC.
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    return apply


def test_full_disk_is_reported_and_the_node_keeps_running(ros_processes, ros_graph, tmp_path):
    limit = 4 * 1024 * 1024
    publisher = ros_graph.node.create_publisher(String, 'fill', RELIABLE)
    recorder = ros_processes.start(ros_processes.module(
        RECORDER, output_dir=str(tmp_path), bag_name='full', topics=['/fill'],
        chunk_size=64 * 1024, status_period=0.05, discovery_period=0.05), name='recorder',
        preexec_fn=_limit_file_size(limit))
    ros_graph.spin_until(lambda: publisher.get_subscription_count() > 0, 'the recorder')
    payload = 'x' * 20000
    for i in range(300):
        publisher.publish(String(data=f'{i} {payload}'))
    status = _state(ros_graph, RecorderStatus.STATE_ERROR)
    assert 'cannot write' in status.message and 'too large' in status.message.lower()
    assert ros_graph.call(Trigger, 'stop_recording', Trigger.Request()).success
    assert recorder.running()
    assert recorder.stop() == 0, recorder.describe()
    recovered = [int(m.message.data.split()[0])
                 for m in reader.iter_messages(tmp_path / 'full')]
    assert recovered and recovered == list(range(len(recovered)))


@pytest.mark.parametrize('name, value, match', [
    ('compression', 'bz2', 'compression'),
    ('output_dir', '', 'output_dir'),
])
def test_invalid_parameters_are_rejected(rclpy_context, name, value, match):
    from rclpy.parameter import Parameter

    from mtc_planner.ros.recorder import Recorder

    with pytest.raises(ValueError, match=match):
        Recorder(context=rclpy_context, parameter_overrides=[Parameter(name, value=value)])


def test_recorder_parameters_are_declared_read_only_with_descriptions(rclpy_context, tmp_path):
    from rclpy.parameter import Parameter

    from mtc_planner.ros.recorder import Recorder

    node = Recorder(context=rclpy_context, parameter_overrides=[
        Parameter('autostart', value=False), Parameter('output_dir', value=str(tmp_path))])
    try:
        names = ['output_dir', 'bag_name', 'topics', 'exclude_topics', 'include_hidden_topics',
                 'discovery_period', 'flush_period', 'status_period', 'chunk_size',
                 'compression', 'qos_depth', 'autostart']
        for descriptor in node.describe_parameters(names):
            assert descriptor.read_only and descriptor.description, descriptor.name
        assert node.state == RecorderStatus.STATE_IDLE
        assert node.set_parameters([Parameter('flush_period', value=2.0)])[0].successful is False
        assert node.config.flush_period == 0.5 and node.config.topics == ()
    finally:
        node.close()
        node.destroy_node()
