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
Publish /clock (rosgraph_msgs/Clock) from t = 1000 s at ``speed`` x wall time, in 1 ms ticks.

Usage: clock_pub.py SPEED [SECONDS]. Stands in for a simulator that owns /clock.
"""
import sys
import time

from builtin_interfaces.msg import Time
import rclpy
from rosgraph_msgs.msg import Clock


def main():
    speed = float(sys.argv[1])
    seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 120.0
    rclpy.init()
    node = rclpy.create_node('clock_pub')
    pub = node.create_publisher(Clock, '/clock', 10)
    t_ns = 1000 * 10**9
    step_ns = 10**6
    t0 = time.monotonic()
    k = 0
    try:
        while rclpy.ok() and time.monotonic() - t0 < seconds:
            k += 1
            t = t_ns + k * step_ns
            pub.publish(Clock(clock=Time(sec=t // 10**9, nanosec=t % 10**9)))
            delay = t0 + k * step_ns * 1e-9 / speed - time.monotonic()
            if delay > 0:
                time.sleep(delay)
    except KeyboardInterrupt:
        pass
    except Exception:   # noqa: BLE001 - SIGINT invalidated the context mid-publish
        if rclpy.ok():
            raise
    finally:
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
