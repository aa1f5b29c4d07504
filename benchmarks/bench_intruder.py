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
Measure how fast an intruder is reported.

A stranger process-like participant publishes on /follower_2/shared; the time until follower 3
(which reads it) reports it on /diagnostics.

    python benchmarks/bench_intruder.py [--trials 10] [--domain 77] [--json]

Each trial creates the stranger on a fresh rclpy Context (a new DDS participant, as a new
process would be), waits for the ERROR status of follower 3's intruder check, removes the
stranger and waits for the OK status again. Prints every latency and the median and maximum.
"""
import argparse
import json
import os
from pathlib import Path
import statistics
import subprocess
import sys
import time

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'test'))


def main():
    ap = argparse.ArgumentParser(description=' '.join(__doc__.strip().split('\n\n')[:2]))
    ap.add_argument('--trials', type=int, default=10)
    ap.add_argument('--domain', type=int, default=77)
    ap.add_argument('--json', action='store_true', help='print the results as one JSON object '
                    'on the last line')
    args = ap.parse_args()
    os.environ.update(ROS_DOMAIN_ID=str(args.domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    import rclpy
    from rclpy.context import Context
    from sensor_msgs.msg import JointState

    from resilient_mas_ros import topics
    from resilient_mas_ros.nodes import qos
    from ros_procs import node_cmd
    from test_fault_channel import Peer, _lvl

    sc = str(ROOT / 'config/paper_theorem4.yaml')
    common = {'scenario': sc, 'mode': 'lockstep', 'duration': 600.0, 'use_injector': False,
              'start_timeout': 600.0}
    procs = [subprocess.Popen(node_cmd('follower', dict(common, agent_id=i),
                                       ns=f'/follower_{i}'),
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
             for i in (2, 3)]
    peer = Peer('bench_observer')
    peer.listen_diagnostics()
    name = '/follower_3/follower: intruders'

    def status_since(t0, level):
        return next((t for t, st in peer.diags if t >= t0 and name in st.name
                     and _lvl(st) == level), None)
    lat = []
    try:
        peer.spin_until(lambda: status_since(0, 0) is not None, 30, 'follower 3 diagnostics')
        for k in range(args.trials):
            ctx = Context()
            rclpy.init(context=ctx)
            stranger = rclpy.create_node(f'stranger_{k}', context=ctx)
            t0 = time.monotonic()
            stranger.create_publisher(JointState, topics.follower_topic(2, topics.SHARED),
                                      qos.STATE_QOS)
            peer.spin_until(lambda: status_since(t0, 2) is not None, 30, 'the intruder report')
            lat.append(status_since(t0, 2) - t0)
            print(f'trial {k + 1}: reported after {lat[-1]:.3f} s', flush=True)
            stranger.destroy_node()
            ctx.try_shutdown()
            t1 = time.monotonic()
            peer.spin_until(lambda: status_since(t1, 0) is not None, 30, 'the OK status again')
    finally:
        for p in procs:
            p.terminate()
            p.wait()
        peer.close()
    print(f'intruder reported after median {statistics.median(lat):.3f} s, max {max(lat):.3f} s '
          f'({len(lat)} trials)')
    if args.json:
        print(json.dumps({'trials': len(lat), 'median_s': round(statistics.median(lat), 4),
                          'max_s': round(max(lat), 4), 'latencies_s': [round(x, 4) for x in lat]}))


if __name__ == '__main__':
    main()
