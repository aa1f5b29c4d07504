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
Latency of a reliable stamped topic (the QoS of the state streams) between two processes.

Usage: latency_probe.py pub COUNT RATE_HZ | latency_probe.py sub COUNT TIMEOUT_S

``pub`` waits for a subscriber, publishes COUNT JointState messages stamped with the wall clock
at RATE_HZ and waits for them to be acknowledged; ``sub`` prints one JSON line with the number
received and the latency quantiles (receive wall time minus stamp, ms) once it has COUNT
messages or after TIMEOUT_S. The two sides must share a clock (one kernel, or synchronized
hosts). Used by benchmarks/bench_network.py.
"""
import json
import sys
import time

import numpy as np
import rclpy
from rclpy.duration import Duration
from sensor_msgs.msg import JointState

sys.path.insert(0, __file__.rsplit('/test/', 1)[0])
from resilient_mas_ros import topics  # noqa: E402, I100

TOPIC = '/probe/state'


def main():
    mode, count = sys.argv[1], int(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node(f'latency_{mode}')
    try:
        if mode == 'pub':
            rate = float(sys.argv[3])
            pub = node.create_publisher(JointState, TOPIC, topics.STATE_QOS)
            deadline = time.monotonic() + 60
            while pub.get_subscription_count() < 1:
                if time.monotonic() > deadline:
                    print('latency_probe: no subscriber within 60 s', file=sys.stderr)
                    return 1
                time.sleep(0.05)
            time.sleep(1.0)   # the subscriber's side of the match settles
            t0 = time.monotonic()
            for k in range(count):
                msg = JointState()
                ns = time.time_ns()
                msg.header.stamp.sec, msg.header.stamp.nanosec = ns // 10**9, ns % 10**9
                msg.name, msg.position = ['k'], [float(k)]
                pub.publish(msg)
                delay = t0 + (k + 1) / rate - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            pub.wait_for_all_acked(Duration(seconds=30))
            return 0
        timeout = float(sys.argv[3])
        lat, seen = [], set()

        def cb(msg):
            now = time.time_ns()
            seen.add(int(msg.position[0]))
            lat.append((now - (msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)) * 1e-6)

        node.create_subscription(JointState, TOPIC, cb, topics.STATE_QOS)
        deadline = time.monotonic() + timeout
        while len(seen) < count and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        q = np.percentile(lat, [50, 90, 99]).round(1).tolist() if lat else [None] * 3
        print(json.dumps({'received': len(seen), 'p50_ms': q[0], 'p90_ms': q[1],
                          'p99_ms': q[2]}), flush=True)
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
