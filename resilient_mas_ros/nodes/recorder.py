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

r"""
Recorder node: the topics of a run into one MCAP file that rosbag2 accepts.

Polls the ROS graph every ``poll_interval`` s and subscribes (``raw=True``, the exact wire
bytes) to every topic that matches the selection, including topics that appear later. Each
subscription matches its publishers (reliable if all are reliable, transient-local if all are)
with a deep history, so nothing is dropped. Callbacks only queue the bytes; a writer thread
(:class:`~resilient_mas_ros.recording.queue_writer.QueueWriter`) writes zstd chunks and
flushes every ``flush_interval`` s, so a killed recorder loses at most about one interval.
SIGINT/SIGTERM stop it cleanly: it takes what the middleware still holds (until nothing new
comes, at most 1 s), writes it, and finalizes the file; it then prints the messages recorded
per topic. The file layout is described in :mod:`resilient_mas_ros.recording.mcap_io`.

The fault injector's command topic is never subscribed (the injector must be its only
subscriber, so that a command published once reaches it); the events, which echo every
command, are recorded instead.

``log_time`` is the node clock at the callback. ``publish_time`` is the receive time too
(never later than ``log_time``, as rosbag2 and ``pymcap-cli doctor`` expect), since the fast
EventsExecutor cannot hand over rclpy's MessageInfo; ``source_timestamps:=true`` stores the DDS
source time of every message instead (capped at the receive time: another host's clock may run
ahead), with a slower executor (about 5x the CPU, so a lower rate without loss). The header
stamps, which the analysis uses, stay inside the messages. ``sequence`` is the publisher's
sequence number with ``source_timestamps``, else the recorder's count per channel (from 1), as
the MCAP specification asks when the publisher's is unknown.

Parameters: ``output`` (.mcap path, parents created), ``topics`` (string array; empty = all),
``regex`` / ``exclude_regex`` (full-match, as rosbag2), ``scenario``, ``protocol``,
``design_file``, ``seed``, ``flush_interval``, ``poll_interval``, ``depth``,
``source_timestamps``, ``run_command``.

The recording carries the design of the run, so that a report of it can check the H-infinity
bound without designing (a reader only reads): the ``design_file`` handed over (the one design
of a ``run_scenario.sh`` run), or else the design of ``scenario`` for ``protocol`` that this
node computes as every follower not handed a design does (same scenario, same code: the same
fingerprint; the gains agree to the last bits of the BLAS kernel of each host).

Usage::

    python -m resilient_mas_ros.nodes.recorder --ros-args -p output:=runs/a.mcap \
        -p scenario:=config/paper_theorem3.yaml
"""
import json
import os
from pathlib import Path
import re
import signal
import socket
import sys
import time

from rcl_interfaces.msg import ParameterDescriptor
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
from std_msgs.msg import String

from . import messages
from .exit_watch import exit_guard
from .lifecycle import CLEANUP_LIMIT, stacks_on_demand, StallDump, StopRequested
from .messages import message_class
from .qos import LATCHED_QOS
from .run_params import declare_node_parameters, RunError
from .. import __version__, topics
from ..core.errors import ResilientMasError
from ..core.fault_auth import KeyFileError, load_key
from ..core.scenario import resolve_scenario
from ..core.team_auth import team_auth
from ..fastdds_profile import use_team_profile
from ..recording import msgdef
from ..recording.bag_metadata import OfferedQos, ros_distro
from ..recording.mcap_io import DESIGN_ATTACHMENT, RecordingWriter, SCENARIO_ATTACHMENT
from ..recording.queue_writer import QueueWriter

# After a stop request the recorder keeps taking messages until the middleware is empty
# (nothing new for DRAIN_QUIET s), but at most DRAIN_MAX s, as publishers may still be sending.
# A full history of 10,000 messages takes about 0.3 s to take.
DRAIN_QUIET = 0.1
DRAIN_MAX = 1.0


class RecorderError(ResilientMasError, RuntimeError):
    """The recorder cannot start or go on (bad parameter, unwritable file)."""


#: the recorder's parameters: (name, default, description[, (lowest, highest)]), read-only
RECORDER_PARAMETERS = (
    ('output', '', 'the .mcap file to write (parents are created)'),
    ('regex', '', 'record topics that fully match ("" = see topics)'),
    ('exclude_regex', '', 'never record topics that fully match'),
    ('scenario', '', 'scenario YAML of the run (stored in the recording)'),
    ('protocol', '', "protocol of the run ('' = the scenario's; for its design)"),
    ('design_file', '', "gains JSON of the run (stored in the recording; '' = designed here "
     'from the scenario, as a follower does)'),
    ('seed', -1, 'seed of the run (-1: unknown)', (-1, 2**32 - 1)),
    ('flush_interval', 1.0, 's between chunk flushes (a kill loses at most this)',
     (0.001, 3600.0)),
    ('poll_interval', 0.5, 's between looks for new topics', (0.05, 60.0)),
    ('depth', 10000, 'subscription history depth', (1, 1_000_000)),
    ('source_timestamps', False, 'publish_time = the DDS source time (slower executor); '
     'default: the receive time'),
    ('run_command', '', 'command line of the whole run (stored in the recording)'),
    ('planned_outages', '', 'followers whose outage the run plans, comma-separated ids '
     '(stored in the recording: their gaps do not taint it)'),
    ('fault_key', '', "the run's key file: the start-barrier announcement is signed, as the "
     "leader of a keyed run wants it ('' = none)"),
)


def offered_qos(q):
    """:class:`OfferedQos` of an rclpy QoSProfile (e.g. a ``TopicEndpointInfo.qos_profile``)."""
    return OfferedQos(q.history.name.lower(), int(q.depth), q.reliability.name.lower(),
                      q.durability.name.lower(), q.deadline.nanoseconds, q.lifespan.nanoseconds,
                      q.liveliness.name.lower(), q.liveliness_lease_duration.nanoseconds,
                      bool(q.avoid_ros_namespace_conventions))


def subscription_qos(infos, depth):
    """
    Return a QoS that connects to every publisher in ``infos``.

    Rosbag2's adapt_request_to_offers.
    """
    rel = [i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos]
    dur = [i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos]
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if all(rel) else ReliabilityPolicy.BEST_EFFORT,
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if all(dur)
                    else DurabilityPolicy.VOLATILE))


class TopicSelection:
    """
    Which topics to record: exact names and/or a regex, minus an exclude regex.

    :param names: absolute topic names (relative ones get a leading '/').
    :param regex: full-match include pattern ('' = none).
    :param exclude_regex: full-match exclude pattern ('' = none).
    """

    def __init__(self, names=(), regex='', exclude_regex=''):
        self.names = {n if n.startswith('/') else '/' + n for n in names if n}
        try:
            self.regex = re.compile(regex) if regex else None
            self.exclude = re.compile(exclude_regex) if exclude_regex else None
        except re.error as exc:
            raise RecorderError(f'bad regex parameter: {exc}') from None

    def __call__(self, topic):
        if self.exclude is not None and self.exclude.fullmatch(topic):
            return False
        if not self.names and self.regex is None:
            return not topic_or_service_is_hidden(topic)
        return topic in self.names or bool(self.regex and self.regex.fullmatch(topic))


class RecorderNode(Node):
    """Subscribes to the selected topics as they appear; hands raw messages to the writer."""

    def __init__(self):
        super().__init__(topics.RECORDER_NODE)
        p = self._declare_parameters()
        try:
            self.team_auth = team_auth(load_key(p['fault_key']) if p['fault_key'] else None)
        except KeyFileError as exc:
            raise RecorderError(f'parameter "fault_key": {exc}') from None
        self.selection = TopicSelection(p['topics'], p['regex'], p['exclude_regex'])
        self.depth = p['depth']
        self.source_timestamps = p['source_timestamps']
        run_info, attachments, sc = self._run_description(p)
        out = Path(p['output'] or time.strftime('recording_%Y%m%d-%H%M%S.mcap'))
        if out.exists():
            self.get_logger().warning(f'overwriting {out}')
        try:
            writer = RecordingWriter(out)
        except OSError as exc:
            raise RecorderError(f'cannot write {out}: {exc.strerror or exc}') from None
        writer.custom_data = {'resilient_mas_ros.version': __version__,
                              'resilient_mas_ros.seed': str(p['seed'])}
        self.output = out
        self.writer = QueueWriter(writer, p['flush_interval'])
        self.writer.add_run_info(run_info, attachments)
        self.subs = {}           # topic -> Subscription
        self.ignored = set()     # topics seen and not recordable (logged once)
        # Never the command topic: the injector must be its only subscriber (a command
        # published "as soon as a subscriber matched" must reach it); every command is
        # echoed by its event on the (transient-local) events topic, which is recorded.
        self.ignored.add(topics.INJECTOR_COMMAND)
        if self.selection(topics.INJECTOR_COMMAND):
            self.get_logger().info(f'not recording {topics.INJECTOR_COMMAND}: the injector is '
                                   f'its only subscriber; {topics.INJECTOR_EVENTS} echoes every '
                                   'command')
        # the start barrier: with a scenario, the leader (-p clients:=['/recorder/ready']) waits
        # until every run stream the selection takes is matched, so step 0 is recorded too
        self.needs = [t for t in topics.run_streams(sc.graph.agent_ids)
                      if self.selection(t)] if sc is not None else []
        self.pub_ready = self.create_publisher(String, topics.RECORDER_READY, LATCHED_QOS)
        self.announced = None
        self.create_timer(p['poll_interval'], self.poll_graph)
        self.poll_graph()
        self.get_logger().info(f'recording to {out}')

    def _declare_parameters(self):
        try:
            p = declare_node_parameters(self, RECORDER_PARAMETERS)
        except RunError as exc:
            raise RecorderError(str(exc)) from None
        self.declare_parameter('topics', Parameter.Type.STRING_ARRAY, ParameterDescriptor(
            description='topics to record (empty and no regex: all)', read_only=True))
        p['topics'] = list(self.get_parameter_or(
            'topics', Parameter('topics', Parameter.Type.STRING_ARRAY, [])).value or [])
        return p

    def _run_description(self, p):
        """
        Return the ``resilient_mas_ros`` metadata record, the attachments and the scenario.

        The scenario (None: no ``scenario`` parameter) is loaded once, here.
        """
        info = {'package': 'resilient_mas_ros', 'version': __version__,
                'command_line': json.dumps(sys.argv), 'seed': p['seed'],
                'run_command': p['run_command'], 'planned_outages': p['planned_outages'],
                'scenario': '', 'design_file': '',
                'recorder_start_ns': self.get_clock().now().nanoseconds,
                'hostname': socket.gethostname(), 'ros_distro': ros_distro(),
                'rmw_implementation': os.environ.get('RMW_IMPLEMENTATION', ''),
                'selection': json.dumps({'topics': p['topics'], 'regex': p['regex'],
                                         'exclude_regex': p['exclude_regex']})}
        attachments = []
        for key, name, media in (('scenario', SCENARIO_ATTACHMENT, 'application/yaml'),
                                 ('design_file', DESIGN_ATTACHMENT, 'application/json')):
            if not p[key]:
                continue
            path = self._resolve(key, p[key])
            try:
                data = path.read_bytes()
            except OSError as exc:
                raise RecorderError(f'parameter "{key}": cannot read {path}: '
                                    f'{exc.strerror or exc}') from None
            info[key] = str(path.resolve())
            attachments.append((name, media, data))
        sc = self._load_scenario(p['scenario']) if p['scenario'] else None
        if sc is not None and not p['design_file']:
            design = self._design(sc, p['protocol'])
            if design is not None:
                info['design_file'] = 'designed by the recorder from the scenario'
                attachments.append((DESIGN_ATTACHMENT, 'application/json', design))
        return info, attachments, sc

    def _design(self, sc, protocol):
        """Return the JSON of the scenario's design for the run's protocol (None: cannot)."""
        from ..core.design_files import design_for

        try:   # (a DesignError and an unknown protocol are ValueErrors)
            d = design_for(sc, protocol or None)
        except ValueError as exc:
            self.get_logger().warning(f'recording without the design: {exc} (a report of it '
                                      'cannot check the H-infinity bound)')
            return None
        self.get_logger().info(f'design of {sc.name} for protocol {protocol or sc.protocol}'
                               f' computed (fingerprint {d.fingerprint}) and recorded')
        return json.dumps(d.to_dict()).encode()

    @staticmethod
    def _resolve(key, value):
        if key == 'scenario':
            return Path(resolve_scenario(value))
        return Path(value)

    def _load_scenario(self, scenario):
        from ..core.scenario import load_scenario
        try:
            return load_scenario(self._resolve('scenario', scenario))
        except ValueError as exc:
            raise RecorderError(f'parameter "scenario": {exc}') from None

    def announce(self):
        """Publish the start-barrier announcement when it changed."""
        d = {'client': 'recorder', 'needs': self.needs, 'outputs': {},
             'reads': {t: s.get_publisher_count() for t, s in self.subs.items()}}
        text = messages.coordination_text(self, topics.RECORDER_READY, d)
        if text != self.announced:
            self.announced = text
            self.pub_ready.publish(String(data=text))

    def poll_graph(self):
        """Subscribe to every new selected topic that has a publisher."""
        if self.writer.error is not None:
            return
        self.announce()
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subs or topic in self.ignored or not self.selection(topic):
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue   # only subscribers so far: QoS unknown, look again later
            self._subscribe(topic, types, infos)

    def _subscribe(self, topic, types, infos, qos=None):
        """Record ``topic``; QoS from its publishers ``infos``, or ``qos`` when none yet."""
        type_name = types[0]
        log = self.get_logger()
        if len(types) > 1:
            log.warning(f'{topic} has several types {types}: recording {type_name} only')
        infos = [i for i in infos if i.topic_type == type_name] or infos
        try:
            cls = message_class(type_name)
        except (ImportError, AttributeError, msgdef.DefinitionNotFoundError) as exc:
            log.warning(f'not recording {topic}: no Python type support for {type_name} ({exc})')
            self.ignored.add(topic)
            return
        try:
            definition = msgdef.full_text(type_name)
        except (msgdef.DefinitionNotFoundError, OSError) as exc:
            log.warning(f'{topic}: {exc}; recording without a message definition')
            definition = ''
        qos = subscription_qos(infos, self.depth) if infos else qos
        box = []   # the channel id, known once the channel is registered below
        sub = self.create_subscription(cls, topic, lambda data: box[0](data), qos, raw=True) \
            if not self.source_timestamps else \
            self.create_subscription(cls, topic, lambda data, mi: box[0](data, mi), qos,
                                     raw=True)
        if infos:
            offered = [offered_qos(i.qos_profile) for i in infos]
        else:   # no publisher yet (the command topic): the QoS this system publishes it with
            offered = [offered_qos(qos)]
        # the type hash is the type's, whoever reports it: the publishers or our own endpoint
        own = [i for i in self.get_subscriptions_info_by_topic(topic)
               if i.node_name == self.get_name() and i.node_namespace == self.get_namespace()]
        hashes = [i.topic_type_hash for i in list(infos) + own
                  if i.topic_type == type_name and getattr(i.topic_type_hash, 'version', -1) > 0]
        type_hash = str(hashes[0]) if hashes else ''
        cid = self.writer.add_topic(topic, type_name, definition, offered, type_hash)
        box.append(self._callback(cid))
        self.subs[topic] = sub
        log.info(f'recording {topic} [{type_name}] ({qos.reliability.name.lower()}, '
                 f'{qos.durability.name.lower()})')

    def _callback(self, cid):
        """Return the subscription callback of channel ``cid``: stamp and queue, nothing else."""
        put = self.writer.put
        now = self.get_clock().now
        if not self.source_timestamps:
            seq = [0]

            def on_message(data):
                t = now().nanoseconds
                seq[0] += 1
                put(cid, t, t, data, seq[0])
            return on_message

        def on_message_info(data, msg_info):
            t = now().nanoseconds
            src = msg_info.get('source_timestamp') or t
            put(cid, t, min(src, t), data, msg_info.get('publication_sequence_number') or 0)
        return on_message_info

    def make_executor(self):
        """
        Return an EventsExecutor unless source timestamps are wanted.

        Return an EventsExecutor (about 5x less CPU per message) unless source timestamps are
        wanted: rclpy 9.1's EventsExecutor fails (SystemError) on callbacks that take a
        MessageInfo.
        """
        if not self.source_timestamps:
            try:
                from rclpy.experimental import EventsExecutor
                return EventsExecutor()
            except ImportError:   # pragma: no cover - older rclpy
                pass
        return SingleThreadedExecutor()

    def drain(self, executor, tick=None):
        """
        After a stop request: take what the middleware still holds, until it is quiet.

        ``tick()`` is called after each spin (the stall watchdog's re-arm: a drain held in the
        middleware prints every stack).
        """
        end = time.monotonic() + DRAIN_MAX
        last, quiet_since = self.writer.enqueued, time.monotonic()
        while time.monotonic() < end and time.monotonic() - quiet_since < DRAIN_QUIET:
            executor.spin_once(timeout_sec=0.02)
            if tick is not None:
                tick()
            if self.writer.enqueued != last:
                last, quiet_since = self.writer.enqueued, time.monotonic()

    def finish(self):
        """Finalize the file; report messages per topic (log and stdout); returns counts."""
        for sub in list(self.subs.values()):
            self.destroy_subscription(sub)
        self.subs.clear()
        counts = self.writer.close()
        total = sum(counts.values())
        lines = [f'recorder: {total} messages on {len(counts)} topics in {self.output}']
        lines += [f'  {n:>9}  {t}' for t, n in sorted(counts.items())]
        self.get_logger().info('\n'.join(lines))
        print('\n'.join(lines), flush=True)
        return counts


class _StopRequest:
    """
    SIGINT/SIGTERM set a flag (the main loop then drains and finalizes).

    A second one raises StopRequested (not KeyboardInterrupt: lifecycle.stop_on_sigint), which
    still finalizes the file but skips the drain.
    """

    def __init__(self):
        self.requested = False
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handle)

    def _handle(self, signum, frame):
        if self.requested:
            raise StopRequested(signal.Signals(signum).name)
        self.requested = True

    @staticmethod
    def ignore():
        """While the file is being finalized: nothing may interrupt it."""
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)


def main(args=None):
    """
    Console script ``recorder``.

    Unlike ``nodes.lifecycle.run_node`` the signal handlers are ours, not rclpy's: rclpy's would
    shut the context down at once, losing what the middleware has received but not delivered.
    """
    stacks_on_demand()
    use_team_profile()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = _StopRequest()
    node = None
    status = 0
    executor = None
    try:
        node = RecorderNode()
        executor = node.make_executor()
        executor.add_node(node)
        stall = StallDump()
        while not stop.requested and rclpy.ok() and node.writer.error is None:
            executor.spin_once(timeout_sec=0.1)
            stall.arm()
        if node.writer.error is None and rclpy.ok():
            # watched too: a recorder stopped with the team once never left its drain (killed
            # after 60 s by run_scenario, nothing in its log to say where it was held)
            node.drain(executor, stall.arm)
        stall.cancel()
    except (RecorderError, ParameterException) as exc:
        print(f'[recorder] error: {exc}', file=sys.stderr, flush=True)
        status = 2
    except StopRequested:   # a second signal: finalize without the drain, still clean
        status = 0
    finally:
        StallDump.cancel()
        stop.ignore()
        if executor is not None:   # unhook it from the subscriptions first (lifecycle.run_node)
            try:
                executor.shutdown(timeout_sec=1.0)
            except Exception:   # noqa: BLE001 - best effort on the way out
                pass
        if node is not None:
            try:
                node.finish()
            except OSError as exc:
                print(f'[recorder] error: writing {node.output} failed: {exc}',
                      file=sys.stderr, flush=True)
                status = 1
        # the recording is closed; the middleware's teardown must not keep the process
        guard = exit_guard(status, 'recorder', CLEANUP_LIMIT)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        guard.cancel()
    return status


if __name__ == '__main__':
    sys.exit(main())
