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
What rosbag2 writes beside the messages of an MCAP file: the publishers' QoS and the bag metadata.

:class:`OfferedQos` is one publisher's QoS in rosbag2's terms; :func:`qos_yaml` /
:func:`parse_qos_yaml` the channel metadata ``offered_qos_profiles``; :func:`bag_metadata`
the ``BagMetadata`` (version 9) of the ``rosbag2`` metadata record and of a bag folder's
``metadata.yaml`` (:func:`metadata_file_yaml`). Used by :mod:`.mcap_io`.
"""
from dataclasses import dataclass
import os
from typing import NamedTuple

import yaml

ROSBAG2_VERSION = 9
INFINITE_NS = 2**63 - 1   # RMW_DURATION_INFINITE


class OfferedQos(NamedTuple):
    """
    One publisher's QoS, in rosbag2's terms (lower-case rmw policy names, durations in ns).

    ``history`` is e.g. ``'keep_last'`` or ``'unknown'`` (what DDS discovery reports),
    ``reliability`` ``'reliable'`` | ``'best_effort'``, ``durability`` ``'volatile'`` |
    ``'transient_local'``, ``liveliness`` ``'automatic'`` | ``'manual_by_topic'``; durations are
    integer nanoseconds, :data:`INFINITE_NS` for infinite.
    """

    history: str
    depth: int
    reliability: str
    durability: str
    deadline_ns: int = INFINITE_NS
    lifespan_ns: int = INFINITE_NS
    liveliness: str = 'automatic'
    liveliness_lease_duration_ns: int = INFINITE_NS
    avoid_ros_namespace_conventions: bool = False

    def to_rosbag2(self):
        """Return the dict rosbag2 (metadata version 9) writes for this profile."""
        def t(ns):
            return {'sec': int(ns) // 1_000_000_000, 'nsec': int(ns) % 1_000_000_000}
        return {'history': self.history, 'depth': int(self.depth),
                'reliability': self.reliability, 'durability': self.durability,
                'deadline': t(self.deadline_ns), 'lifespan': t(self.lifespan_ns),
                'liveliness': self.liveliness,
                'liveliness_lease_duration': t(self.liveliness_lease_duration_ns),
                'avoid_ros_namespace_conventions': bool(self.avoid_ros_namespace_conventions)}


# The ROS 2 distribution of the PyPI wheels pinned in requirements.txt; a sourced ROS 2 sets
# ROS_DISTRO, which then wins.
WHEEL_DISTRO = 'kilted'


def ros_distro():
    """Return the ROS 2 distribution the recording is made with (rosbag2's ``ros_distro``)."""
    return os.environ.get('ROS_DISTRO') or WHEEL_DISTRO


def _dump(obj):
    return yaml.safe_dump(obj, sort_keys=False, default_flow_style=False).rstrip('\n')


def qos_yaml(profiles):
    """
    ``offered_qos_profiles`` channel metadata: a YAML list, as rosbag2 serializes it.

    Parameters
    ----------
    profiles : sequence of OfferedQos
        One per publisher on the topic.

    """
    return _dump([p.to_rosbag2() for p in profiles]) if profiles else '[]'


def parse_qos_yaml(text):
    """Inverse of :func:`qos_yaml` (also reads rosbag2's older integer enums as given)."""
    items = yaml.safe_load(text) if text else []
    out = []
    for d in items or []:
        def ns(key):
            return int(d[key]['sec']) * 1_000_000_000 + int(d[key]['nsec'])
        out.append(OfferedQos(str(d['history']), int(d['depth']), str(d['reliability']),
                              str(d['durability']), ns('deadline'), ns('lifespan'),
                              str(d['liveliness']), ns('liveliness_lease_duration'),
                              bool(d['avoid_ros_namespace_conventions'])))
    return out


@dataclass
class TopicInfo:
    """What a recording knows about one topic (one channel)."""

    channel_id: int
    topic: str
    type_name: str
    message_encoding: str
    schema_encoding: str
    definition: str
    offered_qos: list
    type_hash: str
    count: int = 0


def bag_metadata(topics, file_name, start_ns, end_ns, custom_data=None, ros_distro=''):
    """
    rosbag2 ``BagMetadata`` (version 9) of a single-file MCAP bag, as a dict.

    Parameters
    ----------
    topics : iterable of TopicInfo
        With their message counts.
    file_name : str
        The MCAP file's name (``relative_file_paths``).
    start_ns, end_ns : int
        First and last message log times [ns] (0, 0 if empty).
    custom_data : dict of str to str, optional
        rosbag2 ``custom_data``.
    ros_distro : str
        ``ROS_DISTRO`` of the recording.

    """
    topics = list(topics)
    count = sum(t.count for t in topics)
    duration = max(0, end_ns - start_ns) if count else 0
    start = start_ns if count else 0
    return {
        'version': ROSBAG2_VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': count,
        'topics_with_message_count': [
            {'topic_metadata': {'name': t.topic, 'type': t.type_name,
                                'serialization_format': t.message_encoding,
                                'offered_qos_profiles': [q.to_rosbag2() for q in t.offered_qos],
                                'type_description_hash': t.type_hash},
             'message_count': t.count} for t in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [file_name],
        'files': [{'path': file_name, 'starting_time': {'nanoseconds_since_epoch': start},
                   'duration': {'nanoseconds': duration}, 'message_count': count}],
        'custom_data': dict(custom_data or {}),
        'ros_distro': ros_distro,
    }


def bag_metadata_yaml(metadata):
    """``serialized_metadata`` value of the ``rosbag2`` MCAP metadata record."""
    return _dump(metadata)


def metadata_file_yaml(metadata):
    """Text of a rosbag2 ``metadata.yaml`` for a bag directory holding the MCAP file."""
    return _dump({'rosbag2_bagfile_information': metadata}) + '\n'
