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
Fault injector node: live JSON fault commands in, per-follower fault sets out.

Subscribes to ``/fault_injector/command`` (std_msgs/String JSON, see
:mod:`resilient_mas_ros.core.fault_commands` for the format) as its only subscriber, validates
every command against the scenario's plant and team, and publishes the changed follower's
fault set on ``/follower_<i>/faults`` (latched, so late-starting followers get the faults in
force). At start it publishes every follower's scheduled faults from the scenario file. Every
command is answered by one event on ``/fault_injector/events``::

    {"event": "accepted" | "rejected", "reason": str, "command": <parsed dict | raw text>,
     "t": <scenario time, s>, "id": <the command's id, when it had one>,
     "sha256": <of the command text as received>, "size": <bytes, rejected only>}

A rejected command's text is echoed only up to :data:`ECHO_CHARS` characters (its sha256
identifies it); one refused by the signature check is not echoed at all. Commands the
middleware reports lost (a writer that kept too few in a burst) are counted in an
``{"event": "overloaded", "reason": "overloaded: N dropped", "dropped": N}`` event. ``list``
is answered with ``"schedule"``: per agent, the faults in force and those scheduled.

Input is bounded: the command subscription takes the serialized bytes and refuses more than
64 KiB before anything is decoded (see :mod:`~resilient_mas_ros.core.fault_commands`).

With ``fault_key`` (a shared key file, mode 0600) every command must be signed and the fault
sets are signed for the followers to verify (:mod:`resilient_mas_ros.core.fault_auth`); without
one the injector warns once that the channel is open. With ``command_journal`` (a file; the
run directory's with run_scenario.sh) every accepted set and clear is recorded, and a restarted
injector given the same file restores them (:mod:`..core.fault_journal`), saying what it
restored, before it publishes any fault set. ``strict:=true`` stops it when another
node publishes on a topic it reads (start signal, leader state).

Scenario time comes from the start signal and the leader's state stamps
(:class:`~resilient_mas_ros.core.fault_book.RunClock`); the start is judged as every node judges
it (:mod:`.start_signal`: its content, and that the leader's node wrote it), so a stranger's
start is dropped and cannot move the clock; each new start of the leader (a new run) is
followed. The node never dies on input: any
failure while handling a command is reported as a rejection.

Run: ``scripts/fault_injector.sh SCENARIO [--fault-key FILE]`` or
``ros2 run resilient_mas_ros fault_injector --ros-args -p scenario:=<file.yaml or name>``.
"""
import ctypes
import hashlib
import json
import os
import sys

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.duration import Duration
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import ParameterException
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from . import messages, qos
from .channel import channel_checks, declare_channel_parameters, declare_run_id
from .lifecycle import run_node
from .peers import reject
from .run_params import declare_described, lock_parameters
from .start_signal import StartSignal
from .stepping import PollingNode
from .. import topics
from ..core.coordination import Expected
from ..core.errors import ScenarioError
from ..core.fault_auth import CommandVerifier, DEFAULT_WINDOW, key_id, sign
from ..core.fault_book import FaultBook, RunClock
from ..core.fault_commands import (
    command_id, CommandError, ListCommand, MAX_COMMAND_BYTES, parse_command, SetCommand,
    UnauthorizedCommand
)
from ..core.fault_journal import CommandJournal, JournalError, restore
from ..core.scenario import load_scenario, resolve_scenario
from ..fastdds_profile import PROFILE_FILE, use_team_profile
from ..recording.cdr import cdr_string_bytes, stamp_ns as stamp_ns_of_raw

_LOG_TEXT_CHARS = 300     # commands are logged truncated to this many characters
ECHO_CHARS = 1000         # rejected command texts are echoed in events up to this many


class FaultInjector(PollingNode):
    """Validates fault commands and publishes per-follower fault sets; see the module doc."""

    def __init__(self, **kwargs):
        """
        Load the scenario, publish the scheduled fault sets, then listen for commands.

        :param kwargs: passed to :class:`rclpy.node.Node` (e.g. ``context``).
        :raises ScenarioError: when the ``scenario`` parameter is empty, not a string or names
            a bad scenario file.
        """
        super().__init__(topics.INJECTOR_NODE, **kwargs)
        self.done = None          # run_node: runs until shut down
        try:
            self.declare_parameter('scenario', '', ParameterDescriptor(
                description='scenario YAML path or name in config/ (plant, team size, '
                'scheduled faults)',
                read_only=True))
        except ParameterException as exc:
            raise ScenarioError('scenario', f'parameter must be a string path ({exc})') from None
        path = self.get_parameter('scenario').value
        if not path:
            raise ScenarioError('scenario', 'parameter is required: pass --ros-args -p '
                                'scenario:=<file.yaml or name in config/>')
        declare_described(self, 'auth_window', DEFAULT_WINDOW,
                          "seconds a signed command's timestamp may differ from this clock",
                          (0.001, 86400.0))
        self.run_id = declare_run_id(self)
        self.declare_parameter('command_journal', '', ParameterDescriptor(
            description='file where the accepted live commands are kept (JSON lines): a '
            'restarted injector given the same file restores them; empty: none',
            read_only=True))
        ch = declare_channel_parameters(self)
        self.declare_parameter('command', '', ParameterDescriptor(
            description="set to a fault command's JSON (as on /fault_injector/command; signed "
            'when the channel is): applied at once, answered in the result (accepted: ... / '
            'rejected: why)'))
        # added before the lock: the last to run, so its answer is the result's reason
        self.add_on_set_parameters_callback(self._on_set_parameters)
        lock_parameters(self, settable=('command',))
        self.scenario = load_scenario(resolve_scenario(path))
        self.book = FaultBook.from_scenario(self.scenario)
        self.leader_auth = messages.StateVerifier(
            self.team_auth, self.scenario.plant.state_names, {0: topics.LEADER_STATE}) \
            if self.team_auth is not None else None
        journal = self.get_parameter('command_journal').value
        self.journal = CommandJournal(journal) if journal else None
        if self.journal is not None:
            try:
                restored = restore(self.journal, self.book, self.scenario.plant,
                                   self.book.num_followers, self.scenario.fault_value_limit)
            except JournalError as exc:
                raise ScenarioError('command_journal', str(exc)) from None
            if restored:
                self.get_logger().warning(
                    f'restarted: restored {len(restored)} live command(s) from {journal}: '
                    + '; '.join(restored))
        self.clock = RunClock()
        self.key = ch['key']
        self.verifier = (CommandVerifier(self.key, self.get_parameter('auth_window').value,
                                         run=self.run_id)
                         if self.key is not None else None)
        self.dropped = 0              # commands the middleware reported lost
        self._since_ack = 0           # events published since the last wait for their acks
        self.diag, self.watch = channel_checks(self, ch['strict'])
        if self.key is None:
            msg = ('the fault channel is open: anyone on ROS_DOMAIN_ID '
                   f"{os.environ.get('ROS_DOMAIN_ID', '0')} can send fault commands and "
                   'publish fault sets (give fault_key, a shared key file, to sign them)')
            self.get_logger().warning(msg)
            self.diag.warn('fault channel', msg, signed='false')
        else:
            self.diag.ok('fault channel', 'commands and fault sets are signed (HMAC-SHA256)'
                         + (f'; commands bound to run {self.run_id}' if self.run_id else ''),
                         signed='true', key_id=key_id(self.key), run_id=self.run_id or '')

        self._fault_pubs = {
            a: self.create_publisher(String, topics.follower_topic(a, topics.FAULTS),
                                     qos.LATCHED_QOS)
            for a in self.book.agents}
        self._events = self.create_publisher(String, topics.INJECTOR_EVENTS, qos.EVENTS_QOS)
        # the newest event alone, latched: `ros2 topic echo --once` shows the latest answer
        self._last_event = self.create_publisher(String, topics.INJECTOR_LAST_EVENT,
                                                 qos.LATCHED_QOS)
        for a in self.book.agents:
            self._publish_fault_set(a)
        # the run's start, judged like every node's (its content, and that the leader wrote
        # it): a stranger's start cannot move this clock; each new start of the leader (a new
        # run) is followed, and one from before this process came up too (a restart)
        self.start_signal = StartSignal(
            self, self._on_start,
            Expected(dt_ns=None, steps=None, mode=None, num_followers=self.book.num_followers),
            past_ok=lambda d: True, follow=True)
        # only the newest leader stamp matters ("now"), and only when a command is handled: a
        # depth-1 reader that no executor serves (stepping.PolledInputs); the newest sample
        # is taken when needed (``_now``), so the leader's every step wakes nobody here (raw:
        # only its stamp is read, the values are never deserialized)
        self.polled.add(self.create_subscription(JointState, topics.LEADER_STATE,
                                                 self._on_leader, qos.LATEST_QOS, raw=True),
                        self._on_leader)
        # Created last: a client that sees this subscription knows the scheduled sets are out.
        # Raw bytes: the size is checked before anything is decoded.
        self.create_subscription(
            String, topics.INJECTOR_COMMAND, self._on_command, qos.COMMAND_QOS, raw=True,
            event_callbacks=SubscriptionEventCallbacks(message_lost=self._on_lost))
        self.get_logger().info(
            f'scenario {self.scenario.name!r}: published the scheduled fault sets of '
            f'{self.book.num_followers} followers ({len(self.scenario.faults)} faults in all); '
            f'listening on {topics.INJECTOR_COMMAND}')

    def _now(self):
        """Return scenario time (s) from the newest leader sample received so far."""
        try:
            self.polled.take()
        except Exception as exc:   # noqa: BLE001 - the clock must never fail a command
            self.get_logger().warning(f'could not read the leader state: {exc!r}')
        return self.clock.now()

    def _publish_fault_set(self, agent):
        """
        Publish one follower's current fault set (latched).

        :param agent: follower id.
        """
        fs = self.book.fault_set(agent)
        if self.key is not None:
            fs = sign(fs, self.key, run=self.run_id)
        self._fault_pubs[agent].publish(String(data=json.dumps(fs)))

    def _on_start(self, d):
        """Take the judged start signal ``d`` of a run (the scenario time origin)."""
        try:
            self.clock.on_start(d)
        except ValueError as exc:
            self.get_logger().warning(f'ignoring a start signal: {exc}')

    def _on_leader(self, msg):
        """
        Advance scenario time to the leader sample's stamp (the newest, taken by ``_now``).

        :param msg: serialized sensor_msgs/JointState leader state; only its stamp is used.
        """
        try:
            stamp = stamp_ns_of_raw(msg)
        except Exception as exc:
            self.get_logger().warning(f'ignoring leader state with a bad stamp: {exc}')
            return
        if self.leader_auth is not None:   # with the run's key: the leader's own samples only
            why = self.leader_auth.check(0, stamp, msg)
            if why is not None:
                reject(self, 'leader state', why)
                return
        self.clock.on_leader_stamp(stamp)

    def _on_lost(self, info):
        """
        Report that the middleware lost commands.

        A writer overwrote them before they arrived.
        """
        n = int(info.total_count_change)
        if n <= 0:
            return
        self.dropped += n
        ev = {'event': 'overloaded', 'reason': f'overloaded: {n} dropped', 'dropped': n,
              'total_dropped': self.dropped, 't': self._now()}
        self.get_logger().error(f'{n} commands lost before they reached the injector (a '
                                f'burst from a writer that keeps fewer; {self.dropped} in all)')
        self.diag.error('commands', f'overloaded: {self.dropped} commands dropped in all',
                        dropped=self.dropped)
        self._publish_event(ev)

    def _on_command(self, raw):
        """
        Validate and apply one command from the topic (see :meth:`_handle`).

        :param raw: the serialized std_msgs/String (CDR bytes) of the command.
        """
        now = 0.0
        try:
            now = self._now()
            size = len(cdr_string_bytes(raw))
            if size > MAX_COMMAND_BYTES:
                self._too_long(size, _cdr_prefix(raw, ECHO_CHARS), now, _cdr_digest(raw))
                return
            text = deserialize_message(raw, String).data
        except Exception as exc:        # never die on input: report whatever went wrong
            self.get_logger().error(f'internal error reading a command: {exc!r}')
            self._reject(f'internal error: {exc!r}', _cdr_prefix(raw, ECHO_CHARS), now, None,
                         _cdr_digest(raw), len(raw))
            return
        self._handle(text, now)

    def _on_set_parameters(self, params):
        """
        Handle a command set as the ``command`` parameter at once; the set's result answers.

        ``ros2 param set /fault_injector command '{...}'`` (or any parameter client) succeeds
        when the command is accepted and fails with ``rejected: <why>`` as its reason
        (rclpy keeps a reason for failures only); the event also goes to
        /fault_injector/events, as for a command on the topic.
        """
        for p in params:
            if p.name != 'command':
                continue
            if p.type_ != Parameter.Type.STRING:
                return SetParametersResult(successful=False,
                                           reason='rejected: command must be a JSON string')
            if not p.value:
                return SetParametersResult(successful=True, reason='nothing to do')
            now = self._now()
            size = len(p.value.encode('utf-8', 'surrogatepass'))
            if size > MAX_COMMAND_BYTES:
                ev = self._too_long(size, p.value[:ECHO_CHARS], now, _digest(p.value))
            else:
                ev = self._handle(p.value, now)
            return SetParametersResult(successful=ev['event'] == 'accepted',
                                       reason=f"{ev['event']}: {ev['reason']}")
        return SetParametersResult(successful=True)

    def _handle(self, text, now):
        """
        Validate and apply one command's text, publish the changed fault sets and the event.

        Returns the event (``accepted`` or ``rejected``, with the reason).
        """
        try:
            cmd = parse_command(text, self.scenario.plant, self.book.num_followers, now,
                                self.verifier, self.scenario.fault_value_limit)
            agents = self.book.apply(cmd, now)
            for a in agents:
                self._publish_fault_set(a)
            if self.journal is not None and not isinstance(cmd, ListCommand):
                self._journal(now, cmd)
        except UnauthorizedCommand as exc:       # say only why
            return self._reject(str(exc), None, now, command_id(text), _digest(text),
                                len(text.encode('utf-8', 'surrogatepass')))
        except CommandError as exc:
            return self._reject(str(exc), text[:ECHO_CHARS], now, command_id(text),
                                _digest(text), len(text.encode('utf-8', 'surrogatepass')))
        except Exception as exc:        # never die on input: report whatever went wrong
            self.get_logger().error(f'internal error handling a command: {exc!r}')
            return self._reject(f'internal error: {exc!r}', text[:ECHO_CHARS], now,
                                command_id(text), _digest(text),
                                len(text.encode('utf-8', 'surrogatepass')))
        extra = {}
        if isinstance(cmd, ListCommand):
            extra['schedule'] = {str(a): v for a, v in self.book.schedule(now).items()}
        reason = cmd.summary()
        if isinstance(cmd, SetCommand) and self.book.last_replaced:
            reason += '; replaces ' + '; '.join(self.book.last_replaced)
        ev = {'event': 'accepted', 'reason': reason, 'command': cmd.to_dict(),
              't': now, 'sha256': _digest(text)}
        if cmd.id is not None:
            ev['id'] = cmd.id
        ev.update(extra)
        self._publish_event(ev)
        seqs = {a: self.book.seq(a) for a in agents}
        self.get_logger().info(f'accepted at t = {now:.3f} s: {reason} (seq {seqs})')
        return ev

    def _too_long(self, size, shown, now, digest):
        """Refuse a command over MAX_COMMAND_BYTES unread; return the event."""
        return self._reject(f'command too long ({size} bytes, at most {MAX_COMMAND_BYTES}); '
                            'not read', shown, now, None, digest, size)

    def _journal(self, now, cmd):
        """Record an accepted command for a restart; a failure is said, not fatal."""
        try:
            self.journal.append(now, cmd)
        except JournalError as exc:
            self.get_logger().error(f'{exc}: a restarted injector would not restore it')
            self.diag.error('command journal', str(exc)[:400])

    def _reject(self, reason, shown, now, cid, digest, size):
        """
        Publish and log one rejection; return its event.

        :param reason: why, for a human.
        :param shown: the command text to echo (truncated), or None to echo nothing.
        :param now: scenario time (s) the command was handled at.
        :param cid: the command's id, or None.
        :param digest: sha256 (hex) of the command text.
        :param size: bytes of the command text.
        """
        ev = {'event': 'rejected', 'reason': reason, 't': now, 'sha256': digest, 'size': size}
        if shown is not None:
            ev['command'] = shown
        if cid is not None:
            ev['id'] = cid
        self._publish_event(ev)
        logged = '' if shown is None else (
            shown if len(shown) <= _LOG_TEXT_CHARS else shown[:_LOG_TEXT_CHARS] + '...')
        self.get_logger().warning(f'rejected at t = {now:.3f} s: {reason}; command: '
                                  f'{logged!r} ({size} bytes, sha256 {digest[:12]})')
        return ev

    def _publish_event(self, ev):
        """
        Publish one event, pacing bursts so that no unread answer is overwritten.

        Publish one event; every half history, wait (at most 2 s) until the readers have
        acknowledged the events so far, so a burst never overwrites an unread answer.
        """
        try:
            msg = String(data=json.dumps(ev))
            self._events.publish(msg)
            self._last_event.publish(msg)
        except Exception as exc:
            self.get_logger().error(f'could not publish a command event: {exc!r}')
            return
        self._since_ack += 1
        if self._since_ack >= topics.EVENTS_DEPTH // 2:
            self._since_ack = 0
            try:
                self._events.wait_for_all_acked(Duration(seconds=2))
            except Exception:   # noqa: BLE001 - best effort
                pass


def _cdr_prefix(raw, chars):
    """Return the first ``chars`` characters of a serialized String's text (bad UTF-8 replaced)."""
    return bytes(cdr_string_bytes(raw)[:4 * chars]).decode('utf-8', 'replace')[:chars]


def _cdr_digest(raw):
    """sha256 (hex) of a serialized String's text, read in place."""
    return hashlib.sha256(cdr_string_bytes(raw)).hexdigest()


def _digest(text):
    return hashlib.sha256(text.encode('utf-8', 'surrogatepass')).hexdigest()


def _bound_heap():
    """
    Large buffers straight from mmap (freed at once).

    Glibc's adaptive threshold would otherwise keep the heap grown by big hostile commands. Best
    effort (glibc only).
    """
    try:
        libc = ctypes.CDLL('libc.so.6')
        libc.mallopt(-3, 128 * 1024)        # M_MMAP_THRESHOLD, fixed: no adaptation
    except (OSError, AttributeError):
        pass


#: what a profile file must hold to be taken whole: the rmw defaults and the command reader
PROFILE_MARKS = ('rmw_fastrtps defaults restated', f'profile_name="{topics.INJECTOR_COMMAND}"')


def command_reader_profile(env=os.environ):
    """
    Give the command reader a history that frees each sample's buffer (set in ``env``).

    rmw_fastrtps's readers keep every history buffer at the largest sample they ever held, so
    back-to-back big commands (refused unread) would leave the injector hundreds of MB larger.
    The team's profile (config/fastdds_team.xml, :mod:`..fastdds_profile`) gives the command
    topic's reader the DYNAMIC policy and restates rmw_fastrtps's own settings for everything
    else; for the middleware to take it, RMW_FASTRTPS_USE_QOS_FROM_XML=1. Used when no profile
    file is set, or when the one set holds the same profiles (config/fastdds_network.xml does).
    Returns a note for the log when it is not applied (another profile file,
    RMW_FASTRTPS_USE_QOS_FROM_XML set otherwise, or RMW_FASTRTPS_PUBLICATION_MODE set: the
    profile would override it), else None.
    """
    keep = ('big refused commands may keep their memory in the command reader '
            f'(see config/{PROFILE_FILE})')
    if env.get('RMW_FASTRTPS_USE_QOS_FROM_XML', '1') != '1':
        return f'RMW_FASTRTPS_USE_QOS_FROM_XML is not 1: {keep}'
    if env.get('RMW_FASTRTPS_PUBLICATION_MODE'):
        return f'RMW_FASTRTPS_PUBLICATION_MODE is set, so no profile of its own: {keep}'
    path = use_team_profile(env)
    if not path:
        return f'{PROFILE_FILE} not found: {keep}'
    try:
        with open(path, encoding='utf-8', errors='replace') as fh:
            text = fh.read()
    except OSError as exc:
        return f'Fast DDS profile file {path}: {exc}'
    if not all(mark in text for mark in PROFILE_MARKS):
        return f'the Fast DDS profile file {path} has no profile for the command reader: {keep}'
    env['RMW_FASTRTPS_USE_QOS_FROM_XML'] = '1'
    return None


def main(args=None):
    """
    Entry point of the ``fault_injector`` console script.

    :param args: command-line arguments for :func:`rclpy.init` (default ``sys.argv``).
    :returns: exit status: 0 on shutdown, 2 on a bad ``scenario`` parameter.
    """
    _bound_heap()
    note = command_reader_profile()
    if note:
        print(f'[fault_injector] note: {note}', file=sys.stderr, flush=True)
    return run_node(FaultInjector, args)


if __name__ == '__main__':
    sys.exit(main())
