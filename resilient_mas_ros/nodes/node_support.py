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
What the nodes share (ROS side).

Message conversions, parameters, scenario loading, start signal, spinning and shutdown, message
classes by type name.

Message layout: state-like messages are ``sensor_msgs/JointState``: ``name`` = component names,
``position`` = values, ``header.stamp`` = run start + k dt (integer nanoseconds, so a reader
recovers the scenario time ``t = (stamp - start_ns) / 1e9`` and the step ``k`` exactly).
The functions below are the only place that knows that layout.
"""
import importlib
import json
import os
import signal
import struct
import sys
import time

from builtin_interfaces.msg import Time
import numpy as np
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState

from .exit_watch import exit_guard
from ..core.errors import ResilientMasError
from ..core.scenario import load_scenario, resolve_scenario, RUN_MODES  # noqa: F401
from ..core.telemetry import DEFAULT_RATE as DEFAULT_TELEMETRY_RATE, telemetry_every
from ..recording import msgdef
from ..recording.cdr import stamp_ns as stamp_ns_of_raw  # noqa: F401

FAIL_LINGER = 5.0   # s a failed run node stays up so that peers can still hear from it
# s a finished node waits at most for its reliable subscribers to acknowledge its last samples
# (it leaves as soon as they have): a recorder starved by a loaded machine (up to 18 s seen on
# 2 cores) lost the last samples of a run when this was 3 s
LINGER_MAX = 10.0
# s the middleware's teardown after a run may take before the process just exits with the run's
# status (it takes well under a second unless Fast DDS livelocks: exit_watch)
CLEANUP_LIMIT = 5.0


# -- messages ---------------------------------------------------------------------------------
def stamp_from_ns(ns):
    """builtin_interfaces/Time from integer nanoseconds."""
    ns = int(ns)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def ns_from_stamp(stamp):
    """Integer nanoseconds of a builtin_interfaces/Time."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def joint_state(names, values, stamp_ns, frame_id=''):
    """Return a JointState with ``position = values`` (any float array of len(names))."""
    msg = JointState()
    msg.header.stamp = stamp_from_ns(stamp_ns)
    msg.header.frame_id = frame_id
    msg.name = list(names)
    msg.position = [float(v) for v in values]
    return msg


def values(msg):
    """``position`` of a JointState as a float ndarray."""
    return np.asarray(msg.position, dtype=float)


class JointStateBuffer:
    """
    One JointState message reused for every publish of a stream (no per-step allocation).

    ``fill(values, stamp_ns)`` writes the values into the message's own float64 buffer (a
    numpy view of its ``array('d')``) and sets the stamp; the names never change.
    """

    def __init__(self, names, frame_id=''):
        import array
        self.msg = JointState()
        self.msg.header.frame_id = frame_id
        self.msg.name = list(names)
        self.msg.position = array.array('d', bytes(8 * len(names)))
        self._view = np.frombuffer(self.msg.position, dtype=float)
        self._stamp = self.msg.header.stamp

    def fill(self, values, stamp_ns):
        """Set position and stamp; returns the message, ready to publish."""
        self._view[:] = values
        ns = int(stamp_ns)
        self._stamp.sec = ns // 1_000_000_000
        self._stamp.nanosec = ns % 1_000_000_000
        return self.msg


def is_read(pub):
    """
    Tell whether a telemetry sample on ``pub`` can reach anyone: a subscription is matched.

    State streams are volatile (``qos.STATE_QOS``): a sample published while no subscription
    is matched is delivered to nobody, not even to one that matches later, so skipping it
    changes nothing a reader can see and saves its conversion and write (telemetry is mostly
    unread outside recorded or monitored runs).
    """
    return pub.get_subscription_count() > 0


def estimate_names(labels, state_names):
    """Component names of the estimates message: ``'<label>/<state>'``."""
    return [f'{lb}/{s}' for lb in labels for s in state_names]


def fault_names(state_names, input_names):
    """Component names of the applied-fault message: ``sensor/<state>``, ``actuator/<input>``."""
    return [f'sensor/{s}' for s in state_names] + [f'actuator/{u}' for u in input_names]


def message_class(type_name):
    """Return the Python message class of ``pkg/msg/Type``."""
    pkg, name = msgdef.split_type_name(type_name)
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


# -- runs -------------------------------------------------------------------------------------
class RunError(ResilientMasError, RuntimeError):
    """A run cannot go on (timeout, missing peer, protocol mismatch); message says why."""


def decode_object(node, msg, what):
    """Return the JSON object in a std_msgs/String, or None (logged) when it is not one."""
    try:
        d = json.loads(msg.data)
    except ValueError as exc:
        node.get_logger().error(f'ignoring malformed {what}: {exc}')
        return None
    if not isinstance(d, dict):
        node.get_logger().error(f'ignoring {what}: not a JSON object')
        return None
    return d


def watchdog_timer(node, period, callback):
    """
    Return a timer on the steady (wall) clock.

    Timeouts count wall seconds even on sim time, where a node-clock timer would never fire while
    /clock is silent.
    """
    return node.create_timer(period, callback, clock=Clock(clock_type=ClockType.STEADY_TIME))


def step_timer(node, period, callback, next_ns=None):
    """
    Call ``callback()`` once per step of a run (``period`` s); returns the timer or deadline.

    A node that :func:`run_node` spins on the system clock (not sim time) and that says when its
    next step is due (``next_ns()``: ROS time in ns) gets a :class:`StepDeadline`: the spin loop
    itself waits until then and calls it, one wake-up of one thread per step. Otherwise a
    node-clock timer: rclpy's EventsExecutor wakes its timer thread, which wakes the executor's
    thread (``benchmarks/bench_delivery.py``: 78-114 us of CPU per tick at 1 kHz).

    rclpy's EventsExecutor looks up a timer callback's signature at every call (to hand a
    TimerInfo to a callback that takes one): about 8.6 us for a bound method, 1.5 us for a
    function that carries its signature. At 1 kHz in every run process that is worth the
    wrapper.
    """
    import inspect

    deadlines = node.__dict__.get('_step_deadlines')
    if next_ns is not None and deadlines is not None and \
            not node.get_clock().ros_time_is_active:
        deadline = StepDeadline(callback, next_ns)
        deadlines.append(deadline)
        return deadline

    def tick():
        callback()
    tick.__signature__ = inspect.Signature()
    return node.create_timer(period, tick)


class StepDeadline:
    """A step that :func:`run_node`'s loop calls when ROS time reaches ``next_ns()``."""

    __slots__ = ('callback', 'next_ns')

    def __init__(self, callback, next_ns):
        self.callback = callback
        self.next_ns = next_ns


def fire_due_steps(nodes, longest):
    """
    Call the :class:`StepDeadline` of every running node that is due; return the s to the next.

    ROS time here is the system clock (``time.time_ns()``, as rcl reads it; never sim time: see
    :func:`step_timer`). The wait returned is at most ``longest`` and never negative.
    """
    wait_ns = int(longest * 1e9)
    for node in nodes:
        if node.done is not None:
            continue
        for deadline in node._step_deadlines:
            gap = deadline.next_ns() - time.time_ns()
            if gap <= 0:
                deadline.callback()
                if node.done is not None:
                    break
                gap = deadline.next_ns() - time.time_ns()
            wait_ns = min(wait_ns, max(gap, 0))
    return wait_ns * 1e-9


class PolledInputs:
    """
    Subscriptions that no executor serves: their samples are taken when the node asks.

    For inputs of which only the newest samples matter when the node acts on them: a realtime
    follower's state inputs (the in-neighbors' shared vectors, the leader's state), taken at
    each step in the thread that steps instead of waking that thread once per arriving sample
    (a delivery from another process cost 104-124 us of the receiver's CPU through the
    EventsExecutor, ``benchmarks/bench_delivery.py``), and the injector's clock (the newest
    leader stamp, read when a command comes). The subscriptions are the node's own: the ROS
    graph shows them as any other, the node's intruder check watches them, and they are
    destroyed with the node. :class:`PollingNode` leaves them out of what its executor serves.
    """

    def __init__(self):
        self._subs = {}
        self._aside = []

    def add(self, sub, callback):
        """Poll ``sub`` from now on; ``take()`` hands its samples to ``callback(msg)``."""
        self._subs[sub] = callback
        return sub

    def set_aside(self, sub):
        """Serve ``sub`` neither by the executor nor by ``take()``: its owner takes its samples."""
        self._aside.append(sub)
        return sub

    @property
    def subscriptions(self):
        """Return the polled subscriptions."""
        return list(self._subs) + self._aside

    def served(self, subscriptions):
        """Return the ``subscriptions`` an executor should serve: all but the polled ones."""
        return (s for s in subscriptions if s not in self._subs and s not in self._aside)

    def take(self):
        """Hand every waiting sample to its callback, oldest first per subscription."""
        for sub, callback in self._subs.items():
            handle, mtype, raw = sub.handle, sub.msg_type, sub.raw
            with handle:
                while (got := handle.take_message(mtype, raw)) is not None:
                    callback(got[0])


class PollingNode(Node):
    """A node with :class:`PolledInputs` (``self.polled``), which its executor does not serve."""

    def __init__(self, *args, **kwargs):
        self.polled = PolledInputs()
        super().__init__(*args, **kwargs)

    @property
    def subscriptions(self):
        """Return the subscriptions an executor serves: all but the polled ones."""
        return self.polled.served(super().subscriptions)

    @property
    def unserved_subscriptions(self):
        """Return the polled subscriptions (the intruder check watches them too: graph_watch)."""
        return self.polled.subscriptions


def fail_run(node, msg, status=3):
    """Stop a run node with an error: log it, print it on stderr, set ``node.done``."""
    if node.done is None:
        node.get_logger().error(msg)
        print(f'[{node.get_namespace().strip("/") or node.get_name()}] error: {msg}',
              file=sys.stderr, flush=True)
        node.done = status


def declare_run_parameters(node):
    """
    Declare the parameters every run node has; returns them as a dict.

    ``scenario`` (path or name), ``mode`` (lockstep|realtime), ``protocol`` ('' = scenario's),
    ``duration`` (<= 0: scenario's), ``seed`` (-1: scenario's), ``realtime_rate`` [Hz] and
    ``dt`` [s] (<= 0: scenario's), ``telemetry_rate`` [Hz] (see core.telemetry),
    ``start_timeout`` [s],
    ``step_timeout`` [s] (lockstep: longest wait for a peer's step data).
    """
    ro = ParameterDescriptor(read_only=True)
    specs = [('scenario', '', 'scenario YAML path or name in config/'),
             ('mode', 'lockstep', 'lockstep | realtime'),
             ('protocol', '', "protocol override ('' = the scenario's)"),
             ('duration', 0.0, 'run length override [s] (<= 0: the scenario file)'),
             ('seed', -1, 'initial-state seed override (-1: the scenario file)'),
             ('realtime_rate', 0.0, 'realtime step rate override [Hz] (<= 0: the scenario)'),
             ('dt', 0.0, 'lockstep step override [s] (<= 0: the scenario file)'),
             ('telemetry_rate', DEFAULT_TELEMETRY_RATE,
              'Hz of the telemetry topics, a divisor of the step rate (<= 0: every step)'),
             ('start_timeout', 60.0, 'seconds to wait for all agents before failing'),
             ('step_timeout', 20.0, 'lockstep: seconds to wait for a peer before failing'),
             ('sched_priority', 0, 'realtime: SCHED_FIFO priority 1-99 of the executor threads '
              'while the run goes on (0: the normal scheduler); needs root or ulimit -r'),
             ('cpu_dma_latency', -1, 'us: while the node runs, no CPU idles in a state slower '
              'to leave than this (/dev/cpu_dma_latency, as cyclictest holds it; 0: the CPUs '
              'poll instead of sleeping); -1: the kernel chooses; needs root')]
    for name, default, desc in specs:
        node.declare_parameter(name, default, ParameterDescriptor(
            description=desc, read_only=ro.read_only))
    p = {name: node.get_parameter(name).value for name, _, _ in specs}
    if not p['scenario']:
        raise RunError('parameter "scenario" is required (a YAML path or a name in config/)')
    if p['mode'] not in RUN_MODES:
        raise RunError(f'parameter "mode" must be one of {RUN_MODES}, got {p["mode"]!r}')
    for k in ('start_timeout', 'step_timeout'):
        if not p[k] > 0:
            raise RunError(f'parameter "{k}" must be > 0, got {p[k]}')
    if not 0 <= p['sched_priority'] <= 99:
        raise RunError('parameter "sched_priority" must be 0 (the normal scheduler) or a '
                       f'SCHED_FIFO priority 1-99, got {p["sched_priority"]}')
    if p['cpu_dma_latency'] < -1:
        raise RunError('parameter "cpu_dma_latency" must be -1 (the kernel chooses) or a '
                       f'latency >= 0 us, got {p["cpu_dma_latency"]}')
    return p


class FifoScheduling:
    """
    The calling thread, and the threads it starts from now on, on ``SCHED_FIFO`` ``priority``.

    For a realtime run's executor: its timer thread and the thread that runs the callbacks then
    preempt everything of normal priority, as a control loop on a robot does (ros2_control runs
    its loop so). Fast DDS's threads, started before, keep the normal scheduler, so that nothing
    that may spin (the middleware; see exit_watch) runs above them. ``leave()`` puts the
    calling thread back on the normal scheduler (before the teardown).
    """

    def __init__(self, priority, name):
        self.priority = int(priority)
        if not self.priority:
            return
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.priority))
        except (PermissionError, AttributeError, OSError) as exc:
            raise RunError(f'{name}: sched_priority {self.priority} (SCHED_FIFO) refused: {exc}; '
                           'it needs root, CAP_SYS_NICE or an rtprio limit (ulimit -r '
                           f'{self.priority}); 0 runs on the normal scheduler') from None

    def leave(self):
        if self.priority:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
            self.priority = 0


class CpuLatencyRequest:
    """
    Hold the kernel's CPU wake-up latency limit at ``us`` while the node runs (``us`` < 0: not).

    The PM QoS request of realtime Linux (``/dev/cpu_dma_latency``, held open as cyclictest
    does): no CPU enters an idle state that takes longer than ``us`` to leave; 0 keeps an idle
    CPU polling instead of halting. It holds for the whole machine while the file is open, and
    the kernel drops it when the process ends, however it ends. On a virtual machine a halted
    CPU comes back cold: measured here, a small piece of work right after a 10 ms sleep cost
    34-49 us against 6 us back to back, and 8-16 us with this request (docs/benchmarks.md).
    The cost: idle CPUs spin.
    """

    PATH = '/dev/cpu_dma_latency'

    def __init__(self, us, name):
        self.us = int(us)
        self._fd = None
        if self.us < 0:
            return
        try:
            self._fd = os.open(self.PATH, os.O_WRONLY)
            os.write(self._fd, struct.pack('i', self.us))
        except OSError as exc:
            self.release()
            raise RunError(f'{name}: cpu_dma_latency {self.us} refused: {exc} ({self.PATH} '
                           'is root-only); -1 leaves the idle states to the kernel') from None

    def release(self):
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def _run_params(nodes, mode=None):
    """Return the run parameters (``declare_run_parameters``) of the run nodes in ``nodes``."""
    return [n.p for n in nodes if isinstance(getattr(n, 'p', None), dict)
            and (mode is None or getattr(n, 'mode', None) == mode)]


def _cpu_latency(nodes):
    """Return the strictest ``cpu_dma_latency`` asked by the run nodes in ``nodes`` (-1: none)."""
    return min((p['cpu_dma_latency'] for p in _run_params(nodes)
                if p.get('cpu_dma_latency', -1) >= 0), default=-1)


def _realtime_priority(nodes):
    """Return the highest ``sched_priority`` of the realtime run nodes in ``nodes`` (0: none)."""
    return max((p.get('sched_priority', 0) for p in _run_params(nodes, 'realtime')), default=0)


def run_telemetry_every(p, step_ns):
    """Return the steps between telemetry samples from ``telemetry_rate`` (RunError if bad)."""
    try:
        return telemetry_every(step_ns, float(p['telemetry_rate']))
    except ValueError as exc:
        raise RunError(f'parameter {exc}') from None


def lock_parameters(node):
    """After all declarations: refuse any parameter change while the run goes on."""
    node.add_on_set_parameters_callback(_reject_runtime_changes)


def _reject_runtime_changes(params):
    names = [p.name for p in params if p.name != 'use_sim_time']
    if names:
        return SetParametersResult(successful=False,
                                   reason=f'{names} cannot change during a run')
    return SetParametersResult(successful=True)


def load_run_scenario(p):
    """Return the scenario with the node's overrides applied (identical in every process)."""
    sc = load_scenario(p['scenario'])
    return sc.with_overrides(protocol=p['protocol'] or None,
                             duration=p['duration'] if p['duration'] > 0 else None,
                             seed=p['seed'] if p['seed'] >= 0 else None,
                             dt=p['dt'] if p['dt'] > 0 else None,
                             realtime_rate=p['realtime_rate'] if p['realtime_rate'] > 0 else None)


def node_name(info):
    """``'/ns/name'`` of the node of an endpoint (``TopicEndpointInfo``)."""
    return f'{info.node_namespace.rstrip("/")}/{info.node_name}'


def publishers_of(node, topic):
    """``['/ns/name', ...]`` of the nodes publishing ``topic`` now (from the ROS graph)."""
    return sorted(node_name(i) for i in node.get_publishers_info_by_topic(topic))


def subscribers_of(node, topic):
    """``['/ns/name', ...]`` of the nodes subscribed to ``topic`` now (from the ROS graph)."""
    return sorted(node_name(i) for i in node.get_subscriptions_info_by_topic(topic))


def only_publisher_is(node, topic, expected):
    """
    Return True if the ROS graph shows exactly one publisher of ``topic``, the node ``expected``.

    Decides whether a message that contradicts this node's configuration comes from the peer
    itself (a real misconfiguration: stop with an error) or from someone else (reject, report,
    go on): a single message from a stranger must never stop a node.
    """
    return publishers_of(node, topic) == [expected]


REJECT_LOG_EVERY = 5.0   # s between log lines about the same kind of rejected message


# The ROS graph learns node names a moment after data can flow (rmw_fastrtps sends them on a
# discovery topic of its own), so a contradiction is judged again for this long before the
# sender is taken for a stranger.
PEER_JUDGE_S = 5.0


def _endpoints(node, topic):
    """
    Return {endpoint gid: '/ns/name'} of the publishers of ``topic`` now.

    {endpoint gid: '/ns/name'} of the publishers of ``topic`` now (names may still be unknown: they
    contain ``_UNKNOWN_``).
    """
    return {bytes(i.endpoint_gid): node_name(i) for i in node.get_publishers_info_by_topic(topic)}


def vouch(node, topic, once=False):
    """
    Note that a message consistent with this node's configuration arrived on ``topic``.

    When the graph lists exactly one publisher of ``topic`` now, that endpoint has sent this
    run's configuration: a peer cannot change its protocol or mode without a new process (a new
    endpoint), so a contradiction later received while that endpoint is the only one listed is
    a stranger's whose endpoint the graph has not learned (or never will: one that published
    and left at once). Cheap enough for every announcement; a stream passes ``once=True``: the
    graph is looked up at its first message only, whatever that lookup found.
    """
    book = node.__dict__.setdefault('_vouched', {})
    if once and topic in book:
        return
    pubs = _endpoints(node, topic)
    book.setdefault(topic, set()).update(pubs if len(pubs) == 1 else ())


def _verdict(node, topic, expected, at_receipt):
    """
    Classify the sender of a message as 'peer', 'stranger' or None.

    'peer', 'stranger' or None (not known yet) for a message that arrived while the publishers
    ``at_receipt`` ({gid: name}) were on ``topic``.

    It is the peer's only if the peer was the sole publisher when it arrived and had not sent
    this run's configuration before from that endpoint (:func:`vouch`): with several
    publishers nobody can tell who sent it, and a message that may be a stranger's never stops
    a node. A sole publisher whose name the graph did not know yet is looked up again by its
    endpoint, so a stranger that has left meanwhile is not taken for the peer.
    """
    if len(at_receipt) > 1:
        return 'stranger'
    if not at_receipt:
        return None
    (gid, name), = at_receipt.items()
    if '_UNKNOWN_' in name:
        name = _endpoints(node, topic).get(gid, name)
    if '_UNKNOWN_' in name:
        return None
    if gid in node.__dict__.get('_vouched', {}).get(topic, ()):
        return 'stranger'   # this endpoint said the opposite before: someone the graph missed
    return 'peer' if name == expected else 'stranger'


def judge_contradiction(node, topic, expected, what, problem, fail):
    """
    Judge a message on ``topic`` that contradicts this node's configuration: decide who sent it.

    If ``expected`` (``/ns/name``) was the only publisher of ``topic`` when it arrived, the
    peer itself says so: ``fail(problem)`` (a real misconfiguration). If anyone else published
    there too, the message is rejected as possibly a stranger's (logged with the publishers),
    never a stop. If the graph does not know the sole publisher's name yet, the case is judged
    again by :func:`rejudge_contradictions` for up to PEER_JUDGE_S, then rejected.
    """
    at_receipt = _endpoints(node, topic)
    verdict = _verdict(node, topic, expected, at_receipt)
    if verdict == 'peer':
        fail(problem)
    elif verdict == 'stranger':
        _reject_stranger(node, expected, what, problem, at_receipt)
    else:
        book = node.__dict__.setdefault('_contradictions', {})
        book.setdefault(topic, (expected, what, problem, fail, at_receipt,
                                time.monotonic() + PEER_JUDGE_S))


def _reject_stranger(node, expected, what, problem, at_receipt):
    names = ', '.join(sorted(at_receipt.values())) or 'none known'
    reject(node, what, f'{problem} -- but it does not come from {expected} alone '
           f'(publishers: {names})')


def rejudge_contradictions(node):
    """Judge the kept contradictions again (call it from a periodic timer)."""
    book = node.__dict__.get('_contradictions') or {}
    for topic, (expected, what, problem, fail, at_receipt, deadline) in list(book.items()):
        verdict = _verdict(node, topic, expected, at_receipt)
        if verdict == 'peer':
            del book[topic]
            fail(problem)
        elif verdict == 'stranger' or time.monotonic() > deadline:
            del book[topic]
            _reject_stranger(node, expected, what, problem, at_receipt)


class LogThrottle:
    """
    At most one log line per key every ``every`` s (steady clock); the lines held are counted.

    For streams of the same news (rejected messages, an input that flaps): the log must not
    flood, nor cost a loaded node its CPU (an rclpy log call is 1-2 ms there), and the count
    says what was not written.
    """

    def __init__(self, every):
        self.every = float(every)
        self._book = {}   # key -> (time.monotonic() of its last line or None, lines held since)

    def admit(self, key):
        """Return None to hold this line (it is counted), else the count held since the last."""
        now = time.monotonic()
        last, held = self._book.get(key, (None, 0))
        if last is not None and now - last < self.every:
            self._book[key] = (last, held + 1)
            return None
        self._book[key] = (now, 0)
        return held

    def take_held(self):
        """Return ``{key: lines held}`` of the keys holding any, and count them as written."""
        out = {k: n for k, (_, n) in self._book.items() if n}
        for k in out:
            self._book[k] = (None, 0)
        return out


def reject(node, what, reason):
    """
    Report a rejected coordination or data message, in the log and on /diagnostics.

    The same rejection (``what`` and ``reason``) is logged at most once every
    REJECT_LOG_EVERY seconds (a stream must not flood the log), with the count of the repeats
    in between. A node with a :class:`.diagnostics.Diagnostics` (``node.diag``: every run
    node) also shows the status ``rejected messages`` at WARN with the latest rejection and
    the total count, updated as often as the log.
    """
    book = node.__dict__.setdefault('_rejections', LogThrottle(REJECT_LOG_EVERY))
    node.__dict__['_rejected_total'] = node.__dict__.get('_rejected_total', 0) + 1
    skipped = book.admit((what, reason))
    if skipped is None:
        return
    more = f' ({skipped} more since the last report)' if skipped else ''
    node.get_logger().error(f'rejected {what}: {reason}{more}')
    diag = node.__dict__.get('diag')
    if diag is not None:
        diag.warn('rejected messages', f'rejected {what}: {reason}'[:400], what=what,
                  total=node.__dict__['_rejected_total'])


def barrier_announcement(node, needs, subscriptions, publishers):
    """
    Return the start-barrier part of a ready announcement (see :mod:`..start_barrier`).

    ``needs`` (topics), ``reads`` {topic: publishers matched} of ``subscriptions`` and ``outputs``
    {topic: [subscriptions matched, discovered]} of ``publishers``, with absolute names.
    """
    return {'needs': list(needs),
            'reads': {s.topic_name: s.get_publisher_count() for s in subscriptions},
            'outputs': {p.topic_name: [p.get_subscription_count(), compatible_readers(node, p)]
                        for p in publishers}}


def compatible_readers(node, pub):
    """Subscriptions of ``pub``'s topic on the graph that can match it (QoS compatible)."""
    from rclpy.qos import qos_check_compatible, QoSCompatibility
    n = 0
    for info in node.get_subscriptions_info_by_topic(pub.topic_name):
        if qos_check_compatible(pub.qos_profile, info.qos_profile)[0] != \
                QoSCompatibility.ERROR:
            n += 1
    return n


def make_executor():
    """
    Return an EventsExecutor where available, else a SingleThreadedExecutor.

    Measured with ``benchmarks/bench_delivery.py`` (1 kHz, 2 cores): a timer tick costs
    78-114 us of CPU and a delivery from another process 152-158 us with the EventsExecutor,
    266-294 us and 298-338 us with the SingleThreadedExecutor (``--executor single``).
    """
    try:
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    except ImportError:   # pragma: no cover - older rclpy
        return SingleThreadedExecutor()


def linger(node, timeout=LINGER_MAX, deadline=None):
    """
    Wait until every reliable subscriber acknowledged our last samples (or timeout).

    Without it a node that exits right after its last publish loses those samples. Nodes
    sharing a process share one ``deadline`` (time.monotonic() value), so K nodes do not take
    K timeouts. Returns the topics whose samples were not all acknowledged in time (a warning
    names them: a subscriber, a recorder say, may miss their last samples).
    """
    if deadline is None:
        deadline = time.monotonic() + timeout
    unacked = []
    for pub in list(node.publishers):
        try:   # in slices: a run that was stopped (SIGINT/SIGTERM) does not wait
            acked = False
            while not _STOP['requested'] and time.monotonic() < deadline:
                if pub.wait_for_all_acked(Duration(nanoseconds=100_000_000)):
                    acked = True
                    break
            if not acked and not _STOP['requested'] and pub.get_subscription_count():
                unacked.append(pub.topic_name)
        except Exception:   # noqa: BLE001 - best effort on the way out
            pass
    if unacked:
        print(f'[{node.get_name()}] warning: the last samples of {", ".join(unacked)} were '
              f'not acknowledged by every subscriber in {timeout:g} s: a subscriber (a recorder, '
              'say) may miss them', file=sys.stderr, flush=True)
    return unacked


STALL_DUMP_S = 2.0
"""A node's thread away from its executor this long (s) prints every thread's stack."""


class StallDump:
    """
    While a node spins: print every thread's stack if it is held :data:`STALL_DUMP_S` s.

    faulthandler's watchdog thread needs no interpreter lock, so it prints the stacks (on
    stderr, after a line ``Timeout (0:00:02)!``) also when a thread holds that lock in a call
    that does not return. Re-armed at most every 0.5 s from the spin loop (a thread start each
    time). ``kill -USR1 <pid>`` prints them on demand.
    """

    def __init__(self):
        import faulthandler

        self._fh = faulthandler
        self._armed = -1.0
        faulthandler.register(signal.SIGUSR1, all_threads=True)
        self.arm()

    def arm(self):
        now = time.monotonic()
        if now - self._armed > 0.5:
            self._fh.dump_traceback_later(STALL_DUMP_S)
            self._armed = now

    @staticmethod
    def cancel():
        """Disarm (the teardown has its own watchdog, :func:`exit_guard`)."""
        import faulthandler
        faulthandler.cancel_dump_traceback_later()


def run_node(factory, args=None):
    """
    Return the one shutdown idiom: build, spin until done, clean up; exit status for main().

    ``factory()`` returns a node, or a list of nodes sharing this process and its executor
    (each with a ``done`` attribute: None while running, else an exit status, and an optional
    ``finish()`` called on the way out). The process runs until every node is done, or one
    failed (its status is the process's).
    """
    rclpy.init(args=args)
    nodes = []
    status = 0
    ex = fifo = latency = None

    def failed():
        return next((n.done for n in nodes if n.done), 0)

    try:
        made = factory()
        nodes = list(made) if isinstance(made, (list, tuple)) else [made]
        # before the executor: its timer thread inherits the scheduling (realtime runs only)
        fifo = FifoScheduling(_realtime_priority(nodes), nodes[0].get_name())
        latency = CpuLatencyRequest(_cpu_latency(nodes), nodes[0].get_name())
        ex = make_executor()
        for node in nodes:
            node._step_deadlines = []   # the steps this loop fires (step_timer)
            ex.add_node(node)
        stall = StallDump()
        while rclpy.ok() and not failed() and any(n.done is None for n in nodes):
            ex.spin_once(timeout_sec=fire_due_steps(nodes, 0.1))
            stall.arm()
        stall.cancel()
        fifo.leave()
        status = failed()
        if status:
            # stay reachable a moment: peers still discovering us get our latched
            # announcements (e.g. the protocol that made us refuse) before we vanish
            end = time.monotonic() + FAIL_LINGER
            while rclpy.ok() and time.monotonic() < end:
                ex.spin_once(timeout_sec=0.1)
    except (ResilientMasError, ParameterException) as exc:
        name = nodes[0].get_name() if nodes else os.path.basename(sys.argv[0])
        print(f'[{name}] error: {exc}', file=sys.stderr, flush=True)
        status = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        # SIGINT/SIGTERM is the normal way to stop a node (ros2 launch, run_scenario.sh):
        # a clean shutdown, exit 0, unless the run had already failed
        status = failed()
        _STOP['requested'] = True
    except Exception:   # noqa: BLE001 - a signal during start-up shuts the context down
        if rclpy.ok():
            raise
        status = 0   # whatever the constructor was doing failed because we were stopped
    finally:
        StallDump.cancel()
        if fifo is not None:
            fifo.leave()
        if latency is not None:
            latency.release()
        # the run is over (or stopped): a signal now (ros2 launch stops every node once the
        # run ends) must not cut the orderly exit short; it takes at most a few seconds
        ignore_stop_signals()
        for node in nodes:
            fin = getattr(node, 'finish', None)
            if fin is not None:
                fin()
        # unhook the executor from every entity before the nodes go: an EventsExecutor keeps
        # the middleware's new-message callbacks registered (and the handles in use) until it
        # is shut down, so without this they were torn down only when it was garbage collected,
        # after the context was gone (a follower died of SIGSEGV on its way out once)
        if ex is not None:
            try:
                ex.shutdown(timeout_sec=1.0)
            except Exception:   # noqa: BLE001 - best effort on the way out
                pass
        # the work is done; the middleware's teardown must not keep the process (Fast DDS can
        # livelock when the last node goes, holding the interpreter lock: exit_watch)
        guard = exit_guard(status, nodes[0].get_name() if nodes else 'node',
                           LINGER_MAX + CLEANUP_LIMIT)
        until = time.monotonic() + LINGER_MAX
        for node in nodes:
            linger(node, deadline=until)
        guard.rearm(CLEANUP_LIMIT)   # every sample is acknowledged (or said not to be)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
        ignore_stop_signals()   # try_shutdown puts back the handlers from before init
        guard.cancel()
    return status


_STOP = {'requested': False}


def ignore_stop_signals():
    """SIGINT and SIGTERM are ignored from here on (the process is on its way out)."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)
