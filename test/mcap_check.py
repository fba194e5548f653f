# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Independent checks of MCAP files for the tests: index and summary consistency, pymcap-cli.

:func:`check_indexes` walks a file twice, once record by record from the start (the data
section) and once through its summary (footer, summary offsets, chunk indexes, message
indexes, statistics), and reports every disagreement between the two. It uses only the
``mcap`` library's record parsers, not the project's reader.

:func:`pymcap_doctor` runs ``pymcap-cli doctor`` (pinned in requirements.txt), an MCAP
validator written independently of the ``mcap`` library, when it is installed.

:func:`assert_same_values` compares a message decoded by mcap-ros2-support with an rclpy
message field by field (values, never serialized bytes).
"""

import io
import json
import os
from pathlib import Path
import shutil
import subprocess
import sys

from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Message,
    MessageIndex,
    Metadata,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.stream_reader import breakup_chunk, get_chunk_data_stream, StreamReader

__all__ = ['assert_same_values', 'check_indexes', 'pymcap_cli', 'pymcap_doctor']

_SUMMARY_GROUPS = {
    Opcode.SCHEMA: Schema, Opcode.CHANNEL: Channel, Opcode.STATISTICS: Statistics,
    Opcode.CHUNK_INDEX: ChunkIndex,
}


def _record_length(data, offset):
    """Return the length of the record at `offset`: opcode, length field and body."""
    return 1 + 8 + int.from_bytes(data[offset + 1:offset + 9], 'little')


def _split(data, start, end):
    """Yield ``(offset, record)`` for each record in ``data[start:end]`` (chunks unparsed)."""
    offset = start
    while offset < end:
        length = _record_length(data, offset)
        reader = StreamReader(io.BytesIO(data[offset:offset + length]), skip_magic=True,
                              emit_chunks=True)
        yield offset, next(iter(reader.records))
        offset += length


def _records_at(data, start, length):
    """Return the records in ``data[start:start + length]``."""
    return [record for _, record in _split(data, start, start + length)]


def check_indexes(path):
    """
    Return the inconsistencies between an MCAP file's data section and its summary.

    Parameters
    ----------
    path : str or os.PathLike
        An MCAP file.

    Returns
    -------
    list of str
        One line per problem; empty for a consistent file.

    """
    data = Path(path).read_bytes()
    problems = []

    # Data section, linearly: chunks by offset, messages inside them, metadata records.
    if data[:8] != data[-8:] or len(data) < 16:
        return ['the file does not start and end with the MCAP magic']
    chunks = {}
    linear_messages = []
    metadata_names = []
    data_end_seen = False
    footer = None
    for offset, record in _split(data, 8, len(data) - 8):
        if isinstance(record, Chunk):
            chunks[offset] = record
            for inner in breakup_chunk(record, validate_crc=True):
                if isinstance(inner, Message):
                    linear_messages.append(inner)
        elif isinstance(record, Message):
            linear_messages.append(record)
        elif isinstance(record, Metadata):
            metadata_names.append(record.name)
        elif isinstance(record, DataEnd):
            data_end_seen = True
        elif isinstance(record, Footer):
            footer = record
            break
    if not data_end_seen or footer is None:
        return problems + ['no DataEnd or no Footer record']

    summary = SeekingReader(io.BytesIO(data)).get_summary()
    if summary is None or summary.statistics is None:
        return problems + ['no summary with statistics']

    # Footer and summary offsets: every group starts with records of its opcode.
    summary_records = _records_at(data, footer.summary_start,
                                  footer.summary_offset_start - footer.summary_start)
    offsets = [r for r in _records_at(data, footer.summary_offset_start,
                                      len(data) - 8 - footer.summary_offset_start)
               if isinstance(r, SummaryOffset)]
    if not offsets:
        problems.append('no summary offset records')
    for group in offsets:
        records = _records_at(data, group.group_start, group.group_length)
        expected = _SUMMARY_GROUPS.get(group.group_opcode)
        if expected is not None and not all(isinstance(r, expected) for r in records):
            problems.append(f'summary offset group {group.group_opcode} holds '
                            f'{sorted({type(r).__name__ for r in records})}')
    summary_schemas = {r.id for r in summary_records if isinstance(r, Schema)}
    summary_channels = {r.id: r for r in summary_records if isinstance(r, Channel)}
    for channel in summary_channels.values():
        if channel.schema_id and channel.schema_id not in summary_schemas:
            problems.append(f'channel {channel.topic} refers to missing schema '
                            f'{channel.schema_id}')

    # Chunk indexes against the chunks, and message indexes against the chunk contents.
    indexed_chunks = {index.chunk_start_offset: index for index in summary.chunk_indexes}
    if set(indexed_chunks) != set(chunks):
        problems.append(f'chunk indexes point at {sorted(indexed_chunks)}, '
                        f'chunks are at {sorted(chunks)}')
    for start, index in indexed_chunks.items():
        chunk = chunks.get(start)
        if chunk is None:
            continue
        inner = breakup_chunk(chunk)
        messages = [r for r in inner if isinstance(r, Message)]
        times = [m.log_time for m in messages]
        index_range = (index.message_start_time, index.message_end_time)
        if times and index_range != (min(times), max(times)):
            problems.append(f'chunk at {start}: index time range '
                            f'{index.message_start_time}..{index.message_end_time}, '
                            f'messages {min(times)}..{max(times)}')
        if index.chunk_length != _record_length(data, start):
            problems.append(f'chunk at {start}: index length {index.chunk_length}, record '
                            f'length {_record_length(data, start)}')
        if index.uncompressed_size != chunk.uncompressed_size:
            problems.append(f'chunk at {start}: uncompressed size differs from its index')
        problems += _check_message_indexes(data, start, index, chunk, messages)

    # Statistics against what the data section holds.
    statistics = summary.statistics
    counted = {}
    for message in linear_messages:
        counted[message.channel_id] = counted.get(message.channel_id, 0) + 1
    if statistics.message_count != len(linear_messages):
        problems.append(f'statistics count {statistics.message_count} messages, the data '
                        f'section holds {len(linear_messages)}')
    if {k: v for k, v in statistics.channel_message_counts.items() if v} != counted:
        problems.append(f'statistics per channel {dict(statistics.channel_message_counts)}, '
                        f'data section {counted}')
    if statistics.chunk_count != len(chunks):
        problems.append(f'statistics count {statistics.chunk_count} chunks, found '
                        f'{len(chunks)}')
    if linear_messages:
        times = [m.log_time for m in linear_messages]
        statistics_range = (statistics.message_start_time, statistics.message_end_time)
        if statistics_range != (min(times), max(times)):
            problems.append('statistics time range differs from the messages')
    indexed_metadata = [index.name for index in summary.metadata_indexes]
    if sorted(indexed_metadata) != sorted(metadata_names):
        problems.append(f'metadata indexes {indexed_metadata}, metadata records '
                        f'{metadata_names}')
    return problems


def _check_message_indexes(data, chunk_start, index, chunk, messages):
    """Check that each message index entry points at a message of its channel and time."""
    problems = []
    stream, _ = get_chunk_data_stream(chunk)
    records = stream.read(chunk.uncompressed_size)
    by_offset = {position: record for position, record in _split(records, 0, len(records))
                 if isinstance(record, Message)}
    entries = 0
    for channel_id, offset in index.message_index_offsets.items():
        [message_index] = _records_at(data, offset, _record_length(data, offset))
        if not isinstance(message_index, MessageIndex) or message_index.channel_id != channel_id:
            problems.append(f'chunk at {chunk_start}: message index of channel {channel_id} '
                            f'at {offset} is not a message index of that channel')
            continue
        for log_time, message_offset in message_index.records:
            entries += 1
            message = by_offset.get(message_offset)
            if message is None or message.channel_id != channel_id or \
                    message.log_time != log_time:
                problems.append(f'chunk at {chunk_start}: index entry ({log_time}, '
                                f'{message_offset}) of channel {channel_id} points at '
                                f'{message!r:.80}')
    if entries != len(messages):
        problems.append(f'chunk at {chunk_start}: {entries} index entries for '
                        f'{len(messages)} messages')
    return problems


def pymcap_cli():
    """Return the ``pymcap-cli`` executable (the environment's first), or None."""
    search = os.pathsep.join([os.path.dirname(sys.executable), os.environ.get('PATH', '')])
    return shutil.which('pymcap-cli', path=search)


def pymcap_doctor(path):
    """
    Run ``pymcap-cli doctor`` on an MCAP file.

    Parameters
    ----------
    path : str or os.PathLike
        An MCAP file.

    Returns
    -------
    (int, list of dict)
        The exit code and the findings (``severity``, ``code``, ``message``...) it printed.

    """
    result = subprocess.run([pymcap_cli(), 'doctor', '--format', 'jsonl', os.fspath(path)],
                            capture_output=True, text=True, timeout=120, check=False)
    findings = []
    for line in result.stdout.splitlines():
        if line.startswith('{'):
            record = json.loads(line)
            if record.get('type') == 'finding':
                findings.append(record)
    return result.returncode, findings


def assert_same_values(decoded, message):
    """Assert that a message decoded by mcap-ros2-support has the field values of an rclpy one."""
    for name in message.get_fields_and_field_types():
        expected, actual = getattr(message, name), getattr(decoded, name)
        if hasattr(expected, 'get_fields_and_field_types'):
            assert_same_values(actual, expected)
        elif isinstance(expected, (list, tuple)) and expected and \
                hasattr(expected[0], 'get_fields_and_field_types'):
            assert len(actual) == len(expected)
            for a, e in zip(actual, expected):
                assert_same_values(a, e)
        else:
            assert _values(actual) == _values(expected), name


def _values(value):
    """Return a field value as a list (bytes as their integers, scalars as one item)."""
    if isinstance(value, (str, bool, int, float)):
        return [value]
    return list(value)
