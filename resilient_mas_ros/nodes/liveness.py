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
A realtime follower's inputs and what it does when one falls silent (the node side).

The policy (numbers in :mod:`..core.resilience`): at each step ``k`` the follower judges every
input by the age of its latest sample against the step's time ``start + k dt`` on its own clock
(so a step done late, catching up, is judged as if on time: the same step gets the same
verdict under load). An input older than ``stale_after`` steps is *stale*:

* a stale in-neighbor's term is dropped from the coupling (its shared vector replaced by the
  follower's own, so ``a_ij (s_j - s_i) = 0``: no information, no correction) until a fresh
  sample returns it;
* a stale leader (pinned followers) is propagated with the model ``x0' = A x0`` from its last
  sample (exact ZOH), until the next sample.

Each transition is kept for the trajectory file, shown as this node's ``liveness`` status on
/diagnostics (OK, or WARN naming the stale inputs and the leader on model) and logged: one line
per input at most every :data:`LOG_EVERY` s; the changes in between are counted in its next line
(an rclpy log call costs ~1-2 ms of CPU on a loaded machine, so an overloaded team whose
inputs flap must not log every flap), and :meth:`InputLiveness.log_held` writes what is still
held at the end of the run. A return names why the input was stale, from the middleware's
times of its samples (:class:`..core.resilience.SampleTiming`: the sender late, the delivery
late, samples lost, or nothing sent), e.g. ``t=0.970 s: leader returned (sample 0.010 s old):
delivery was late (a sample arrived 0.312 s after it was sent)``.
"""
import dataclasses

from .peers import LogThrottle
from ..core.resilience import (LeaderModel, LivenessTracker, RETURNED, SampleTiming, STALE,
                               STALE_AFTER_STEPS)

LEADER = 'leader'
LOG_EVERY = 1.0
"""Seconds (steady clock) at least between two liveness log lines about the same input."""


def neighbor_name(j):
    """Return the liveness source name of in-neighbor ``j``."""
    return f'follower {j}'


class InputLiveness:
    """
    Liveness of a follower's inputs and the inputs it steps with.

    :param node: the follower node (for its logger).
    :param neighbors: in-neighbor ids.
    :param pinned: True if the follower reads the leader.
    :param plant: the scenario's Plant (the leader model).
    :param step_ns: the run's step [ns].
    :param stale_after: steps after which an input is stale (>= 1).
    :param status: callable ``status(level, message, **values)`` (the node's /diagnostics), or
        None.
    """

    def __init__(self, node, neighbors, pinned, plant, step_ns, stale_after=STALE_AFTER_STEPS,
                 status=None):
        if stale_after < 1:
            raise ValueError(f'parameter stale_after must be >= 1 step, got {stale_after}')
        self.node = node
        self.neighbors = tuple(neighbors)
        self.pinned = bool(pinned)
        self.step_ns = int(step_ns)
        self.stale_after = int(stale_after)
        self.status = status
        self.model = LeaderModel(plant, step_ns * 1e-9) if pinned else None
        self.tracker = None
        self.start_ns = None
        self.events = []          # every transition, in order (LivenessEvent)
        self.model_steps = 0      # steps taken with the leader on model
        self._logged = LogThrottle(LOG_EVERY)   # one line per input per LOG_EVERY s

    def start(self, start_ns):
        """Mark the run started at ``start_ns``: inputs are judged from now on."""
        self.start_ns = int(start_ns)
        sources = [neighbor_name(j) for j in self.neighbors] + ([LEADER] if self.pinned else [])
        self.tracker = LivenessTracker(sources, self.stale_after * self.step_ns, start_ns)
        self.timing = {s: SampleTiming(self.stale_after * self.step_ns) for s in sources}
        self._report()

    def heard_neighbor(self, j, stamp_ns, info=None):
        """Take a sample of in-neighbor j stamped ``stamp_ns``; ``info``: its MessageInfo."""
        if self.tracker is not None:
            self._heard(neighbor_name(j), stamp_ns, info)

    def heard_leader(self, stamp_ns, x0, info=None):
        """Take a leader sample ``x0`` stamped ``stamp_ns`` (= start + k dt)."""
        if self.tracker is None:
            return
        self._heard(LEADER, stamp_ns, info)
        self.model.observe((stamp_ns - self.start_ns) // self.step_ns, x0)

    def _heard(self, source, stamp_ns, info):
        self.tracker.heard(source, stamp_ns)
        if info is None:
            self.timing[source].observe(stamp_ns)
        else:
            gid = info.get('publisher_gid')
            self.timing[source].observe(stamp_ns, info.get('source_timestamp') or 0,
                                        info.get('received_timestamp') or 0,
                                        info.get('publication_sequence_number'),
                                        gid and gid.get('data'))

    def inputs(self, k, latest_nbr, latest_leader, own):
        """
        ``(neighbors, leader)`` to step ``k`` with, by the policy above.

        :param latest_nbr: {j: latest shared vector} (missing: none received yet).
        :param latest_leader: latest leader state or None.
        :param own: the follower's own shared vector now (the stand-in that adds no term).
        """
        events = self.tracker.update(self.start_ns + k * self.step_ns)
        nbrs = {}
        for j in self.neighbors:
            v = latest_nbr.get(j)
            nbrs[j] = own if v is None or self.tracker.is_stale(neighbor_name(j)) else v
        leader = None
        if self.pinned:
            if self.tracker.is_stale(LEADER) and self.model.k is not None:
                leader = self.model.at(k)
                self.model_steps += 1
            else:
                leader = own if latest_leader is None else latest_leader
        for ev in events:
            timing = self.timing[ev.source]
            if ev.kind == RETURNED:   # what the samples that ended the stretch say about it
                ev = dataclasses.replace(ev, cause=timing.cause())
            else:
                timing.mark()
            self.events.append(ev)
            self._log(ev)
        if events:
            self._report(k)
        return nbrs, leader

    def _log(self, ev):
        """Log transition ``ev``, or hold it if its input had a line less than LOG_EVERY ago."""
        held = self._logged.admit(ev.source)
        if held is None:
            return
        line = ev.describe(self.start_ns)
        if ev.source == LEADER and ev.kind == STALE:
            line += ': leader on model' if self.model.k is not None else \
                ': no leader sample yet, its term stays out'
        elif ev.kind == STALE:
            line += ': its term is dropped from the coupling'
        if held:
            line += f' ({held} earlier changes of {ev.source} not logged)'
        if ev.kind == STALE:   # one severity per call site (rclpy)
            self.node.get_logger().warning(f'liveness: {line}')
        else:
            self.node.get_logger().info(f'liveness: {line}')

    def log_held(self):
        """Log, per input, the changes held since its last line, and how it ended (run end)."""
        for source, held in sorted(self._logged.take_held().items()):
            state = 'stale' if self.tracker.is_stale(source) else 'fresh'
            self.node.get_logger().info(f'liveness: {held} more changes of {source} not '
                                        f'logged (see the trajectory file); it ended {state}')

    def _report(self, k=0):
        if self.status is None:
            return
        stale = self.tracker.stale
        last = self.events[-1] if self.events else None
        if not stale:   # with the last return and its cause, if any
            self.status('ok', 'all inputs fresh', stale_after_steps=self.stale_after,
                        last_event=last.describe(self.start_ns) if last else '')
            return
        parts = [s for s in stale if s != LEADER]
        msg = []
        if parts:
            msg.append(f'stale: {", ".join(parts)} (term dropped)')
        if LEADER in stale:
            msg.append('leader on model' if self.model.k is not None else 'no leader sample')
        self.status('warn', '; '.join(msg), stale=', '.join(stale), step=k,
                    stale_after_steps=self.stale_after,
                    last_event=last.describe(self.start_ns) if last else '')

    def as_arrays(self):
        """Return the transitions for a trajectory file: {name: array}."""
        import numpy as np
        ev = self.events
        return {'liveness_t_ns': np.array([e.t_ns for e in ev], dtype=np.int64),
                'liveness_source': np.array([e.source for e in ev], dtype=str),
                'liveness_kind': np.array([e.kind for e in ev], dtype=str),
                'liveness_age_ns': np.array([e.age_ns for e in ev], dtype=np.int64),
                'liveness_last_ns': np.array([-1 if e.last_stamp_ns is None
                                              else e.last_stamp_ns for e in ev],
                                             dtype=np.int64),
                'liveness_cause': np.array([e.cause for e in ev], dtype=str),
                'leader_model_steps': self.model_steps}
