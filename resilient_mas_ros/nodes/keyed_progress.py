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
A lockstep client's progress (the monitor's ``/monitor/progress``), read keyed by its writer.

Each sample is taken with its writer's GID and counted only when that writer is the client's
own node (``topics.expected_publishers``), the only node of that name on the topic: a
stranger's progress -- even one that "chases" the granted window, which no content check can
tell from the real one -- is dropped and reported, never used. The reader keeps more samples
than the client's writer (depth 1, latched), so that a stranger's burst cannot push the real
client's last report out before it is taken. Samples are taken when the leader asks
(:meth:`KeyedProgress.poll`: at each follower's progress and on a timer), with their
MessageInfo, which the EventsExecutor does not hand to callbacks.
"""
import time

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Int64

from .graph_watch import UNKNOWN_NAME
from .peers import node_name, PEER_JUDGE_S, reject, writer_gid
from .. import topics

#: deeper than the client's writer (latched, depth 1): room for a stranger's burst
READER_DEPTH = 100
READER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=READER_DEPTH,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)


class KeyedProgress:
    """The progress topic ``topic`` of one lockstep client; ``on_step(step)`` for each of its."""

    def __init__(self, node, topic, on_step):
        self.node, self.topic, self.on_step = node, topic, on_step
        self.expected = topics.expected_publishers(topic) or frozenset()
        self.sub = node.create_subscription(Int64, topic, lambda m: None, READER_QOS)
        node.polled.set_aside(self.sub)
        self.held = []   # [(step, gid, give up at)]: writers not on the graph yet
        self._known = {}  # writer GID -> node, of every writer ever seen on the topic
        self._count = None   # the count of writers when the graph was last read in full
        self.own_now = 0     # writers of the client's name on the graph now

    @property
    def topic_name(self):
        return self.sub.topic_name

    def get_publisher_count(self):
        return self.sub.get_publisher_count()

    def _writers(self, gids):
        """
        Return {writer GID: node} of every writer seen on the topic (the graph read when new).

        The graph is read again when a GID or the count of writers is new. A writer stays known
        after it left: the client's last report is often taken after the client has gone (the
        monitor exits once it published it). ``self.own_now`` is the number of writers of the
        client's name on the graph now (2 or more: an impersonator).
        """
        count = self.sub.get_publisher_count()
        if count != self._count or any(
                g and not any(w[:len(g)] == g for w in self._known) for g in gids):
            infos = self.node.get_publishers_info_by_topic(self.topic)
            now = {bytes(i.endpoint_gid): node_name(i) for i in infos}
            named = {g: n for g, n in now.items()
                     if UNKNOWN_NAME not in n and not n.endswith('/')}
            self._known.update(named)
            self.own_now = sum(n in self.expected for n in now.values())
            if len(named) == len(now):
                self._count = count
        return self._known

    def poll(self):
        """Take every waiting sample; count the client's own, drop a stranger's."""
        with self.sub.handle:
            while (got := self.sub.handle.take_message(Int64, False)) is not None:
                self.held.append((int(got[0].data), writer_gid(got[1]),
                                  time.monotonic() + PEER_JUDGE_S))
        if not self.held:
            return
        writers = self._writers([gid for _, gid, _ in self.held])
        held, self.held = self.held, []
        for step, gid, give_up in held:
            writer = next((n for g, n in writers.items() if gid and g[:len(gid)] == gid), None)
            if writer is None and not gid and len(writers) == 1:   # no GID from the middleware
                writer = next(iter(writers.values()))
            if writer is not None and (UNKNOWN_NAME in writer or writer.endswith('/')):
                writer = None   # on the graph, its node not named yet
            if writer in self.expected and self.own_now <= 1:
                self.on_step(step)
            elif writer is not None:
                reject(self.node, f'lockstep progress on {self.topic}',
                       f'written by {writer}, not by {"/".join(sorted(self.expected))} alone: '
                       'dropped')
            elif time.monotonic() < give_up:
                self.held.append((step, gid, give_up))   # its writer is not on the graph yet
            else:
                reject(self.node, f'lockstep progress on {self.topic}',
                       f'its writer did not appear on the ROS graph in {PEER_JUDGE_S:g} s: '
                       'dropped')
