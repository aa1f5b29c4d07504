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

"""Message helpers: the reused JointState buffer and the stamp read off serialized bytes."""
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from resilient_mas_ros.nodes import messages
from resilient_mas_ros.recording import cdr
from resilient_mas_ros.recording.cdr import stamp_ns as stamp_ns_of_raw
from sensor_msgs.msg import JointState

STAMPS = [0, 1, 999_999_999, 1_000_000_000, 1_797_399_167_013_017_945, 2 ** 31 * 10 ** 9 - 1]


@pytest.mark.parametrize('ns', STAMPS)
def test_stamp_read_off_the_serialized_bytes(ns):
    data = serialize_message(messages.joint_state(['y1', 'y2'], [0.5, -1.0], ns, 'theorem4'))
    assert stamp_ns_of_raw(data) == ns == messages.ns_from_stamp(
        deserialize_message(data, JointState).header.stamp)
    assert cdr.cdr_joint_state(data).stamp_ns == ns      # the full decoder agrees


def test_stamp_of_a_too_short_buffer_is_a_clear_error():
    with pytest.raises(ValueError, match='at least 12 bytes'):
        stamp_ns_of_raw(b'\x00\x01\x00\x00')


def test_reused_message_serializes_like_a_fresh_one():
    names = ['y1', 'y1_dot', 'y2', 'y2_dot']
    buf = messages.JointStateBuffer(names, 'theorem3')
    rng = np.random.default_rng(0)
    for ns in STAMPS:
        x = rng.normal(size=4)
        m = buf.fill(x, ns)
        assert m is buf.msg                       # one object for the whole stream
        got, want = serialize_message(m), serialize_message(
            messages.joint_state(names, x, ns, 'theorem3'))
        # the same layout and every field equal; not the same bytes: the serializer does not
        # zero the alignment padding (it holds whatever its buffer held)
        assert len(got) == len(want)
        a, b = deserialize_message(got, JointState), deserialize_message(want, JointState)
        assert (a.header.stamp.sec, a.header.stamp.nanosec, a.header.frame_id, list(a.name)) \
            == (b.header.stamp.sec, b.header.stamp.nanosec, b.header.frame_id, list(b.name))
        assert np.array_equal(a.position, b.position) and np.array_equal(a.position, x)
        assert list(a.velocity) == list(b.velocity) == [] and list(a.effort) == list(b.effort)
    with pytest.raises(ValueError):
        buf.fill(np.zeros(3), 0)                  # a wrong length never publishes garbage
