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
Message layouts and conversions of the nodes (the only place that knows them).

State-like messages are ``sensor_msgs/JointState``: ``name`` = component names,
``position`` = values, ``header.stamp`` = run start + k dt (integer nanoseconds, so a
reader recovers the scenario time ``t = (stamp - start_ns) / 1e9`` and the step ``k``
exactly). Also the JSON objects of ``std_msgs/String`` topics and message classes by
type name.
"""
import importlib
import json

from builtin_interfaces.msg import Time
import numpy as np
from sensor_msgs.msg import JointState

from .peers import reject
from ..core import coordination
from ..core.errors import CoordinationError
from ..core.team_auth import tag_bytes, TAG_WORDS
from ..recording import msgdef
from ..recording.cdr import cdr_joint_state, JointStateLayout


def stamp_from_ns(ns):
    """builtin_interfaces/Time from integer nanoseconds."""
    ns = int(ns)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def ns_from_stamp(stamp):
    """Integer nanoseconds of a builtin_interfaces/Time."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def joint_state(names, values, stamp_ns, frame_id=''):
    """Return a JointState with ``position = values`` (any float array of len(names))."""
    msg = JointState()
    msg.header.stamp = stamp_from_ns(stamp_ns)
    msg.header.frame_id = frame_id
    msg.name = list(names)
    msg.position = [float(v) for v in values]
    return msg


def values(msg):
    """``position`` of a JointState as a float ndarray."""
    return np.asarray(msg.position, dtype=float)


class JointStateBuffer:
    """
    One JointState message reused for every publish of a stream (no per-step allocation).

    ``fill(values, stamp_ns)`` writes the values into the message's own float64 buffer (a
    numpy view of its ``array('d')``) and sets the stamp; the names never change. With
    ``auth`` (a :class:`..core.team_auth.TeamAuth`) and the stream's fully resolved ``topic``,
    each fill also writes the sample's MAC into ``effort``.
    """

    def __init__(self, names, frame_id='', auth=None, topic=None):
        import array
        self.msg = JointState()
        self.msg.header.frame_id = frame_id
        self.msg.name = list(names)
        self.msg.position = array.array('d', bytes(8 * len(names)))
        self._view = np.frombuffer(self.msg.position, dtype=float)
        self._stamp = self.msg.header.stamp
        self._auth = auth
        if auth is not None:
            if not topic:
                raise ValueError('a signed stream needs its topic name')
            self._topic = auth.topic_key(topic)
            self.msg.effort = array.array('d', bytes(8 * TAG_WORDS))
            self._tag = np.frombuffer(self.msg.effort, dtype=float)

    def fill(self, values, stamp_ns):
        """Set position and stamp (and the MAC, when signed); returns the message."""
        self._view[:] = values
        ns = int(stamp_ns)
        self._stamp.sec = ns // 1_000_000_000
        self._stamp.nanosec = ns % 1_000_000_000
        if self._auth is not None:
            self._tag[:] = self._auth.state_words(self._topic, ns, self._view.tobytes())
        return self.msg


def signed_buffer(node, pub, names):
    """Return the :class:`JointStateBuffer` of publisher ``pub`` (signed if the node has a key)."""
    auth = getattr(node, 'team_auth', None)
    return JointStateBuffer(names, auth=auth, topic=pub.topic_name if auth else None)


class StateVerifier:
    """
    Checks the MACs of the state samples of several senders of one layout (one per node).

    :param auth: the node's :class:`..core.team_auth.TeamAuth`.
    :param names: the samples' component names (all senders alike).
    :param topic_of: sender -> its topic's fully resolved name.

    ``layout`` is the signed layout of these samples, for a reader that reads them in place.
    """

    def __init__(self, auth, names, topic_of):
        self.auth = auth
        self.layout = JointStateLayout('', names, TAG_WORDS)
        self.keys = {s: auth.topic_key(t) for s, t in topic_of.items()}

    def check_parts(self, sender, stamp_ns, values_le, tag_le):
        """Return why a sample (values and tag as wire bytes) is not authentic, or None."""
        return self.auth.check_state(self.keys[sender], stamp_ns, values_le, tag_le)

    def check(self, sender, stamp_ns, data):
        """Return why serialized ``data`` (stamped ``stamp_ns``) is not authentic, or None."""
        if self.layout.read(data) is not None:
            return self.check_parts(sender, stamp_ns, *self.layout.signed_parts(data))
        try:
            m = cdr_joint_state(data)
        except ValueError as exc:
            return f'not a JointState: {exc}'
        return self.check_parts(sender, stamp_ns, m.position.astype('<f8').tobytes(),
                                tag_bytes(m.effort))

    def check_msg(self, sender, msg):
        """Return why a deserialized JointState is not authentic, or None."""
        return self.check_parts(sender, ns_from_stamp(msg.header.stamp),
                                np.ascontiguousarray(msg.position, dtype='<f8').tobytes(),
                                tag_bytes(msg.effort))


def is_read(pub):
    """
    Tell whether a telemetry sample on ``pub`` can reach anyone: a subscription is matched.

    State streams are volatile (``qos.STATE_QOS``): a sample published while no subscription
    is matched is delivered to nobody, not even to one that matches later, so skipping it
    changes nothing a reader can see and saves its conversion and write (telemetry is mostly
    unread outside recorded or monitored runs).
    """
    return pub.get_subscription_count() > 0


def estimate_names(labels, state_names):
    """Component names of the estimates message: ``'<label>/<state>'``."""
    return [f'{lb}/{s}' for lb in labels for s in state_names]


def fault_names(state_names, input_names):
    """Component names of the applied-fault message: ``sensor/<state>``, ``actuator/<input>``."""
    return [f'sensor/{s}' for s in state_names] + [f'actuator/{u}' for u in input_names]


def coordination_text(node, topic, obj):
    """Return the JSON text of a coordination object for ``topic``, with its MAC if keyed."""
    auth = getattr(node, 'team_auth', None)
    return auth.sign_json(topic, obj) if auth else json.dumps(obj, sort_keys=True)


def authentic_text(node, topic, text, what):
    """
    Tell whether a coordination object's ``text`` from ``topic`` may be used.

    Always with no key; with the run's key only when its MAC is right (else it is rejected:
    logged, counted, on /diagnostics).
    """
    auth = getattr(node, 'team_auth', None)
    if auth is None:
        return True
    try:
        auth.check_json(topic, text)
    except CoordinationError as exc:
        reject(node, what, str(exc))
        return False
    return True


def message_class(type_name):
    """Return the Python message class of ``pkg/msg/Type``."""
    pkg, name = msgdef.split_type_name(type_name)
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def decode_object(node, msg, what):
    """
    Return the JSON object in a std_msgs/String, or None (logged) when it is not one.

    Decoded by the coordination messages' one decoder (bounded; one-line reasons).
    """
    try:
        return coordination.decode_object(msg.data, what)
    except CoordinationError as exc:
        node.get_logger().error(f'ignoring {exc}')
        return None
