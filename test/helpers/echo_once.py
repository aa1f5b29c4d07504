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
Stand-in for ``ros2 topic echo --once TOPIC TYPE``: a separate rclpy process.

Usage: echo_once.py TOPIC sensor_msgs/msg/JointState|std_msgs/msg/String [TIMEOUT] [DURABILITY]
(DURABILITY: volatile (default) or transient_local, like --qos-durability.)
Prints the first message as YAML-ish text (like ros2 topic echo) and exits 0; exit 1 on timeout.
"""
import importlib
import sys
import time

import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from resilient_mas_ros.nodes.exit_watch import exit_guard
from resilient_mas_ros.nodes.lifecycle import CLEANUP_LIMIT


def main():
    topic, typ = sys.argv[1], sys.argv[2]
    timeout = float(sys.argv[3]) if len(sys.argv) > 3 else 20.0
    latched = len(sys.argv) > 4 and sys.argv[4] == 'transient_local'
    pkg, _, name = typ.split('/')
    cls = getattr(importlib.import_module(f'{pkg}.msg'), name)
    rclpy.init()
    node = rclpy.create_node('echo_once')
    got = []
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                     else DurabilityPolicy.VOLATILE)
    node.create_subscription(cls, topic, got.append, qos)
    deadline = time.monotonic() + timeout
    while not got and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    # what it saw is printed before the middleware's teardown, which is bounded (as in the nodes):
    # beside CPU burners this helper once outlived its caller's 60 s timeout having printed
    # nothing (its output came only after the teardown then), so nobody could tell where it hung
    if got:
        msg = got[0]
        for field in msg.get_fields_and_field_types():
            print(f'{field}: {getattr(msg, field)}')
        print('---', flush=True)
    else:
        print(f'no message on {topic} within {timeout} s', file=sys.stderr, flush=True)
    status = 0 if got else 1
    guard = exit_guard(status, 'echo_once', CLEANUP_LIMIT)
    rclpy.try_shutdown()
    guard.cancel()
    return status


if __name__ == '__main__':
    sys.exit(main())
