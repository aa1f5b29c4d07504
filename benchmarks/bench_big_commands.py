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
Big refused commands and the fault injector's memory.

``python benchmarks/bench_big_commands.py [--count 100] [--mb 10] [--domain 191]``: a lone
injector (paper_theorem4, open channel) and a KEEP_ALL reliable writer publishing COUNT commands
of MB megabytes back to back (each refused unread as too long); prints the injector's resident
memory before and after, and the seconds until every one was answered.
"""
import argparse
import os
from pathlib import Path
import subprocess
import sys
import time

ROOT = Path(__file__).resolve().parents[1]


def _rss_mb(pid):
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS'):
            return int(line.split()[1]) / 1024
    return float('nan')


def main():
    """Run the measurement once and print it."""
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--count', type=int, default=100)
    ap.add_argument('--mb', type=float, default=10.0)
    ap.add_argument('--domain', type=int, default=191)
    a = ap.parse_args()
    os.environ['ROS_DOMAIN_ID'] = str(a.domain)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    import rclpy
    from std_msgs.msg import String

    from resilient_mas_ros import topics
    from resilient_mas_ros.nodes import qos
    inj = subprocess.Popen([sys.executable, '-m', 'resilient_mas_ros.nodes.fault_injector',
                            '--ros-args', '-p',
                            f'scenario:={ROOT / "config" / "paper_theorem4.yaml"}'],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    node = rclpy.create_node('big_commands')
    try:
        pub = node.create_publisher(String, topics.INJECTOR_COMMAND, qos.COMMAND_QOS)
        answers = []
        node.create_subscription(String, topics.INJECTOR_EVENTS,
                                 lambda m: answers.append(m.data), qos.EVENTS_QOS)
        end = time.monotonic() + 60
        while pub.get_subscription_count() == 0 or node.count_publishers(
                topics.INJECTOR_EVENTS) == 0:
            if time.monotonic() > end:
                sys.exit('the injector did not come up within 60 s')
            rclpy.spin_once(node, timeout_sec=0.1)
        before, first = _rss_mb(inj.pid), len(answers)
        msg = String(data='x' * int(a.mb * 1024 * 1024))
        t0 = time.monotonic()
        for _ in range(a.count):
            pub.publish(msg)
        end = time.monotonic() + 300
        while len(answers) - first < a.count and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.1)
        took = time.monotonic() - t0
        time.sleep(1.0)
        print(f'{a.count} x {a.mb:g} MB back to back: {len(answers) - first} answered in '
              f'{took:.1f} s; injector RSS {before:.1f} -> {_rss_mb(inj.pid):.1f} MB')
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        inj.terminate()
        inj.wait(30)


if __name__ == '__main__':
    main()
