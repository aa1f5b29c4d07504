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
A late reader with the QoS ``ros2 topic echo`` picks, beside a reference.

A reader that comes in the middle of a run with the QoS ``ros2 topic echo`` picks (it adopts the
publishers' reliability and durability, depth 10), beside a reference reader that was there all
along; shared by test_qos.py and benchmarks/bench_echo.py.

Everything is judged on the samples' step stamps (start + k dt): the reference tells which
step had already been published when the echo's subscription was made, so "the echo's first
sample is a live one" needs no wall clock. The wall-clock age of the first sample is kept too,
for the benchmark only.
"""
import time

from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from resilient_mas_ros.nodes import messages, qos
from sensor_msgs.msg import JointState


def echo_qos(node, topic):
    """ros2 topic echo's choice: reliable / transient-local only if every publisher is."""
    infos = node.get_publishers_info_by_topic(topic)
    rel = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
    dur = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
    return QoSProfile(depth=10,
                      reliability=ReliabilityPolicy.RELIABLE if rel
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if dur
                      else DurabilityPolicy.VOLATILE)


class EchoProbe:
    """
    Reference readers on ``streams`` at once; echo readers when :meth:`attach` is called.

    :param start_ns: the run's start (from /mas/start); :param dt_ns: its step.
    """

    def __init__(self, node, streams, start_ns, dt_ns):
        self.node, self.streams, self.start_ns, self.dt_ns = node, list(streams), start_ns, dt_ns
        self.latest = {}       # topic -> newest step the reference reader got
        self.at_attach = {}    # topic -> that step when the echo's subscription was made
        self.steps = {}        # topic -> steps the echo got, in arrival order
        self.first_age_ns = {}  # topic -> wall-clock age of the echo's first sample
        self.lost = {}         # topic -> message-lost count reported to the echo
        self.durability = {}
        for t in self.streams:
            node.create_subscription(JointState, t, lambda m, t=t: self._ref(t, m),
                                     qos.STATE_QOS)

    def step(self, m):
        return (messages.ns_from_stamp(m.header.stamp) - self.start_ns) // self.dt_ns

    def _ref(self, t, m):
        self.latest[t] = max(self.latest.get(t, -1), self.step(m))

    def _echo(self, t, m):
        if t not in self.steps:
            self.first_age_ns[t] = time.time_ns() - messages.ns_from_stamp(m.header.stamp)
            self.steps[t] = []
        self.steps[t].append(self.step(m))

    def attach(self):
        """Subscribe like ``ros2 topic echo`` on every stream, now."""
        for t in self.streams:
            q = echo_qos(self.node, t)
            self.durability[t] = q.durability
            self.at_attach[t] = self.latest.get(t, -1)
            ev = SubscriptionEventCallbacks(
                message_lost=lambda info, t=t: self.lost.__setitem__(t, info.total_count))
            self.node.create_subscription(JointState, t, lambda m, t=t: self._echo(t, m), q,
                                          event_callbacks=ev)

    def stale_first(self):
        """
        Return the streams whose first echoed sample is history, not a live one.

        ``{topic: (first step the echo got, newest step published before it subscribed)}`` for
        every stream whose first echoed sample is history, not a live one.
        """
        return {t: (s[0], self.at_attach[t]) for t, s in self.steps.items()
                if s[0] <= self.at_attach[t]}
