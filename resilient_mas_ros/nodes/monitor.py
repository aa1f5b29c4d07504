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
Monitor node: the live performance index and a PoseArray of the team, for evaluation.

Subscribes to the leader state and every follower's ground truth (evaluation topics; the
monitor is no protocol), publishes ``Index(t)`` per step and the mass positions as a
geometry_msgs/PoseArray, and at the end prints (and optionally writes) the index summary.
"""
import json
from pathlib import Path
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Pose, PoseArray
import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Int64, String

from . import lifecycle, messages
from . import qos
from .channel import channel_checks, declare_channel_parameters
from .lifecycle import run_node
from .peers import barrier_announcement, reject
from .run_params import (declare_node_parameters, declare_run_parameters, load_run_scenario,
                         lock_parameters, run_telemetry_every)
from .start_signal import StartSignal
from .stepping import PollingNode, watchdog_timer
from .. import topics
from ..core.coordination import Expected
from ..core.metrics import RunningIndexStatistics
from ..core.status_events import StatusEvents
from ..core.telemetry import is_telemetry_step, telemetry_steps
from ..recording.cdr import stamp_ns as stamp_ns_of_raw
from ..recording.integrity import when

LANE = 1.0      # m between agents' lanes in the PoseArray
SPACING = 3.0   # m between the masses of one agent


#: the monitor's own parameters (beside the run parameters): name, default, description, range
MONITOR_PARAMETERS = (
    ('summary_file', '', "write the run's summary JSON here at the end ('' = none)"),
    ('pose_rate', 20.0, 'Hz of /mas/team_poses (the team for RViz and Foxglove)', (1e-3, 1e4)),
)


class MonitorNode(PollingNode):
    """Scores the run: Index(t) = sum_i sum_c |x_i,c - x_0,c| on true states."""

    def __init__(self):
        super().__init__(topics.MONITOR_NODE)
        p = declare_run_parameters(self)
        ch = declare_channel_parameters(self)
        own = declare_node_parameters(self, MONITOR_PARAMETERS)
        self.summary_file = own['summary_file']
        self.pose_rate = float(own['pose_rate'])
        lock_parameters(self)
        self.p = p
        self.done = None
        sc = load_run_scenario(p)
        self.scenario = sc
        self.step_ns = sc.step_ns(p['mode'])
        self.steps = sc.run_steps(self.step_ns)
        # the followers' ground truth comes at the telemetry steps only: score those
        self.tel_every = run_telemetry_every(p, self.step_ns)
        self.N = sc.num_followers
        self.comps = list(sc.index_components)
        self.start_ns = None
        self.pending = []        # samples that arrived before the start signal
        self.buf = {}            # step -> {agent: x (n,)} ; agent 0 = leader
        self.gaps = []           # realtime outages: steps nobody can score
        self.k = 0
        # constant memory however long the run: statistics accumulate step by step
        self.stats = RunningIndexStatistics(self.steps * self.step_ns * 1e-9, self.N, self.comps)
        self.index_names = ['index'] + [f'follower_{i}' for i in range(1, self.N + 1)]
        self.pose_every = max(1, int(round(1e9 / (self.pose_rate * self.step_ns))))
        self.last_pose = None
        self.last_tenth = 0                # a progress log line at every tenth of the run
        q = qos.STATE_QOS
        self.pub_idx = self.create_publisher(JointState, topics.MONITOR_INDEX, q)
        self.pub_poses = self.create_publisher(PoseArray, topics.TEAM_POSES, 10)
        self.pub_prog = self.create_publisher(Int64, topics.MONITOR_PROGRESS, qos.LATCHED_QOS)
        self.pub_ready = self.create_publisher(String, topics.MONITOR_READY, qos.LATCHED_QOS)
        # with the run's key the scored streams are used only if authentic (core.team_auth)
        self.verifier = messages.StateVerifier(self.team_auth, sc.plant.state_names, {
            0: topics.LEADER_STATE,
            **{i: topics.follower_topic(i, topics.EVAL_GROUND_TRUTH)
               for i in sc.graph.agent_ids}}) if self.team_auth is not None else None
        # the leader state comes every step; raw, so off-telemetry steps cost no deserialization
        self.needed = [self.create_subscription(JointState, topics.LEADER_STATE,
                                                self.on_leader_raw, q, raw=True)]
        for i in sc.graph.agent_ids:
            self.needed.append(self.create_subscription(
                JointState, topics.follower_topic(i, topics.EVAL_GROUND_TRUTH),
                lambda m, i=i: self.on_state(i, m), q))
        self.announced = None
        # every node's status changes (stale inputs, leader on model, intruders, rejected
        # messages, ...): logged with their run times and listed in the summary
        self.status_events = StatusEvents()
        self.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self.on_diagnostics,
                                 qos.DIAGNOSTICS_QOS)
        self.start_signal = StartSignal(self, self.on_start, Expected(
            dt_ns=self.step_ns, steps=self.steps, mode=p['mode'], num_followers=self.N,
            telemetry_every=self.tel_every),
            on_past=self.on_run_in_progress)
        self.last_data = time.monotonic()
        watchdog_timer(self, 0.5, self.check_timeouts)
        self.diag, self.watch = channel_checks(self, ch['strict'])
        self.announce()

    def announce(self):
        """Announce the start barrier: every stream the index needs, matched (the leader waits)."""
        d = barrier_announcement(self, [s.topic_name for s in self.needed], self.needed, [])
        text = messages.coordination_text(self, topics.MONITOR_READY, dict(d, client='monitor'))
        if text != self.announced:
            self.announced = text
            self.pub_ready.publish(String(data=text))

    def on_run_in_progress(self, d, why):
        """Refuse the leader's start, older than this monitor: a run it cannot score whole."""
        lifecycle.fail_run(self, f"monitor: cannot score the run in progress: the leader's "
                           f"start {why.split(':')[0]} (start the monitor before the leader)")

    def on_start(self, d):
        if self.start_ns is None:
            self.start_ns = int(d['start_ns'])
            self.protocol = d.get('protocol', self.scenario.protocol)
            self.mode = d.get('mode')
            pending, self.pending = self.pending, []
            for who, msg in pending:
                self.on_state(who, msg)

    def on_diagnostics(self, msg):
        stamp = messages.ns_from_stamp(msg.header.stamp)
        t = None if self.start_ns is None else round((stamp - self.start_ns) * 1e-9, 3)
        for st in msg.status:
            lvl = ord(st.level) if isinstance(st.level, bytes) else int(st.level)
            ev = self.status_events.feed(t, st.name, lvl, st.message)
            if ev is not None:
                self.get_logger().info(f'status {ev["level"]} {when(t)}: {st.name}: '
                                       f'{st.message}')

    def on_leader_raw(self, data):
        if self.start_ns is not None:
            try:
                k = (stamp_ns_of_raw(data) - self.start_ns) // self.step_ns
            except ValueError:
                return
            if k < self.k or not is_telemetry_step(k, self.tel_every, self.steps):
                return
        from rclpy.serialization import deserialize_message
        self.on_state(0, deserialize_message(data, JointState))

    def on_state(self, who, msg):
        if self.start_ns is None:
            self.pending.append((who, msg))   # judged at the start, with the rest
            return
        k = (messages.ns_from_stamp(msg.header.stamp) - self.start_ns) // self.step_ns
        if k < self.k or not is_telemetry_step(k, self.tel_every, self.steps):
            return
        if self.verifier is not None:   # checked once, and only a sample that would be scored
            why = self.verifier.check_msg(who, msg)
            if why is not None:
                reject(self, 'leader state' if who == 0 else f'ground truth of follower {who}',
                       why)
                return
        self.buf.setdefault(k, {})[who] = messages.values(msg)
        self.last_data = time.monotonic()
        self.score()

    def skip_gap(self):
        """
        Realtime: skip the steps some agent never published.

        Realtime: skip the steps some agent never published (it was down) once a later step is
        complete; each agent publishes every step in order on a reliable stream, so a complete
        later step proves the earlier one will never be. Kept as an outage.
        """
        if self.mode != 'realtime' or self.done is not None:
            return
        if len(self.buf.get(self.k, {})) == self.N + 1:
            return
        later = [k for k, d in self.buf.items() if k > self.k and len(d) == self.N + 1]
        if not later:
            return
        k_to = min(later)
        # self.k and k_to are telemetry steps; nothing is published between them
        missing = sorted({w for k in range(self.k, k_to, self.tel_every)
                          for w in range(self.N + 1) if w not in self.buf.get(k, {})})
        names = ['leader' if w == 0 else f'follower {w}' for w in missing]
        self.gaps.append({'from_s': self.k * self.step_ns * 1e-9,
                          'to_s': k_to * self.step_ns * 1e-9, 'missing': names})
        self.get_logger().warning(f'monitor: no data from {", ".join(names)} for t in '
                                  f'[{self.k * self.step_ns * 1e-9:.2f}, '
                                  f'{k_to * self.step_ns * 1e-9:.2f}) s: an outage, not scored')
        for k in range(self.k, k_to):
            self.buf.pop(k, None)
        self.k = k_to

    def score(self):
        self.skip_gap()
        while self.k in self.buf and len(self.buf[self.k]) == self.N + 1 and self.done is None:
            d = self.buf.pop(self.k)
            x0 = d[0]
            xs = np.array([d[i] for i in range(1, self.N + 1)])
            index = self.stats.add(self.k * self.step_ns * 1e-9, xs, x0)
            st = self.start_ns + self.k * self.step_ns
            # the index, then each follower's term of it (a plot of who lags, live or recorded)
            self.pub_idx.publish(messages.joint_state(
                self.index_names, [index] + self.stats.follower_terms(), st))
            if self.last_pose is None or self.k - self.last_pose >= self.pose_every:
                self.last_pose = self.k
                self.publish_poses(x0, xs, st)
            self.pub_prog.publish(Int64(data=self.k))
            tenth = self.k * 10 // self.steps
            if tenth > self.last_tenth and self.k < self.steps:
                self.last_tenth = tenth
                self.get_logger().info(
                    f'progress: step {self.k} of {self.steps} (t = '
                    f'{self.k * self.step_ns * 1e-9:.1f} s of '
                    f'{self.steps * self.step_ns * 1e-9:g} s), index {index:.4f}')
            if self.k >= self.steps:
                self.report()
                self.done = 0
            self.k = min(self.k + self.tel_every, self.steps)

    def publish_poses(self, x0, xs, st):
        pa = PoseArray()
        pa.header.stamp = messages.stamp_from_ns(st)
        pa.header.frame_id = 'world'
        for lane, x in enumerate([x0] + list(xs)):
            for m, c in enumerate(self.comps):
                pose = Pose()
                pose.position.x = float(x[c]) + SPACING * m
                pose.position.y = LANE * lane
                pose.orientation.w = 1.0
                pa.poses.append(pose)
        self.pub_poses.publish(pa)

    def summary(self):
        out = {'protocol': self.protocol, 'mode': self.mode, 'scenario': self.scenario.name,
               'seed': self.scenario.seed, 'steps_scored': self.stats.count,
               'steps_expected': len(telemetry_steps(self.steps, self.tel_every)),
               'telemetry_every': self.tel_every,
               'telemetry_rate': 1e9 / (self.step_ns * self.tel_every), 'outages': self.gaps,
               'status_events': self.status_events.events,
               'status_events_not_kept': self.status_events.dropped}
        if self.stats.count:
            out.update(self.stats.statistics())
            out['tracking'] = self.stats.tracking()
        return out

    def report(self):
        s = self.summary()
        line = json.dumps(s)
        print(f'MONITOR_SUMMARY {line}', flush=True)
        if self.summary_file:
            Path(self.summary_file).parent.mkdir(parents=True, exist_ok=True)
            Path(self.summary_file).write_text(line + '\n')
        self.get_logger().info(
            f'{s["protocol"]}: index mean over last third {s.get("index_mean_last_third", 0):.4f}'
            f', final {s.get("index_final", 0):.4f} ({s["steps_scored"]} steps)')

    # realtime: this long after the run's scheduled end (and 1 s without data) the steps still
    # missing an agent are closed as an outage (the run is over; an agent that never came back
    # is reported, not waited for)
    END_GRACE_S = 2.0

    def close_realtime_run(self):
        """Realtime, past the end: score what came, list the rest as an outage; True if done."""
        if self.start_ns is None or self.mode != 'realtime' or self.done is not None:
            return False
        end_ns = self.start_ns + self.steps * self.step_ns
        if self.get_clock().now().nanoseconds < end_ns + self.END_GRACE_S * 1e9 or \
                time.monotonic() - self.last_data < 1.0:
            return False
        have = self.buf.get(self.k, {})
        names = ['leader' if w == 0 else f'follower {w}' for w in range(self.N + 1)
                 if w not in have]
        self.gaps.append({'from_s': self.k * self.step_ns * 1e-9,
                          'to_s': (self.steps + 1) * self.step_ns * 1e-9, 'missing': names,
                          'to_the_end': True})
        self.get_logger().warning(f'monitor: no data from {", ".join(names)} from t = '
                                  f'{self.k * self.step_ns * 1e-9:.2f} s to the end of the run: '
                                  'an outage to the end, not scored')
        self.report()
        self.done = 0
        if not self.stats.count:   # a run nobody can score is no result, whatever the cause
            msg = (f'monitor: scored none of the {self.steps} steps of the run (a start signal '
                   'from the past, or no agent published): no result')
            self.get_logger().error(msg)
            print(f'[monitor] error: {msg}', file=sys.stderr, flush=True)
            self.done = 3
        return True

    def check_timeouts(self):
        if self.close_realtime_run():
            return
        if self.start_ns is None:
            self.announce()
        if self.done is None and self.start_ns is not None and \
                time.monotonic() - self.last_data > self.p['step_timeout']:
            have = self.buf.get(self.k, {})
            missing = ['leader' if w == 0 else f'follower {w}' for w in range(self.N + 1)
                       if w not in have]
            later = sorted(k for k in self.buf if k > self.k)
            msg = (f'monitor: no state data for {self.p["step_timeout"]:g} s at step {self.k} of '
                   f'{self.steps} (missing: {", ".join(missing) or "nothing"}; later steps held: '
                   f'{later[:5]}{" ..." if len(later) > 5 else ""}); writing a partial summary')
            self.get_logger().error(msg)
            print(f'[monitor] error: {msg}', file=sys.stderr, flush=True)
            self.report()
            self.done = 3


def main(args=None):
    """Console script ``monitor``."""
    sys.exit(run_node(MonitorNode, args))


if __name__ == '__main__':
    main()
