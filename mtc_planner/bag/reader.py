# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Read rosbag2 MCAP recordings into numpy arrays, without ROS.

Messages are decoded with mcap-ros2-support from the schemas stored in the file, so no ROS
install and no message package is needed. A bag is a rosbag2 folder (``metadata.yaml`` and its
``.mcap`` files) or a single ``.mcap`` file.

Files that a killed recorder left without a summary are read too: the reader then scans the data
section from the start and stops at the first incomplete record, so it returns every message of
every complete chunk, and :attr:`BagInfo.complete` is False.

Decoded messages are flattened into columns named by their dotted field paths (``point.x``,
``header.stamp.sec``); a field inside an array of messages (``hand_path.x`` for a
``geometry_msgs/Point[] hand_path``) becomes one array per message. :func:`read_topic` stacks a
column over the messages along axis 0 when every message has the same shape there, so sample
``i`` of a topic is row ``i``.
"""

import math
import struct
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory

__all__ = [
    'BagInfo',
    'BagMessage',
    'TopicArrays',
    'TopicInfo',
    'bag_files',
    'bag_info',
    'flatten_message',
    'format_size',
    'iter_messages',
    'read_bag',
    'read_topic',
    'time_seconds',
]

# Everything a truncated or damaged file can raise while it is parsed.
_READ_ERRORS = (McapError, struct.error, EOFError, ValueError, KeyError, IndexError,
                UnicodeDecodeError, MemoryError, OSError)


@dataclass
class TopicInfo:
    """
    What a bag holds for one topic.

    Attributes
    ----------
    name : str
        Topic name.
    type : str
        ``pkg/msg/Type``.
    message_count : int
        Messages recorded.
    serialization_format : str
        Message encoding (``cdr``).
    offered_qos_profiles : str
        The publishers' QoS profiles, YAML as rosbag2 stores it.
    type_description_hash : str
        RIHS01 type hash, or ``''``.

    """

    name: str
    type: str
    message_count: int = 0
    serialization_format: str = 'cdr'
    offered_qos_profiles: str = ''
    type_description_hash: str = ''


@dataclass
class BagInfo:
    """
    Summary of a bag, from its MCAP summaries (or a scan of a file without one).

    Attributes
    ----------
    path : pathlib.Path
        The bag folder or file given.
    files : list of pathlib.Path
        Its MCAP files.
    topics : list of TopicInfo
        Topics, in channel order.
    message_count : int
        Messages in all files.
    start_time, end_time : int
        Log time of the first and last message, ns (0 when there is none).
    size : int
        Bytes of all files.
    complete : bool
        Whether every file has its summary (False for a file a killed recorder left).
    ros_distro : str
        From ``metadata.yaml`` when there is one, else ``''``.
    compression : str
        Chunk compression of the first chunk (``''`` for none).

    """

    path: Path
    files: list = field(default_factory=list)
    topics: list = field(default_factory=list)
    message_count: int = 0
    start_time: int = 0
    end_time: int = 0
    size: int = 0
    complete: bool = True
    ros_distro: str = ''
    compression: str = ''

    @property
    def duration(self):
        """Return ``end_time - start_time``, ns."""
        return self.end_time - self.start_time

    def topic(self, name):
        """Return the :class:`TopicInfo` of topic `name` (KeyError if absent)."""
        for info in self.topics:
            if info.name == name:
                return info
        raise KeyError(f'topic {name} is not in {self.path}')


@dataclass
class BagMessage:
    """
    One recorded message.

    Attributes
    ----------
    topic : str
        Topic name.
    type : str
        ``pkg/msg/Type`` (the schema name).
    log_time, publish_time : int
        Receive and publish time, ns.
    sequence : int
        Sequence number stored with the message.
    data : bytes
        The serialized message, as recorded.
    message : object or None
        The decoded message (attribute access by field name), when decoding was asked for and
        the schema allows it; None otherwise.

    """

    topic: str
    type: str
    log_time: int
    publish_time: int
    sequence: int
    data: bytes
    message: object = None


@dataclass
class TopicArrays:
    """
    The messages of one topic as numpy arrays, sample ``i`` in row ``i``.

    Attributes
    ----------
    topic : str
        Topic name.
    type : str
        ``pkg/msg/Type``.
    log_time, publish_time : numpy.ndarray
        Receive and publish times, ns, int64, shape (N,).
    fields : dict of str to numpy.ndarray
        One column per flattened field path (see :func:`flatten_message`): shape (N,) for
        scalars, (N, ...) when every message has the same shape there, otherwise an object
        array of shape (N,) holding one array per message.
    messages : list
        The decoded messages, in the same order.

    """

    topic: str
    type: str
    log_time: np.ndarray
    publish_time: np.ndarray
    fields: dict
    messages: list

    def __len__(self):
        return len(self.log_time)

    def __getitem__(self, name):
        """Return column `name` (KeyError naming the available columns if absent)."""
        try:
            return self.fields[name]
        except KeyError:
            raise KeyError(f'{self.topic} has no field {name!r}; fields: '
                           f'{sorted(self.fields)}') from None


def time_seconds(sec, nanosec):
    """
    Return ``builtin_interfaces`` times or durations as seconds.

    Parameters
    ----------
    sec, nanosec : array_like
        Integer seconds and nanoseconds, any matching shapes.

    Returns
    -------
    numpy.ndarray
        ``sec + 1e-9 * nanosec``, float64, s.

    """
    return np.asarray(sec, dtype=np.float64) + 1e-9 * np.asarray(nanosec, dtype=np.float64)


def bag_files(path):
    """
    Return the MCAP files of a bag folder (or the file itself).

    Parameters
    ----------
    path : str or os.PathLike
        A bag folder or an ``.mcap`` file.

    Returns
    -------
    list of pathlib.Path
        The files named in ``metadata.yaml`` that exist, else every ``*.mcap`` in the folder,
        in name order.

    Raises
    ------
    FileNotFoundError
        If `path` does not exist or the folder holds no MCAP file.

    """
    path = Path(path)
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise FileNotFoundError(f'no bag at {path}')
    files = []
    metadata = _read_metadata_file(path)
    if metadata:
        files = [path / name for name in metadata.get('relative_file_paths') or []
                 if (path / name).is_file()]
    if not files:
        files = sorted(path.glob('*.mcap'))
    if not files:
        raise FileNotFoundError(f'no .mcap file in {path}')
    return files


def _read_metadata_file(folder):
    target = Path(folder) / 'metadata.yaml'
    if not target.is_file():
        return {}
    try:
        document = yaml.safe_load(target.read_text(encoding='utf-8')) or {}
    except yaml.YAMLError:
        return {}
    return document.get('rosbag2_bagfile_information') or {}


def _summary(stream):
    """Return the summary of an MCAP file, or None if it has none (truncated file)."""
    try:
        summary = SeekingReader(stream).get_summary()
    except _READ_ERRORS:
        return None
    if summary is None or summary.statistics is None:
        return None
    return summary


def _scan(stream):
    """Yield (schema, channel, message) in file order, stopping at the first broken record."""
    stream.seek(0)
    schemas = {}
    channels = {}
    try:
        for record in StreamReader(stream, record_size_limit=1 << 31).records:
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message) and record.channel_id in channels:
                channel = channels[record.channel_id]
                yield schemas.get(channel.schema_id), channel, record
    except _READ_ERRORS:
        return


class _Decoders:
    """Decoders per schema, built once; a schema that cannot be decoded warns once."""

    def __init__(self):
        self._factory = DecoderFactory()
        self._decoders = {}

    def decode(self, schema, channel, message):
        key = None if schema is None else (schema.id, schema.name)
        if key not in self._decoders:
            decoder, reason = None, None
            try:
                decoder = self._factory.decoder_for(channel.message_encoding, schema)
            except Exception as error:  # noqa: B902 - any schema parser failure is reported
                reason = str(error)
            if decoder is None:
                reason = reason or (f'no ros2msg definition of '
                                    f'{schema.name if schema else "its type"} in the file')
                warnings.warn(f'cannot decode {channel.topic}: {reason}', stacklevel=3)
            self._decoders[key] = decoder
        decoder = self._decoders[key]
        return None if decoder is None else decoder(message.data)


def iter_messages(path, topics=None, *, decode=True):
    """
    Iterate over the messages of a bag.

    Parameters
    ----------
    path : str or os.PathLike
        A bag folder or an ``.mcap`` file.
    topics : iterable of str, optional
        Only these topics; default all.
    decode : bool, optional
        Decode the messages (:attr:`BagMessage.message`); False leaves it None.

    Yields
    ------
    BagMessage
        In log-time order within each file that has a summary; in file order in a file
        without one (a recorder writes in receive order, so that is nearly the same).

    """
    wanted = None if topics is None else set(topics)
    decoders = _Decoders()
    for file_path in bag_files(path):
        with open(file_path, 'rb') as stream:
            summary = _summary(stream)
            if summary is not None and summary.chunk_indexes:
                source = SeekingReader(stream).iter_messages(
                    topics=None if wanted is None else sorted(wanted), log_time_order=True)
            else:
                source = _scan(stream)
            for schema, channel, message in source:
                if wanted is not None and channel.topic not in wanted:
                    continue
                yield BagMessage(
                    topic=channel.topic,
                    type=schema.name if schema is not None else '',
                    log_time=message.log_time, publish_time=message.publish_time,
                    sequence=message.sequence, data=bytes(message.data),
                    message=decoders.decode(schema, channel, message) if decode else None)


def bag_info(path):
    """
    Summarize a bag: topics, types, counts, time range, size, completeness.

    Parameters
    ----------
    path : str or os.PathLike
        A bag folder or an ``.mcap`` file.

    Returns
    -------
    BagInfo

    """
    path = Path(path)
    info = BagInfo(path=path, files=bag_files(path))
    if path.is_dir():
        info.ros_distro = str(_read_metadata_file(path).get('ros_distro') or '')
    topics = {}
    starts, ends = [], []
    for file_path in info.files:
        info.size += file_path.stat().st_size
        with open(file_path, 'rb') as stream:
            summary = _summary(stream)
            if summary is not None:
                channels = summary.channels
                schemas = summary.schemas
                counts = dict(summary.statistics.channel_message_counts)
                if summary.statistics.message_count:
                    starts.append(summary.statistics.message_start_time)
                    ends.append(summary.statistics.message_end_time)
                if summary.chunk_indexes and not info.compression:
                    info.compression = summary.chunk_indexes[0].compression
            else:
                info.complete = False
                channels, schemas, counts = {}, {}, {}
                for schema, channel, message in _scan(stream):
                    channels[channel.id] = channel
                    if schema is not None:
                        schemas[schema.id] = schema
                    counts[channel.id] = counts.get(channel.id, 0) + 1
                    starts.append(message.log_time)
                    ends.append(message.log_time)
        for channel_id, channel in sorted(channels.items()):
            schema = schemas.get(channel.schema_id)
            entry = topics.setdefault(channel.topic, TopicInfo(
                name=channel.topic, type=schema.name if schema is not None else '',
                serialization_format=channel.message_encoding,
                offered_qos_profiles=channel.metadata.get('offered_qos_profiles', ''),
                type_description_hash=channel.metadata.get('topic_type_hash', '')))
            entry.message_count += counts.get(channel_id, 0)
    info.topics = list(topics.values())
    info.message_count = sum(topic.message_count for topic in info.topics)
    if starts:
        info.start_time, info.end_time = min(starts), max(ends)
    return info


def _is_message(value):
    return hasattr(value, '__slots__') and hasattr(type(value), '_type')


def _leaf(value):
    if isinstance(value, (bytes, bytearray)):
        return np.frombuffer(bytes(value), dtype=np.uint8)
    if isinstance(value, (list, tuple)):
        return np.asarray(value)
    return value


def flatten_message(message, prefix=''):
    """
    Flatten a decoded message into a dict of dotted field paths.

    Parameters
    ----------
    message : object
        A message decoded by mcap-ros2-support (or any object whose ``__slots__`` are its
        fields).
    prefix : str, optional
        Prepended to every key.

    Returns
    -------
    dict of str to object
        Scalars as Python/numpy scalars, primitive arrays as numpy arrays (``uint8[]`` as
        uint8), and for an array of M messages one numpy array of shape (M, ...) per field
        path inside it. An empty array of messages gives one empty array under its own name.

    """
    flat = {}
    for name in message.__slots__:
        value = getattr(message, name)
        key = prefix + name
        if _is_message(value):
            flat.update(flatten_message(value, key + '.'))
        elif isinstance(value, (list, tuple)) and value and _is_message(value[0]):
            rows = [flatten_message(element) for element in value]
            for sub_key in rows[0]:
                flat[f'{key}.{sub_key}'] = _stack([row[sub_key] for row in rows])
        elif isinstance(value, (list, tuple)) and not value:
            flat[key] = np.empty(0)
        else:
            flat[key] = _leaf(value)
    return flat


def _stack(values):
    """Stack per-message values along a new axis 0, or keep them apart if shapes differ."""
    arrays = [np.asarray(value) for value in values]
    shapes = {array.shape for array in arrays}
    if len(shapes) == 1:
        return np.stack(arrays) if arrays else np.empty(0)
    ragged = np.empty(len(arrays), dtype=object)
    for index, array in enumerate(arrays):
        ragged[index] = array
    return ragged


def _topic_arrays(topic, type_name, messages):
    rows = [flatten_message(message.message) for message in messages]
    keys = []
    for row in rows:
        keys.extend(key for key in row if key not in keys)
    columns = {}
    for key in keys:
        columns[key] = _stack([row.get(key, np.empty(0)) for row in rows])
    return TopicArrays(
        topic=topic, type=type_name,
        log_time=np.array([message.log_time for message in messages], dtype=np.int64),
        publish_time=np.array([message.publish_time for message in messages], dtype=np.int64),
        fields=columns, messages=[message.message for message in messages])


def read_bag(path, topics=None):
    """
    Read a bag into numpy arrays, one :class:`TopicArrays` per topic.

    Parameters
    ----------
    path : str or os.PathLike
        A bag folder or an ``.mcap`` file.
    topics : iterable of str, optional
        Only these topics; default all. Names without a leading ``/`` match ``/name``.

    Returns
    -------
    dict of str to TopicArrays
        Keyed by topic name, messages sorted by log time. Topics whose messages cannot be
        decoded (no schema) are left out with a warning.

    """
    wanted = None if topics is None else {_absolute(name) for name in topics}
    grouped = {}
    types = {}
    for message in iter_messages(path, wanted):
        if message.message is None:
            continue
        grouped.setdefault(message.topic, []).append(message)
        types[message.topic] = message.type
    result = {}
    for topic, messages in grouped.items():
        messages.sort(key=lambda item: item.log_time)
        result[topic] = _topic_arrays(topic, types[topic], messages)
    return result


def read_topic(path, topic):
    """
    Read one topic of a bag into numpy arrays.

    Parameters
    ----------
    path : str or os.PathLike
        A bag folder or an ``.mcap`` file.
    topic : str
        Topic name (``/hand_position`` or ``hand_position``).

    Returns
    -------
    TopicArrays
        Empty arrays if the topic has no decodable message.

    Raises
    ------
    KeyError
        If the bag has no such topic.

    """
    name = _absolute(topic)
    info = bag_info(path)
    type_name = info.topic(name).type
    arrays = read_bag(path, [name]).get(name)
    if arrays is None:
        arrays = TopicArrays(topic=name, type=type_name, log_time=np.empty(0, dtype=np.int64),
                             publish_time=np.empty(0, dtype=np.int64), fields={}, messages=[])
    return arrays


def _absolute(topic):
    return topic if topic.startswith('/') else '/' + topic


def format_size(size):
    """Return a byte count as ``ros2 bag info`` prints it (B, KiB, MiB, GiB)."""
    units = ['B', 'KiB', 'MiB', 'GiB', 'TiB']
    exponent = 0 if size <= 0 else min(int(math.log(size, 1024)), len(units) - 1)
    return f'{size / 1024 ** exponent:.1f} {units[exponent]}'
