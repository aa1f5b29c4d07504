# Copyright 2026 The resilient_mas_ros authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Plain CDR (XCDR1) decoding without ROS: the one home of the wire layout this package reads.

The recorder stores, and raw subscriptions deliver, the exact serialized bytes: a 4-byte
encapsulation header (byte 1: 0 big-, 1 little-endian), then the message's fields with
alignment relative to the payload start. A stamped message begins with its ``std_msgs/Header``:
``stamp.sec`` (int32), ``stamp.nanosec`` (uint32), ``frame_id`` (string).
"""

from dataclasses import dataclass
import struct
from typing import NamedTuple

import numpy as np


def stamp_ns(data):
    """
    Return the header stamp (integer ns) of a serialized stamped message.

    The hot path of a reader that needs only the step (the leader counting progress, the
    injector's clock, the monitor): one unpack, the names and values are skipped.

    Raises
    ------
    ValueError
        If ``data`` is shorter than the encapsulation header and the stamp (12 bytes).

    """
    if len(data) < 12:
        raise ValueError(f'a stamped message has at least 12 bytes, got {len(data)}')
    sec, nsec = struct.unpack_from('<iI' if data[1] & 1 else '>iI', data, 4)
    return sec * 1_000_000_000 + nsec


# A serialized std_msgs/String: the encapsulation header, the length (uint32, counting the
# terminating NUL), then the text and its NUL.
STRING_TEXT_OFFSET = 8


def _string_length(data):
    return struct.unpack_from('<I' if data[1] & 1 else '>I', data, 4)[0]


def cdr_string(data):
    """
    Return the ``data`` field of a CDR-serialized ``std_msgs/String`` (plain or XCDR2, any endian).

    Raises
    ------
    ValueError
        If ``data`` is too short for its declared length.

    """
    if len(data) < STRING_TEXT_OFFSET:
        raise ValueError('CDR string message shorter than 8 bytes')
    n = _string_length(data)
    if n == 0 or STRING_TEXT_OFFSET + n > len(data):
        raise ValueError('CDR string length out of range')
    return bytes(data[STRING_TEXT_OFFSET:STRING_TEXT_OFFSET + n - 1]).decode('utf-8')


def cdr_string_bytes(data):
    """
    Return the text bytes of a serialized ``std_msgs/String`` in place, never raising.

    A view without the terminating NUL, cut to the bytes present (a declared length beyond them
    is not believed), empty for data shorter than the header; not decoded, so that a reader can
    measure or hash a hostile message without copying or trusting it.
    """
    if len(data) < STRING_TEXT_OFFSET:
        return memoryview(b'')
    size = max(0, min(_string_length(data), len(data) - STRING_TEXT_OFFSET) - 1)
    return memoryview(data)[STRING_TEXT_OFFSET:STRING_TEXT_OFFSET + size]


@dataclass(frozen=True)
class JointStateSample:
    """The fields of a ``sensor_msgs/JointState`` the analysis reads."""

    stamp_ns: int
    frame_id: str
    name: tuple
    position: np.ndarray
    effort: tuple = ()     # a signed sample's MAC (core.team_auth); () when none or truncated


class CdrReader:
    """Plain CDR (XCDR1) reading with alignment relative to the payload start."""

    def __init__(self, data):
        if len(data) < 4:
            raise ValueError('CDR message shorter than its 4-byte encapsulation header')
        self.data = bytes(data)
        self.end = '<' if self.data[1] & 1 else '>'
        self.pos = 4

    def _align(self, n):
        self.pos += (-(self.pos - 4)) % n

    def _take(self, fmt, size, align):
        self._align(align)
        if self.pos + size > len(self.data):
            raise ValueError('CDR message truncated')
        v = struct.unpack_from(self.end + fmt, self.data, self.pos)
        self.pos += size
        return v

    def u8(self):
        return self._take('B', 1, 1)[0]

    def header(self):
        """Return a ``std_msgs/Header``: ``(stamp_ns, frame_id)``."""
        sec, nanosec = self.i32(), self.u32()
        return sec * 1_000_000_000 + nanosec, self.string()

    def u32(self):
        return self._take('I', 4, 4)[0]

    def i32(self):
        return self._take('i', 4, 4)[0]

    def string(self):
        n = self.u32()
        if n == 0 or self.pos + n > len(self.data):
            raise ValueError('CDR string length out of range')
        s = self.data[self.pos:self.pos + n - 1].decode('utf-8')
        self.pos += n
        return s

    def doubles(self):
        n = self.u32()
        if n:
            self._align(8)
        if self.pos + 8 * n > len(self.data):
            raise ValueError('CDR double sequence truncated')
        a = np.frombuffer(self.data, dtype=self.end + 'f8', count=n, offset=self.pos)
        self.pos += 8 * n
        return a.astype(float)


def cdr_joint_state(data):
    """
    Decode a CDR-serialized ``sensor_msgs/JointState`` without ROS (exact float64 values).

    Raises
    ------
    ValueError
        If ``data`` is truncated or malformed.

    """
    r = CdrReader(data)
    stamp, frame_id = r.header()
    names = tuple(r.string() for _ in range(r.u32()))
    position = r.doubles()
    try:
        r.doubles()                      # velocity
        effort = tuple(r.doubles())
    except ValueError:                   # a sample that ends after its positions
        effort = ()
    return JointStateSample(stamp, frame_id, names, position, effort)


class JointStateLayout:
    """
    The fixed part of one stream's serialized ``sensor_msgs/JointState``, for a reader's hot path.

    A stream whose ``frame_id`` and names never change (a follower's shared vector) differs from
    sample to sample only in its stamp and values. :meth:`read` checks the fixed bytes with one
    comparison and unpacks the stamp and the values at their known offsets, instead of
    decoding every field. Little-endian plain CDR, as the nodes publish; anything else (another
    frame_id or names, big-endian, truncated) gives None, and the caller decodes the sample in
    full with :func:`cdr_joint_state` to judge it. With ``tag_words`` the stream is signed:
    no velocity, a MAC of that many words in ``effort`` (:meth:`signed_parts`).
    """

    def __init__(self, frame_id, names, tag_words=0):
        pos = 12                  # after the encapsulation header and the stamp
        pieces = []               # (offset, bytes): the fixed fields, without alignment padding

        def put(raw, alignment):
            nonlocal pos
            pos += (-(pos - 4)) % alignment   # alignment counts from the payload start
            if pieces and pieces[-1][0] + len(pieces[-1][1]) == pos:
                pieces[-1] = (pieces[-1][0], pieces[-1][1] + raw)
            else:
                pieces.append((pos, raw))
            pos += len(raw)

        def string(text):
            raw = text.encode('utf-8')
            put(struct.pack('<I', len(raw) + 1) + raw + b'\0', 4)

        string(frame_id)
        put(struct.pack('<I', len(names)), 4)
        for name in names:
            string(name)
        put(struct.pack('<I', len(names)), 4)     # as many positions as names
        self._values_at = pos + (-(pos - 4)) % 8 if names else pos
        self._values_end = self._values_at + 8 * len(names)
        self._tag_at = None
        if tag_words:   # a signed stream: no velocity, the tag in effort (core.team_auth)
            pos = self._values_end
            put(struct.pack('<II', 0, tag_words), 4)
            self._tag_at = pos + (-(pos - 4)) % 8
            self._tag_end = self._tag_at + 8 * tag_words
        # padding bytes are not compared: the serializer leaves whatever was in its buffer
        self._pieces = [(a, a + len(b), b) for a, b in pieces]
        self._fmt = struct.Struct(f'<{len(names)}d')
        self._stamp = struct.Struct('<iI')

    def read(self, data):
        """Return ``(stamp_ns, position tuple)`` of a sample laid out as expected, else None."""
        if data[1:2] != b'\x01':
            return None
        for a, b, raw in self._pieces:
            if data[a:b] != raw:
                return None
        try:
            values = self._fmt.unpack_from(data, self._values_at)
        except struct.error:   # truncated
            return None
        if self._tag_at is not None and len(data) < self._tag_end:
            return None
        sec, nanosec = self._stamp.unpack_from(data, 4)
        return sec * 1_000_000_000 + nanosec, values

    def signed_parts(self, data):
        """
        Return ``(values bytes, tag bytes)`` of a sample :meth:`read` accepted (signed layout).

        Both as on the wire (little-endian float64): the ``position`` the tag signs and the
        tag in ``effort`` (:class:`..core.team_auth.TeamAuth`).
        """
        return (bytes(data[self._values_at:self._values_end]),
                bytes(data[self._tag_at:self._tag_end]))


class DiagnosticSample(NamedTuple):
    """One ``diagnostic_msgs/DiagnosticStatus`` of a recorded ``DiagnosticArray``."""

    stamp_ns: int        # the array's header stamp
    level: int           # 0 OK, 1 WARN, 2 ERROR, 3 STALE
    name: str
    message: str
    values: dict


def cdr_diagnostic_array(data):
    """
    Decode a CDR-serialized ``diagnostic_msgs/DiagnosticArray`` without ROS.

    A list of :class:`DiagnosticSample`.

    Raises
    ------
    ValueError
        If ``data`` is truncated or malformed.

    """
    r = CdrReader(data)
    stamp, _ = r.header()
    out = []
    for _ in range(r.u32()):
        level = r.u8()
        name, message = r.string(), r.string()
        r.string()                               # hardware_id
        values = {}
        for _ in range(r.u32()):
            k = r.string()
            values[k] = r.string()
        out.append(DiagnosticSample(stamp, level, name, message, values))
    return out
