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
A follower's comeback: a process restarted into its running realtime run takes over its plant.

Started with a plant store (``plant_state_file``) and perhaps ``resume_at``, a new process of a
follower that an outage killed waits for the scheduled moment and for the process it replaces
to fall silent (:mod:`.takeover`), then resumes the plant from its last published state,
advanced open-loop over the gap, and steps on in the running run.
"""
import json
import os
import time

import numpy as np

from .run_params import RunError
from .takeover import TakeoverWatch
from ..core.resilience import advance_open_loop


class Comeback:
    """The comeback of one follower node (``resume_at`` [s] scenario time, < 0: at once)."""

    def __init__(self, node, resume_at, takeover_timeout):
        if not takeover_timeout > 0:
            raise RunError(f'parameter "takeover_timeout" must be > 0, got {takeover_timeout}')
        self.node = node
        self.resume_at = float(resume_at)
        # a comeback that cannot take over (the process it replaces still publishes) fails then
        self.takeover_timeout = float(takeover_timeout)
        self.timer = None      # retries the start every step while it waits
        self.takeover = None   # who else publishes this follower's shared vector
        self.held = None       # since when the takeover waits for the process it replaces
        self.why = None        # what it waits for (logged when it changes)

    def refuse(self, d, why):
        """Refuse the leader's start, older than this process: a run it cannot join."""
        how = ('a lockstep run cannot be joined once it runs' if self.node.mode == 'lockstep'
               else 'a realtime run is joined only with the plant state of this follower '
               '(plant_state_file; run_scenario.sh --outage restarts it so)')
        self.node.fail(f'follower {self.node.agent_id}: cannot join the run in progress: the '
                       f"leader's start {why.split(':')[0]}; {how}")

    def resume(self, d):
        """
        Resume the plant after a restart into the running realtime run ``d``, or return False.

        False: not a comeback (a normal start); True: resumed, or waiting to (tried again every
        step until it may take over).

        The plant continues from the last state this follower published (its plant store),
        advanced open-loop over the outage (u = 0 plus the actuator fault in force, which needs
        the fault set: the start waits for it). The protocol restarts from its state at that
        last published step (for Theorems 2-4 exactly the x_hat it shared and the fault
        estimates it published), not from zero: a fault estimate (a sensor ramp's, say) is
        still close after seconds, while from zero the protocol must learn it again; measured
        in-process on paper_theorem4 (5 s outage at t = 10 s, index over [20, 30] s): +16.5 %
        from zero, -0.3 % from the last estimates.

        It never takes over while the process it replaces still publishes its shared vector
        (:mod:`.takeover`): it waits, and fails after ``takeover_timeout`` s of that.
        """
        n = self.node
        start = int(d['start_ns'])
        saved = n.plant_store.load(start)
        now = n.get_clock().now().nanoseconds
        due = min((now - start) // n.step_ns, n.steps - 1)
        if self.takeover is None:
            if self.resume_at < 0 and (saved is None or due <= saved[0]):
                return False     # a first start (perhaps late): the normal path
            # a comeback (scheduled, or a state of this run is saved): from now on, listen to
            # who else publishes this follower's shared vector
            self.takeover = TakeoverWatch(n, n.pub_shared.topic_name,
                                          n.live.stale_after * n.step_ns)
        blocker = None
        if self.resume_at < 0 or due >= min(round(self.resume_at * 1e9 / n.step_ns),
                                            n.steps - 1):
            # not before the scheduled moment; then not while the process it replaces publishes
            blocker = self.takeover.blocker()
            if blocker is None and (saved is None or saved[0] >= due):
                blocker = (f'its plant store {n.plant_store.path} holds no state of this run '
                           'before the current step')
            if blocker is not None:
                self._report_wait(blocker)
        else:
            blocker = 'before its resume_at'
        if blocker is not None or n.use_injector and n.faults_seq is None:
            n.deferred_start = d     # not yet; tried again every step
            if self.timer is None:
                self.timer = n.create_timer(n.step_ns * 1e-9, self._retry)
            return True
        if self.timer is not None:
            n.destroy_timer(self.timer)
            self.timer = None
        heard = self.takeover.last_stamp_ns
        self.takeover.close()            # before this process publishes there itself
        k_saved, x, z = saved
        n.agent.plant.x = advance_open_loop(n.scenario.plant, n.step_ns * 1e-9,
                                            np.array(x), k_saved, due, n.agent.actuator)
        if len(z) == len(n.agent.protocol.z):
            n.agent.protocol.z = np.array(z)
        n.start_ns = start
        n.k = n.k_first = due
        last = 'none heard by this process' if heard is None else \
            f'step {(heard - start) // n.step_ns}'
        n.get_logger().warning(
            f'follower {n.agent_id}: restarted into the running run at step {due}: plant '
            f'resumed from its state at step {k_saved}, advanced open-loop over '
            f'{(due - k_saved) * n.step_ns * 1e-9:.2f} s; protocol state from that step '
            f'(last shared vector heard from the process it replaces: {last}); saved plant '
            f'state {json.dumps([float(v) for v in x])}')
        if n.live is not None:
            n.live.start(start)
        n.inputs.replay()
        n.measure_and_share()
        n._start_ticking()
        n.ready.announce()
        return True

    def _report_wait(self, why):
        """Log what holds the takeover (when that changes); fail after takeover_timeout s."""
        n = self.node
        now = time.monotonic()
        kind = why.split(' (')[0]
        if self.held is None:
            self.held = now
        if kind != self.why:
            self.why = kind
            n.get_logger().warning(
                f'follower {n.agent_id}: not taking over its plant yet: {why} (waiting up to '
                f'{self.takeover_timeout:g} s from its comeback)')
        if now - self.held > self.takeover_timeout:
            n.fail(f'follower {n.agent_id}: did not take over its plant within '
                   f'{self.takeover_timeout:g} s of its comeback: {why}; is another '
                   f'follower {n.agent_id} still running on ROS_DOMAIN_ID '
                   f'{os.environ.get("ROS_DOMAIN_ID", "0")}? Stop it first')

    def _retry(self):
        n = self.node
        if n.done is not None:    # a failed follower lingers, and must not start any more
            n.destroy_timer(self.timer)
            self.timer = None
            return
        if n.deferred_start is not None and n.start_ns is None:
            d, n.deferred_start = n.deferred_start, None
            n.on_start(d)
