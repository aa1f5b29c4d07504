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
Benchmark the MAC of a team message: its cost per message, to the sender and to a reader.

In one process, for the paper's 4-state shared vector (``sensor_msgs/JointState``), as the nodes
do it: the sender's fill of its reused message (``messages.JointStateBuffer``) with and without
the tag, and the reader's in-place read of the serialized sample (``recording.cdr
.JointStateLayout``) with and without the check (``core.team_auth``); and a coordination
object's sign and check (the start signal). Best of ``--repeats`` timings of ``--number``
calls each, in microseconds per message. The cost on a running team (lockstep steps/s, realtime
missed periods): ``benchmarks/bench_distributed.py --key`` against the same without.
Usage: python benchmarks/bench_team_auth.py [--number 20000] [--repeats 5] [--json]
"""
import argparse
import json
import timeit

import numpy as np
from rclpy.serialization import serialize_message
from resilient_mas_ros.core.team_auth import TAG_WORDS, TeamAuth
from resilient_mas_ros.nodes import messages
from resilient_mas_ros.recording.cdr import JointStateLayout

NAMES = ['y1', 'y1_dot', 'y2', 'y2_dot']
TOPIC = '/follower_1/shared'
STAMP = 1_798_126_801_057_111_521


def main():
    ap = argparse.ArgumentParser(description=__doc__.strip(),
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--number', type=int, default=20000)
    ap.add_argument('--repeats', type=int, default=5)
    ap.add_argument('--json', action='store_true', help='print one JSON object as the last line')
    args = ap.parse_args()
    auth = TeamAuth(b'k' * 32)
    values = np.array([0.25, -1.5, 3.0, 4e-3])
    open_buf = messages.JointStateBuffer(NAMES)
    signed_buf = messages.JointStateBuffer(NAMES, auth=auth, topic=TOPIC)
    open_data = serialize_message(open_buf.fill(values, STAMP))
    signed_data = serialize_message(signed_buf.fill(values, STAMP))
    open_layout = JointStateLayout('', NAMES)
    signed_layout = JointStateLayout('', NAMES, TAG_WORDS)
    key = auth.topic_key(TOPIC)

    def read_checked():
        stamp, _ = signed_layout.read(signed_data)
        raw, tag = signed_layout.signed_parts(signed_data)
        assert auth.check_state(key, stamp, raw, tag) is None

    start = {'start_ns': STAMP, 'dt_ns': 10**6, 'steps': 30000, 'mode': 'lockstep',
             'protocol': 'theorem4', 'num_followers': 4, 'telemetry_every': 10}
    start_text = auth.sign_json('/mas/start', start)
    cases = {'fill, open': lambda: open_buf.fill(values, STAMP),
             'fill, signed': lambda: signed_buf.fill(values, STAMP),
             'serialize, open': lambda: serialize_message(open_buf.msg),
             'serialize, signed': lambda: serialize_message(signed_buf.msg),
             'read in place, open': lambda: open_layout.read(open_data),
             'read in place + check': read_checked,
             'start signal: sign': lambda: auth.sign_json('/mas/start', start),
             'start signal: check': lambda: auth.check_json('/mas/start', start_text)}
    out = {}
    for name, fn in cases.items():
        best = min(timeit.repeat(fn, number=args.number, repeat=args.repeats)) / args.number
        out[name] = round(best * 1e6, 2)
        print(f'{name:24s} {out[name]:8.2f} us per message', flush=True)
    out['sender_mac_us'] = round(out['fill, signed'] - out['fill, open'], 2)
    out['reader_mac_us'] = round(out['read in place + check'] - out['read in place, open'], 2)
    out['bytes_per_sample'] = {'open': len(open_data), 'signed': len(signed_data)}
    print(f'the MAC: +{out["sender_mac_us"]} us to send, +{out["reader_mac_us"]} us to read, '
          f'{len(open_data)} -> {len(signed_data)} bytes per sample', flush=True)
    if args.json:
        print(json.dumps(out))


if __name__ == '__main__':
    main()
