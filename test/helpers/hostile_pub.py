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
A stranger on the ROS domain: publishes one crafted message on a coordination topic.

Usage: hostile_pub.py [--after FILE] TOPIC KIND PAYLOAD [QOS] [MIN_SUBSCRIBERS] [STAY_S] [WAIT_S]
KIND: string (PAYLOAD is the text), int64 (an integer), shared (PAYLOAD is JSON
{"frame_id": ..., "values": [...], "stamp_ns": ...} for a JointState). QOS is the name of a
profile in resilient_mas_ros.nodes.qos (default LATCHED_QOS). Waits for MIN_SUBSCRIBERS (default
1) matched subscribers (at most WAIT_S, default 30 s; ``up on TOPIC`` on stderr once its
publisher exists), publishes once, waits for the
acknowledgements, exits (after STAY_S more seconds, default 0: a stranger that stays on the
graph, still publishing its latched sample). ``--after FILE``: the node comes up at once, as an
observer (no publisher on a team topic: a domain probe does not count it), and creates its
publisher only once FILE exists (at most 600 s): a stranger that strikes the moment a run is
under way, without the seconds a process takes to start on a loaded machine.

Usage: hostile_pub.py --each JSON: one stranger for several messages, in turn: JSON is a list of
[TOPIC, KIND, PAYLOAD, QOS, MIN_SUBSCRIBERS]. For each it reads a line on stdin (the caller's go:
a reader that keeps only the newest sample must have taken the last one), then a publisher of its
own waits for its readers (at most 30 s), publishes once, waits for the acknowledgements and is
destroyed (``published on TOPIC`` on stdout); the node leaves after the last, or at the end of
stdin. One process instead of one per message: the messages are the same, the seconds and CPU of a
process start-up each are not spent.
"""
import json
import os
import sys
import time

import rclpy
from rclpy.duration import Duration
from resilient_mas_ros.nodes import messages, qos
from sensor_msgs.msg import JointState
from std_msgs.msg import Int64, String


def _publisher(node, topic, kind, payload, profile):
    """Return a new publisher of ``kind`` on ``topic`` and its crafted message."""
    if kind == 'string':
        return node.create_publisher(String, topic, profile), String(data=payload)
    if kind == 'int64':
        return node.create_publisher(Int64, topic, profile), Int64(data=int(payload))
    d = json.loads(payload)
    msg = messages.joint_state([f'c{i}' for i in range(len(d['values']))], d['values'],
                               d['stamp_ns'])
    msg.header.frame_id = d['frame_id']
    return node.create_publisher(JointState, topic, profile), msg


def _publish_when_read(node, pub, msg, topic, need, wait):
    """Wait for ``need`` readers (at most ``wait`` s), publish, wait for the acks; False if not."""
    deadline = time.monotonic() + wait
    while pub.get_subscription_count() < need and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    if pub.get_subscription_count() < need:
        print(f'only {pub.get_subscription_count()} subscribers on {topic} within {wait:g} s',
              file=sys.stderr)
        return False
    pub.publish(msg)
    pub.wait_for_all_acked(Duration(seconds=5))
    print(f'published on {topic}', flush=True)
    return True


def each(items):
    """Publish each [TOPIC, KIND, PAYLOAD, QOS, MIN_SUBSCRIBERS] of ``items`` in turn."""
    rclpy.init()
    node = rclpy.create_node('stranger')
    try:
        for topic, kind, payload, profile, need in items:
            if not sys.stdin.readline():
                return 1
            pub, msg = _publisher(node, topic, kind, payload, getattr(qos, profile))
            ok = _publish_when_read(node, pub, msg, topic, int(need), 30.0)
            node.destroy_publisher(pub)
            if not ok:
                return 1
        return 0
    finally:
        rclpy.try_shutdown()


def main():
    argv = list(sys.argv)
    if len(argv) == 3 and argv[1] == '--each':
        return each(json.loads(argv[2]))
    after = None
    if len(argv) > 2 and argv[1] == '--after':
        after = argv.pop(2)
        argv.pop(1)
    topic, kind, payload = argv[1:4]
    profile = getattr(qos, argv[4] if len(argv) > 4 else 'LATCHED_QOS')
    need = int(argv[5]) if len(argv) > 5 else 1
    rclpy.init()
    node = rclpy.create_node('stranger')
    if after is not None:
        print('waiting for ' + after, file=sys.stderr, flush=True)
        deadline = time.monotonic() + 600.0
        while not os.path.exists(after) and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        if not os.path.exists(after):
            print(f'{after} did not appear within 600 s', file=sys.stderr)
            return 1
    pub, msg = _publisher(node, topic, kind, payload, profile)
    print(f'up on {topic}', file=sys.stderr, flush=True)   # on the graph: the caller may go on
    if not _publish_when_read(node, pub, msg, topic, need,
                              float(argv[7]) if len(argv) > 7 else 30.0):
        return 1
    stay = time.monotonic() + (float(argv[6]) if len(argv) > 6 else 0.0)
    while time.monotonic() < stay:
        rclpy.spin_once(node, timeout_sec=0.2)
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
