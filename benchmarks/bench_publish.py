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
Benchmark: the cost of one publish of a follower's 4-component JointState from rclpy.

Times ``publisher.publish(msg)`` (the call the nodes make every step) on the nodes' state QoS,
three ways: a fresh message built per call (``messages.joint_state``, what the nodes did before),
the reused message of ``messages.JointStateBuffer`` (what they do now; fill + publish), and the
publish call alone; each with no subscriber and with one matched reliable subscriber in
another process (private domain, loopback). ``--json`` prints one object as the last line.

Usage: python benchmarks/bench_publish.py [--count 20000] [--json]
"""
import argparse
import json
import os
from pathlib import Path
import subprocess
import sys
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SUB = """
import rclpy, sys
from sensor_msgs.msg import JointState
from resilient_mas_ros import topics
from resilient_mas_ros.nodes import qos
rclpy.init()
n = rclpy.create_node('bench_sub')
got = [0]
n.create_subscription(JointState, '/bench/js', lambda m: got.__setitem__(0, got[0] + 1),
                      qos.STATE_QOS)
from rclpy.experimental import EventsExecutor
ex = EventsExecutor(); ex.add_node(n)
print('ready', flush=True)
try:
    while rclpy.ok():
        ex.spin_once(timeout_sec=0.1)
except BaseException:   # terminated by the benchmark: just end
    pass
"""


def measure(pub, count):
    from resilient_mas_ros.nodes import messages
    names = ['y1', 'y1_dot', 'y2', 'y2_dot']
    x = np.array([0.1, 0.2, 0.3, 0.4])
    buf = messages.JointStateBuffer(names)
    out = {}
    for label, fn in (
            ('fresh_message_us', lambda k: pub.publish(messages.joint_state(names, x, k))),
            ('reused_message_us', lambda k: pub.publish(buf.fill(x, k))),
            ('publish_call_only_us', lambda k, m=buf.fill(x, 0): pub.publish(m))):
        for k in range(500):            # warm up
            fn(k)
        t0 = time.perf_counter()
        for k in range(count):
            fn(k)
        out[label] = round(1e6 * (time.perf_counter() - t0) / count, 2)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.strip(),
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--count', type=int, default=20000)
    ap.add_argument('--json', action='store_true')
    args = ap.parse_args()
    from resilient_mas_ros.domain_lease import lease_random_domain
    lease = lease_random_domain()   # held until the benchmark exits: no other run there
    os.environ['ROS_DOMAIN_ID'] = str(lease.domain)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    import rclpy
    from sensor_msgs.msg import JointState

    from resilient_mas_ros.nodes import qos
    rclpy.init()
    node = rclpy.create_node('bench_pub')
    pub = node.create_publisher(JointState, '/bench/js', qos.STATE_QOS)
    res = {'load_average': [round(x, 2) for x in os.getloadavg()],
           'no_subscriber': measure(pub, args.count)}
    print('no subscriber:', res['no_subscriber'], flush=True)
    sub = subprocess.Popen([sys.executable, '-c', SUB], stdout=subprocess.PIPE, text=True,
                           env=dict(os.environ), start_new_session=True)
    try:
        assert sub.stdout.readline().strip() == 'ready', 'the subscriber did not start'
        deadline = time.monotonic() + 20
        while pub.get_subscription_count() < 1:
            if time.monotonic() > deadline:
                raise SystemExit('bench_publish: the subscriber was not matched within 20 s')
            time.sleep(0.05)
        res['one_subscriber'] = measure(pub, args.count)
        print('one subscriber (another process):', res['one_subscriber'], flush=True)
    finally:
        sub.terminate()
        sub.wait(timeout=10)
        node.destroy_node()
        rclpy.shutdown()
    if args.json:
        print(json.dumps(res))


if __name__ == '__main__':
    main()
