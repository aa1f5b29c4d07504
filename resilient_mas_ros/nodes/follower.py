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

The node wires its parts, each of which owns one thing: the state inputs
(:mod:`.follower_inputs`; in lockstep into :class:`~resilient_mas_ros.core.lockstep_inbox.
LockstepInbox`), the telemetry (:mod:`.follower_telemetry`), the ready handshake
(:mod:`.follower_ready`), the fault sets and the fault-estimate status (:mod:`.follower_faults`),
the comeback into a running run (:mod:`.comeback`) and the trajectory file
(:class:`~resilient_mas_ros.core.trajectory_log.TrajectoryLog`).
"""
import os
import sys
import time

from sensor_msgs.msg import JointState
from std_msgs.msg import Int64, String

from . import messages
from . import qos
from .channel import channel_checks, declare_channel_parameters, declare_run_id
from .comeback import Comeback
from .follower_faults import FaultEstimateStatus, FaultSetInput
from .follower_inputs import FollowerInputs
from .follower_ready import ReadyExchange
from .follower_telemetry import FollowerTelemetry
from .lifecycle import fail_run, run_node
from .liveness import InputLiveness
from .peers import rejudge_contradictions
from .plant_store import PlantStore
from .run_params import (declare_node_parameters, declare_run_parameters, load_run_scenario,
                         lock_parameters, run_telemetry_every, RunError)
from .start_signal import StartSignal
from .stepping import PollingNode, step_timer, StepDeadline, watchdog_timer
from .. import topics
from ..core.agents import FollowerAgent
from ..core.coordination import Expected
from ..core.design_files import design_for
from ..core.lockstep_inbox import LockstepInbox
from ..core.resilience import FAULT_ESTIMATE_WARN, STALE_AFTER_STEPS
from ..core.telemetry import is_telemetry_step
from ..core.trajectory_log import TrajectoryLog


#: the follower's own parameters (beside the run parameters): name, default, description and
#: the range of a number (run_params.declare_node_parameters)
FOLLOWER_PARAMETERS = (
    ('agent_id', 0, 'which follower, 1..N (its namespace is /follower_<agent_id>)',
     (0, 1_000_000)),
    ('use_injector', True, 'wait for the fault set of the fault injector (false: no faults)'),
    ('publish_eval', True, 'publish the evaluation topics (true state, faults, estimates)'),
    ('trajectory_file', '', 'write the whole run to this .npz file at the end (tests)'),
    ('design_file', '', "the run's gains JSON, checked on load ('' = designed here)"),
    ('stale_after', STALE_AFTER_STEPS, 'realtime: steps after which an input is stale',
     (1, 1_000_000)),
    ('fault_estimate_warn', FAULT_ESTIMATE_WARN,
     "norm of a fault estimate above which the 'fault estimate' status turns WARN",
     (0.0, 1e12)),
    ('plant_state_file', '', 'realtime: keep the published plant state here (a restart '
     'resumes it)'),
    ('resume_at', -1.0, 'a restarted follower: take over its plant no earlier than this run '
     'time [s] (-1: at once)', (-1.0, 1e7)),
    ('takeover_timeout', 60.0, 'a restarted follower: fail when it could not take over '
     'within this many seconds', (1e-3, 1e6)),
)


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
        self.ready.announce()

    def _read_parameters(self):
        """Read the run parameters every node has, and the follower's own."""
        self.p = declare_run_parameters(self)
        declare_node_parameters(self, FOLLOWER_PARAMETERS)
        self.agent_id = int(self.get_parameter('agent_id').value)
        self.use_injector = bool(self.get_parameter('use_injector').value)
        self.publish_eval = bool(self.get_parameter('publish_eval').value)
        self.trajectory_file = self.get_parameter('trajectory_file').value
        self.design_file = self.get_parameter('design_file').value
        self.mode = self.p['mode']
        self.channel = declare_channel_parameters(self)
        key = self.channel['key']
        self.fault_sets = FaultSetInput(self, key, self.agent_id, declare_run_id(self))
        # realtime: the plant's last published state survives this process (a restart resumes it)
        self.plant_store = PlantStore(self.get_parameter('plant_state_file').value
                                      if self.mode == 'realtime' else '')
        # a scheduled restart: resume no earlier than this scenario time (s; < 0: at once)
        self.comeback = Comeback(self, self.get_parameter('resume_at').value,
                                 self.get_parameter('takeover_timeout').value)

    def _start_channel_checks(self):
        """/diagnostics, the intruder check, and the status of the fault-set check."""
        self.diag, self.watch = channel_checks(self, self.channel['strict'])
        if self.fault_status is not None:
            self.fault_status.announce(self.diag)
        if self.use_injector:
            self.fault_sets.announce(self.diag)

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
        self.fault_status = FaultEstimateStatus(
            self, self.agent_id, self.get_parameter('fault_estimate_warn').value) \
            if proto.estimate_layout else None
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
        self.inbox = LockstepInbox(self.neighbors, self.pinned)   # lockstep: the step data
        self.inputs = FollowerInputs(self, self.names)
        self.own_shared = None   # the shared vector published last (measure_and_share)
        self.k = 0
        self.start_ns = None
        self.faults_seq = None if self.use_injector else -1
        self.deferred_start = None   # a running run joined before the fault set arrived
        self.k_first = 0             # first step of this process (> 0 after a restart)
        self.waiting_since = None
        # the whole run, step by step: only for a trajectory_file
        self.traj = TrajectoryLog(len(self.names)) if self.trajectory_file else None

    def _create_publishers(self):
        self.pub_shared = self.create_publisher(JointState, topics.SHARED, qos.STATE_QOS)
        # one reusable message per stream: publishing allocates no message objects
        self.msg_shared = messages.signed_buffer(self, self.pub_shared, self.names)
        self.tel = FollowerTelemetry(self, self.names, self.inames, self.est_names,
                                     self.fault_names, self.publish_eval)
        t = self.tel
        self.outputs = [t.pub_meas, self.pub_shared, t.pub_u, t.pub_ubar] + t.eval_publishers

    def _create_subscriptions(self):
        """
        Subscribe to exactly what the follower needs.

        Exactly: in-neighbors' shared and ready, the leader if pinned, own faults, start and
        (lockstep) the window.
        """
        self.needed = []   # subscriptions that must be matched before the start
        for j in self.neighbors:
            self.needed.append(self.inputs.subscribe(topics.follower_topic(j, topics.SHARED),
                                                     lambda m, i=None, j=j:
                                                     self.inputs.shared(j, m, i)))
        self.ready = ReadyExchange(self)   # its own announcement; the in-neighbors' checked
        if self.pinned:
            self.needed.append(self.inputs.subscribe(topics.LEADER_STATE, self.inputs.leader))
        if self.use_injector:
            # deeper than the writer's 1: a stranger's flood cannot push out the injector's set
            self.create_subscription(String, topics.FAULTS, self.on_faults,
                                     qos.FAULT_SET_READER_QOS)
        # a start from before this process came up: only into a run it resumes (a comeback)
        self.start_signal = StartSignal(self, self.on_start, self.expected_run, past_ok=lambda d: (
            self.mode == 'realtime' and self.plant_store.path is not None and (
                self.comeback.resume_at >= 0
                or self.plant_store.load(int(d['start_ns'])) is not None)),
            on_past=self.comeback.refuse)
        if self.mode == 'lockstep':
            self.create_subscription(Int64, topics.LOCKSTEP_WINDOW, self.on_window,
                                     qos.LATCHED_QOS)

    # -- start-up -------------------------------------------------------------------------------
    def on_faults(self, msg):
        d = self.fault_sets.take(msg.data)
        if d is None:
            return
        first = self.faults_seq is None
        self.faults_seq = d.get('seq', 0)
        if first:
            self.ready.announce()
        if self.deferred_start is not None:
            d, self.deferred_start = self.deferred_start, None
            self.on_start(d)

    def on_start(self, d):
        if self.start_ns is not None:   # validated (StartSignal); the first one holds
            return
        if self.done is not None:       # it failed (a takeover timed out, say) and lingers
            return
        if self.mode == 'realtime' and self.plant_store.path is not None and \
                self.comeback.resume(d):
            return
        self.start_ns = int(d['start_ns'])
        if self.live is not None:
            self.live.start(self.start_ns)
        # step 0's measurement and shared vector first: in lockstep the messages kept from
        # before the start (in-neighbours that started first) complete step 0 at once, and
        # computing it before measuring it would skip step 0's publication -- its readers
        # would wait for it for ever (a lockstep stall at step 0)
        self.measure_and_share()
        self.inputs.replay()
        self.ready.announce()
        if self.mode == 'realtime':
            self._start_ticking()
        else:
            self.try_advance()

    # -- data in ----------------------------------------------------------------------------------
    def on_window(self, msg):
        self.inbox.open_window(msg.data)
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
        if tel:
            self.tel.measured(st, xbar, a)
        if self.traj is not None:
            self.traj.measured(a.plant.x, xbar, a.delta_s, a.protocol.z)
        if tel and self.fault_status is not None:
            self.fault_status.update(k, k * self.step_ns * 1e-9, a.estimates())
        # after the step's samples went out: the store only ever holds a published state
        self.plant_store.save(self.start_ns, k, a.plant.x, a.protocol.z)

    def compute(self, neighbors, leader):
        """
        Advance from step k to k+1 with the given inputs.

        The step-k inputs are published at a telemetry step. Progress needs no message: the
        step k+1 shared vector tells it.
        """
        k, a = self.k, self.agent
        u, ubar, delta_a = a.advance(k, neighbors, leader)
        if k % self.tel_every == 0:
            self.tel.stepped(self.stamp(k), u, ubar, a.delta_s, delta_a)
        if self.traj is not None:   # the leader state stepped with (received, or the model's)
            self.traj.stepped(u, ubar, delta_a, leader)
        self.k = k + 1
        self.measure_and_share()
        if self.k >= self.steps:
            self.finish_run()

    def try_advance(self):
        """Lockstep: compute every step whose data is complete and inside the window."""
        while self.done is None and self.start_ns is not None and self.k < self.steps:
            inputs = self.inbox.take(self.k)
            if inputs is None:
                return self.mark_waiting()
            self.waiting_since = None
            self.compute(*inputs)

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
        if due > self.k and self.traj is not None:
            self.traj.tick(now, due - self.k)
        while self.k < due and self.done is None:
            # a neighbor not heard yet, or stale, stands in our own shared vector, so that its
            # coupling term is zero (no information, no correction); a stale leader is on model
            nbrs, leader = self.live.inputs(self.k, self.inputs.latest_shared,
                                            self.inputs.latest_leader, self.own_shared)
            self.compute(nbrs, leader)

    def check_timeouts(self):
        if self.done is not None:
            return
        rejudge_contradictions(self)
        if self.done is not None:
            return
        now = time.monotonic()
        if self.start_ns is None:
            self.ready.announce()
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
            missing = self.inbox.missing(k)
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
        if self.traj is None:
            return
        self.traj.save(self.trajectory_file, self.k_first, self.step_ns, agent_id=self.agent_id,
                       protocol=self.protocol, completed=self.done == 0,
                       start_ns=self.start_ns if self.start_ns is not None else -1,
                       **(self.live.as_arrays() if self.live is not None else {}))


def main(args=None):
    """Console script ``follower``."""
    sys.exit(run_node(FollowerNode, args))


if __name__ == '__main__':
    main()
