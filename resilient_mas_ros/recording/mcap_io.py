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
MCAP files of a run: the layout rosbag2 writes, a writer for it and a tolerant reader.

Layout (what :class:`RecordingWriter` produces; rosbag2's MCAP storage plugin reads it):

* header profile ``ros2``; chunks compressed with zstd, with message indexes and a summary;
* one schema per message type: name ``pkg/msg/Type``, encoding ``ros2msg``, data = the complete
  definition (:func:`.msgdef.full_text`);
* one channel per topic: message encoding ``cdr``, metadata ``offered_qos_profiles`` (the
  publishers' QoS as rosbag2 serializes them, version 9 YAML) and ``topic_type_hash``
  (``RIHS01_...``);
* messages: the exact CDR bytes from the wire; ``log_time`` = receive time [ns],
  ``publish_time`` = the publisher's source time [ns] where known, ``sequence`` = the
  publisher's sequence number (0 if unknown);
* metadata ``rosbag2`` with key ``serialized_metadata`` (rosbag2 ``BagMetadata``, version 9),
  written when the file is closed, as rosbag2 does;
* metadata ``resilient_mas_ros`` (:data:`RUN_METADATA`): package version, command line, seed,
  scenario and design paths, written first so that a killed recorder still leaves it;
* attachments ``scenario.yaml`` and ``design.json`` (the files' text), also written first.

The reader (:class:`RecordingReader`) reads the summary of a complete file, and falls back to a
sequential scan that stops at the first unreadable record, so a file whose writer was killed
yields every message up to its last flushed chunk (``problem`` says what was wrong).
"""
from dataclasses import dataclass, field
from pathlib import Path
import struct
from typing import NamedTuple

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer
import yaml

from .bag_metadata import (bag_metadata, bag_metadata_yaml, parse_qos_yaml, qos_yaml,
                           ros_distro, TopicInfo)
from .. import __version__
from ..core.errors import ResilientMasError

PROFILE = 'ros2'
SCHEMA_ENCODING = 'ros2msg'
MESSAGE_ENCODING = 'cdr'
ROSBAG2_METADATA = 'rosbag2'
ROSBAG2_METADATA_KEY = 'serialized_metadata'
RUN_METADATA = 'resilient_mas_ros'
SCENARIO_ATTACHMENT = 'scenario.yaml'
DESIGN_ATTACHMENT = 'design.json'
MAGIC = b'\x89MCAP0\r\n'
LIBRARY = f'resilient_mas_ros/{__version__}'


class RecordingError(ResilientMasError, ValueError):
    """A file is not a readable MCAP recording (empty, not MCAP, unreadable header)."""


def _end_chunk(writer):
    """
    Write the open chunk (if it holds messages) and flush the stream to the OS.

    The mcap writer keeps the open chunk in memory; a killed process loses it. Recent mcap
    (1.6 here) has the public ``Writer.flush()``; older releases only the private chunk
    finalizer, used as the fallback here so that the private names appear in one place only.
    """
    flush = getattr(writer, 'flush', None)
    if flush is not None:
        flush()
        return
    writer._Writer__finalize_chunk()   # noqa: SLF001 - see docstring
    writer._Writer__stream.flush()     # noqa: SLF001


def _drop_empty_index_groups(writer):
    """
    Leave empty index groups out before ``finish()``.

    ``mcap`` 1.6 writes a SummaryOffset for every index group, even an empty one (no attachments,
    no chunks), which MCAP checkers report as an error ("SummaryOffset points to a missing group"):
    leave those index types out before ``finish()``. Private names (name-mangled), as in
    :func:`_end_chunk`, so that they appear in one place only.
    """
    try:
        from mcap.writer import IndexType
        types = writer._Writer__index_types                     # noqa: SLF001
        if not writer._Writer__attachment_indexes:              # noqa: SLF001
            types &= ~IndexType.ATTACHMENT
        if not writer._Writer__metadata_indexes:                # noqa: SLF001
            types &= ~IndexType.METADATA
        if not writer._Writer__chunk_indices:                   # noqa: SLF001
            types &= ~IndexType.CHUNK
        writer._Writer__index_types = types                     # noqa: SLF001
    except (AttributeError, ImportError):   # another mcap release: leave it as it is
        pass


class RecordingWriter:
    """
    Writes one MCAP recording; a context manager that finalizes the file on exit.

    Not thread-safe: :class:`.queue_writer.QueueWriter` serializes access from ROS callbacks.

    Parameters
    ----------
    path : str or Path
        Output ``.mcap`` file; parent directories are created.
    chunk_size : int
        Uncompressed bytes after which a chunk is closed (a flush also closes it).
    compression : {'zstd', 'none'}
        Chunk compression.
    profile, library : str
        Of the MCAP header (a repaired file keeps its original ones).

    """

    def __init__(self, path, chunk_size=1024 * 1024, compression='zstd', profile=PROFILE,
                 library=LIBRARY):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        comp = {'zstd': CompressionType.ZSTD, 'none': CompressionType.NONE}[compression]
        self._file = open(self.path, 'wb')
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=comp)
        self._writer.start(profile=profile, library=library)
        self._schemas = {}            # type name -> schema id
        self.topics = {}              # topic -> TopicInfo
        self._by_id = {}              # channel id -> TopicInfo
        self.start_ns = None
        self.end_ns = None
        self.custom_data = {}
        self.ros_distro = ros_distro()
        self.file_name = self.path.name   # the bag's file name in the rosbag2 metadata
        self.closed = False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def add_run_info(self, metadata, attachments=()):
        """
        Write the run's self-description: one metadata record and attachments.

        Parameters
        ----------
        metadata : dict of str to str
            Stored as the :data:`RUN_METADATA` metadata record.
        attachments : iterable of (name, media_type, bytes)
            E.g. ``('scenario.yaml', 'application/yaml', text)``.

        """
        self._writer.add_metadata(RUN_METADATA, {k: str(v) for k, v in metadata.items()})
        for name, media_type, data in attachments:
            self._writer.add_attachment(create_time=0, log_time=0, name=name,
                                        media_type=media_type, data=bytes(data))
        _end_chunk(self._writer)

    def add_topic(self, topic, type_name, definition, offered_qos=(), type_hash=''):
        """
        Register a topic (its schema once per type); returns the channel id.

        Parameters
        ----------
        topic : str
            Absolute topic name.
        type_name : str
            ``pkg/msg/Type``.
        definition : str
            Complete ``ros2msg`` text; ``''`` if unknown (schema encoding ``''`` then).
        offered_qos : sequence of OfferedQos
            The publishers' QoS.
        type_hash : str
            ``RIHS01_...`` type description hash, ``''`` if unknown.

        """
        if topic in self.topics:
            return self.topics[topic].channel_id
        enc = SCHEMA_ENCODING if definition else ''
        sid = self._schemas.get(type_name)
        if sid is None:
            sid = self._writer.register_schema(name=type_name, encoding=enc,
                                               data=definition.encode('utf-8'))
            self._schemas[type_name] = sid
        meta = {'offered_qos_profiles': qos_yaml(offered_qos), 'topic_type_hash': type_hash}
        cid = self._writer.register_channel(topic=topic, message_encoding=MESSAGE_ENCODING,
                                            schema_id=sid, metadata=meta)
        info = TopicInfo(cid, topic, type_name, MESSAGE_ENCODING, enc, definition,
                         list(offered_qos), type_hash)
        self.topics[topic] = info
        self._by_id[cid] = info
        return cid

    def write(self, channel_id, log_time, publish_time, data, sequence=0):
        """Append one message (``data``: serialized CDR bytes) to the open chunk."""
        self._writer.add_message(channel_id=channel_id, log_time=log_time, data=data,
                                 publish_time=publish_time, sequence=sequence)
        self._by_id[channel_id].count += 1
        if self.start_ns is None or log_time < self.start_ns:
            self.start_ns = log_time
        if self.end_ns is None or log_time > self.end_ns:
            self.end_ns = log_time

    def flush(self):
        """Put everything written so far on disk (closes the open chunk)."""
        _end_chunk(self._writer)

    def counts(self):
        """Messages written per topic."""
        return {t: info.count for t, info in self.topics.items()}

    def close(self):
        """Write the ``rosbag2`` metadata record, the summary and the footer; close the file."""
        if self.closed:
            return
        self.closed = True
        try:
            meta = bag_metadata(self.topics.values(), self.file_name, self.start_ns or 0,
                                self.end_ns or 0, self.custom_data, self.ros_distro)
            self._writer.add_metadata(ROSBAG2_METADATA,
                                      {ROSBAG2_METADATA_KEY: bag_metadata_yaml(meta)})
            _drop_empty_index_groups(self._writer)
            self._writer.finish()
        finally:
            self._file.close()


# -- reading -----------------------------------------------------------------------------------

class RecordedMessage(NamedTuple):
    """One message of a recording."""

    topic: str
    type_name: str
    log_time: int
    publish_time: int
    sequence: int
    data: bytes


@dataclass
class RecordingSummary:
    """
    Everything in a recording except the message payloads.

    ``complete`` is False when the file has no valid footer/summary (writer killed), then
    ``problem`` says where reading stopped; counts and times cover what could be read.
    """

    path: Path
    profile: str = ''
    library: str = ''
    topics: dict = field(default_factory=dict)        # topic -> TopicInfo (with count)
    metadata: dict = field(default_factory=dict)      # name -> dict (last record of a name)
    attachments: dict = field(default_factory=dict)   # name -> bytes
    message_count: int = 0
    start_ns: int = 0
    end_ns: int = 0
    complete: bool = True
    problem: str = ''

    @property
    def run_info(self):
        """Return the :data:`RUN_METADATA` record (empty dict if absent)."""
        return self.metadata.get(RUN_METADATA, {})


# Anything a cut-off file can make the mcap stream parser raise.
_TRUNCATION_ERRORS = (McapError, struct.error, EOFError, ValueError, UnicodeDecodeError,
                      MemoryError)
try:   # zstandard is what decompresses chunks; a cut-off chunk fails there
    import zstandard
    _TRUNCATION_ERRORS += (zstandard.ZstdError,)
except ImportError:   # pragma: no cover - mcap then fails earlier, on the writer side
    pass


class RecordingReader:
    """
    Reads a recording written by :class:`RecordingWriter` (or by rosbag2's MCAP plugin).

    Opening checks the file (missing: ``FileNotFoundError``; empty, a directory or not MCAP:
    :class:`RecordingError`) without reading it all. :meth:`summary` and :meth:`messages`
    tolerate a truncated end: they stop at the first unreadable record and record the reason
    in ``self.problem`` (and ``summary().problem``).

    Parameters
    ----------
    path : str or Path
        The ``.mcap`` file.

    """

    def __init__(self, path):
        self.path = Path(path)
        if not self.path.exists():
            raise FileNotFoundError(f'{self.path}: no such file')
        if self.path.is_dir():
            raise RecordingError(f'{self.path}: is a directory, not an MCAP file')
        size = self.path.stat().st_size
        if size == 0:
            raise RecordingError(f'{self.path}: empty file (0 bytes), not an MCAP recording')
        with open(self.path, 'rb') as f:
            head = f.read(len(MAGIC))
        if head != MAGIC:
            raise RecordingError(f'{self.path}: not an MCAP file (no MCAP magic at the start)')
        self.size = size
        self.problem = ''
        self.complete = None
        self._summary = None

    # records of the whole file, in order, stopping quietly at a cut-off end
    def _records(self):
        self.problem = ''
        self.complete = False
        with open(self.path, 'rb') as f:
            reader = StreamReader(f, skip_magic=False, emit_chunks=False)
            it = iter(reader.records)
            footer = False
            while True:
                try:
                    rec = next(it)
                except StopIteration:   # the stream reader stops after footer + magic
                    self.complete = footer
                    break
                except _TRUNCATION_ERRORS as exc:
                    why = str(exc) or 'unexpected end of file'
                    self.problem = (f'{self.path} is truncated or damaged ({why}; file size '
                                    f'{self.size} bytes): read up to the last complete chunk')
                    return
                footer = footer or isinstance(rec, Footer)
                yield rec
        if not self.complete:
            self.problem = f'{self.path} has no footer (writer stopped early)'

    def summary(self):
        """Return the :class:`RecordingSummary` (from the file's summary section when complete)."""
        if self._summary is None:
            self._summary = self._indexed_summary() or self._scanned_summary()
        return self._summary

    def _indexed_summary(self):
        try:
            with open(self.path, 'rb') as f:
                reader = make_reader(f)
                header = reader.get_header()
                summ = reader.get_summary()
                if summ is None or summ.statistics is None:
                    return None
                out = RecordingSummary(self.path, header.profile, header.library)
                for ch in summ.channels.values():
                    out.topics[ch.topic] = topic_info(ch, summ.schemas.get(ch.schema_id))
                counts = summ.statistics.channel_message_counts
                for info in out.topics.values():
                    info.count = int(counts.get(info.channel_id, 0))
                st = summ.statistics
                out.message_count = st.message_count
                out.start_ns, out.end_ns = st.message_start_time, st.message_end_time
                for m in reader.iter_metadata():
                    out.metadata[m.name] = dict(m.metadata)
                for a in reader.iter_attachments():
                    out.attachments[a.name] = bytes(a.data)
        except _TRUNCATION_ERRORS:
            return None
        self.complete, self.problem = True, ''
        return out

    def _scanned_summary(self):
        out = RecordingSummary(self.path)
        schemas, by_id = {}, {}
        for rec in self._records():
            if isinstance(rec, Header):
                out.profile, out.library = rec.profile, rec.library
            elif isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                if rec.id not in by_id:
                    by_id[rec.id] = info = topic_info(rec, schemas.get(rec.schema_id))
                    out.topics[rec.topic] = info
            elif isinstance(rec, Message):
                info = by_id.get(rec.channel_id)
                if info is not None:
                    info.count += 1
                if out.message_count == 0:
                    out.start_ns = out.end_ns = rec.log_time
                out.start_ns = min(out.start_ns, rec.log_time)
                out.end_ns = max(out.end_ns, rec.log_time)
                out.message_count += 1
            elif isinstance(rec, Metadata):
                out.metadata[rec.name] = dict(rec.metadata)
            elif isinstance(rec, Attachment):
                out.attachments[rec.name] = bytes(rec.data)
        out.complete, out.problem = bool(self.complete), self.problem
        return out

    def messages(self, topics=None):
        """
        Messages in file order (= receive order for our recorder), as RecordedMessage.

        Parameters
        ----------
        topics : container of str, optional
            Only these topics; default all.

        Notes
        -----
        Reads sequentially; a truncated file ends the iteration early and sets ``problem``.

        """
        schemas, by_id = {}, {}
        for rec in self._records():
            if isinstance(rec, Message):
                info = by_id.get(rec.channel_id)
                if info is None or (topics is not None and info[0] not in topics):
                    continue
                yield RecordedMessage(info[0], info[1], rec.log_time, rec.publish_time,
                                      rec.sequence, rec.data)
            elif isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                sch = schemas.get(rec.schema_id)
                by_id[rec.id] = (rec.topic, sch.name if sch is not None else '')


def topic_info(channel, schema):
    """Return the :class:`~.bag_metadata.TopicInfo` of an MCAP channel and its schema."""
    meta = dict(channel.metadata)
    try:
        qos = parse_qos_yaml(meta.get('offered_qos_profiles', ''))
    except (yaml.YAMLError, KeyError, TypeError, ValueError):
        qos = []
    return TopicInfo(channel.id, channel.topic, schema.name if schema is not None else '',
                     channel.message_encoding, schema.encoding if schema is not None else '',
                     schema.data.decode('utf-8', 'replace') if schema is not None else '',
                     qos, meta.get('topic_type_hash', ''))
