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
Leader node: the command generator x_0' = A x_0, the start signal and the lockstep window.

Waits until every follower of the scenario announced itself ready (or fails after
``start_timeout``), publishes the start signal (latched), then publishes x_0[k]. In lockstep it
never runs more than ``window`` steps ahead of the slowest follower (or extra client such as the
monitor), and publishes the window so followers stay inside it too. A follower's progress is
read off the stamp of its measured-state telemetry (published with the step-k shared vector,
after step k-1 finished, at every telemetry step: every ``telemetry_every``-th and the last;
raw subscription, only the stamp is read). So the leader takes one progress message per
follower per telemetry step instead of one per step: each delivery costs the leader a
wake-up, and at 1 ms steps with 100 Hz telemetry that is a tenth of them (see
docs/benchmarks.md). The window is at least ``telemetry_every`` steps, so a follower always reaches
its next telemetry step inside it. Extra clients that publish nothing else (the monitor) send
a progress topic.
"""
import os
import sys
import time

from sensor_msgs.msg import JointState
from std_msgs.msg import Int64, String

from . import messages
from . import qos
from .channel import channel_checks, declare_channel_parameters
from .keyed_progress import KeyedProgress
from .lifecycle import fail_run, run_node
from .messages import decode_object
from .peers import (
    checked_ready, compatible_readers, judge_contradiction, PEER_JUDGE_S, publishers_of, reject,
    rejudge_contradictions, subscribers_of, vouch
)
from .run_params import (declare_node_parameters, declare_run_parameters, load_run_scenario,
                         lock_parameters, run_telemetry_every)
from .stepping import PollingNode, step_timer, watchdog_timer
from .. import start_barrier, topics
from ..core.agents import LeaderAgent
from ..core.coordination import Expected, validate_progress
from ..core.errors import CoordinationError
from ..recording.cdr import stamp_ns as stamp_ns_of_raw


#: the leader's own parameters (beside the run parameters): name, default, description, range
LEADER_PARAMETERS = (
    ('window', 20, 'lockstep: steps the leader may run ahead of the slowest agent',
     (1, 1_000_000)),
    ('lockstep_clients', [''], 'lockstep: progress topics of clients the window also waits for '
     "(e.g. '/monitor/progress')"),
    ('clients', [''], 'ready topics of clients on other hosts the start barrier waits for '
     "(e.g. '/monitor/ready', '/recorder/ready')"),
    ('start_delay', 1.0, 'realtime: seconds from the start signal to step 0 (every agent gets '
     'the signal first)', (0.0, 3600.0)),
)


class LeaderNode(PollingNode):
    """Thin plumbing around :class:`~resilient_mas_ros.core.agents.LeaderAgent`."""

    def __init__(self):
        super().__init__(topics.LEADER_NODE)
        p = declare_run_parameters(self)
        ch = declare_channel_parameters(self)
        own = declare_node_parameters(self, LEADER_PARAMETERS)
        self.p = p
        self.window = int(own['window'])
        extra = [t for t in own['lockstep_clients'] if t]
        self.barrier_clients = {t: None for t in own['clients'] if t}
        self.start_delay = float(own['start_delay'])
        self.done = None
        sc = load_run_scenario(p)
        self.scenario = sc
        self.mode = p['mode']
        self.step_ns = sc.step_ns(self.mode)
        self.steps = sc.run_steps(self.step_ns)
        self.tel_every = run_telemetry_every(p, self.step_ns)
        # a client scoring telemetry steps only (the monitor) moves in strides of tel_every
        self.window = max(self.window, self.tel_every)
        self.sent_window = None
        self.agent = LeaderAgent(sc, dt=self.step_ns * 1e-9)
        self.names = list(sc.plant.state_names)
        self.N = sc.num_followers
        self.ready = {}
        self.start_ns = None
        self.k = 0
        # progress: client -> last finished step (-1 = none yet)
        self.progress = {f'follower {i}': -1 for i in sc.graph.agent_ids}
        self.progress.update({t: -1 for t in extra})
        self.last_move = None
        self.granted = -1   # the highest lockstep window granted so far (leader states sent)
        self.expected_run = Expected(dt_ns=self.step_ns, steps=self.steps, mode=self.mode,
                                     num_followers=self.N, telemetry_every=self.tel_every)
        self.pub_state = self.create_publisher(JointState, topics.LEADER_STATE, qos.STATE_QOS)
        self.pub_start = self.create_publisher(String, topics.START, qos.LATCHED_QOS)
        self.pub_window = self.create_publisher(Int64, topics.LOCKSTEP_WINDOW, qos.LATCHED_QOS)
        # one reused message for x_0[k]: publishing allocates no message objects
        self.msg_state = messages.signed_buffer(self, self.pub_state, self.names)
        self.progress_subs = []   # lockstep: the followers' measured states (their progress)
        self.measured_auth = messages.StateVerifier(
            self.team_auth, self.names,
            {f'follower {i}': topics.follower_topic(i, topics.MEASURED_STATE)
             for i in sc.graph.agent_ids}) if self.team_auth is not None else None
        for i in sc.graph.agent_ids:
            self.create_subscription(String, topics.follower_topic(i, topics.READY),
                                     lambda m, i=i: self.on_ready(i, m), qos.LATCHED_QOS)
            if self.mode == 'lockstep':
                self.progress_subs.append(self.create_subscription(
                    JointState, topics.follower_topic(i, topics.MEASURED_STATE),
                    lambda m, i=i: self.on_measured(f'follower {i}', m), qos.STATE_QOS,
                    raw=True))
        # lockstep: the extra clients' progress (the monitor's), each counted only from the
        # client's own node (a stranger's is dropped), taken at each follower's progress and
        # on a timer
        self.client_progress_subs = [KeyedProgress(self, t, lambda k, t=t: self.note_progress(
            t, k)) for t in extra] if self.mode == 'lockstep' else []
        if self.client_progress_subs:
            watchdog_timer(self, 0.02, self.poll_clients)
        for t in self.barrier_clients:
            self.create_subscription(String, t, lambda m, t=t: self.on_client(t, m),
                                     qos.LATCHED_QOS)
        lock_parameters(self)
        self.diag, self.watch = channel_checks(self, ch['strict'])
        self.t_created = time.monotonic()
        self.protocol = None
        # follower -> (announcement of a running run, judge until, its ready entry before)
        self.resume_pending = {}
        self.waiting_clock = False
        self.waiting_barrier = False
        self.published_last = False
        watchdog_timer(self, 0.5, self.check_timeouts)
        self.get_logger().info(f'leader: waiting for {self.N} followers ({self.mode}, '
                               f'{self.steps} steps of {self.step_ns / 1e6:g} ms)')

    def on_ready(self, i, msg):
        d = checked_ready(self, i, msg.data, self.expected_run)
        if d is None:
            return
        what = f'ready announcement of follower {i}'
        if (d.get('mode'), d.get('dt_ns'), d.get('steps'), d.get('telemetry_every', 1)) != \
                (self.mode, self.step_ns, self.steps, self.tel_every):
            problem = (f'follower {i} is set up for {d.get("mode")} / {d.get("dt_ns")} ns / '
                       f'{d.get("steps")} steps / telemetry every {d.get("telemetry_every", 1)}, '
                       f'the leader for {self.mode} / {self.step_ns} ns / {self.steps} steps / '
                       f'telemetry every {self.tel_every}: start all agents with the same '
                       'scenario, mode and telemetry_rate')
            # the follower itself says so: a real misconfiguration; else a stranger's message
            judge_contradiction(self, topics.follower_topic(i, topics.READY),
                                f'{topics.follower_ns(i)}/follower', what, problem, self.fail)
            return
        vouch(self, topics.follower_topic(i, topics.READY))
        if not d.get('ready'):
            self.ready.pop(i, None)
            return
        start = d.get('start_ns')
        if self.mode == 'realtime' and self.start_ns is None and isinstance(start, int) and \
                not isinstance(start, bool) and 0 < start <= self.get_clock().now().nanoseconds:
            own, pubs = self.ready_senders(i)
            if own:
                # a run is going on (the follower itself says so)
                self.resume(start, d)
                return
            # never taken for a follower ready for a new run (a restarted leader once started
            # one), and a stranger's must not undo what the follower itself announced before
            held = self.resume_pending.pop(i, None)
            prev = held[2] if held is not None else self.ready.pop(i, None)
            if any('_UNKNOWN_' in n for n in pubs):
                # the graph does not know the sender's name yet (it comes a moment after the
                # data): judged again from check_timeouts
                self.resume_pending[i] = (d, time.monotonic() + PEER_JUDGE_S, prev)
                return
            self.reject_resume(i, prev, pubs)
            return
        self.resume_pending.pop(i, None)
        self.ready[i] = d
        self.maybe_begin()

    def ready_senders(self, i):
        """
        Return (only follower ``i`` itself, the publishers) of its ready topic, from the graph.

        Only follower ``i`` itself: every publisher is its node (two processes of it are listed
        while a killed one's DDS lease runs).
        """
        pubs = publishers_of(self, topics.follower_topic(i, topics.READY))
        return bool(pubs) and set(pubs) == {f'{topics.follower_ns(i)}/follower'}, pubs

    def reject_resume(self, i, prev, pubs):
        """Reject follower ``i``'s running-run announcement from ``pubs``; restore ``prev``."""
        if prev is not None:
            self.ready[i] = prev
        reject(self, f'ready announcement of follower {i}',
               f'it announces a running run but comes from {pubs}, not from '
               f'{topics.follower_ns(i)}/follower alone')
        self.maybe_begin()

    def rejudge_resumes(self):
        """Judge again the running-run announcements whose sender was not known yet."""
        for i, (d, deadline, prev) in list(self.resume_pending.items()):
            if self.start_ns is not None:
                self.resume_pending.clear()
                return
            own, pubs = self.ready_senders(i)
            if own:
                del self.resume_pending[i]
                self.resume(d['start_ns'], d)
            elif time.monotonic() > deadline or not any('_UNKNOWN_' in n for n in pubs):
                del self.resume_pending[i]
                self.reject_resume(i, prev, pubs)

    def resume(self, start_ns, d):
        """
        Resume after a restart into a running realtime run (a follower announced its start).

        Resume x0 at the current step, exactly the uninterrupted leader's (x0 is a known function
        of time from the start), and latch the same start signal again.
        """
        now = self.get_clock().now().nanoseconds
        if start_ns + self.steps * self.step_ns <= now:
            return   # that run is over
        due = max(0, (now - start_ns) // self.step_ns)
        self.protocol = d.get('protocol')
        self.start_ns = start_ns
        for _ in range(due):   # the very steps an uninterrupted leader took
            self.agent.advance()
        self.k = due
        self.pub_start.publish(String(data=messages.coordination_text(
            self, topics.START, self.start_info())))
        self.get_logger().warning(f'leader: restarted into the running run at step {due}: x0 '
                                  "resumed from the run's start")
        self.last_move = time.monotonic()
        step_timer(self, self.step_ns * 1e-9, self.on_tick, self.next_step_ns)

    def start_info(self):
        """Return the start signal's content."""
        return {'start_ns': self.start_ns, 'dt_ns': self.step_ns, 'steps': self.steps,
                'mode': self.mode, 'protocol': self.protocol, 'scenario': self.scenario.name,
                'num_followers': self.N, 'seed': self.scenario.seed,
                'telemetry_every': self.tel_every,
                'telemetry_rate': 1e9 / (self.step_ns * self.tel_every),
                'state_names': self.names, 'index_components': list(
                    self.scenario.index_components)}

    def on_client(self, topic, msg):
        if not messages.authentic_text(self, topic, msg.data, f'announcement on {topic}'):
            return
        d = decode_object(self, msg, f'announcement on {topic}')
        if d is not None:
            self.barrier_clients[topic] = d
            self.maybe_begin()

    def barrier(self):
        """Return what keeps the run from starting (empty: nothing); see start_barrier."""
        silent = [t for t, d in self.barrier_clients.items() if d is None]
        if silent:
            return [f'no announcement on {", ".join(silent)} yet']
        parts = {f'follower {i}': d for i, d in self.ready.items()}
        parts.update(self.barrier_clients)
        if self.progress_subs:
            # the leader reads every measured state too: counted as a reader, it cannot stand
            # in for another reader (the monitor's) that the writer has not matched yet
            parts['leader'] = {'needs': [s.topic_name for s in self.progress_subs],
                               'reads': {s.topic_name: s.get_publisher_count()
                                         for s in self.progress_subs}}
        t = self.pub_state.topic_name
        why = start_barrier.missing(
            parts, {t: [self.pub_state.get_subscription_count(),
                        compatible_readers(self, self.pub_state)]})
        # the readers of x_0 by name as well: counts alone can be made up by a reader that
        # announces nothing (the injector's clock) while a pinned follower's reader, which
        # already matched this writer from its side, is not discovered here yet -- the run then
        # started without it, and a volatile reader matched later never gets x_0[0]
        listed = set(subscribers_of(self, t))
        for name, d in sorted(parts.items()):
            needs = d.get('needs') if isinstance(d, dict) else None
            if not isinstance(needs, list) or t not in needs:
                continue
            if name.startswith('follower '):
                node = f'{topics.follower_ns(int(name.split()[1]))}/follower'
            else:
                node = f'/{d.get("client")}'
            if node not in listed:
                why.append(f'{t} has not discovered the reader of {name} ({node}) yet')
        # the window waits for these readers: started before they match, a run whose client's
        # progress never arrives stalls at the first window (seen across network namespaces)
        why += [f'the leader has not matched the publisher of {s.topic_name} yet'
                for s in self.client_progress_subs if s.get_publisher_count() < 1]
        return why

    def maybe_begin(self):
        """
        Start once every follower is ready, every reader matched, the clock runs.

        Start once every follower is ready, every reader of a run stream is matched (the start
        barrier) and the clock runs (on sim time: /clock seen).
        """
        if self.start_ns is not None or len(self.ready) < self.N:
            return
        why = self.barrier()
        if why:
            if not self.waiting_barrier:   # said once; the start timeout lists the rest
                self.get_logger().info(f'all {self.N} followers ready; the start waits for '
                                       f'the start barrier: {why[0]}')
                self.waiting_barrier = True
            return
        if self.get_clock().now().nanoseconds == 0:
            if not self.waiting_clock:
                self.get_logger().info('all followers ready; waiting for /clock (use_sim_time)')
                self.waiting_clock = True
            return
        self.begin()

    def begin(self):
        protocols = sorted({d['protocol'] for d in self.ready.values()})
        self.protocol = protocols[0] if len(protocols) == 1 else ','.join(protocols)
        now = self.get_clock().now().nanoseconds
        delay = 0 if self.mode == 'lockstep' else int(self.start_delay * 1e9)
        self.start_ns = now + delay
        self.pub_start.publish(String(data=messages.coordination_text(
            self, topics.START, self.start_info())))
        # the run's clock is t = (now - start_ns) / 1e9 (run_scenario.sh reads it here)
        self.get_logger().info(f'all {self.N} followers ready (protocol {self.protocol}): start '
                               f'(start_ns={self.start_ns})')
        self.last_move = time.monotonic()
        if self.mode == 'lockstep':
            self.advance_lockstep()
        else:
            step_timer(self, self.step_ns * 1e-9, self.on_tick, self.next_step_ns)

    def publish_state(self):
        st = self.start_ns + self.k * self.step_ns
        self.pub_state.publish(self.msg_state.fill(self.agent.x, st))

    def allowed(self):
        return min(self.progress.values()) + self.window

    def advance_lockstep(self):
        """Publish x_0[k] for every k inside the window."""
        allowed = self.allowed()
        lim = min(allowed, self.steps)
        # what a real client can have done: the leader states go out up to ``allowed`` (a
        # client scoring them, the monitor, can be there), followers stay inside the window
        # published, which is never ahead of it
        self.granted = max(self.granted, allowed)
        # a new window every half window of progress (and once it covers the run): nobody
        # waits for it, and the window costs one message per window/2 steps, not per step
        sent, half = self.sent_window, max(1, self.window // 2)
        if sent is None or sent < self.steps and allowed >= min(sent + half, self.steps):
            self.sent_window = allowed
            self.pub_window.publish(Int64(data=allowed))
        while self.k <= lim and not self.published_last:
            self.publish_state()
            if self.k == self.steps:
                self.published_last = True   # x_0[steps] once, however often we are called
                break
            self.agent.advance()
            self.k += 1
        if min(self.progress.values()) >= self.steps - 1:
            self.get_logger().info('leader: every client finished the run')
            self.done = 0

    def on_measured(self, who, data):
        """
        Take a follower's step-k measured state (serialized) as "it finished step k - 1".

        Only its stamp is read. A real follower measures nothing before the start signal, which
        the leader sends only after it fixed start_ns: anything earlier is not from a real
        client.
        """
        if self.start_ns is None:
            reject(self, f'lockstep progress of {who}', 'a measured state before the start '
                   'signal: not from a real client')
            return
        try:
            stamp = stamp_ns_of_raw(data)
        except ValueError as exc:
            reject(self, f'measured state of {who}', str(exc))
            return
        if self.measured_auth is not None:   # with the run's key: the follower's signed ones only
            why = self.measured_auth.check(who, stamp, data)
            if why is not None:
                reject(self, f'lockstep progress of {who}', why)
                return
        self.note_progress(who, (stamp - self.start_ns) // self.step_ns - 1)
        self.poll_clients()

    def poll_clients(self):
        for c in self.client_progress_subs:
            c.poll()

    def note_progress(self, who, step):
        """
        Note that client ``who`` finished lockstep step ``step``.

        Validated: never past the window granted to it, which a real client cannot be.
        """
        if step <= self.progress[who]:
            return   # old news (a repeated sample): harmless
        try:
            step = validate_progress(step, self.progress[who], self.granted, self.steps, who)
        except CoordinationError as exc:
            reject(self, f'lockstep progress of {who}', str(exc))
            return
        self.progress[who] = step
        self.last_move = time.monotonic()
        if self.start_ns is not None:
            self.advance_lockstep()

    def next_step_ns(self):
        """Realtime: the ROS time at which x_0[k] is due (``on_tick`` then publishes it)."""
        return self.start_ns + self.k * self.step_ns

    def on_tick(self):
        now = self.get_clock().now().nanoseconds
        due = min((now - self.start_ns) // self.step_ns, self.steps)
        while self.k <= due:
            self.publish_state()
            if self.k == self.steps:
                self.get_logger().info('leader: run finished')
                self.done = 0
                return
            self.agent.advance()
            self.k += 1

    def check_timeouts(self):
        if self.done is not None:
            return
        rejudge_contradictions(self)
        if self.done is not None:
            return
        self.rejudge_resumes()
        now = time.monotonic()
        self.maybe_begin()
        if self.start_ns is None:
            if now - self.t_created > self.p['start_timeout']:
                missing = [str(i) for i in self.scenario.graph.agent_ids if i not in self.ready]
                if missing:
                    self.fail(f'followers {", ".join(missing)} did not announce themselves '
                              f'within {self.p["start_timeout"]:g} s (started? in ROS_DOMAIN_ID '
                              f'{os.environ.get("ROS_DOMAIN_ID", "0")} as the leader? fault '
                              'injector running, or use_injector:=false?)')
                else:
                    why = self.barrier()
                    self.fail(f'the run could not start within {self.p["start_timeout"]:g} s: '
                              + '; '.join(why[:4]) + (f' (and {len(why) - 4} more)'
                                                      if len(why) > 4 else ''))
            return
        if self.mode == 'lockstep' and now - self.last_move > self.p['step_timeout']:
            low = min(self.progress.values())
            slow = [w for w, v in self.progress.items() if v == low]
            self.fail(f'no progress for {self.p["step_timeout"]:g} s: {", ".join(slow)} stuck '
                      f'after step {low}; is it still running?')

    def fail(self, msg):
        fail_run(self, msg)


def main(args=None):
    """Console script ``leader``."""
    sys.exit(run_node(LeaderNode, args))


if __name__ == '__main__':
    main()
