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
A follower's state inputs: its in-neighbors' shared vectors and the leader's state.

Each sample comes serialized (a raw subscription): one in this run's layout is read in place
(:class:`~resilient_mas_ros.recording.cdr.JointStateLayout`), anything else decoded in full and
judged (another protocol is a contradiction, a wrong count or a non-finite value a rejection).
With the run's key a sample is used only if its MAC is right (:mod:`..core.team_auth`): one
without, or with a wrong one, is rejected and dropped.
Before the follower's start the samples are kept and handed over at the start
(:meth:`FollowerInputs.replay`); then the newest of each sender is what a realtime step uses,
and in lockstep each sample is its step's data (the node's lockstep inbox).
"""
import math

import numpy as np
from sensor_msgs.msg import JointState

from . import qos

from .messages import StateVerifier
from .peers import reject, vouch
from .. import topics
from ..core.team_auth import NewestStamp, tag_bytes
from ..recording.cdr import cdr_joint_state, JointStateLayout


class FollowerInputs:
    """The state inputs of one follower node (``names``: the plant's state names)."""

    def __init__(self, node, names):
        self.node = node
        self.n_states = len(names)
        # an in-neighbor's shared vector and the leader's x_0 alike: no frame (they are not
        # poses), the plant's state names
        # with the run's key every sample must carry its MAC (the leader's sender: None)
        self.verifier = StateVerifier(node.team_auth, names, {
            None: topics.LEADER_STATE,
            **{j: topics.follower_topic(j, topics.SHARED) for j in node.neighbors}}) \
            if node.team_auth is not None else None
        self.layout = JointStateLayout('', names) if self.verifier is None else \
            self.verifier.layout
        self.newest = NewestStamp()  # realtime: an older authentic sample is a replay
        self.latest_shared = {}    # in-neighbor -> its newest shared vector
        self.latest_leader = None  # the newest leader state
        self.pending = []          # (sender, callback, message) that came before the start

    def subscribe(self, topic, callback):
        """
        Subscribe to a state input (raw: the fixed layout is read in place, recording.cdr).

        Lockstep: each sample is a step's data and drives the run, so the executor hands it
        over as it comes. Realtime: the step uses each input's newest sample, so the samples
        are taken at the step (:class:`.stepping.PolledInputs`).
        """
        n = self.node
        sub = n.create_subscription(JointState, topic, callback, qos.STATE_QOS, raw=True)
        if n.mode == 'realtime':   # with each sample's times: the cause of a stale input
            n.polled.add(sub, callback, info=True)
        return sub

    def shared(self, j, data, info=None):
        """
        Take in-neighbor j's shared vector (serialized: a raw subscription).

        A sample in this run's layout (no frame_id, the state names) is read in place;
        anything else is decoded in full and judged: a frame, a wrong count or a non-finite
        value is a rejection. (That the neighbor runs the same protocol, its ready
        announcement says: :class:`.follower_ready.ReadyExchange`.) ``info``: the sample's
        MessageInfo (realtime), for the liveness check.
        """
        n = self.node
        got = self._decode(data, self.layout, j)
        if got is None:
            return
        stamp, v = got
        # once per in-neighbor: the graph lookup costs a step's worth
        vouch(n, topics.follower_topic(j, topics.SHARED), once=True)
        if n.start_ns is None:
            self._defer(j, lambda m, j=j: self.shared(j, m), data)
            return
        self.latest_shared[j] = v
        if n.live is not None:
            n.live.heard_neighbor(j, stamp, info)
        if n.mode == 'lockstep':
            n.inbox.put_shared(j, (stamp - n.start_ns) // n.step_ns, v)
            n.try_advance()

    def _defer(self, sender, callback, data):
        """
        Keep a state message that came before this follower's start, for :meth:`replay`.

        Lockstep keeps every one (each is a step's data). Realtime uses only a sender's newest
        sample, so it keeps only that: a restarted follower waiting to take over its plant
        (up to ``takeover_timeout``) holds one message per sender, not every one of the wait.
        """
        n = self.node
        if n.mode == 'realtime':
            self.pending = [p for p in self.pending if p[0] != sender]
        self.pending.append((sender, callback, data))

    def replay(self):
        """Hand the messages kept before the start to their callbacks, in arrival order."""
        pending, self.pending = self.pending, []
        for _, callback, data in pending:
            callback(data)

    def _decode(self, data, layout, sender):
        """
        Return ``(stamp_ns, vector)`` of a serialized state sample, or None (rejected).

        ``sender``: the in-neighbor's id, None for the leader. A sample in this run's layout is
        read in place (the hot path: nothing else is done); anything else is decoded in full
        and judged: not a JointState, a frame_id (a pose, not this run's vector) or not n finite
        values is rejected.
        """
        fast = layout.read(data)
        if fast is not None and all(map(math.isfinite, fast[1])):
            if self.verifier is None:
                return fast[0], np.array(fast[1])
            values, tag = layout.signed_parts(data)
            return self._authentic(sender, fast[0], values, tag, fast[1])
        n = self.node
        what = 'leader state' if sender is None else f'shared vector of follower {sender}'
        try:
            m = cdr_joint_state(data)
        except ValueError as exc:
            reject(n, what, f'not a JointState: {exc}')
            return None
        if m.frame_id:
            reject(n, what, f'frame_id {m.frame_id!r:.40}: not a vector of this run (its '
                   'state vectors have no frame)')
            return None
        want = self.n_states
        if len(m.position) != want or not np.all(np.isfinite(m.position)):
            reject(n, what, f'{len(m.position)} values (want {want} finite ones)')
            return None
        if self.verifier is not None:
            return self._authentic(sender, m.stamp_ns, m.position.astype('<f8').tobytes(),
                                   tag_bytes(m.effort), m.position)
        return m.stamp_ns, m.position

    def _authentic(self, sender, stamp, values_le, tag, values):
        """Return ``(stamp, values)`` of a sample whose MAC is right, else None (rejected)."""
        why = self.verifier.check_parts(sender, stamp, values_le, tag)
        if why is None and self.node.mode == 'realtime' and \
                not self.newest.admit(sender, stamp):
            why = 'older than the newest authentic sample of its sender: a replay, dropped'
        if why is not None:
            reject(self.node, 'leader state' if sender is None else
                   f'shared vector of follower {sender}', why)
            return None
        return stamp, np.array(values)

    def leader(self, data, info=None):
        """Take the leader's state x_0[k] (serialized, read in place; ``info`` as shared's)."""
        n = self.node
        got = self._decode(data, self.layout, None)
        if got is None:
            return
        stamp, v = got
        if n.start_ns is None:
            self._defer('leader', self.leader, data)
            return
        self.latest_leader = v
        if n.live is not None:
            n.live.heard_leader(stamp, v, info)
        if n.mode == 'lockstep':
            n.inbox.put_leader((stamp - n.start_ns) // n.step_ns, v)
            n.try_advance()
