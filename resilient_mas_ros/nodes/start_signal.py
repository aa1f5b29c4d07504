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
The latched start signal, judged sample by sample: by its content and by who sent it.

Every sample of ``/mas/start`` is taken with its message info (the executor never serves the
subscription: an EventsExecutor delivers no message info) and checked against the reader's own
run (:func:`..core.coordination.validate_start`: the run's step, length, mode, protocol; not
implausibly far in the future; not from before the reader came up, except where the caller
allows it: a restarted follower resuming a run it saved state of). Then its writer: the sample's
publisher GID is looked up on the ROS graph, and only a sample written by the leader's node is
adopted. A stranger's start (another node's name) is rejected and dropped, and the genuine one
is judged whenever it comes, before or after it; a sample whose writer the graph does not know
yet, or that more than one node named like the leader publishes, is held and judged again until
that is clear (``PEER_JUDGE_S`` for an unknown writer). With the run's key a start without the
leader's MAC is rejected before anything else (:mod:`..core.team_auth`).
"""
import time

from std_msgs.msg import String

from .peers import node_name, PEER_JUDGE_S, reject, writer_gid
from .qos import LATCHED_QOS
from .stepping import watchdog_timer
from .. import topics
from ..core.coordination import start_too_old, validate_start
from ..core.errors import CoordinationError

POLL_S = 0.05
"""Seconds between two looks for start samples."""


class StartSignal:
    """
    Subscribe to the start signal of ``node``; ``callback(d)`` gets the one adopted dict.

    :param expected: :class:`..core.coordination.Expected`, the node's own view of the run.
    :param past_ok: ``past_ok(d) -> bool``: whether a start from before the node came up may be
        adopted (default: never).
    :param on_past: ``on_past(d, why)``, called when the leader itself latched a start from
        before the node came up that it may not adopt: a run in progress it cannot join (default:
        rejected like any other).
    :param follow: keep judging after the first adoption, and adopt each new start of the
        leader (another ``start_ns``: a new run) too (the fault injector, which may serve one
        run after another); default: the first adopted start is the node's only one.
    """

    def __init__(self, node, callback, expected, past_ok=None, on_past=None, follow=False):
        self.node, self.callback, self.expected = node, callback, expected
        self.follow = follow
        self.past_ok = past_ok or (lambda d: False)
        self.on_past = on_past
        self.born_ns = node.get_clock().now().nanoseconds   # 0 on sim time before /clock
        self.leader = next(iter(topics.expected_publishers(topics.START)))
        self.held = []        # [(d, gid, give up at (monotonic) or None, why held)]
        self.adopted = None
        self.sub = node.polled.set_aside(
            node.create_subscription(String, topics.START, lambda m: None, LATCHED_QOS))
        self.timer = watchdog_timer(node, POLL_S, self.poll)

    def poll(self):
        if self.adopted is not None and not self.follow:   # judged: no more looks (K nodes of
            # a process: K timers)
            if self.timer is not None:
                self.node.destroy_timer(self.timer)
                self.timer = None
            return
        with self.sub.handle:
            while (got := self.sub.handle.take_message(self.sub.msg_type, False)) is not None:
                self.judge_content(got[0].data, writer_gid(got[1]))
        held, self.held = self.held, []
        for d, gid, give_up, why in held:
            if self.adopted is None or self.follow:
                self.judge_writer(d, gid, give_up, why)

    def judge_content(self, text, gid):
        auth = getattr(self.node, 'team_auth', None)
        try:
            if auth is not None:   # with the run's key: only the leader's signed start
                auth.check_json(topics.START, text)
            d = validate_start(text, self.expected, self.node.get_clock().now().nanoseconds)
        except CoordinationError as exc:
            reject(self.node, 'start signal', str(exc))
            return
        self.judge_writer(d, gid, None, None)

    def too_old(self, d):
        """Why ``d`` is too old for this node to adopt (None: it is not)."""
        if self.past_ok(d):
            return None
        return start_too_old(int(d['start_ns']), self.born_ns)

    def judge_writer(self, d, gid, give_up, why):
        infos = self.node.get_publishers_info_by_topic(topics.START)
        everyone = [node_name(i) for i in infos]
        leaders = [n for n in everyone if n == self.leader]
        if gid:
            writer = {bytes(i.endpoint_gid)[:len(gid)]: node_name(i) for i in infos}.get(gid)
        else:   # a middleware that gives no writer GID: the sole publisher, if any
            writer = everyone[0] if len(everyone) == 1 else None
        old = self.too_old(d)
        if writer == self.leader and len(leaders) == 1:
            if old is None:
                if self.adopted is None or self.follow and \
                        int(d['start_ns']) != int(self.adopted['start_ns']):
                    self.adopted = d
                    self.callback(d)
            elif self.on_past is not None:
                self.adopted = d      # judged: the node says what it does about it
                self.on_past(d, old)
            else:
                reject(self.node, 'start signal', old)
            return
        if writer is not None and writer != self.leader and '_UNKNOWN_' not in writer:
            reject(self.node, 'start signal', f'written by {writer}, not by the leader '
                   f"({self.leader}): dropped (the leader's start is judged whenever it comes)"
                   + (f'; it also {old}' if old else ''))
            return
        if writer == self.leader:   # two nodes of the leader's name: wait until one is gone
            hold = (f'{len(leaders)} nodes named {self.leader} publish {topics.START}: held '
                    'until one of them is gone')
            give_up = None
        else:
            hold = 'its writer is not on the ROS graph yet: held'
            if give_up is None:
                give_up = time.monotonic() + PEER_JUDGE_S
            elif time.monotonic() > give_up:
                reject(self.node, 'start signal', f'its writer never appeared on the ROS graph '
                       f'in {PEER_JUDGE_S:g} s (not a ROS node?): dropped'
                       + (f'; it also {old}' if old else ''))
                return
        if hold != why:
            self.node.get_logger().warning(f'start signal: {hold}')
        self.held.append((d, gid, give_up, hold))


__all__ = ['StartSignal']
