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
publisher of the topic matched, none of them heard for more than ``stale_after`` steps.
"""
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from .node_support import stamp_ns_of_raw
from ..core.resilience import takeover_wait

# best effort matches every writer (a reliable one too); only the newest stamp matters
LISTEN_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                        reliability=ReliabilityPolicy.BEST_EFFORT)


class TakeoverWatch:
    """
    Who else publishes ``topic`` (the follower's own shared topic), until :meth:`close`.

    :param node: the follower node (it must have created its own publisher of ``topic``).
    :param topic: the follower's shared topic (absolute name).
    :param quiet_ns: silence after which the other process counts as gone.
    """

    def __init__(self, node, topic, quiet_ns):
        self.node, self.topic, self.quiet_ns = node, topic, int(quiet_ns)
        self.since_ns = node.get_clock().now().nanoseconds
        self.last_heard_ns = None          # newest stamp heard from another process
        self._sub = node.create_subscription(JointState, topic, self._heard, LISTEN_QOS,
                                             raw=True)

    def _heard(self, data):
        try:
            st = stamp_ns_of_raw(data)
        except ValueError:
            return
        if self.last_heard_ns is None or st > self.last_heard_ns:
            self.last_heard_ns = st

    def blocker(self):
        """Return why the follower must not take over yet, or None (see the module doc)."""
        # the graph lists this node's own (silent) publisher too
        others = max(0, self.node.count_publishers(self.topic) - 1)
        return takeover_wait(self.node.get_clock().now().nanoseconds, self.since_ns,
                             self.last_heard_ns, others, self._sub.get_publisher_count(),
                             self.quiet_ns)

    def close(self):
        """Stop listening (before the follower publishes there itself)."""
        if self._sub is not None:
            self.node.destroy_subscription(self._sub)
            self._sub = None
