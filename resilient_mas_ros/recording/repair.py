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

"""``resilient-mas repair``: rewrite a recording whose writer was killed as a complete file."""
import os
from pathlib import Path

from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema

from .mcap_io import (LIBRARY, PROFILE, RecordingError, RecordingReader, RecordingWriter,
                      ROSBAG2_METADATA, RUN_METADATA, topic_info)


def repair_recording(src, dst=None):
    """
    Rewrite a recording whose writer was killed as a complete file.

    Rewrite a recording whose writer was killed as a complete file (summary, indexes, ``rosbag2``
    metadata record, footer), so that every MCAP reader, rosbags too, opens it.

    Everything the stream holds up to its last complete record is kept as it is: header,
    schemas, channels (with their metadata), messages (times and sequence), metadata records
    and attachments; the ``rosbag2`` record is made anew from the messages kept.

    Parameters
    ----------
    src : str or Path
        The damaged (or complete) recording.
    dst : str or Path, optional
        Where to write; default: replace ``src`` (through a temporary file beside it, so an
        interrupted repair leaves ``src`` as it was).

    Returns
    -------
    (RecordingSummary, RecordingSummary)
        Of ``src`` as read, and of the repaired file.

    """
    reader = RecordingReader(src)
    before = reader.summary()
    src = Path(src)
    out = Path(dst) if dst is not None else src.with_name(f'.{src.name}.repair.tmp')
    writer = None
    try:
        channels = {}    # old channel id -> new
        schemas = {}     # old schema id -> Schema
        run_info = {}
        for rec in reader._records():
            if isinstance(rec, Header):
                writer = RecordingWriter(out, profile=rec.profile or PROFILE,
                                         library=rec.library or LIBRARY)
                writer.file_name = (out if dst is not None else src).name
            elif writer is None:
                continue
            elif isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel) and rec.id not in channels:
                sch = schemas.get(rec.schema_id)
                info = topic_info(rec, sch)
                channels[rec.id] = writer.add_topic(rec.topic, info.type_name,
                                                    info.definition, info.offered_qos,
                                                    info.type_hash)
            elif isinstance(rec, Message) and rec.channel_id in channels:
                writer.write(channels[rec.channel_id], rec.log_time, rec.publish_time,
                             rec.data, rec.sequence)
            elif isinstance(rec, Metadata) and rec.name != ROSBAG2_METADATA:
                if rec.name == RUN_METADATA:
                    run_info = dict(rec.metadata)
                writer._writer.add_metadata(rec.name, dict(rec.metadata))
            elif isinstance(rec, Attachment):
                writer._writer.add_attachment(create_time=rec.create_time,
                                              log_time=rec.log_time, name=rec.name,
                                              media_type=rec.media_type, data=bytes(rec.data))
        if writer is None:
            raise RecordingError(f'{src}: no MCAP header could be read: nothing to repair')
        if 'version' in run_info:
            writer.custom_data = {'resilient_mas_ros.version': run_info['version'],
                                  'resilient_mas_ros.seed': run_info.get('seed', '-1')}
        writer.ros_distro = run_info.get('ros_distro') or writer.ros_distro
        writer.close()
        if dst is None:
            os.replace(out, src)
            out = src
    except BaseException:
        if writer is not None and not writer.closed:
            writer._file.close()
        if dst is None and out.exists() and out != src:
            out.unlink()
        raise
    return before, RecordingReader(out).summary()
