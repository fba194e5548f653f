# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
A rosbag2-layout MCAP writer built on the ``mcap`` library, without rclpy.

A bag is a folder holding ``metadata.yaml`` (the ``rosbag2_bagfile_information`` of rosbag2's
metadata version 9, as Jazzy writes it) and one MCAP file ``<folder name>_0.mcap`` written as
rosbag2's MCAP storage plugin writes it: profile ``ros2``, one schema per type (``pkg/msg/Type``,
encoding ``ros2msg``), one channel per topic (message encoding ``cdr``, metadata
``offered_qos_profiles`` and ``topic_type_hash``), log and publish time on every message, chunks
with message indexes, a summary with chunk indexes and statistics, and a ``rosbag2`` metadata
record holding the serialized bag metadata.

Crash safety: the MCAP records go straight to the operating system (no user-space buffer), so a
process killed with SIGKILL loses only the chunk that was still being filled. Call
:meth:`BagWriter.flush` regularly to bound that loss in time; it also rewrites ``metadata.yaml``,
so a killed recording keeps a metadata file that describes everything flushed.

QoS profiles are given as plain dicts with rosbag2's keys and string values (see
:func:`qos_profiles_yaml`); ``mtc_planner.ros.qos`` converts rclpy profiles to and from them.
"""

import os
import re
from datetime import datetime

import yaml
from mcap.writer import CompressionType, IndexType, Writer

from . import schema as _schema

__all__ = [
    'BagWriter',
    'DEFAULT_CHUNK_SIZE',
    'METADATA_FILE',
    'METADATA_VERSION',
    'qos_profiles_yaml',
]

#: Bytes of message data per chunk before the chunk is written out (smaller than rosbag2's
#: default so that a killed recorder loses little).
DEFAULT_CHUNK_SIZE = 256 * 1024
#: rosbag2 metadata version written (that of ROS 2 Jazzy).
METADATA_VERSION = 9
#: Name of the metadata file in a bag folder.
METADATA_FILE = 'metadata.yaml'

_COMPRESSION = {
    'none': CompressionType.NONE,
    'zstd': CompressionType.ZSTD,
    'lz4': CompressionType.LZ4,
}
# Attachments are never written, so no attachment index group (see _McapWriter).
_INDEX_TYPES = IndexType.CHUNK | IndexType.MESSAGE | IndexType.METADATA
_QOS_KEYS = (
    'history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan', 'liveliness',
    'liveliness_lease_duration', 'avoid_ros_namespace_conventions',
)
_NAME_PATTERN = re.compile(r'^[A-Za-z0-9_.\-]+$')


class _Dumper(yaml.SafeDumper):
    """YAML dumper that writes repeated values out (no ``&id`` anchors), as yaml-cpp does."""

    def ignore_aliases(self, data):
        return True


def _dump_yaml(document):
    return yaml.dump(document, Dumper=_Dumper, sort_keys=False, default_flow_style=False)


def qos_profiles_yaml(profiles):
    """
    Serialize offered QoS profiles as rosbag2 stores them in MCAP channel metadata.

    Parameters
    ----------
    profiles : sequence of dict
        One dict per publisher with keys ``history``, ``depth``, ``reliability``,
        ``durability``, ``deadline``, ``lifespan``, ``liveliness``,
        ``liveliness_lease_duration`` and ``avoid_ros_namespace_conventions``. Policies are
        rmw's lower-case names (``keep_last``, ``reliable``, ``transient_local``,
        ``automatic``, ``unknown``...); durations are ``{'sec': s, 'nsec': ns}``.

    Returns
    -------
    str
        A YAML sequence of mappings in that key order, without a trailing newline (as
        yaml-cpp's ``Dump`` writes it); ``''`` for no profiles.

    Raises
    ------
    ValueError
        If a profile misses a key.

    """
    ordered = []
    for index, profile in enumerate(profiles):
        missing = [key for key in _QOS_KEYS if key not in profile]
        if missing:
            raise ValueError(f'profiles[{index}] misses the QoS keys {missing}')
        ordered.append({key: profile[key] for key in _QOS_KEYS})
    if not ordered:
        return ''
    return _dump_yaml(ordered).rstrip('\n')


class _DirectFile:
    """
    A write-only file without user-space buffering, as the output stream of mcap.Writer.

    mcap.Writer wraps raw files in a BufferedWriter; this object is not a RawIOBase, so the
    writer uses it as it is and every record it emits reaches the operating system at once.
    """

    def __init__(self, path):
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o644)
        self._position = 0

    def write(self, data):
        view = memoryview(data)
        while view:
            written = os.write(self._fd, view)
            self._position += written
            view = view[written:]
        return len(data)

    def tell(self):
        return self._position

    def flush(self):
        """Do nothing: every write already reached the operating system."""

    def fsync(self):
        os.fsync(self._fd)

    def close(self):
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


class _McapWriter(Writer):
    """
    mcap.Writer that finishes files as the reference (C++) MCAP writer used by rosbag2 does.

    Two differences matter for a recorder. Schema and channel records are buffered in the
    open chunk, and mcap-python drops a chunk without messages when finishing, so a topic that
    got no message after the last chunk would be missing from the data section; here such a
    chunk is written. And mcap-python writes a summary offset for every summary group even when
    it is empty, which validators reject (pymcap-cli doctor: SUMMARY_OFFSET_WITHOUT_GROUP);
    here empty groups are left out. mcap-python has no public switch for either, hence its
    private attributes; test_bag_writer checks both behaviours.
    """

    def finish(self):
        builder = self._Writer__chunk_builder
        if builder.num_messages == 0 and builder.count > 0:
            # __finalize_chunk skips chunks without messages; reset() clears the count again.
            builder.num_messages = 1
            self._Writer__finalize_chunk()
        if self._Writer__statistics.chunk_count == 0 and builder.num_messages == 0:
            self._Writer__index_types &= ~IndexType.CHUNK
        if not self._Writer__schemas:
            self._Writer__repeat_schemas = False
        if not self._Writer__channels:
            self._Writer__repeat_channels = False
        super().finish()


def _default_bag_name(now):
    return now.strftime('rosbag2_%Y_%m_%d-%H_%M_%S')


def _create_bag_folder(directory, name):
    """Create a new folder ``directory/name``, adding ``_1``, ``_2``... if that one exists."""
    os.makedirs(directory, exist_ok=True)
    candidate = os.path.join(directory, name)
    suffix = 0
    while True:
        try:
            os.mkdir(candidate)
            return candidate
        except FileExistsError:
            suffix += 1
            candidate = os.path.join(directory, f'{name}_{suffix}')


class BagWriter:
    """
    Write one rosbag2 bag (a folder with ``metadata.yaml`` and one MCAP file).

    Parameters
    ----------
    directory : str or os.PathLike
        Folder in which the bag folder is created (created too if missing).
    name : str, optional
        Name of the bag folder; default ``rosbag2_YYYY_MM_DD-HH_MM_SS`` (local time), as
        ``ros2 bag record`` names it. An existing folder is never reused: ``_1``, ``_2``... is
        appended until the name is new.
    chunk_size : int, optional
        Bytes of records per chunk before the chunk is written out.
    compression : {'none', 'zstd', 'lz4'}, optional
        Chunk compression (rosbag2's default is none).
    ros_distro : str, optional
        Distribution recorded in the metadata; default ``$ROS_DISTRO`` or ``jazzy``.
    custom_data : dict of str to str, optional
        Free key-value pairs stored as the metadata's ``custom_data``.

    Raises
    ------
    ValueError
        If `name`, `chunk_size` or `compression` is invalid.
    OSError
        If the folder or the file cannot be created.

    Notes
    -----
    Not thread-safe: call it from one thread (the recorder calls it from its executor).

    """

    def __init__(self, directory, name=None, *, chunk_size=DEFAULT_CHUNK_SIZE,
                 compression='none', ros_distro=None, custom_data=None):
        if name is None or name == '':
            name = _default_bag_name(datetime.now())
        if not _NAME_PATTERN.match(name):
            raise ValueError(f'name must be a plain folder name (letters, digits, _.-), '
                             f'got {name!r}')
        if int(chunk_size) < 1:
            raise ValueError(f'chunk_size must be positive, got {chunk_size}')
        if compression not in _COMPRESSION:
            raise ValueError(f'compression must be one of {sorted(_COMPRESSION)}, '
                             f'got {compression!r}')
        self._path = _create_bag_folder(os.fspath(directory), name)
        self._file_name = os.path.basename(self._path) + '_0.mcap'
        self._ros_distro = ros_distro or os.environ.get('ROS_DISTRO') or 'jazzy'
        self._custom_data = dict(custom_data or {})
        self._schemas = {}
        self._topics = {}
        self._message_count = 0
        self._start_time = None
        self._end_time = None
        self._closed = False
        self._file = _DirectFile(os.path.join(self._path, self._file_name))
        self._writer = _McapWriter(
            self._file, chunk_size=int(chunk_size), compression=_COMPRESSION[compression],
            index_types=_INDEX_TYPES, use_chunking=True, use_statistics=True,
            use_summary_offsets=True, enable_crcs=True)
        self._writer.start(profile='ros2', library='mtc_planner BagWriter (mcap-python)')
        self._write_metadata_file()

    # -- properties ---------------------------------------------------------------------------

    @property
    def path(self):
        """Return the bag folder (str)."""
        return self._path

    @property
    def mcap_path(self):
        """Return the path of the MCAP file inside the bag folder (str)."""
        return os.path.join(self._path, self._file_name)

    @property
    def message_count(self):
        """Return the number of messages written so far, the open chunk included."""
        return self._message_count

    @property
    def topic_counts(self):
        """Return the messages written per topic (dict, in the order topics were added)."""
        return {topic: info['message_count'] for topic, info in self._topics.items()}

    @property
    def bytes_written(self):
        """Return the bytes of the MCAP file that have reached the operating system."""
        return self._file.tell()

    @property
    def closed(self):
        """Return whether :meth:`close` was called."""
        return self._closed

    def has_topic(self, topic):
        """Return whether `topic` was added."""
        return topic in self._topics

    # -- writing ------------------------------------------------------------------------------

    def add_topic(self, topic, type_name, *, offered_qos_profiles=(), type_description_hash=None,
                  message_definition=None, serialization_format='cdr'):
        """
        Add a topic (an MCAP channel, and a schema for its type if it has none yet).

        Parameters
        ----------
        topic : str
            Fully qualified topic name, e.g. ``/hand_position``.
        type_name : str
            ``pkg/msg/Type`` (``pkg/Type`` is accepted and normalized).
        offered_qos_profiles : sequence of dict, optional
            QoS of the topic's publishers, as for :func:`qos_profiles_yaml`.
        type_description_hash : str, optional
            RIHS01 hash of the type; default: the installed type's hash, or ``''`` if the type
            is not installed.
        message_definition : str, optional
            Full ``ros2msg`` definition; default: built from the installed interface files.
            When the type is not installed the schema is stored with an empty encoding and no
            text (the messages stay replayable, but not decodable without the type).
        serialization_format : str, optional
            Message encoding, ``cdr`` for ROS 2.

        Raises
        ------
        ValueError
            If `topic` was already added with another type, or `type_name` is invalid.

        """
        self._check_open()
        full_type = _schema.normalize_type_name(type_name)
        if topic in self._topics:
            if self._topics[topic]['type'] != full_type:
                raise ValueError(f'topic {topic} was added with type '
                                 f'{self._topics[topic]["type"]}, not {full_type}')
            return
        if not topic.startswith('/'):
            raise ValueError(f'topic must be a fully qualified name starting with /, '
                             f'got {topic!r}')
        if full_type not in self._schemas:
            encoding = 'ros2msg'
            if message_definition is None:
                try:
                    message_definition = _schema.message_definition(full_type)
                except _schema.InterfaceNotFoundError:
                    encoding, message_definition = '', ''
            self._schemas[full_type] = self._writer.register_schema(
                name=full_type, encoding=encoding, data=message_definition.encode('utf-8'))
        if type_description_hash is None:
            try:
                type_description_hash = _schema.type_hash(full_type)
            except _schema.InterfaceNotFoundError:
                type_description_hash = ''
        profiles = [dict(profile) for profile in offered_qos_profiles]
        channel_id = self._writer.register_channel(
            topic=topic, message_encoding=serialization_format,
            schema_id=self._schemas[full_type],
            metadata={'offered_qos_profiles': qos_profiles_yaml(profiles),
                      'topic_type_hash': type_description_hash})
        self._topics[topic] = {
            'channel_id': channel_id, 'type': full_type, 'profiles': profiles,
            'hash': type_description_hash, 'format': serialization_format, 'message_count': 0,
        }

    def write(self, topic, data, log_time, publish_time=None, sequence=0):
        """
        Write one serialized message.

        Parameters
        ----------
        topic : str
            A topic added with :meth:`add_topic`.
        data : bytes
            The serialized (CDR) message, stored as it is.
        log_time : int
            Receive time, ns since the epoch of the recording clock.
        publish_time : int, optional
            Publish (source) time, ns; default `log_time`.
        sequence : int, optional
            Publisher sequence number (stored modulo 2**32).

        Raises
        ------
        ValueError
            If `topic` was not added.
        OSError
            If the file cannot be written (disk full...).

        """
        self._check_open()
        info = self._topics.get(topic)
        if info is None:
            raise ValueError(f'topic {topic} was not added to the bag')
        log_time = int(log_time)
        publish_time = log_time if publish_time is None else int(publish_time)
        self._writer.add_message(channel_id=info['channel_id'], log_time=log_time, data=data,
                                 publish_time=publish_time, sequence=int(sequence) & 0xFFFFFFFF)
        info['message_count'] += 1
        self._message_count += 1
        self._start_time = log_time if self._start_time is None else min(self._start_time,
                                                                         log_time)
        self._end_time = log_time if self._end_time is None else max(self._end_time, log_time)

    def flush(self, fsync=False):
        """
        Write out the chunk being filled and refresh ``metadata.yaml``.

        Parameters
        ----------
        fsync : bool, optional
            Also ask the operating system to put the file on the disk (survives power loss,
            costs a disk round trip).

        Raises
        ------
        OSError
            If the file cannot be written.

        """
        self._check_open()
        self._writer.flush()
        if fsync:
            self._file.fsync()
        self._write_metadata_file()

    def close(self):
        """
        Finish the MCAP file (summary, indexes, footer) and write ``metadata.yaml``.

        Calling it again does nothing. If finishing fails (disk full), the file is closed as
        it is, readable up to its last complete chunk, and the error is raised.
        """
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.add_metadata(
                'rosbag2', {'serialized_metadata': _dump_yaml(self.metadata())})
            self._writer.finish()
        finally:
            self._file.close()
        self._write_metadata_file()

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()

    # -- metadata -----------------------------------------------------------------------------

    def metadata(self):
        """
        Return the bag metadata as rosbag2 stores it under ``rosbag2_bagfile_information``.

        Returns
        -------
        dict
            Keys ``version``, ``storage_identifier``, ``duration``, ``starting_time``,
            ``message_count``, ``topics_with_message_count``, ``compression_format``,
            ``compression_mode``, ``relative_file_paths``, ``files``, ``custom_data`` and
            ``ros_distro``; times in ns.

        """
        start = self._start_time or 0
        duration = {'nanoseconds': (self._end_time - start) if self._end_time else 0}
        starting_time = {'nanoseconds_since_epoch': start}
        topics = [{
            'topic_metadata': {
                'name': topic,
                'type': info['type'],
                'serialization_format': info['format'],
                'offered_qos_profiles': [dict(profile) for profile in info['profiles']],
                'type_description_hash': info['hash'],
            },
            'message_count': info['message_count'],
        } for topic, info in self._topics.items()]
        return {
            'version': METADATA_VERSION,
            'storage_identifier': 'mcap',
            'duration': duration,
            'starting_time': starting_time,
            'message_count': self._message_count,
            'topics_with_message_count': topics,
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [self._file_name],
            'files': [{'path': self._file_name, 'starting_time': dict(starting_time),
                       'duration': dict(duration), 'message_count': self._message_count}],
            'custom_data': dict(self._custom_data) or None,
            'ros_distro': self._ros_distro,
        }

    def _write_metadata_file(self):
        text = _dump_yaml({'rosbag2_bagfile_information': self.metadata()})
        target = os.path.join(self._path, METADATA_FILE)
        temporary = target + '.tmp'
        with open(temporary, 'w', encoding='utf-8') as stream:
            stream.write(text)
        os.replace(temporary, target)

    def _check_open(self):
        if self._closed:
            raise ValueError(f'the bag {self._path} is closed')
