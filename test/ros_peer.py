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
An rclpy peer on its own Context for tests.

It listens to the fault injector's events (keep-all, with a lost-message count) and to
/diagnostics, and sends commands.
"""
import json
import time

DISCOVERY = 20.0   # s to wait for discovery and matching


def diag_level(st):
    """Return a DiagnosticStatus level as an int (0 OK, 1 WARN, 2 ERROR): rclpy gives a byte."""
    return ord(st.level) if isinstance(st.level, bytes) else int(st.level)


class Peer:
    """rclpy on its own Context: events (keep-all, with a lost-message count), diagnostics."""

    def __init__(self, name='test_peer'):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        self.ctx = Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node(name, context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.events, self.diags, self.events_lost = [], [], [0]
        self.thread = None
        self.closed = False

    def spin_in_thread(self):
        """Spin the executor in a daemon thread until :meth:`close`."""
        import threading
        self.thread = threading.Thread(target=self.ex.spin, daemon=True)
        self.thread.start()

    def close(self):
        """
        Leave the domain (again: a no-op).

        Close a peer before the team it watches stops, not after: Fast DDS 3.2.3 can deadlock a
        participant whose discovery thread removes a departing peer's writers while its event
        thread runs the participant's announcement (eProsima/Fast-DDS#6502; docs/architecture.md,
        "The middleware's own hangs"). A test peer that outlives its team sees every team
        writer go; one that leaves first is seen going by each team node as one or two writers,
        just before they stop.
        """
        if self.closed:
            return
        self.closed = True
        self.ex.shutdown(timeout_sec=5.0)
        if self.thread is not None:
            self.thread.join(timeout=5.0)
        self.node.destroy_node()
        self.ctx.try_shutdown()

    def spin_some(self):
        """Deliver what has arrived (a ``spin`` callable for ros_procs.wait_until)."""
        for _ in range(20):
            self.ex.spin_once(timeout_sec=0.005)

    def spin_until(self, pred, timeout, what, procs=None, alive=()):
        deadline = time.monotonic() + timeout
        while not pred():
            for n in alive:
                assert procs.alive(n), f'{n} died while waiting for {what}:\n{procs.log(n)}'
            assert time.monotonic() < deadline, f'timed out after {timeout} s waiting for {what}'
            self.ex.spin_once(timeout_sec=0.02)

    def listen_events(self):
        from rclpy.event_handler import SubscriptionEventCallbacks
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import String

        from resilient_mas_ros import topics

        def lost(info):
            self.events_lost[0] = info.total_count
        keep_all = QoSProfile(history=HistoryPolicy.KEEP_ALL,
                              reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.node.create_subscription(
            String, topics.INJECTOR_EVENTS, lambda m: self.events.append(json.loads(m.data)),
            keep_all, event_callbacks=SubscriptionEventCallbacks(message_lost=lost))

    def listen_diagnostics(self):
        from diagnostic_msgs.msg import DiagnosticArray

        from resilient_mas_ros import topics
        from resilient_mas_ros.nodes import qos

        def on(msg):
            t = time.monotonic()
            for st in msg.status:
                self.diags.append((t, st))
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, on,
                                      qos.DIAGNOSTICS_QOS)

    def diag(self, name_part, level=None):
        """Return the latest diagnostic status whose name contains ``name_part``."""
        hits = [st for _, st in self.diags if name_part in st.name
                and (level is None or diag_level(st) == level)]
        return hits[-1] if hits else None

    def command_publisher(self, profile=None):
        from std_msgs.msg import String

        from resilient_mas_ros import topics
        from resilient_mas_ros.nodes import qos

        pub = self.node.create_publisher(String, topics.INJECTOR_COMMAND,
                                         profile or qos.COMMAND_QOS)
        self.spin_until(lambda: pub.get_subscription_count() > 0
                        and self.node.count_publishers(topics.INJECTOR_EVENTS) > 0, DISCOVERY,
                        'the injector to match our command publisher and events subscriber')
        return pub

    def event(self, cid=None, sha=None):
        for e in self.events:
            if (cid is not None and e.get('id') == cid) or (sha is not None
                                                            and e.get('sha256') == sha):
                return e
        return None

    def request(self, pub, text, cid, timeout=10.0):
        from std_msgs.msg import String

        pub.publish(String(data=text))
        self.spin_until(lambda: self.event(cid=cid) is not None, timeout,
                        f'the event answering {cid}')
        return self.event(cid=cid)
