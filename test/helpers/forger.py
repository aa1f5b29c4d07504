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
A stranger that forges a run's state stream: each next step's sample, racing the real writer.

Usage: forger.py TOPIC STEPS VALUE NAMES
Reads the run's start signal (``start_ns`` and the step, off ``/mas/start``, as anyone on the
domain can) and the real stream itself; whenever the real writer's sample of step k arrives it
publishes on TOPIC (a JointState state stream, e.g. ``/leader/state``) samples of steps k + 1
and k + 2 (up to STEPS) in the stream's layout (NAMES: its component names, comma-separated),
values VALUE, stamped exactly as the real writer stamps them, with four made-up MAC words in
``effort``: each is out before the real one, and the stream carries three times its own
traffic, not a flood (a flood is another attack: a reader's history of STATE_DEPTH samples
is shared by every writer). Writes ``up`` to stderr once its endpoints exist, prints
``forging`` at its first sample and stays until killed.
"""
import json
import sys

import rclpy
from resilient_mas_ros.nodes import messages, qos
from resilient_mas_ros.recording.cdr import stamp_ns
from sensor_msgs.msg import JointState
from std_msgs.msg import String

AHEAD = 2


def main():
    topic, steps, value = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
    names = sys.argv[4].split(',')
    rclpy.init()
    node = rclpy.create_node('forger')
    run = {}

    def on_start(m):
        try:
            d = json.loads(m.data)
            run.setdefault('start', (int(d['start_ns']), int(d['dt_ns'])))
        except (ValueError, KeyError, TypeError):
            pass
    node.create_subscription(String, '/mas/start', on_start, qos.LATCHED_QOS)
    pub = node.create_publisher(JointState, topic, qos.STATE_QOS)
    forged = set()

    def on_real(data):
        if 'start' not in run:
            return
        start_ns, dt_ns = run['start']
        k = (stamp_ns(data) - start_ns) // dt_ns
        for j in range(k + 1, min(k + AHEAD, steps) + 1):
            if j in forged:
                continue
            msg = messages.joint_state(names, [value] * len(names), start_ns + j * dt_ns)
            msg.effort = [123456789.0, 987654321.0, 42.0, 7.0]   # a made-up tag
            pub.publish(msg)
            if not forged:
                print('forging', flush=True)
            forged.add(j)
    node.create_subscription(JointState, topic, on_real, qos.STATE_QOS, raw=True)
    print('up', file=sys.stderr, flush=True)   # on the graph: the caller may start the run
    while True:
        rclpy.spin_once(node, timeout_sec=0.2)


if __name__ == '__main__':
    sys.exit(main())
