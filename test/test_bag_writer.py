# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""The bag writer and reader without ROS processes: layout, round trips, truncation, errors."""

import errno
import hashlib
from pathlib import Path
import shutil

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point, PointStamped
from mcap.reader import make_reader
from mcap_ros2._dynamic import generate_dynamic
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import String, UInt8MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
import yaml

from mcap_check import assert_same_values, check_indexes, pymcap_cli, pymcap_doctor
from mtc_planner.bag import reader, schema, writer
from mtc_planner.bag.writer import BagWriter, qos_profiles_yaml

INFINITE = {'sec': 9223372036, 'nsec': 854775807}
PROFILE = {'history': 'unknown', 'depth': 0, 'reliability': 'reliable',
           'durability': 'transient_local', 'deadline': INFINITE, 'lifespan': INFINITE,
           'liveliness': 'automatic', 'liveliness_lease_duration': INFINITE,
           'avoid_ros_namespace_conventions': False}
T0 = 1_700_000_000_000_000_000
TOPICS = {
    '/chatter': String,
    '/hand_position': PointStamped,
    '/joint_states': JointState,
    '/planned_trajectory': JointTrajectory,
    '/blob': UInt8MultiArray,
}


def sample(topic, i, rng):
    """Return message `i` of `topic` with values drawn from `rng`."""
    if topic == '/chatter':
        return String(data=f'message {i} \u00e9')
    if topic == '/hand_position':
        msg = PointStamped()
        msg.header.stamp.sec, msg.header.stamp.nanosec = 100 + i, 1000 * i
        msg.header.frame_id = 'shoulder'
        msg.point = Point(x=float(rng.normal()), y=float(rng.normal()), z=0.0)
        return msg
    if topic == '/joint_states':
        return JointState(name=['shoulder', 'elbow'], position=rng.normal(size=2).tolist(),
                          velocity=rng.normal(size=2).tolist(), effort=[])
    if topic == '/planned_trajectory':
        points = [JointTrajectoryPoint(positions=rng.normal(size=2).tolist(),
                                       time_from_start=Duration(sec=k, nanosec=5 * k))
                  for k in range(i % 4)]
        return JointTrajectory(joint_names=['shoulder', 'elbow'], points=points)
    return UInt8MultiArray(data=rng.integers(0, 256, size=i % 7).astype(np.uint8).tobytes())


def write_bag(directory, count=40, seed=1, **options):
    """Write `count` messages per topic, interleaved, 1 ms apart; return writer, messages."""
    rng = np.random.default_rng(seed)
    published = []
    with BagWriter(directory, 'sample', **options) as bag:
        for topic, message_type in TOPICS.items():
            bag.add_topic(topic, message_type.__module__.split('.')[0] + '/msg/'
                          + message_type.__name__, offered_qos_profiles=[PROFILE])
        stamp = T0
        for i in range(count):
            for topic in TOPICS:
                message = sample(topic, i, rng)
                bag.write(topic, serialize_message(message), stamp, stamp - 1000, sequence=i)
                published.append((topic, stamp, message))
                stamp += 1_000_000
            if i % 10 == 9:
                bag.flush()
    return bag, published


@pytest.fixture
def sample_bag(tmp_path):
    return write_bag(tmp_path)


def test_layout_and_metadata(sample_bag):
    bag, published = sample_bag
    folder = Path(bag.path)
    assert sorted(p.name for p in folder.iterdir()) == ['metadata.yaml', 'sample_0.mcap']
    info = yaml.safe_load((folder / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert list(info) == ['version', 'storage_identifier', 'duration', 'starting_time',
                          'message_count', 'topics_with_message_count', 'compression_format',
                          'compression_mode', 'relative_file_paths', 'files', 'custom_data',
                          'ros_distro']
    assert (info['version'], info['storage_identifier']) == (9, 'mcap')
    assert info['message_count'] == len(published)
    assert info['starting_time'] == {'nanoseconds_since_epoch': T0}
    assert info['duration'] == {'nanoseconds': published[-1][1] - T0}
    assert info['relative_file_paths'] == ['sample_0.mcap']
    assert info['files'] == [{'path': 'sample_0.mcap', 'starting_time': info['starting_time'],
                              'duration': info['duration'], 'message_count': len(published)}]
    topics = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    assert list(topics) == list(TOPICS)
    point = topics['/hand_position']
    assert point['message_count'] == 40
    assert point['topic_metadata'] == {
        'name': '/hand_position', 'type': 'geometry_msgs/msg/PointStamped',
        'serialization_format': 'cdr', 'offered_qos_profiles': [PROFILE],
        'type_description_hash': schema.type_hash('geometry_msgs/msg/PointStamped')}


def test_mcap_records_follow_rosbag2(sample_bag):
    bag, _ = sample_bag
    with open(bag.mcap_path, 'rb') as stream:
        mcap = make_reader(stream)
        assert mcap.get_header().profile == 'ros2'
        summary = mcap.get_summary()
        for channel in summary.channels.values():
            found = summary.schemas[channel.schema_id]
            assert found.encoding == 'ros2msg'
            assert found.data.decode() == schema.message_definition(found.name)
            assert channel.message_encoding == 'cdr'
            assert set(channel.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
            assert yaml.safe_load(channel.metadata['offered_qos_profiles']) == [PROFILE]
            assert channel.metadata['topic_type_hash'] == schema.type_hash(found.name)
        [record] = [m for m in mcap.iter_metadata() if m.name == 'rosbag2']
        stored = yaml.safe_load(record.metadata['serialized_metadata'])
        assert stored['message_count'] == bag.message_count
        assert summary.statistics.chunk_count > 1
        assert all(index.message_index_offsets for index in summary.chunk_indexes)


def test_values_round_trip_through_two_independent_decoders(sample_bag):
    bag, published = sample_bag
    with open(bag.mcap_path, 'rb') as stream:
        decoded = list(make_reader(stream, decoder_factories=[DecoderFactory()])
                       .iter_decoded_messages(log_time_order=True))
    assert len(decoded) == len(published)
    for (schema_, channel, message, value), (topic, stamp, original) in zip(decoded, published):
        assert (channel.topic, message.log_time, message.publish_time) == \
            (topic, stamp, stamp - 1000)
        assert_same_values(value, original)
        assert deserialize_message(message.data, TOPICS[topic]) == original


def test_reader_gives_numpy_columns(sample_bag):
    bag, published = sample_bag
    arrays = reader.read_bag(bag.path)
    assert set(arrays) == set(TOPICS)
    points = arrays['/hand_position']
    expected = [m for t, _, m in published if t == '/hand_position']
    np.testing.assert_array_equal(points['point.x'], [m.point.x for m in expected])
    np.testing.assert_array_equal(points.log_time,
                                  [s for t, s, _ in published if t == '/hand_position'])
    assert points['header.frame_id'].tolist() == ['shoulder'] * 40
    stamps = reader.time_seconds(points['header.stamp.sec'], points['header.stamp.nanosec'])
    np.testing.assert_allclose(stamps, [100 + i + 1e-6 * i for i in range(40)], rtol=0,
                               atol=1e-9)
    joints = arrays['/joint_states']
    assert joints['position'].shape == (40, 2)
    states = [m for t, _, m in published if t == '/joint_states']
    np.testing.assert_array_equal(joints['position'][7], states[7].position)
    # A field inside an array of messages: one array per message, ragged here (0..3 points).
    trajectory = arrays['/planned_trajectory']
    assert trajectory['points.positions'].dtype == object
    assert trajectory['points.positions'][3].shape == (3, 2)
    assert trajectory['points.time_from_start.sec'][3].tolist() == [0, 1, 2]
    blob = arrays['/blob']['data']
    assert blob[5].dtype == np.uint8 and blob[5].shape == (5,)
    with pytest.raises(KeyError, match='point.x'):
        points['point.w']


def test_bag_info_from_the_summary(sample_bag):
    bag, published = sample_bag
    info = reader.bag_info(bag.path)
    assert info.complete and info.message_count == len(published)
    assert (info.start_time, info.end_time) == (T0, published[-1][1])
    assert [(t.name, t.type, t.message_count) for t in info.topics] == [
        (topic, schema.normalize_type_name(cls.__module__.split('.')[0] + '/' + cls.__name__),
         40) for topic, cls in TOPICS.items()]
    assert reader.bag_info(bag.mcap_path).message_count == len(published)


def test_files_pass_the_index_consistency_check(tmp_path):
    for compression in ('none', 'zstd', 'lz4'):
        bag, _ = write_bag(tmp_path / compression, count=30, compression=compression,
                           chunk_size=4096)
        assert check_indexes(bag.mcap_path) == [], compression


def test_index_check_finds_a_broken_index(sample_bag):
    bag, _ = sample_bag
    data = bytearray(Path(bag.mcap_path).read_bytes())
    # Shift the first message index entry's offset by corrupting the first chunk index.
    with open(bag.mcap_path, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    first = summary.chunk_indexes[0]
    offset = next(iter(first.message_index_offsets.values()))
    # Message index: opcode, length, channel id (2), records length (4), then (time, offset).
    entry = offset + 1 + 8 + 2 + 4 + 8
    data[entry] ^= 0x10
    broken = bag.mcap_path + '.broken'
    Path(broken).write_bytes(bytes(data))
    assert any('index entry' in problem for problem in check_indexes(broken))


@pytest.mark.skipif(pymcap_cli() is None, reason='pymcap-cli not installed: pin '
                    'pymcap-cli==0.34.0 in requirements.txt')
def test_files_pass_pymcap_cli_doctor(tmp_path):
    bag, _ = write_bag(tmp_path / 'full', count=30, chunk_size=4096)
    empty = BagWriter(tmp_path, 'empty')
    empty.add_topic('/never', 'std_msgs/msg/String')
    empty.close()
    for path in (bag.mcap_path, empty.mcap_path):
        code, findings = pymcap_doctor(path)
        problems = [f for f in findings if f['severity'] != 'info']
        assert code == 0 and not problems, problems


def test_truncated_file_reads_every_complete_chunk(tmp_path):
    bag, published = write_bag(tmp_path, count=60, chunk_size=2048)
    data = Path(bag.mcap_path).read_bytes()
    with open(bag.mcap_path, 'rb') as stream:
        chunk_indexes = make_reader(stream).get_summary().chunk_indexes
    assert len(chunk_indexes) > 5
    ends = sorted((c.chunk_start_offset + c.chunk_length, c.message_end_time)
                  for c in chunk_indexes)
    rng = np.random.default_rng(7)
    cuts = sorted({*(end for end, _ in ends), *(end - 1 for end, _ in ends),
                   *rng.integers(8, len(data), size=40).tolist()})
    for cut in cuts:
        truncated = tmp_path / 'cut.mcap'
        truncated.write_bytes(data[:cut])
        complete = [stamp for end, stamp in ends if end <= cut]
        last = complete[-1] if complete else -1
        expected = [(t, s) for t, s, _ in published if s <= last]
        got = [(m.topic, m.log_time) for m in reader.iter_messages(truncated)]
        assert got == expected, cut
        info = reader.bag_info(truncated)
        assert info.message_count == len(expected) and (info.complete == (cut == len(data)))
    # Decoded values of a truncated file are those that were written.
    truncated.write_bytes(data[:ends[2][0] + 10])
    for message, (topic, stamp, original) in zip(reader.iter_messages(truncated), published):
        assert deserialize_message(message.data, TOPICS[topic]) == original


def test_never_overwrites(tmp_path):
    first, _ = write_bag(tmp_path)
    digest = hashlib.sha256(Path(first.mcap_path).read_bytes()).hexdigest()
    second, _ = write_bag(tmp_path, count=3)
    third = BagWriter(tmp_path, 'sample')
    third.close()
    assert [first.path, second.path, third.path] == [
        str(tmp_path / 'sample'), str(tmp_path / 'sample_1'), str(tmp_path / 'sample_2')]
    assert hashlib.sha256(Path(first.mcap_path).read_bytes()).hexdigest() == digest
    default = BagWriter(tmp_path)
    default.close()
    assert default.path.split('/')[-1].startswith('rosbag2_')


def test_disk_full_raises_and_leaves_a_readable_file(tmp_path, monkeypatch):
    bag = BagWriter(tmp_path, 'full', chunk_size=1024)
    bag.add_topic('/chatter', 'std_msgs/msg/String')
    for i in range(50):
        bag.write('/chatter', serialize_message(String(data=f'{i}' * 20)), T0 + i)
    bag.flush()
    written = bag.bytes_written
    real_write = writer.os.write

    def full(fd, data):
        if fd == bag._file._fd:
            raise OSError(errno.ENOSPC, 'No space left on device')
        return real_write(fd, data)

    monkeypatch.setattr(writer.os, 'write', full)
    with pytest.raises(OSError, match='space'):
        for i in range(200):
            bag.write('/chatter', serialize_message(String(data='x' * 100)), T0 + 50 + i)
    with pytest.raises(OSError):
        bag.close()
    monkeypatch.undo()
    assert bag.closed and bag.bytes_written == written
    assert len(list(reader.iter_messages(bag.path))) == 50


def test_invalid_use_is_rejected(tmp_path):
    with pytest.raises(ValueError, match='name'):
        BagWriter(tmp_path, '../escape')
    with pytest.raises(ValueError, match='chunk_size'):
        BagWriter(tmp_path, 'a', chunk_size=0)
    with pytest.raises(ValueError, match='compression'):
        BagWriter(tmp_path, 'b', compression='bz2')
    bag = BagWriter(tmp_path, 'c')
    with pytest.raises(ValueError, match='topic'):
        bag.add_topic('relative', 'std_msgs/msg/String')
    bag.add_topic('/x', 'std_msgs/msg/String')
    bag.add_topic('/x', 'std_msgs/String')
    with pytest.raises(ValueError, match='added with type'):
        bag.add_topic('/x', 'std_msgs/msg/Header')
    with pytest.raises(ValueError, match='not added'):
        bag.write('/y', b'', T0)
    bag.close()
    bag.close()
    with pytest.raises(ValueError, match='closed'):
        bag.write('/x', b'', T0)
    with pytest.raises(ValueError, match='QoS keys'):
        qos_profiles_yaml([{'history': 'keep_last'}])


def test_uninstalled_type_is_stored_without_definition(tmp_path):
    bag = BagWriter(tmp_path, 'unknown')
    bag.add_topic('/mystery', 'nobody_msgs/msg/Mystery')
    bag.write('/mystery', b'\x00\x01\x00\x00\x01\x02', T0)
    bag.close()
    with open(bag.mcap_path, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    [found] = summary.schemas.values()
    assert (found.name, found.encoding, found.data) == ('nobody_msgs/msg/Mystery', '', b'')
    with pytest.warns(UserWarning, match='mystery'):
        [message] = reader.iter_messages(bag.path)
    assert message.message is None and message.data == b'\x00\x01\x00\x00\x01\x02'
    assert check_indexes(bag.mcap_path) == []


def test_qos_yaml_is_laid_out_as_rosbag2_writes_it():
    assert qos_profiles_yaml([PROFILE]) == '\n'.join([
        '- history: unknown', '  depth: 0', '  reliability: reliable',
        '  durability: transient_local', '  deadline:', '    sec: 9223372036',
        '    nsec: 854775807', '  lifespan:', '    sec: 9223372036', '    nsec: 854775807',
        '  liveliness: automatic', '  liveliness_lease_duration:', '    sec: 9223372036',
        '    nsec: 854775807', '  avoid_ros_namespace_conventions: false'])
    assert qos_profiles_yaml([]) == ''


def test_flatten_message_handles_nesting_and_empty_arrays():
    decoded = reader.flatten_message(_decode(JointTrajectory(joint_names=['a'])))
    assert decoded['points'].shape == (0,)
    assert decoded['joint_names'].tolist() == ['a']
    assert decoded['header.stamp.sec'] == 0


def _decode(message):
    type_name = message.__module__.split('.')[0] + '/msg/' + type(message).__name__
    return generate_dynamic(type_name, schema.message_definition(type_name))[type_name](
        serialize_message(message))


def test_metadata_file_is_refreshed_on_flush(tmp_path):
    bag = BagWriter(tmp_path, 'live')
    bag.add_topic('/chatter', 'std_msgs/msg/String')
    bag.write('/chatter', serialize_message(String(data='a')), T0)
    bag.flush()
    copy = tmp_path / 'copy'
    shutil.copytree(bag.path, copy)
    bag.close()
    info = yaml.safe_load((copy / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['message_count'] == 1
    assert reader.bag_info(copy).message_count == 1
