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
A follower's start-up handshake: its ready announcement, and its in-neighbors' checked.

Each follower announces itself on its latched ``ready`` topic at once (protocol, mode, step,
what it needs matched for the start barrier), so that neighbors refuse a protocol mismatch
early, and again with ``ready: true`` once its fault set arrived; once running, the
announcement also carries the run's start (a restarted leader resumes the run from it). An
in-neighbor that announces another protocol or step is a misconfiguration when the neighbor
itself says so, else a stranger (:mod:`.peers`).
"""
from std_msgs.msg import String

from . import messages, qos
from .peers import barrier_announcement, checked_ready, judge_contradiction, vouch
from .. import topics


class ReadyExchange:
    """The ready announcements of one follower node and of its in-neighbors."""

    def __init__(self, node):
        self.node = node
        self.pub = node.create_publisher(String, topics.READY, qos.LATCHED_QOS)
        self.announced = None   # what the last announcement said
        self.accepted = {}      # in-neighbor -> its announcement, checked
        for j in node.neighbors:
            node.create_subscription(String, topics.follower_topic(j, topics.READY),
                                     lambda m, j=j: self.on_neighbor(j, m), qos.LATCHED_QOS)

    def announce(self):
        """
        Announce this follower (protocol, mode, step); ``ready`` once its faults are in.

        Announced at once, so neighbors can refuse a protocol mismatch early, and again with
        ``ready: true`` when the fault set arrived (when an injector is used).
        """
        n = self.node
        # on sim time the clock reads 0 until /clock arrives: not ready before that, or the
        # first tick would find the whole run already due
        ready = n.faults_seq is not None and n.get_clock().now().nanoseconds > 0
        # once running, the announcement also carries the run's start: a restarted leader
        # (whose latched start signal died with it) resumes the run from it
        d = {'agent': n.agent_id, 'protocol': n.protocol,
             'shared': n.agent.protocol.shared_meaning, 'mode': n.mode,
             'steps': n.steps, 'dt_ns': n.step_ns, 'telemetry_every': n.tel_every,
             'ready': ready, 'start_ns': n.start_ns}
        # the start barrier: what this follower needs and what of it is matched, both ways
        d.update(barrier_announcement(n, [s.topic_name for s in n.needed], n.needed, n.outputs))
        text = messages.coordination_text(n, self.pub.topic_name, d)
        if text == self.announced:
            return
        self.announced = text
        self.pub.publish(String(data=text))

    def on_neighbor(self, j, msg):
        """Check in-neighbor ``j``'s announcement against this follower's own run."""
        n = self.node
        d = checked_ready(n, j, msg.data, n.expected_run)
        if d is None:
            return
        what = f'ready announcement of follower {j}'
        mine = n.agent.protocol.shared_meaning
        problem = None
        if d.get('shared') != mine or d.get('protocol') != n.protocol:
            problem = (f'follower {n.agent_id} runs protocol {n.protocol} but its '
                       f'in-neighbor follower {j} runs {d.get("protocol")}: their shared vectors '
                       'mean different things; run every follower with the same protocol')
        elif d.get('mode') != n.mode or d.get('dt_ns') != n.step_ns:
            problem = (f'follower {j} runs mode {d.get("mode")} with step {d.get("dt_ns")} ns, '
                       f'this follower {n.mode} with {n.step_ns} ns')
        if problem is None:
            self.accepted[j] = d
            vouch(n, topics.follower_topic(j, topics.READY))
        else:   # the neighbor itself says so: a real misconfiguration; else a stranger
            judge_contradiction(n, topics.follower_topic(j, topics.READY),
                                f'{topics.follower_ns(j)}/follower', what, problem, n.fail)
