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
A restarted follower listens on its own shared topic until the process it replaces is gone.

Its plant resumes from the state the earlier process last published (its plant store); while
that process still runs, the store still moves and two controllers would drive one robot (a
starved original, a replacement started by hand too early, a kill that came late). So the new
process, publishing nothing on its shared topic itself, listens there and takes over only when
:func:`..core.resilience.takeover_wait` says so: after a discovery window, every other
publisher of the topic matched, none of them heard for more than ``stale_after`` steps and at
least :data:`..core.resilience.TAKEOVER_QUIET_S`. "Heard" is a receipt on this node's clock,
and a verdict first takes what already waits in the listener (a sample that arrived while this
process was starved is not missed because the executor had not served it yet).
"""
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from ..core.resilience import TAKEOVER_QUIET_S, takeover_wait
from ..recording.cdr import stamp_ns as stamp_ns_of_raw

# best effort matches every writer (a reliable one too); only the newest stamp matters
LISTEN_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                        reliability=ReliabilityPolicy.BEST_EFFORT)


class TakeoverWatch:
    """
    Who else publishes ``topic`` (the follower's own shared topic), until :meth:`close`.

    :param node: the follower node (it must have created its own publisher of ``topic``).
    :param topic: the follower's shared topic (absolute name).
    :param quiet_ns: silence after which the other process counts as gone (raised to
        :data:`..core.resilience.TAKEOVER_QUIET_S` if shorter).
    """

    def __init__(self, node, topic, quiet_ns):
        self.node, self.topic = node, topic
        self.quiet_ns = max(int(quiet_ns), int(TAKEOVER_QUIET_S * 1e9))
        self.since_ns = node.get_clock().now().nanoseconds
        self.last_heard_ns = None          # when a sample of another process last came in
        self.last_stamp_ns = None          # the newest stamp heard (for the log)
        self._sub = node.create_subscription(JointState, topic, self._heard, LISTEN_QOS,
                                             raw=True)

    def _heard(self, data):
        self.last_heard_ns = self.node.get_clock().now().nanoseconds
        try:
            st = stamp_ns_of_raw(data)
        except ValueError:
            return
        if self.last_stamp_ns is None or st > self.last_stamp_ns:
            self.last_stamp_ns = st

    def blocker(self):
        """Return why the follower must not take over yet, or None (see the module doc)."""
        # what already came in counts, whether or not the executor served it yet (an executor
        # finds a sample taken here gone, and takes nothing)
        while True:
            taken = self._sub.handle.take_message(JointState, True)
            if taken is None:
                break
            self._heard(taken[0])
        # the graph lists this node's own (silent) publisher too, and its listener matches it
        others = max(0, self.node.count_publishers(self.topic) - 1)
        matched = max(0, self._sub.get_publisher_count() - 1)
        return takeover_wait(self.node.get_clock().now().nanoseconds, self.since_ns,
                             self.last_heard_ns, others, matched, self.quiet_ns)

    def close(self):
        """Stop listening (before the follower publishes there itself)."""
        if self._sub is not None:
            self.node.destroy_subscription(self._sub)
            self._sub = None
