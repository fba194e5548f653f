# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Bulk CDR encoding and decoding of ROS 2 messages with numpy, for the hot paths.

rclpy converts a message to CDR field by field in Python objects: a 500-point
``JointTrajectory`` costs milliseconds to build and as much again to serialise. The
planner and the simulator publish such messages per request and per sample, so they write the
bytes themselves: :class:`CdrWriter` lays scalars and strings down one by one (there are few)
and sequences of fixed-layout structs (trajectory points, hand points) as strided numpy views,
so the cost does not grow with Python work per sample. :class:`CdrReader` reads the same way.

The format is the one Fast DDS gives ROS 2 messages (plain CDR, XCDR1, little endian): a
4-byte encapsulation header ``00 01 00 00``, then the fields in declaration order, each
primitive aligned to its own size (at most 8) counted from the end of the header; a string is
a uint32 length (including the terminating NUL), the bytes and the NUL; a sequence is a uint32
count followed by the elements, with no padding when it is empty. The tests check every
encoder against ``rclpy.serialization`` in both directions, by decoded value (the padding
bytes rclpy writes are not initialised, so bytes are never compared).

Nothing here imports rclpy.
"""

import numpy as np

__all__ = ['CdrError', 'CdrReader', 'CdrWriter', 'ENCAPSULATION', 'Field', 'StructLayout']

#: Encapsulation header of little-endian plain CDR (``CDR_LE``).
ENCAPSULATION = b'\x00\x01\x00\x00'
_HEADER = len(ENCAPSULATION)

_SCALARS = {
    'u1': (np.dtype('u1'), 1), 'i4': (np.dtype('<i4'), 4), 'u4': (np.dtype('<u4'), 4),
    'f8': (np.dtype('<f8'), 8), 'u8': (np.dtype('<u8'), 8),
}


class CdrError(ValueError):
    """Malformed or truncated CDR data, or a layout this module does not handle."""


def _pad(offset, size):
    """Return the padding that aligns payload `offset` to `size` bytes."""
    return -offset % size


class Field:
    """
    One member of a fixed-layout struct for :class:`StructLayout`.

    Parameters
    ----------
    kind : {'f8seq', 'f8', 'i4', 'u4', 'u1'}
        A float64 sequence (``float64[]``, uint32 count then the values) or a scalar.
    width : int
        Number of values per struct for 'f8seq' (0 writes an empty sequence); 1 for scalars.

    """

    __slots__ = ('kind', 'width')

    def __init__(self, kind, width=1):
        if kind != 'f8seq' and kind not in _SCALARS:
            raise CdrError(f'unknown field kind {kind!r}')
        self.kind = kind
        self.width = int(width)


class StructLayout:
    """
    Byte offsets of consecutive structs that all have the same member sizes.

    Alignment is counted from the start of the payload, so a struct's padding depends on
    where it starts modulo 8, and so does its size. Walking struct by struct, the start
    residue modulo 8 eventually repeats: from there on the layout is periodic (a period of
    one or two structs for the members used here). A layout covers either one whole period
    (``repeats`` true: it applies to any number of structs) or the structs before the period
    starts (``repeats`` false: it applies to at most ``period`` structs).

    Parameters
    ----------
    fields : sequence of Field
        Members in declaration order.
    start : int
        Payload offset of the first struct.

    Attributes
    ----------
    offsets : list of list of tuple
        ``offsets[p][f] = (count_at, value_at)``: for the struct at position p of the period,
        the offsets of field f's sequence count (None for scalars) and of its first value,
        relative to the start of the period.
    sizes : list of int
        Size of each struct of the period, bytes.
    period, period_bytes : int
        Structs and bytes in one period.
    repeats : bool
        Whether the layout repeats from its first struct.

    """

    def __init__(self, fields, start):
        self.fields = list(fields)
        pos = start
        seen = {}
        offsets, sizes = [], []
        while pos % 8 not in seen:
            seen[pos % 8] = len(sizes)
            begin = pos
            per_field = []
            for fld in self.fields:
                if fld.kind == 'f8seq':
                    pos += _pad(pos, 4)
                    count_at = pos - start
                    pos += 4
                    if fld.width:
                        pos += _pad(pos, 8)
                    per_field.append((count_at, pos - start))
                    pos += 8 * fld.width
                else:
                    size = _SCALARS[fld.kind][1]
                    pos += _pad(pos, size)
                    per_field.append((None, pos - start))
                    pos += size
            offsets.append(per_field)
            sizes.append(pos - begin)
        cycle_start = seen[pos % 8]
        self.repeats = cycle_start == 0
        if not self.repeats:
            offsets, sizes = offsets[:cycle_start], sizes[:cycle_start]
        self.offsets = offsets
        self.sizes = sizes
        self.period = len(sizes)
        self.period_bytes = sum(sizes)

    def covers(self, count):
        """Return how many of `count` remaining structs this layout lays out."""
        return count if self.repeats else min(count, self.period)

    def total(self, count):
        """Return the bytes taken by `count` structs (at most :meth:`covers`)."""
        full, rest = divmod(count, self.period)
        return full * self.period_bytes + sum(self.sizes[:rest])


class CdrWriter:
    """
    Write one CDR message field by field.

    Examples
    --------
    >>> w = CdrWriter()
    >>> w.time(1, 500_000_000)
    >>> w.string('frame')
    >>> data = w.getvalue()

    """

    def __init__(self):
        self._buf = bytearray(ENCAPSULATION)

    @property
    def offset(self):
        """Payload offset of the next byte (alignment is counted from here)."""
        return len(self._buf) - _HEADER

    def align(self, size):
        """Pad to a multiple of `size` bytes (counted from the payload start)."""
        pad = _pad(self.offset, size)
        if pad:
            self._buf += bytes(pad)

    def scalar(self, kind, value):
        """Write one scalar of `kind` ('u1', 'i4', 'u4', 'u8', 'f8')."""
        dtype, size = _SCALARS[kind]
        self.align(size)
        self._buf += np.array(value, dtype=dtype).tobytes()

    def uint8(self, value):
        """Write one unsigned byte (also a bool)."""
        self._buf.append(int(value) & 0xFF)

    def uint32(self, value):
        """Write an unsigned 32-bit integer (also a sequence count)."""
        self.scalar('u4', value)

    def int32(self, value):
        """Write an int32."""
        self.scalar('i4', value)

    def float64(self, value):
        """Write a float64."""
        self.scalar('f8', value)

    def string(self, text):
        """Write a UTF-8 text."""
        raw = text.encode('utf-8')
        self.uint32(len(raw) + 1)
        self._buf += raw
        self._buf.append(0)

    def strings(self, texts):
        """Write a ``string[]``."""
        self.uint32(len(texts))
        for text in texts:
            self.string(text)

    def time(self, sec, nanosec):
        """Write a builtin_interfaces/Time or Duration (int32 sec, uint32 nanosec)."""
        self.int32(sec)
        self.uint32(nanosec)

    def float64s(self, values):
        """Write a ``float64[]`` from an array_like of shape (m,)."""
        arr = np.ascontiguousarray(values, dtype='<f8').reshape(-1)
        self.uint32(arr.size)
        if arr.size:
            self.align(8)
            self._buf += arr.tobytes()

    def float64_rows(self, rows):
        """
        Write a sequence of structs of float64 members only (e.g. ``geometry_msgs/Point[]``).

        Parameters
        ----------
        rows : array_like, shape (m, k)
            One row per struct, the members in declaration order.

        """
        arr = np.ascontiguousarray(rows, dtype='<f8')
        self.uint32(arr.shape[0])
        if arr.size:
            self.align(8)
            self._buf += arr.tobytes()

    def structs(self, fields, columns, count):
        """
        Write a sequence of `count` structs with the same member sizes, in bulk.

        Parameters
        ----------
        fields : sequence of Field
            Members in declaration order.
        columns : sequence of array_like
            Per field, shape (count, width) for 'f8seq' and (count,) for scalars.
        count : int
            Number of structs.

        """
        self.uint32(count)
        columns = [np.asarray(col) for col in columns]
        done = 0
        while done < count:
            layout = StructLayout(fields, self.offset)
            n = layout.covers(count - done)
            block = np.zeros(layout.total(n), dtype=np.uint8)
            for p in range(min(layout.period, n)):
                n_p = len(range(p, n, layout.period))
                rows = slice(done + p, done + n, layout.period)
                for fld, col, (count_at, value_at) in zip(fields, columns, layout.offsets[p]):
                    if fld.kind == 'f8seq':
                        _view(block, '<u4', (n_p,), count_at, layout)[:] = fld.width
                        if fld.width:
                            _view(block, '<f8', (n_p, fld.width), value_at, layout)[:] = \
                                col[rows]
                    else:
                        _view(block, _SCALARS[fld.kind][0], (n_p,), value_at,
                              layout)[:] = col[rows]
            self._buf += block.tobytes()
            done += n

    def raw(self, data):
        """Append bytes already laid out for the current offset."""
        self._buf += data

    def getvalue(self):
        """Return the message as bytes, header included."""
        return bytes(self._buf)


def _view(block, dtype, shape, offset, layout):
    """Return a strided view into `block` for one field of every struct at a period position."""
    dtype = np.dtype(dtype)
    strides = (layout.period_bytes,) + ((dtype.itemsize,) if len(shape) == 2 else ())
    return np.ndarray(shape, dtype=dtype, buffer=block, offset=offset, strides=strides)


class CdrReader:
    """
    Read one CDR message field by field.

    Parameters
    ----------
    data : bytes-like
        The serialised message, encapsulation header included.

    Raises
    ------
    CdrError
        If the header is not little-endian plain CDR or a read runs past the end.

    """

    def __init__(self, data):
        self._data = memoryview(data).cast('B')
        if len(self._data) < _HEADER or bytes(self._data[:_HEADER]) != ENCAPSULATION:
            raise CdrError('not little-endian plain CDR (encapsulation header '
                           f'{bytes(self._data[:_HEADER]).hex()})')
        self._pos = _HEADER

    @property
    def offset(self):
        """Payload offset of the next byte."""
        return self._pos - _HEADER

    def _take(self, size, align):
        self._pos += _pad(self._pos - _HEADER, align)
        end = self._pos + size
        if end > len(self._data):
            raise CdrError(f'truncated message: need {end} bytes, have {len(self._data)}')
        start, self._pos = self._pos, end
        return start

    def scalar(self, kind):
        """Read one scalar of `kind` ('u1', 'i4', 'u4', 'u8', 'f8')."""
        dtype, size = _SCALARS[kind]
        start = self._take(size, size)
        return np.frombuffer(self._data, dtype=dtype, count=1, offset=start)[0].item()

    def uint8(self):
        """Read a uint8."""
        return self.scalar('u1')

    def uint32(self):
        """Read a uint32."""
        return self.scalar('u4')

    def int32(self):
        """Read an int32."""
        return self.scalar('i4')

    def float64(self):
        """Read a float64."""
        return self.scalar('f8')

    def string(self):
        """Read a string."""
        length = self.uint32()
        if length == 0:
            raise CdrError('string without its terminating NUL')
        start = self._take(length, 1)
        return bytes(self._data[start:start + length - 1]).decode('utf-8')

    def strings(self):
        """Read a ``string[]``."""
        return [self.string() for _ in range(self._count(4))]

    def time(self):
        """Read a Time or Duration as ``(sec, nanosec)``."""
        return self.int32(), self.uint32()

    def _count(self, min_element_size):
        count = self.uint32()
        if count * min_element_size > len(self._data) - self._pos:
            raise CdrError(f'sequence of {count} elements runs past the end of the message')
        return count

    def float64s(self):
        """Read a ``float64[]`` as an array of shape (m,) (a copy)."""
        count = self._count(8)
        if not count:
            return np.zeros(0)
        start = self._take(8 * count, 8)
        return np.frombuffer(self._data, dtype='<f8', count=count, offset=start).copy()

    def float64_rows(self, k):
        """Read a sequence of structs of `k` float64 members as an array of shape (m, k)."""
        count = self._count(8 * k)
        if not count:
            return np.zeros((0, k))
        start = self._take(8 * k * count, 8)
        return np.frombuffer(self._data, dtype='<f8', count=k * count,
                             offset=start).reshape(count, k).copy()

    def structs(self, kinds, count=None):
        """
        Read a sequence of structs whose float64 sequences all have the same length.

        The widths of the 'f8seq' members are taken from the first struct; the counts of all
        others are checked against them.

        Parameters
        ----------
        kinds : sequence of str
            Member kinds in declaration order ('f8seq', 'f8', 'i4', 'u4', 'u1').
        count : int, optional
            Number of structs when already read; by default the uint32 count is read here.

        Returns
        -------
        list of ndarray
            Per member, shape (m, width) for 'f8seq' and (m,) for scalars (copies).

        Raises
        ------
        CdrError
            If a later struct's sequence lengths differ from the first one's.

        """
        if count is None:
            count = self._count(4)
        if not count:
            return [np.zeros((0, 0)) if k == 'f8seq' else np.zeros(0, _SCALARS[k][0])
                    for k in kinds]
        # Widths from the first struct, read without consuming it.
        probe = CdrReader.__new__(CdrReader)
        probe._data, probe._pos = self._data, self._pos
        fields = []
        for kind in kinds:
            if kind == 'f8seq':
                width = probe.uint32()
                if width:
                    probe._take(8 * width, 8)
                fields.append(Field('f8seq', width))
            else:
                probe.scalar(kind)
                fields.append(Field(kind))
        out = [np.empty((count, f.width)) if f.kind == 'f8seq'
               else np.empty(count, _SCALARS[f.kind][0]) for f in fields]
        done = 0
        while done < count:
            layout = StructLayout(fields, self.offset)
            n = layout.covers(count - done)
            total = layout.total(n)
            start = self._take(total, 1)
            block = np.frombuffer(self._data, dtype=np.uint8, count=total, offset=start)
            for p in range(min(layout.period, n)):
                n_p = len(range(p, n, layout.period))
                rows = slice(done + p, done + n, layout.period)
                for dest, fld, (count_at, value_at) in zip(out, fields, layout.offsets[p]):
                    if fld.kind == 'f8seq':
                        counts = _view(block, '<u4', (n_p,), count_at, layout)
                        if np.any(counts != fld.width):
                            raise CdrError('struct sequence with differing member lengths '
                                           f'({sorted(set(counts.tolist()))} and '
                                           f'{fld.width})')
                        if fld.width:
                            dest[rows] = _view(block, '<f8', (n_p, fld.width), value_at,
                                               layout)
                    else:
                        dest[rows] = _view(block, _SCALARS[fld.kind][0], (n_p,), value_at,
                                           layout)
            done += n
        return out

    def remaining(self):
        """Return the number of bytes not read yet (rclpy may append slack bytes)."""
        return len(self._data) - self._pos
