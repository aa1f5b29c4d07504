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
Stand-in for ``ros2 topic pub --once TOPIC std_msgs/msg/String "{data: '...'}"``.

Usage: pub_once.py TOPIC TEXT [TIMEOUT]. Waits for a subscriber (like ros2 topic pub does with
--wait-matching-subscriptions), publishes once, waits for the acknowledgement, exits.
"""
import sys
import time

import rclpy
from rclpy.duration import Duration
from resilient_mas_ros.nodes import qos
from resilient_mas_ros.nodes.exit_watch import exit_guard
from resilient_mas_ros.nodes.lifecycle import CLEANUP_LIMIT
from std_msgs.msg import String


def main():
    topic, text = sys.argv[1], sys.argv[2]
    timeout = float(sys.argv[3]) if len(sys.argv) > 3 else 20.0
    rclpy.init()
    node = rclpy.create_node('pub_once')
    pub = node.create_publisher(String, topic, qos.COMMAND_QOS)
    deadline = time.monotonic() + timeout
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    if pub.get_subscription_count() == 0:
        print(f'no subscriber on {topic} within {timeout} s', file=sys.stderr, flush=True)
        status = 1
    else:
        pub.publish(String(data=text))
        pub.wait_for_all_acked(Duration(seconds=5))
        print(f'publishing #1: std_msgs.msg.String(data={text!r})', flush=True)
        status = 0
    guard = exit_guard(status, 'pub_once', CLEANUP_LIMIT)   # a bounded teardown, as in echo_once
    rclpy.try_shutdown()
    guard.cancel()
    return status


if __name__ == '__main__':
    sys.exit(main())
