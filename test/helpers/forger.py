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
A stranger that forges a run's state stream: every step's sample, ahead of the real writer.

Usage: forger.py TOPIC STEPS VALUE NAMES
Waits for the run's start signal (it reads ``start_ns`` and the step off ``/mas/start``, as
anyone on the domain can), then publishes on TOPIC (a JointState state stream, e.g.
``/leader/state``) a sample in the stream's layout (NAMES: its component names, comma-separated)
of values VALUE for every step 0..STEPS, stamped exactly as the real writer stamps step k, with
four made-up MAC words in ``effort`` -- all at once, so each arrives before the real one, and
BURSTS times in all, BURST_GAP_S apart. Prints ``forged N samples`` at each burst and stays on
the graph until killed.
"""
import json
import sys
import time

import rclpy
from resilient_mas_ros.nodes import messages, qos
from sensor_msgs.msg import JointState
from std_msgs.msg import String

BURSTS = 4
BURST_GAP_S = 0.3


def main():
    topic, steps, value = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
    names = sys.argv[4].split(',')
    rclpy.init()
    node = rclpy.create_node('forger')
    got = []
    node.create_subscription(String, '/mas/start', lambda m: got.append(m.data),
                             qos.LATCHED_QOS)
    pub = node.create_publisher(JointState, topic, qos.STATE_QOS)
    start = None
    while start is None:
        rclpy.spin_once(node, timeout_sec=0.05)
        for text in got:
            try:
                d = json.loads(text)
                start = (int(d['start_ns']), int(d['dt_ns']))
            except (ValueError, KeyError, TypeError):
                continue
    start_ns, dt_ns = start
    msgs = []
    for k in range(steps + 1):
        msg = messages.joint_state(names, [value] * len(names), start_ns + k * dt_ns)
        msg.effort = [123456789.0, 987654321.0, 42.0, 7.0]   # a made-up tag
        msgs.append(msg)
    for burst in range(BURSTS):   # at once, then again while the run goes on
        for msg in msgs:
            pub.publish(msg)
        print(f'forged {len(msgs)} samples', flush=True)
        time.sleep(BURST_GAP_S)
    while True:
        rclpy.spin_once(node, timeout_sec=0.2)


if __name__ == '__main__':
    sys.exit(main())
