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
Authenticated team messages (core.team_auth): the MACs, their wire layout, and a forged stream.

The unit tests need no ROS processes; the last test runs a keyed lockstep team beside a stranger
that forges each next step of ``/leader/state``, racing the leader.
"""
import json
import struct
import subprocess
import sys

import numpy as np
import pytest

from resilient_mas_ros.core.errors import CoordinationError
from resilient_mas_ros.core.team_auth import (NewestStamp, tag_bytes, TAG_WORDS, TeamAuth,
                                              TeamAuthError)

KEY = bytes(range(32))
TOPIC = '/follower_1/shared'
NAMES = ['y1', 'y1_dot', 'y2', 'y2_dot']
STAMP = 1_798_126_801_057_111_521


def _wire(auth, values, stamp=STAMP, topic=TOPIC):
    """Serialize a sample as a node publishes it (rclpy's own serializer)."""
    from rclpy.serialization import serialize_message
    from resilient_mas_ros.nodes import messages
    buf = messages.JointStateBuffer(NAMES, auth=auth, topic=topic if auth else None)
    return serialize_message(buf.fill(np.asarray(values, dtype=float), stamp))


def test_a_signed_sample_checks_and_any_change_fails():
    from resilient_mas_ros.recording.cdr import JointStateLayout
    a = TeamAuth(KEY)
    data = _wire(a, [1.0, -2.5, 3e-9, 4.0])
    layout = JointStateLayout('', NAMES, TAG_WORDS)
    stamp, values = layout.read(data)
    raw, tag = layout.signed_parts(data)
    assert stamp == STAMP and values == (1.0, -2.5, 3e-9, 4.0)
    words = struct.unpack('<4d', tag)
    assert all(float(int(w)) == w and 0 <= w < 2 ** 32 for w in words), words
    key = a.topic_key(TOPIC)
    assert a.check_state(key, stamp, raw, tag) is None
    # another topic, another step, other values, another key, a changed tag: all refused
    assert 'bad MAC' in a.check_state(a.topic_key('/follower_2/shared'), stamp, raw, tag)
    assert 'bad MAC' in a.check_state(key, stamp + 1, raw, tag)
    other = np.array([1.0, -2.5, 3e-9, 4.000000000000001]).astype('<f8').tobytes()
    assert 'bad MAC' in a.check_state(key, stamp, other, tag)
    assert 'bad MAC' in TeamAuth(b'another key of 16+').check_state(key, stamp, raw, tag)
    for w0 in (words[0] + 1, words[0] + 0.5, float('nan')):
        assert 'bad MAC' in a.check_state(key, stamp, raw, tag_bytes((w0,) + words[1:]))
    assert a.check_state(key, stamp, raw, tag_bytes(words)) is None
    assert 'no MAC' in a.check_state(key, stamp, raw, b'')
    assert 'no MAC' in a.check_state(key, stamp, raw, tag_bytes(words[:3]))


def test_the_layouts_of_signed_and_open_streams():
    """An open reader reads a signed sample; a signed one leaves an open one to the full check."""
    from resilient_mas_ros.recording.cdr import cdr_joint_state, JointStateLayout
    signed, open_ = _wire(TeamAuth(KEY), [1, 2, 3, 4]), _wire(None, [1, 2, 3, 4])
    assert JointStateLayout('', NAMES).read(signed) == (STAMP, (1.0, 2.0, 3.0, 4.0))
    assert JointStateLayout('', NAMES, TAG_WORDS).read(open_) is None
    full = cdr_joint_state(open_)
    assert full.effort == () and list(full.position) == [1, 2, 3, 4]
    assert len(cdr_joint_state(signed).effort) == TAG_WORDS
    # truncated inside the tag: not read in place
    assert JointStateLayout('', NAMES, TAG_WORDS).read(signed[:-12]) is None


def test_deserialized_and_in_place_checks_agree():
    from rclpy.serialization import deserialize_message
    from resilient_mas_ros.nodes import messages
    from sensor_msgs.msg import JointState
    a = TeamAuth(KEY)
    data = _wire(a, [0.5, 0.25, -1.0, 8.0])
    v = messages.StateVerifier(a, NAMES, {1: TOPIC})
    msg = deserialize_message(data, JointState)
    assert v.check_msg(1, msg) is None and v.check(1, STAMP, data) is None
    msg.position[2] = -1.5
    assert 'bad MAC' in v.check_msg(1, msg)


def test_coordination_objects():
    a = TeamAuth(KEY)
    text = a.sign_json('/mas/start', {'start_ns': 5, 'steps': 3000})
    assert json.loads(text)['start_ns'] == 5 and len(json.loads(text)['mac']) == 32
    a.check_json('/mas/start', text)
    bad = [a.sign_json('/follower_1/ready', {'start_ns': 5, 'steps': 3000}),   # other topic
           json.dumps(dict(json.loads(text), start_ns=6)),                     # changed body
           json.dumps({'start_ns': 5, 'steps': 3000}),                         # unsigned
           'not json', '[1, 2]',
           TeamAuth(b'k' * 16).sign_json('/mas/start', {'start_ns': 5, 'steps': 3000})]
    for t in bad:
        with pytest.raises(TeamAuthError) as exc:
            a.check_json('/mas/start', t)
        assert isinstance(exc.value, CoordinationError) and '\n' not in str(exc.value)


def test_the_run_key_and_the_team_key_are_separate():
    """A fault command's signature and a team MAC are made under different keys."""
    import hashlib
    import hmac
    a = TeamAuth(KEY)
    body = {'start_ns': 5}
    text = json.dumps(body, sort_keys=True, separators=(',', ':'))
    plain = hmac.new(KEY, b'J/mas/start\0' + text.encode(), hashlib.sha256).digest()[:16].hex()
    assert json.loads(a.sign_json('/mas/start', body))['mac'] != plain


def test_newest_stamp_refuses_older_samples_per_sender():
    n = NewestStamp()
    assert n.admit(1, 10) and n.admit(1, 10) and n.admit(1, 11) and n.admit(2, 3)
    assert not n.admit(1, 9) and n.admit(2, 4)


@pytest.mark.ros
@pytest.mark.timeout(300)
def test_a_forged_leader_stream_is_dropped_and_the_keyed_run_is_bit_identical(
        procs, ros_env, tmp_path):
    """
    A stranger forges each next step of /leader/state, racing the leader, in a keyed lockstep run.

    Every forged sample lacks the run's MAC: the pinned follower and the monitor reject them
    (logged, counted on /diagnostics: the run is tainted), and the followers' trajectories are
    bit-identical to the in-process agents engine. (Unkeyed, the same stranger's samples are
    taken: checked by hand, the followers' states then leave the in-process run at once.)
    """
    from resilient_mas_ros.core.fault_auth import generate_key_file
    from ros_procs import ROOT, start_team, wait_line, wait_until

    sys.path.insert(0, str(ROOT / 'test' / 'golden'))
    import golden_runs as g

    duration = 2.0
    key = tmp_path / 'run.key'
    generate_key_file(key)
    forger = subprocess.Popen(
        [sys.executable, str(ROOT / 'test' / 'helpers' / 'forger.py'), '/leader/state',
         str(int(duration * 1000)), '50.0', ','.join(NAMES)],
        env=ros_env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    traj = {i: tmp_path / f'f{i}.npz' for i in range(1, 5)}
    try:
        # the team only once the forger is on the graph: beside CPU burners its start-up once
        # outlasted the whole 2 s run (it never forged, and a blocking read of its output hung)
        wait_line(forger.stderr, 'up', 120, 'the forger to come up')
        start_team(procs, f'config/{g.LOCKSTEP_SCENARIO}.yaml', 'lockstep', duration,
                   monitor=True, key=key,
                   follower_extra={i: {'trajectory_file': str(p)} for i, p in traj.items()})
        codes = procs.wait(['leader', 'monitor'] + [f'follower_{i}' for i in traj], timeout=180)
        forged = wait_line(forger.stdout, 'forging', 10) is not None
    finally:
        forger.kill()
        _, err = forger.communicate(timeout=30)
    assert forged, f'the forger never forged (it saw no leader sample in the run): {err[-1500:]}'
    assert all(c == 0 for c in codes.values()), (codes, procs.log('follower_1')[-2000:])
    exact = g.in_process_result(g.LOCKSTEP_SCENARIO, None, 'agents', duration)
    for i, path in traj.items():
        f = np.load(path)
        assert bool(f['completed']), f'follower {i} did not complete'
        assert np.array_equal(f['x'], exact.x[i - 1]), \
            f'follower {i}: the forged leader states changed the run'
    for name in ('follower_1', 'monitor'):
        wait_until(lambda n=name: 'rejected leader state: bad MAC' in procs.log(n), 5,
                   f'{name} to reject the forged leader states')
