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

r"""
Test publisher: sensor_msgs/JointState and std_msgs/String streams at given rates and counts.

Each message carries its sequence number (JointState: ``position[0]`` and ``header.frame_id``;
String: JSON ``{"seq": n}``) so a reader can check identity and order. Messages are published
in bursts from a timer (``--burst`` messages per tick) so high rates do not need a fast timer.

Waits until every publisher has ``--wait-subs`` matched subscriptions (exit status 3 on
timeout), publishes, waits until every sample is acknowledged, then prints one JSON line on
stdout: ``{"sent": {topic: count}, "elapsed": seconds}``.

Usage::

    python test/helpers/pub_joint_states.py --js /js --js-rate 5000 --js-count 50000 \
        --str /events --str-rate 10 --str-count 20 --burst 50
"""
import argparse
import json
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String

NAMES = ['j0', 'j1', 'j2']


def parse_args(argv):
    """Command-line options (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--js', default='', help='JointState topic ("" = none)')
    ap.add_argument('--js-rate', type=float, default=100.0, help='JointState msgs/s')
    ap.add_argument('--js-count', type=int, default=100, help='JointState msgs in total')
    ap.add_argument('--str', default='', help='String topic ("" = none)')
    ap.add_argument('--str-rate', type=float, default=10.0, help='String msgs/s')
    ap.add_argument('--str-count', type=int, default=10, help='String msgs in total')
    ap.add_argument('--burst', type=int, default=10,
                    help='messages per timer tick at the highest rate')
    ap.add_argument('--depth', type=int, default=10000, help='publisher history depth')
    ap.add_argument('--best-effort', action='store_true', help='best-effort instead of reliable')
    ap.add_argument('--transient-local', action='store_true', help='transient-local durability')
    ap.add_argument('--wait-subs', type=int, default=1,
                    help='matched subscriptions to wait for before publishing')
    ap.add_argument('--js-wait-subs', type=int, default=None, help='--wait-subs for --js')
    ap.add_argument('--str-wait-subs', type=int, default=None, help='--wait-subs for --str')
    ap.add_argument('--wait-timeout', type=float, default=20.0, help='seconds (exit 3 after)')
    ap.add_argument('--ack-timeout', type=float, default=10.0,
                    help='seconds to wait for every sample to be acknowledged at the end')
    ap.add_argument('--node-name', default='test_publisher')
    return ap.parse_args(argv)


def joint_state(seq, now_ns):
    """Return JointState number ``seq``: ``frame_id = str(seq)``, ``position[0] = seq``."""
    msg = JointState()
    msg.header.stamp.sec = now_ns // 1_000_000_000
    msg.header.stamp.nanosec = now_ns % 1_000_000_000
    msg.header.frame_id = str(seq)
    msg.name = NAMES
    msg.position = [float(seq), 0.5 * seq, -1.0]
    msg.velocity = [0.1, 0.2, 0.3]
    return msg


class Stream:
    """One topic's schedule: ``due(t)`` messages should have gone out by time ``t``."""

    def __init__(self, pub, rate, count, make, wait_subs):
        self.pub, self.rate, self.count, self.make = pub, rate, count, make
        self.wait_subs = wait_subs
        self.sent = 0

    def due(self, elapsed):
        """Messages that should have been sent ``elapsed`` s after the start."""
        return min(self.count, int(elapsed * self.rate) + 1)


def main(argv=None):
    """Publish as the options say; exit status (3: subscribers did not match in time)."""
    args = parse_args(sys.argv[1:] if argv is None else argv)
    rclpy.init()
    node = rclpy.create_node(args.node_name)
    qos = QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=args.depth,
        reliability=(ReliabilityPolicy.BEST_EFFORT if args.best_effort
                     else ReliabilityPolicy.RELIABLE),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if args.transient_local
                    else DurabilityPolicy.VOLATILE))
    streams = []
    if args.js:
        pub = node.create_publisher(JointState, args.js, qos)
        streams.append(Stream(pub, args.js_rate, args.js_count,
                              lambda s: joint_state(s, node.get_clock().now().nanoseconds),
                              args.wait_subs if args.js_wait_subs is None
                              else args.js_wait_subs))
    if args.str:
        pub = node.create_publisher(String, args.str, qos)
        streams.append(Stream(pub, args.str_rate, args.str_count,
                              lambda s: String(data=json.dumps({'seq': s})),
                              args.wait_subs if args.str_wait_subs is None
                              else args.str_wait_subs))
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    status = 0
    try:
        deadline = time.monotonic() + args.wait_timeout
        while any(s.pub.get_subscription_count() < s.wait_subs for s in streams):
            if time.monotonic() > deadline:
                short = [f'{s.pub.topic_name} ({s.pub.get_subscription_count()}/{s.wait_subs})'
                         for s in streams if s.pub.get_subscription_count() < s.wait_subs]
                print(f'pub_joint_states: too few subscribers matched within '
                      f'{args.wait_timeout} s: {", ".join(short)}', file=sys.stderr, flush=True)
                return 3
            ex.spin_once(timeout_sec=0.05)
        t0 = time.monotonic()

        def tick():
            elapsed = time.monotonic() - t0
            for s in streams:
                for _ in range(s.due(elapsed) - s.sent):   # a late tick catches up
                    s.pub.publish(s.make(s.sent))
                    s.sent += 1

        period = max(0.001, args.burst / max(s.rate for s in streams)) if streams else 0.01
        node.create_timer(min(period, 0.01), tick)
        while any(s.sent < s.count for s in streams):
            ex.spin_once(timeout_sec=0.05)
        elapsed = time.monotonic() - t0
        for s in streams:
            s.pub.wait_for_all_acked(Duration(nanoseconds=int(args.ack_timeout * 1e9)))
        sent = {s.pub.topic_name: s.sent for s in streams}
        print(json.dumps({'sent': sent, 'elapsed': elapsed}), flush=True)
    except (KeyboardInterrupt, ExternalShutdownException):
        status = 130
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == '__main__':
    sys.exit(main())
