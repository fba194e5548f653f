# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
``recorder_node``: record the topics of the ROS graph to MCAP, in rosbag2's bag layout.

The node polls the graph for topics (all of them, or the ``topics`` parameter's list) and
subscribes to each new one as soon as it has a publisher, with raw subscriptions, so the stored
bytes are exactly the CDR that was published, and with a QoS that matches every publisher
(reliable / transient local only when all publishers offer it, as rosbag2 does). The publishers'
offered QoS profiles and type hash go into the bag with each topic. Writing is done by
:class:`mtc_planner.bag.writer.BagWriter`; the chunk being filled is written out every
``flush_period`` seconds, so a recorder killed with SIGKILL loses at most that chunk, and SIGINT
or SIGTERM leaves a complete, indexed file.

Interface (names relative to the node's namespace):

- publishes ``recorder_status`` (mtc_planner_msgs/RecorderStatus, reliable, transient local,
  depth 1) every ``status_period`` seconds and on every change of state;
- serves ``start_recording`` (std_srvs/Trigger: open a new bag, or resume a paused one),
  ``pause_recording`` (std_srvs/SetBool: true pauses, false resumes; the bag stays open) and
  ``stop_recording`` (std_srvs/Trigger: finish the bag).

When the output cannot be written (folder not creatable, disk full), the node logs the error,
reports ``STATE_ERROR`` with the reason, and keeps running; ``start_recording`` tries again with
a new bag.
"""

from dataclasses import dataclass
from functools import partial
import re

from mtc_planner_msgs.msg import RecorderStatus
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
)
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import SetBool, Trigger

from mtc_planner.bag.schema import InterfaceNotFoundError, type_hash
from mtc_planner.bag.writer import BagWriter, DEFAULT_CHUNK_SIZE
from mtc_planner.ros.bag_io import message_class, profile_from_qos, request_qos
from mtc_planner.ros.runner import run_node

__all__ = ['Recorder', 'RecorderConfig', 'main']

_COMPRESSIONS = ('none', 'zstd', 'lz4')
_VALID_HASH = re.compile(r'^RIHS01_(?!0{64}$)[0-9a-f]{64}$')
STATUS_TOPIC = 'recorder_status'


@dataclass(frozen=True)
class RecorderConfig:
    """
    Settings of the recorder, read once from the node's parameters.

    Attributes
    ----------
    output_dir : str
        Folder in which bag folders are created.
    bag_name : str
        Name of the bag folder; ``''`` for ``rosbag2_YYYY_MM_DD-HH_MM_SS``. An existing
        folder is never reused (``_1``, ``_2``... is appended).
    topics : tuple of str
        Topics to record; empty for every topic on the graph.
    exclude_topics : tuple of str
        Topics never recorded.
    include_hidden_topics : bool
        Also record hidden topics (a name part starting with ``_``, e.g. action topics).
    discovery_period : float
        Period of the graph polling for new topics, s.
    flush_period : float
        Period of writing out the chunk being filled, s (bounds what SIGKILL loses).
    status_period : float
        Period of the status message, s.
    chunk_size : int
        Bytes per MCAP chunk before it is written out regardless of the period.
    compression : str
        Chunk compression: none, zstd or lz4.
    qos_depth : int
        Keep-last depth of the recording subscriptions (messages queued per topic).
    autostart : bool
        Start recording when the node starts.

    """

    output_dir: str = 'runs'
    bag_name: str = ''
    topics: tuple = ()
    exclude_topics: tuple = ()
    include_hidden_topics: bool = False
    discovery_period: float = 0.2
    flush_period: float = 0.5
    status_period: float = 1.0
    chunk_size: int = DEFAULT_CHUNK_SIZE
    compression: str = 'none'
    qos_depth: int = 1000
    autostart: bool = True

    def __post_init__(self):
        """Reject values the recorder cannot work with, naming the parameter."""
        if not self.output_dir:
            raise ValueError('output_dir must not be empty')
        for name in ('discovery_period', 'flush_period', 'status_period'):
            value = getattr(self, name)
            if not value > 0:
                raise ValueError(f'{name} must be positive, got {value}')
        if self.chunk_size < 1:
            raise ValueError(f'chunk_size must be positive, got {self.chunk_size}')
        if self.qos_depth < 1:
            raise ValueError(f'qos_depth must be positive, got {self.qos_depth}')
        if self.compression not in _COMPRESSIONS:
            raise ValueError(f'compression must be one of {_COMPRESSIONS}, '
                             f'got {self.compression!r}')


def _float_range(low, high):
    return [FloatingPointRange(from_value=low, to_value=high, step=0.0)]


_PARAMETERS = {
    'output_dir': ('runs', ParameterDescriptor(
        description='folder in which bag folders are created', read_only=True)),
    'bag_name': ('', ParameterDescriptor(
        description='bag folder name; empty: rosbag2_YYYY_MM_DD-HH_MM_SS; never overwritten',
        read_only=True)),
    'topics': (Parameter.Type.STRING_ARRAY, ParameterDescriptor(
        description='topics to record; unset or empty: every topic', read_only=True)),
    'exclude_topics': (Parameter.Type.STRING_ARRAY, ParameterDescriptor(
        description='topics never recorded', read_only=True)),
    'include_hidden_topics': (False, ParameterDescriptor(
        description='also record hidden topics (a name part starting with _)',
        read_only=True)),
    'discovery_period': (0.2, ParameterDescriptor(
        description='graph polling period for new topics, s', read_only=True,
        floating_point_range=_float_range(0.01, 60.0))),
    'flush_period': (0.5, ParameterDescriptor(
        description='period of writing out the open chunk, s (bounds the loss on SIGKILL)',
        read_only=True, floating_point_range=_float_range(0.01, 3600.0))),
    'status_period': (1.0, ParameterDescriptor(
        description='period of recorder_status, s', read_only=True,
        floating_point_range=_float_range(0.01, 3600.0))),
    'chunk_size': (DEFAULT_CHUNK_SIZE, ParameterDescriptor(
        description='bytes per MCAP chunk', read_only=True,
        integer_range=[IntegerRange(from_value=1024, to_value=1 << 30, step=0)])),
    'compression': ('none', ParameterDescriptor(
        description='chunk compression: none, zstd or lz4', read_only=True)),
    'qos_depth': (1000, ParameterDescriptor(
        description='keep-last depth of the recording subscriptions, messages',
        read_only=True, integer_range=[IntegerRange(from_value=1, to_value=100000, step=0)])),
    'autostart': (True, ParameterDescriptor(
        description='start recording when the node starts', read_only=True)),
}


def _is_hidden(topic):
    return any(part.startswith('_') for part in topic.split('/'))


class Recorder(Node):
    """
    Record topics of the ROS graph to an MCAP bag (see the module docstring).

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``...).

    Raises
    ------
    ValueError
        If a parameter value is invalid.

    """

    def __init__(self, **kwargs):
        super().__init__('recorder', **kwargs)
        values = {}
        for name, (default, descriptor) in _PARAMETERS.items():
            values[name] = self.declare_parameter(name, default, descriptor).value
        for name in ('topics', 'exclude_topics'):
            values[name] = tuple(self.resolve_topic_name(topic) for topic in values[name] or ())
        self.config = RecorderConfig(**values)
        self._status_topic = self.resolve_topic_name(STATUS_TOPIC)
        self._sim_time = bool(self.get_parameter('use_sim_time').value)

        self._state = RecorderStatus.STATE_IDLE
        self._message = 'idle'
        self._writer = None
        self._last_path = ''
        self._recorded = {}
        self._ignored = set()

        self._status_publisher = self.create_publisher(
            RecorderStatus, STATUS_TOPIC,
            QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.create_service(Trigger, 'start_recording', self._on_start)
        self.create_service(Trigger, 'stop_recording', self._on_stop)
        self.create_service(SetBool, 'pause_recording', self._on_pause)
        self.create_timer(self.config.discovery_period, self._discover)
        self.create_timer(self.config.flush_period, self._flush)
        self.create_timer(self.config.status_period, self.publish_status)
        if self.config.autostart:
            self.start()
        else:
            self.publish_status()

    # -- state changes ------------------------------------------------------------------------

    @property
    def state(self):
        """Return the current ``RecorderStatus.STATE_*`` value."""
        return self._state

    def start(self):
        """
        Open a new bag and record, or resume when paused.

        Returns
        -------
        (bool, str)
            Success and a message (the reason on failure).

        """
        if self._state == RecorderStatus.STATE_RECORDING:
            return True, f'already recording to {self._last_path}'
        if self._state == RecorderStatus.STATE_PAUSED:
            return self.pause(False)
        try:
            self._writer = BagWriter(self.config.output_dir, self.config.bag_name or None,
                                     chunk_size=self.config.chunk_size,
                                     compression=self.config.compression)
        except OSError as error:
            self._fail(f'cannot create a bag in {self.config.output_dir}: {error}')
            return False, self._message
        self._last_path = self._writer.path
        self._ignored.clear()
        self.get_logger().info(f'recording to {self._last_path}')
        # Subscribe first, so that a RECORDING status means the known topics are recorded.
        self._discover()
        if self._writer is None:
            return False, self._message
        self._set_state(RecorderStatus.STATE_RECORDING, f'recording to {self._last_path}')
        return True, self._message

    def pause(self, paused):
        """
        Pause (`paused` true) or resume writing; the bag stays open.

        Returns
        -------
        (bool, str)
            Success and a message.

        """
        if self._writer is None:
            return False, f'not recording ({self._message})'
        if paused:
            self._set_state(RecorderStatus.STATE_PAUSED, f'paused, {self._last_path} open')
        else:
            self._set_state(RecorderStatus.STATE_RECORDING, f'recording to {self._last_path}')
        return True, self._message

    def stop(self):
        """
        Finish the bag (summary and indexes) and stop recording.

        Returns
        -------
        (bool, str)
            Success and a message (the reason on failure).

        """
        if self._writer is None:
            return True, f'not recording ({self._message})'
        self._drop_subscriptions()
        writer, self._writer = self._writer, None
        try:
            writer.close()
        except OSError as error:
            self._fail(f'cannot finish {writer.path}: {error}')
            return False, self._message
        self._set_state(RecorderStatus.STATE_IDLE,
                        f'stopped; {writer.message_count} messages in {writer.path}')
        self.get_logger().info(self._message)
        return True, self._message

    def _fail(self, message):
        """Report an output error: log it, drop the bag, keep the node running."""
        self.get_logger().error(message)
        self._drop_subscriptions()
        writer, self._writer = self._writer, None
        if writer is not None:
            try:
                writer.close()
            except OSError:
                pass
        self._set_state(RecorderStatus.STATE_ERROR, message)

    def _set_state(self, state, message):
        self._state = state
        self._message = message
        self.publish_status()

    def _drop_subscriptions(self):
        for subscription in self._recorded.values():
            self.destroy_subscription(subscription)
        self._recorded.clear()

    # -- recording ----------------------------------------------------------------------------

    def _wanted(self, topic):
        if topic == self._status_topic or topic in self.config.exclude_topics:
            return False
        if self.config.topics:
            return topic in self.config.topics
        return self.config.include_hidden_topics or not _is_hidden(topic)

    def _discover(self):
        """Subscribe to every wanted topic that has publishers and no subscription yet."""
        if self._writer is None:
            return
        for topic, types in self.get_topic_names_and_types():
            if topic in self._recorded or topic in self._ignored or not self._wanted(topic):
                continue
            if len(types) != 1:
                self.get_logger().warning(f'not recording {topic}: it has several types {types}')
                self._ignored.add(topic)
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            self._subscribe(topic, types[0], publishers)

    def _subscribe(self, topic, type_name, publishers):
        try:
            message_type = message_class(type_name)
        except LookupError as error:
            self.get_logger().warning(f'not recording {topic}: {error}')
            self._ignored.add(topic)
            return
        profiles = [profile_from_qos(info.qos_profile) for info in publishers]
        offered_hash = str(publishers[0].topic_type_hash)
        if not _VALID_HASH.match(offered_hash):
            try:
                offered_hash = type_hash(type_name)
            except InterfaceNotFoundError:
                offered_hash = ''
        try:
            self._writer.add_topic(topic, type_name, offered_qos_profiles=profiles,
                                   type_description_hash=offered_hash)
        except OSError as error:
            self._fail(f'cannot write to {self._last_path}: {error}')
            return
        self._recorded[topic] = self.create_subscription(
            message_type, topic, partial(self._on_message, topic),
            request_qos(profiles, self.config.qos_depth), raw=True)
        self.get_logger().info(f'recording {topic} ({type_name})')

    def _on_message(self, topic, data, info):
        if self._state != RecorderStatus.STATE_RECORDING:
            return
        log_time = info.get('received_timestamp') or 0
        if self._sim_time or log_time <= 0:
            log_time = self.get_clock().now().nanoseconds
        try:
            self._writer.write(topic, data, log_time,
                               publish_time=info.get('source_timestamp') or log_time,
                               sequence=info.get('publication_sequence_number') or 0)
        except OSError as error:
            self._fail(f'cannot write to {self._last_path}: {error}')

    def _flush(self):
        if self._writer is None:
            return
        try:
            self._writer.flush()
        except OSError as error:
            self._fail(f'cannot write to {self._last_path}: {error}')

    # -- interface ----------------------------------------------------------------------------

    def status(self):
        """
        Return the current status.

        Returns
        -------
        mtc_planner_msgs.msg.RecorderStatus

        """
        status = RecorderStatus()
        status.stamp = self.get_clock().now().to_msg()
        status.state = self._state
        status.message = self._message
        status.path = self._last_path
        if self._writer is not None:
            counts = self._writer.topic_counts
            status.topics = list(counts)
            status.message_counts = list(counts.values())
            status.bytes_written = self._writer.bytes_written
        return status

    def publish_status(self):
        """Publish :meth:`status` on ``recorder_status``."""
        self._status_publisher.publish(self.status())

    def _on_start(self, request, response):
        response.success, response.message = self.start()
        return response

    def _on_stop(self, request, response):
        response.success, response.message = self.stop()
        return response

    def _on_pause(self, request, response):
        response.success, response.message = self.pause(request.data)
        return response

    def close(self):
        """Finish the bag if one is open (called on shutdown)."""
        if self._writer is not None:
            writer, self._writer = self._writer, None
            try:
                writer.close()
            except OSError as error:
                self.get_logger().error(f'cannot finish {writer.path}: {error}')


def main(argv=None):
    """
    Run the recorder node until SIGINT or SIGTERM; the bag is finished on the way out.

    Parameters
    ----------
    argv : list of str, optional
        Command line (ROS arguments included); default ``sys.argv``.

    Returns
    -------
    int
        0 on a clean stop, 2 on invalid parameters.

    """
    return run_node('recorder_node', Recorder, argv, stop=lambda node: node.close())


if __name__ == '__main__':
    raise SystemExit(main())
