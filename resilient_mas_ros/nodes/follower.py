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
Follower node: one agent's plant, faults and protocol; talks only to its graph neighbors.

Subscribes to exactly: the ``shared`` topic of each in-neighbor (per the graph), the leader's
state if pinned, its own ``faults`` topic from the injector, the start signal and lockstep
window (coordination), the in-neighbors' ``ready`` announcements (protocol check) and /clock
when ``use_sim_time`` is set; a restarted follower, until it takes over its plant, also listens
on its own ``shared`` topic (:mod:`.takeover`). Never to ground truth.
"""
import json
import math
import os
import sys
import time

import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Int64, String

from . import messages
from . import qos
from .channel import channel_checks, declare_channel_parameters
from .lifecycle import fail_run, run_node
from .liveness import InputLiveness
from .peers import barrier_announcement, judge_contradiction, reject, rejudge_contradictions, vouch
from .plant_store import PlantStore
from .run_params import (
    declare_run_parameters, load_run_scenario, lock_parameters, run_telemetry_every, RunError
)
from .start_signal import StartSignal
from .stepping import PollingNode, step_timer, StepDeadline, watchdog_timer
from .takeover import TakeoverWatch
from .. import topics
from ..core.agents import FollowerAgent
from ..core.coordination import Expected, validate_ready
from ..core.design_files import design_for
from ..core.errors import CoordinationError
from ..core.fault_auth import AuthError, FaultSetVerifier
from ..core.resilience import (
    advance_open_loop, FAULT_ESTIMATE_WARN, FaultEstimateCheck, STALE_AFTER_STEPS
)
from ..core.telemetry import is_telemetry_step
from ..recording.cdr import cdr_joint_state, JointStateLayout


class FollowerNode(PollingNode):
    """
    Thin plumbing around :class:`~resilient_mas_ros.core.agents.FollowerAgent`.

    Per step it publishes one control message, its shared vector; the telemetry topics follow
    at ``telemetry_rate`` (the measured state's stamp also tells the leader its lockstep
    progress), each sample only when a subscription is matched (:func:`.messages.is_read`).
    Each stream reuses one message object. ``agent_id`` and ``namespace`` may be given by a
    process hosting several followers (``followers``); otherwise they come from the ROS
    arguments as for any node.
    """

    def __init__(self, agent_id=None, namespace=None, context=None, overrides=(), slot=None):
        from rclpy.parameter import Parameter
        params = [Parameter('agent_id', Parameter.Type.INTEGER, int(agent_id))] \
            if agent_id is not None else []
        params += [Parameter(k, value=v) for k, v in overrides]
        super().__init__(topics.FOLLOWER_NODE, namespace=namespace, context=context,
                         parameter_overrides=params)
        self.done = None
        self.slot = slot   # realtime: the slot of the period it steps in (default: agent_id)
        self._read_parameters()
        self._build_agent(load_run_scenario(self.p))
        self._reset_run_state()
        self._create_publishers()
        self._create_subscriptions()
        lock_parameters(self)
        self._start_channel_checks()
        self.t_created = time.monotonic()
        self.watchdog = watchdog_timer(self, 0.5, self.check_timeouts)
        self.timer = None
        self.get_logger().info(
            f'follower {self.agent_id}: protocol {self.protocol}, mode {self.mode}, '
            f'in-neighbors {list(self.neighbors)}, pinned {self.pinned}, {self.steps} steps of '
            f'{self.step_ns / 1e6:g} ms, telemetry every {self.tel_every} step(s), design '
            f'{self.design_source}')
        self.maybe_ready()

    def _read_parameters(self):
        """Read the run parameters every node has, and the follower's own."""
        self.p = declare_run_parameters(self)
        self.declare_parameter('agent_id', 0)
        self.declare_parameter('use_injector', True)
        self.declare_parameter('publish_eval', True)
        self.declare_parameter('trajectory_file', '')
        self.declare_parameter('design_file', '')
        self.declare_parameter('stale_after', STALE_AFTER_STEPS)
        self.declare_parameter('fault_estimate_warn', FAULT_ESTIMATE_WARN)
        self.declare_parameter('plant_state_file', '')
        self.declare_parameter('resume_at', -1.0)
        self.declare_parameter('takeover_timeout', 60.0)
        self.agent_id = int(self.get_parameter('agent_id').value)
        self.use_injector = bool(self.get_parameter('use_injector').value)
        self.publish_eval = bool(self.get_parameter('publish_eval').value)
        self.trajectory_file = self.get_parameter('trajectory_file').value
        self.design_file = self.get_parameter('design_file').value
        self.mode = self.p['mode']
        self.channel = declare_channel_parameters(self)
        key = self.channel['key']
        self.fault_sets = FaultSetVerifier(key, self.agent_id) if key is not None else None
        self.rejected_sets = 0
        # realtime: the plant's last published state survives this process (a restart resumes it)
        self.plant_store = PlantStore(self.get_parameter('plant_state_file').value
                                      if self.mode == 'realtime' else '')
        # a scheduled restart: resume no earlier than this scenario time (s; < 0: at once)
        self.resume_at = float(self.get_parameter('resume_at').value)
        # a comeback that cannot take over (the process it replaces still publishes) fails then
        self.takeover_timeout = float(self.get_parameter('takeover_timeout').value)
        if not self.takeover_timeout > 0:
            raise RunError(f'parameter "takeover_timeout" must be > 0, got '
                           f'{self.takeover_timeout}')
        self.resume_timer = None
        self.takeover = None        # a restart: who else publishes its shared vector (takeover)
        self.takeover_held = None   # since when the takeover waits for the process it replaces
        self.takeover_why = None    # what it waits for (logged when it changes)

    def _start_channel_checks(self):
        """/diagnostics, the intruder check, and the status of the fault-set check."""
        self.diag, self.watch = channel_checks(self, self.channel['strict'])
        if self.fault_check is not None:
            self.diag.ok(self.FAULT_STATUS, f'fault estimates below fault_estimate_warn = '
                         f'{self.fault_check.threshold:g}')
        if not self.use_injector:
            return
        if self.fault_sets is None:
            self.diag.warn('fault sets', 'fault sets are not verified (no fault_key): anyone '
                           'on the domain can publish them', signed='false')
        else:
            self.diag.ok('fault sets', 'only fault sets signed by the injector are taken',
                         signed='true')

    def _build_agent(self, sc):
        """Check the agent id and namespace; the run's step; the design; the core agent."""
        if not 1 <= self.agent_id <= sc.num_followers:
            raise RunError(f'parameter agent_id must be 1..{sc.num_followers} for scenario '
                           f'{sc.name}, got {self.agent_id}')
        if self.get_namespace() != topics.follower_ns(self.agent_id):
            raise RunError(f'follower {self.agent_id} must run in namespace '
                           f'{topics.follower_ns(self.agent_id)} (got {self.get_namespace()!r}): '
                           f'add --ros-args -r __ns:={topics.follower_ns(self.agent_id)}')
        self.scenario = sc
        self.step_ns = sc.step_ns(self.mode)
        self.steps = sc.run_steps(self.step_ns)
        slot = self.agent_id if self.slot is None else int(self.slot)
        self.phase_ns = self.step_ns * slot // (sc.num_followers + 1)
        self.tel_every = run_telemetry_every(self.p, self.step_ns)
        # the run's one design when handed over (checked on load), else designed here
        design = design_for(sc, design_file=self.design_file or None)
        self.design_source = (f'{self.design_file} (fingerprint {design.fingerprint})'
                              if self.design_file else
                              f'designed here (fingerprint {design.fingerprint})')
        self.agent = FollowerAgent(sc, design, self.agent_id, dt=self.step_ns * 1e-9)
        proto = self.agent.protocol
        self.protocol = self.agent.protocol_name
        self.names = list(sc.plant.state_names)
        self.inames = list(sc.plant.input_names)
        self.est_labels = [lb for lb, _ in proto.estimate_layout]
        self.est_names = messages.estimate_names(self.est_labels, self.names)
        self.fault_names = messages.fault_names(self.names, self.inames)
        self.neighbors = proto.neighbor_ids
        self.pinned = proto.needs_leader
        # the 'fault estimate' status: WARN while an estimate is large (protocols that have one)
        try:
            self.fault_check = FaultEstimateCheck(
                float(self.get_parameter('fault_estimate_warn').value)) \
                if proto.estimate_layout else None
        except ValueError as exc:
            raise RunError(f'parameter {exc}') from None
        # what this follower's own configuration says the run is (coordination checks)
        self.expected_run = Expected(dt_ns=self.step_ns, steps=self.steps, mode=self.mode,
                                     num_followers=sc.num_followers, protocol=self.protocol,
                                     telemetry_every=self.tel_every)
        # realtime: the inputs' liveness and the policy for silent ones (nodes/liveness.py)
        # its verdicts are this node's 'liveness' status on /diagnostics (self.diag exists by
        # the time the run starts)
        self.live = InputLiveness(self, self.neighbors, self.pinned, sc.plant, self.step_ns,
                                  int(self.get_parameter('stale_after').value),
                                  status=lambda level, message, **values: self.diag.set(
                                      level, 'liveness', message, **values)) \
            if self.mode == 'realtime' else None

    def _reset_run_state(self):
        """Buffers and progress of the run (nothing received yet)."""
        # lockstep buffers: step -> vector, per in-neighbor and for the leader
        self.nbr_buf = {j: {} for j in self.neighbors}
        self.leader_buf = {}
        self.latest_nbr = {}
        self.latest_leader = None
        self.own_shared = None   # the shared vector published last (measure_and_share)
        self.window = -1
        self.k = 0
        self.start_ns = None
        self.faults_seq = None if self.use_injector else -1
        self.deferred_start = None   # a running run joined before the fault set arrived
        self.k_first = 0             # first step of this process (> 0 after a restart)
        self.nbr_ready = {}
        self.pending = []        # (sender, callback, message) that came before the start
        self.announced_ready = None   # what the last announcement said
        self.waiting_since = None
        self.history = {k: [] for k in ('x', 'xbar', 'delta_s', 'z', 'u', 'ubar', 'delta_a',
                                        'leader')}
        # realtime: (clock ns of the tick, steps done in it), kept only for trajectory_file
        self.ticks = []

    def _create_publishers(self):
        q = qos.STATE_QOS
        self.pub_meas = self.create_publisher(JointState, topics.MEASURED_STATE, q)
        self.pub_shared = self.create_publisher(JointState, topics.SHARED, q)
        self.pub_u = self.create_publisher(JointState, topics.INPUT_COMMANDED, q)
        self.pub_ubar = self.create_publisher(JointState, topics.INPUT_APPLIED, q)
        # one reusable message per stream: publishing allocates no message objects
        self.msg_meas = messages.JointStateBuffer(self.names)
        self.msg_shared = messages.JointStateBuffer(self.names, self.protocol)
        # what an in-neighbor's shared vector looks like on the wire (same plant, protocol)
        self.shared_layout = JointStateLayout(self.protocol, self.names)
        self.leader_layout = JointStateLayout('', self.names)   # as the leader publishes x_0
        self.msg_u = messages.JointStateBuffer(self.inames)
        self.msg_ubar = messages.JointStateBuffer(self.inames)
        self.msg_gt = messages.JointStateBuffer(self.names)
        self.msg_est = messages.JointStateBuffer(self.est_names)
        self.msg_fault = messages.JointStateBuffer(self.fault_names)
        self.est_buf = np.empty(len(self.est_names))
        self.fault_buf = np.empty(len(self.fault_names))
        self.pub_ready = self.create_publisher(String, topics.READY, qos.LATCHED_QOS)
        if self.publish_eval:
            self.pub_gt = self.create_publisher(JointState, topics.EVAL_GROUND_TRUTH, q)
            self.pub_fault = self.create_publisher(JointState, topics.EVAL_FAULT, q)
            self.pub_est = self.create_publisher(JointState, topics.EVAL_ESTIMATES, q)
        self.outputs = [self.pub_meas, self.pub_shared, self.pub_u, self.pub_ubar]
        if self.publish_eval:
            self.outputs += [self.pub_gt, self.pub_fault, self.pub_est]

    def _create_subscriptions(self):
        """
        Subscribe to exactly what the follower needs.

        Exactly: in-neighbors' shared and ready, the leader if pinned, own faults, start and
        (lockstep) the window.
        """
        self.needed = []   # subscriptions that must be matched before the start
        for j in self.neighbors:
            self.needed.append(self._input(topics.follower_topic(j, topics.SHARED),
                                           lambda m, j=j: self.on_shared(j, m)))
            self.create_subscription(String, topics.follower_topic(j, topics.READY),
                                     lambda m, j=j: self.on_neighbor_ready(j, m),
                                     qos.LATCHED_QOS)
        if self.pinned:
            self.needed.append(self._input(topics.LEADER_STATE, self.on_leader))
        if self.use_injector:
            # deeper than the writer's 1: a stranger's flood cannot push out the injector's set
            self.create_subscription(String, topics.FAULTS, self.on_faults,
                                     qos.FAULT_SET_READER_QOS)
        # a start from before this process came up: only into a run it resumes (a comeback)
        self.start_signal = StartSignal(self, self.on_start, self.expected_run, past_ok=lambda d: (
            self.mode == 'realtime' and self.plant_store.path is not None and (
                self.resume_at >= 0 or self.plant_store.load(int(d['start_ns'])) is not None)),
            on_past=self.on_run_in_progress)
        if self.mode == 'lockstep':
            self.create_subscription(Int64, topics.LOCKSTEP_WINDOW, self.on_window,
                                     qos.LATCHED_QOS)

    # -- start-up -------------------------------------------------------------------------------
    def maybe_ready(self):
        """
        Announce this follower (protocol, mode, step); ``ready`` once its faults are in.

        Announced at once, so neighbors can refuse a protocol mismatch early, and again with
        ``ready: true`` when the fault set arrived (when an injector is used).
        """
        # on sim time the clock reads 0 until /clock arrives: not ready before that, or the
        # first tick would find the whole run already due
        ready = self.faults_seq is not None and self.get_clock().now().nanoseconds > 0
        # once running, the announcement also carries the run's start: a restarted leader
        # (whose latched start signal died with it) resumes the run from it
        d = {'agent': self.agent_id, 'protocol': self.protocol,
             'shared': self.agent.protocol.shared_meaning, 'mode': self.mode,
             'steps': self.steps, 'dt_ns': self.step_ns, 'telemetry_every': self.tel_every,
             'ready': ready, 'start_ns': self.start_ns}
        # the start barrier: what this follower needs and what of it is matched, both ways
        d.update(barrier_announcement(self, [s.topic_name for s in self.needed], self.needed,
                                      self.outputs))
        text = json.dumps(d, sort_keys=True)
        if text == self.announced_ready:
            return
        self.announced_ready = text
        self.pub_ready.publish(String(data=text))

    def _input(self, topic, callback):
        """
        Subscribe to a state input (raw: the fixed layout is read in place, recording.cdr).

        Lockstep: each sample is a step's data and drives the run, so the executor hands it
        over as it comes. Realtime: the step uses each input's newest sample, so the samples
        are taken at the step (:class:`.stepping.PolledInputs`).
        """
        sub = self.create_subscription(JointState, topic, callback, qos.STATE_QOS, raw=True)
        if self.mode == 'realtime':
            self.polled.add(sub, callback)
        return sub

    def on_neighbor_ready(self, j, msg):
        what = f'ready announcement of follower {j}'
        try:
            d = validate_ready(msg.data, j, self.expected_run)
        except CoordinationError as exc:
            reject(self, what, str(exc))
            return
        mine = self.agent.protocol.shared_meaning
        problem = None
        if d.get('shared') != mine or d.get('protocol') != self.protocol:
            problem = (f'follower {self.agent_id} runs protocol {self.protocol} but its '
                       f'in-neighbor follower {j} runs {d.get("protocol")}: their shared vectors '
                       'mean different things; run every follower with the same protocol')
        elif d.get('mode') != self.mode or d.get('dt_ns') != self.step_ns:
            problem = (f'follower {j} runs mode {d.get("mode")} with step {d.get("dt_ns")} ns, '
                       f'this follower {self.mode} with {self.step_ns} ns')
        if problem is None:
            self.nbr_ready[j] = d
            vouch(self, topics.follower_topic(j, topics.READY))
        else:   # the neighbor itself says so: a real misconfiguration; else a stranger
            judge_contradiction(self, topics.follower_topic(j, topics.READY),
                                f'{topics.follower_ns(j)}/follower', what, problem, self.fail)

    def on_faults(self, msg):
        try:
            d = json.loads(msg.data)
            if self.fault_sets is not None:
                try:
                    d = self.fault_sets.verify(d)
                except AuthError as exc:
                    self.rejected_sets += 1
                    self.get_logger().error(f"ignoring a fault set that is not the injector's: "
                                            f'{exc}')
                    self.diag.error('fault sets', f'ignored a forged or replayed fault set: '
                                    f'{exc}', rejected=self.rejected_sets)
                    return
            f = d['faults']
            self.agent.set_faults(f.get('sensor', []), f.get('actuator', []))
        except (ValueError, KeyError, TypeError, AttributeError) as exc:
            self.get_logger().error(f'ignoring malformed fault set: {exc}')
            return
        first = self.faults_seq is None
        self.faults_seq = d.get('seq', 0)
        self.get_logger().info(f'fault set #{self.faults_seq}: {len(f.get("sensor", []))} sensor, '
                               f'{len(f.get("actuator", []))} actuator faults')
        if first:
            self.maybe_ready()
        if self.deferred_start is not None:
            d, self.deferred_start = self.deferred_start, None
            self.on_start(d)

    def on_start(self, d):
        if self.start_ns is not None:   # validated (StartSignal); the first one holds
            return
        if self.done is not None:       # it failed (a takeover timed out, say) and lingers
            return
        if self.mode == 'realtime' and self.plant_store.path is not None and \
                self.resume_running_run(d):
            return
        self.start_ns = int(d['start_ns'])
        if self.live is not None:
            self.live.start(self.start_ns)
        # step 0's measurement and shared vector first: in lockstep the messages kept from
        # before the start (in-neighbours that started first) complete step 0 at once, and
        # computing it before measuring it would skip step 0's publication -- its readers
        # would wait for it for ever (a lockstep stall at step 0)
        self.measure_and_share()
        self._replay_pending()
        self.maybe_ready()
        if self.mode == 'realtime':
            self._start_ticking()
        else:
            self.try_advance()

    def on_run_in_progress(self, d, why):
        """Refuse the leader's start, older than this process: a run it cannot join."""
        how = ('a lockstep run cannot be joined once it runs' if self.mode == 'lockstep' else
               'a realtime run is joined only with the plant state of this follower '
               '(plant_state_file; run_scenario.sh --outage restarts it so)')
        self.fail(f'follower {self.agent_id}: cannot join the run in progress: the '
                  f"leader's start {why.split(':')[0]}; {how}")

    def resume_running_run(self, d):
        """
        Resume after a restart into a running realtime run.

        Resume the plant, or False (a normal start).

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
        start = int(d['start_ns'])
        saved = self.plant_store.load(start)
        now = self.get_clock().now().nanoseconds
        due = min((now - start) // self.step_ns, self.steps - 1)
        if self.takeover is None:
            if self.resume_at < 0 and (saved is None or due <= saved[0]):
                return False     # a first start (perhaps late): the normal path
            # a comeback (scheduled, or a state of this run is saved): from now on, listen to
            # who else publishes this follower's shared vector
            self.takeover = TakeoverWatch(self, self.pub_shared.topic_name,
                                          self.live.stale_after * self.step_ns)
        blocker = None
        if self.resume_at < 0 or due >= min(round(self.resume_at * 1e9 / self.step_ns),
                                            self.steps - 1):
            # not before the scheduled moment; then not while the process it replaces publishes
            blocker = self.takeover.blocker()
            if blocker is None and (saved is None or saved[0] >= due):
                blocker = (f'its plant store {self.plant_store.path} holds no state of this run '
                           'before the current step')
            if blocker is not None:
                self._report_takeover_wait(blocker)
        else:
            blocker = 'before its resume_at'
        if blocker is not None or self.use_injector and self.faults_seq is None:
            self.deferred_start = d     # not yet; tried again every step
            if self.resume_timer is None:
                self.resume_timer = self.create_timer(self.step_ns * 1e-9, self._retry_start)
            return True
        if self.resume_timer is not None:
            self.destroy_timer(self.resume_timer)
            self.resume_timer = None
        heard = self.takeover.last_stamp_ns
        self.takeover.close()            # before this process publishes there itself
        k_saved, x, z = saved
        self.agent.plant.x = advance_open_loop(self.scenario.plant, self.step_ns * 1e-9,
                                               np.array(x), k_saved, due, self.agent.actuator)
        if len(z) == len(self.agent.protocol.z):
            self.agent.protocol.z = np.array(z)
        self.start_ns = start
        self.k = self.k_first = due
        last = 'none heard by this process' if heard is None else \
            f'step {(heard - start) // self.step_ns}'
        self.get_logger().warning(
            f'follower {self.agent_id}: restarted into the running run at step {due}: plant '
            f'resumed from its state at step {k_saved}, advanced open-loop over '
            f'{(due - k_saved) * self.step_ns * 1e-9:.2f} s; protocol state from that step '
            f'(last shared vector heard from the process it replaces: {last}); saved plant '
            f'state {json.dumps([float(v) for v in x])}')
        if self.live is not None:
            self.live.start(start)
        self._replay_pending()
        self.measure_and_share()
        self._start_ticking()
        self.maybe_ready()
        return True

    def _report_takeover_wait(self, why):
        """Log what holds the takeover (when that changes); fail after takeover_timeout s."""
        now = time.monotonic()
        kind = why.split(' (')[0]
        if self.takeover_held is None:
            self.takeover_held = now
        if kind != self.takeover_why:
            self.takeover_why = kind
            self.get_logger().warning(
                f'follower {self.agent_id}: not taking over its plant yet: {why} (waiting up to '
                f'{self.takeover_timeout:g} s from its comeback)')
        if now - self.takeover_held > self.takeover_timeout:
            self.fail(f'follower {self.agent_id}: did not take over its plant within '
                      f'{self.takeover_timeout:g} s of its comeback: {why}; is another '
                      f'follower {self.agent_id} still running on ROS_DOMAIN_ID '
                      f'{os.environ.get("ROS_DOMAIN_ID", "0")}? Stop it first')

    def _retry_start(self):
        if self.done is not None:    # a failed follower lingers, and must not start any more
            self.destroy_timer(self.resume_timer)
            self.resume_timer = None
            return
        if self.deferred_start is not None and self.start_ns is None:
            d, self.deferred_start = self.deferred_start, None
            self.on_start(d)

    # -- data in ----------------------------------------------------------------------------------
    def on_shared(self, j, data):
        """
        Take in-neighbor j's shared vector (serialized: a raw subscription).

        A sample with this run's layout (frame_id = the protocol, the state names) is read in
        place; anything else is decoded in full and judged: another protocol is a
        contradiction, a wrong count or a non-finite value a rejection.
        """
        fast = self.shared_layout.read(data)
        if fast is not None and all(map(math.isfinite, fast[1])):
            stamp, v = fast[0], np.array(fast[1])
        else:
            what = f'shared vector of follower {j}'
            try:
                m = cdr_joint_state(data)
            except ValueError as exc:
                reject(self, what, f'not a JointState: {exc}')
                return
            if m.frame_id != self.protocol:
                problem = (f'follower {j} shares a {m.frame_id!r:.40} vector but follower '
                           f'{self.agent_id} runs {self.protocol}: protocols must match')
                judge_contradiction(self, topics.follower_topic(j, topics.SHARED),
                                    f'{topics.follower_ns(j)}/follower', what, problem,
                                    self.fail)
                return
            if self._bad_values(what, m):
                return
            stamp, v = m.stamp_ns, m.position
        # once per in-neighbor: the graph lookup costs a step's worth
        vouch(self, topics.follower_topic(j, topics.SHARED), once=True)
        if self.start_ns is None:
            self._defer(j, lambda m, j=j: self.on_shared(j, m), data)
            return
        self.latest_nbr[j] = v
        if self.live is not None:
            self.live.heard_neighbor(j, stamp)
        if self.mode == 'lockstep':
            self.nbr_buf[j][(stamp - self.start_ns) // self.step_ns] = v
            self.try_advance()

    def _defer(self, sender, callback, data):
        """
        Keep a state message that came before this follower's start, for ``_replay_pending``.

        Lockstep keeps every one (each is a step's data). Realtime uses only a sender's newest
        sample, so it keeps only that: a restarted follower waiting to take over its plant
        (up to ``takeover_timeout``) holds one message per sender, not every one of the wait.
        """
        if self.mode == 'realtime':
            self.pending = [p for p in self.pending if p[0] != sender]
        self.pending.append((sender, callback, data))

    def _replay_pending(self):
        """Hand the messages kept before the start to their callbacks, in arrival order."""
        pending, self.pending = self.pending, []
        for _, callback, data in pending:
            callback(data)

    def _bad_values(self, what, m):
        """Reject (and return True) a decoded state that is not n finite values."""
        n = self.scenario.plant.n
        if len(m.position) == n and np.all(np.isfinite(m.position)):
            return False
        reject(self, what, f'{len(m.position)} values (want {n} finite ones)')
        return True

    def on_leader(self, data):
        """Take the leader's state x_0[k] (serialized: a raw subscription, read in place)."""
        fast = self.leader_layout.read(data)
        if fast is not None and all(map(math.isfinite, fast[1])):
            stamp, v = fast[0], np.array(fast[1])
        else:
            try:
                m = cdr_joint_state(data)
            except ValueError as exc:
                reject(self, 'leader state', f'not a JointState: {exc}')
                return
            if self._bad_values('leader state', m):
                return
            stamp, v = m.stamp_ns, m.position
        if self.start_ns is None:
            self._defer('leader', self.on_leader, data)
            return
        self.latest_leader = v
        if self.live is not None:
            self.live.heard_leader(stamp, v)
        if self.mode == 'lockstep':
            self.leader_buf[(stamp - self.start_ns) // self.step_ns] = v
            self.try_advance()

    def on_window(self, msg):
        self.window = max(self.window, int(msg.data))
        self.try_advance()

    # -- stepping ---------------------------------------------------------------------------------
    def stamp(self, k):
        return self.start_ns + k * self.step_ns

    def measure_and_share(self):
        """
        Measure at the current step k; publish the shared vector.

        At a telemetry step, also the telemetry known at step k.
        """
        k, a = self.k, self.agent
        xbar = a.measure(k)
        st = self.stamp(k)
        self.own_shared = a.shared()
        self.pub_shared.publish(self.msg_shared.fill(self.own_shared, st))
        tel = is_telemetry_step(k, self.tel_every, self.steps)
        if tel and messages.is_read(self.pub_meas):
            self.pub_meas.publish(self.msg_meas.fill(xbar, st))
        if self.trajectory_file:   # the whole run is kept only when asked for
            h = self.history
            h['x'].append(a.plant.x.copy())
            h['xbar'].append(xbar)
            h['delta_s'].append(a.delta_s)
            h['z'].append(a.protocol.z.copy())
        if self.publish_eval and tel:
            if messages.is_read(self.pub_gt):
                self.pub_gt.publish(self.msg_gt.fill(a.plant.x, st))
            if self.est_names and messages.is_read(self.pub_est):
                n = len(self.names)
                for j, (_, sl) in enumerate(a.protocol.estimate_layout):
                    self.est_buf[j * n:(j + 1) * n] = a.protocol.z[sl]
                self.pub_est.publish(self.msg_est.fill(self.est_buf, st))
        if tel and self.fault_check is not None:
            change = self.fault_check.update({lb: a.protocol.z[sl]
                                              for lb, sl in a.protocol.estimate_layout})
            if change is not None:
                self.report_fault_estimate(k, *change)
        # after the step's samples went out: the store only ever holds a published state
        self.plant_store.save(self.start_ns, k, a.plant.x, a.protocol.z)

    FAULT_STATUS = 'fault estimate'

    def report_fault_estimate(self, k, large, label, norm):
        """Set the 'fault estimate' status on /diagnostics (and log it) after a change."""
        chk, t = self.fault_check, k * self.step_ns * 1e-9
        if large:
            msg = (f'large fault estimate: |{label}| = {norm:.3f} at t = {t:.2f} s, above '
                   f'fault_estimate_warn = {chk.threshold:g}')
            self.get_logger().warning(f'follower {self.agent_id}: {msg}')
            self.diag.warn(self.FAULT_STATUS, msg, estimate=label, norm=f'{norm:.6g}', step=k,
                           fault_estimate_warn=f'{chk.threshold:g}')
        else:
            msg = (f'fault estimates small again: largest |{label}| = {norm:.3f} at t = '
                   f'{t:.2f} s, below {chk.clear:g}')
            self.get_logger().info(f'follower {self.agent_id}: {msg}')
            self.diag.ok(self.FAULT_STATUS, msg, estimate=label, norm=f'{norm:.6g}', step=k,
                         fault_estimate_warn=f'{chk.threshold:g}')

    def compute(self, neighbors, leader):
        """
        Advance from step k to k+1 with the given inputs.

        The step-k inputs are published at a telemetry step. Progress needs no message: the
        step k+1 shared vector tells it.
        """
        k, a = self.k, self.agent
        u, ubar, delta_a = a.advance(k, neighbors, leader)
        if k % self.tel_every == 0:
            st = self.stamp(k)
            if messages.is_read(self.pub_u):
                self.pub_u.publish(self.msg_u.fill(u, st))
            if messages.is_read(self.pub_ubar):
                self.pub_ubar.publish(self.msg_ubar.fill(ubar, st))
            if self.publish_eval and messages.is_read(self.pub_fault):
                n = len(self.names)
                self.fault_buf[:n] = a.delta_s
                self.fault_buf[n:] = delta_a
                self.pub_fault.publish(self.msg_fault.fill(self.fault_buf, st))
        if self.trajectory_file:
            h = self.history
            h['u'].append(u)
            h['ubar'].append(ubar)
            h['delta_a'].append(delta_a)
            # the leader state stepped with (received, or the model's), NaN when not pinned
            h['leader'].append(np.full(len(self.names), np.nan) if leader is None else
                               np.array(leader, dtype=float))
        self.k = k + 1
        self.measure_and_share()
        if self.k >= self.steps:
            self.finish_run()

    def try_advance(self):
        """Lockstep: compute every step whose data is complete and inside the window."""
        while self.done is None and self.start_ns is not None and self.k < self.steps:
            k = self.k
            if k > self.window:
                return self.mark_waiting()
            if self.pinned and k not in self.leader_buf:
                return self.mark_waiting()
            if any(k not in self.nbr_buf[j] for j in self.neighbors):
                return self.mark_waiting()
            nbrs = {j: self.nbr_buf[j].pop(k) for j in self.neighbors}
            leader = self.leader_buf.pop(k) if self.pinned else None
            self.waiting_since = None
            self.compute(nbrs, leader)

    def mark_waiting(self):
        if self.waiting_since is None:
            self.waiting_since = time.monotonic()

    def _start_ticking(self):
        """Realtime: step from now on, in this follower's slot (or on a timer: no slot)."""
        self.timer = step_timer(self, self.step_ns * 1e-9, self.on_tick, self.next_step_ns)
        if not isinstance(self.timer, StepDeadline):
            self.phase_ns = 0   # a timer (sim time) ticks at a phase of its own

    def next_step_ns(self):
        """
        Realtime: the ROS time at which step k is computed, ``start + k dt + phase``.

        Follower i steps ``i dt / (N + 1)`` after the leader (its slot; the leader's is 0), so
        the team's processes do not all wake at the same instant and queue for the cores: one
        slot of the period each. Followers that share a process share the slot of its first
        (``slot``): one wake-up steps them all. A tick more than a period after its slot does
        the steps it missed (``on_tick``).
        """
        return self.start_ns + self.k * self.step_ns + self.phase_ns

    def on_tick(self):
        """Realtime: do every step that is due on the node clock, with the latest data."""
        if self.done is not None:
            return
        self.polled.take()
        now = self.get_clock().now().nanoseconds
        due = min((now - self.start_ns - self.phase_ns) // self.step_ns + 1, self.steps)
        if due > self.k and self.trajectory_file:
            self.ticks.append((now, due - self.k))
        while self.k < due and self.done is None:
            # a neighbor not heard yet, or stale, stands in our own shared vector, so that its
            # coupling term is zero (no information, no correction); a stale leader is on model
            nbrs, leader = self.live.inputs(self.k, self.latest_nbr, self.latest_leader,
                                            self.own_shared)
            self.compute(nbrs, leader)

    def check_timeouts(self):
        if self.done is not None:
            return
        rejudge_contradictions(self)
        if self.done is not None:
            return
        now = time.monotonic()
        if self.start_ns is None:
            self.maybe_ready()
        if self.start_ns is None:
            # a comeback that has the start and its fault set waits on its own clock (resume_at,
            # then takeover_timeout), not on the start timeout
            comeback = self.deferred_start is not None and self.faults_seq is not None
            if not comeback and now - self.t_created > self.p['start_timeout']:
                what = 'its fault set from the fault_injector' if self.faults_seq is None \
                    else 'the start signal from the leader'
                self.fail(f'follower {self.agent_id}: {what} did not arrive within '
                          f'{self.p["start_timeout"]:g} s (is it running, in ROS_DOMAIN_ID '
                          f'{os.environ.get("ROS_DOMAIN_ID", "0")} as this node?)')
            return
        if self.waiting_since is not None and now - self.waiting_since > self.p['step_timeout']:
            k = self.k
            missing = [f'follower {j}' for j in self.neighbors if k not in self.nbr_buf[j]]
            if self.pinned and k not in self.leader_buf:
                missing.append('the leader')
            if k > self.window:
                missing.append('the lockstep window from the leader (a slower agent holds it)')
            self.fail(f'follower {self.agent_id}: waited {self.p["step_timeout"]:g} s for '
                      f'step {k} data from {", ".join(missing)}; is it still running?')

    # -- end --------------------------------------------------------------------------------
    def fail(self, msg):
        fail_run(self, msg)

    def finish_run(self):
        self.get_logger().info(f'follower {self.agent_id}: finished {self.steps} steps')
        self.done = 0

    def finish(self):
        """Write the trajectory file (if asked), whatever the outcome."""
        if self.live is not None and self.live.tracker is not None:
            self.live.log_held()
        if not self.trajectory_file:
            return
        h = self.history
        arr = {k: np.array(v) for k, v in h.items()}
        arr['t'] = (self.k_first + np.arange(len(h['x']))) * self.step_ns * 1e-9
        arr['agent_id'] = self.agent_id
        arr['protocol'] = self.protocol
        arr['completed'] = self.done == 0
        arr['start_ns'] = self.start_ns if self.start_ns is not None else -1
        arr['dt_ns'] = self.step_ns
        arr['k_first'] = self.k_first
        arr['tick_ns'] = np.array([t for t, _ in self.ticks], dtype=np.int64)
        arr['tick_steps'] = np.array([n for _, n in self.ticks], dtype=np.int64)
        if self.live is not None:
            arr.update(self.live.as_arrays())
        np.savez(self.trajectory_file, **arr)


def main(args=None):
    """Console script ``follower``."""
    sys.exit(run_node(FollowerNode, args))


if __name__ == '__main__':
    main()
