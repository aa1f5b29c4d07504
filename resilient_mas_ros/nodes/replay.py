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
Replay node: republish a recording's topics with the original timing.

Publishes the recorded CDR bytes as they are (``Publisher.publish(bytes)``), each message at
its log-time delta from the start (divided by ``--rate``), optionally from ``--start-offset``
seconds in, in a ``--loop``, for the topics selected by ``--topics`` / ``--exclude``, under a
``--prefix`` next to a live system, and with ``--clock`` (rosgraph_msgs/Clock on ``/clock``).
Publishers offer the recorded QoS (reliability, durability) with a deep history. A truncated
recording (killed recorder) is played up to its last complete chunk, with a warning. Timing
and selection live in :mod:`resilient_mas_ros.recording.playback`.

Usage::

    replay run.mcap --prefix /replay --rate 2        # or: resilient-mas replay run.mcap ...
"""
import argparse
from collections import Counter
import signal
import sys
import time

import rclpy
from rclpy.exceptions import InvalidTopicNameException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args
from rosgraph_msgs.msg import Clock

from .exit_watch import exit_guard
from .lifecycle import CLEANUP_LIMIT, linger, LINGER_MAX, raise_stop, StopRequested
from .messages import message_class
from .. import topics
from ..core.errors import ResilientMasError
from ..fastdds_profile import use_team_profile
from ..recording import msgdef
from ..recording.mcap_io import MESSAGE_ENCODING, RecordingError, RecordingReader
from ..recording.playback import (add_replay_arguments, PlaybackError, remap, run_start_ns,
                                  select_topics, START_TOPIC, Timeline)

CLOCK_TOPIC = '/clock'
MIN_SLEEP = 0.0002   # s: shorter waits are busy enough to skip (sleep overhead is ~0.1 ms)


class ReplayError(ResilientMasError, RuntimeError):
    """Replay cannot go on (no subscribers in time, bad topic name); message says why."""


def publisher_qos(offered, depth):
    """Reliable/transient-local if every recorded publisher offered it; deep KEEP_LAST."""
    rel = all(q.reliability != 'best_effort' for q in offered)
    dur = bool(offered) and all(q.durability == 'transient_local' for q in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if rel else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if dur else DurabilityPolicy.VOLATILE)


class ReplayNode(Node):
    """
    One publisher per selected topic (and /clock); :meth:`play` does the timing.

    :param summary: the recording's RecordingSummary.
    :param selected: recorded topic names to play.
    :param args: parsed replay options.
    :param warn: callable printing a warning line.
    """

    def __init__(self, summary, selected, args, warn):
        super().__init__('replay')
        self.pubs = {}
        self.counts = Counter()   # messages published per topic (see play)
        for topic in selected:
            info = summary.topics[topic]
            try:
                cls = message_class(info.type_name)
            except (ImportError, AttributeError, msgdef.DefinitionNotFoundError):
                warn(f'not playing {topic}: type {info.type_name!r} is not installed here')
                continue
            name = remap(topic, args.prefix)
            try:
                self.pubs[topic] = self.create_publisher(
                    cls, name, publisher_qos(info.offered_qos, args.depth))
            except InvalidTopicNameException as exc:
                raise ReplayError(f'cannot publish {topic} as {name!r}: {exc}') from None
        if not self.pubs:
            raise ReplayError('none of the selected topics can be published')
        self.clock_pub = None
        self.clock_period = 0.0
        if args.clock > 0:
            self.clock_msg = Clock()
            self.clock_pub = self.create_publisher(Clock, CLOCK_TOPIC, 10)
            self.clock_period = 1.0 / args.clock

    def wait_ready(self, delay, subscribers, timeout):
        """Sleep ``delay`` s for discovery; then wait for ``subscribers`` per publisher."""
        time.sleep(max(0.0, delay))
        if subscribers <= 0:
            return
        deadline = time.monotonic() + timeout
        while True:
            missing = [p.topic_name for p in self.pubs.values()
                       if p.get_subscription_count() < subscribers]
            if not missing:
                return
            if time.monotonic() > deadline:
                raise ReplayError(f'{", ".join(missing)}: fewer than {subscribers} '
                                  f'subscriber(s) after {timeout:g} s (same ROS_DOMAIN_ID?)')
            time.sleep(0.05)

    def _publish_clock(self, ns):
        self.clock_msg.clock.sec = ns // 1_000_000_000
        self.clock_msg.clock.nanosec = ns % 1_000_000_000
        self.clock_pub.publish(self.clock_msg)

    def _wait_until(self, w0, due, timeline, next_tick):
        """Sleep until ``due`` s after ``w0``, ticking /clock meanwhile; returns next tick."""
        while True:
            elapsed = time.monotonic() - w0
            if self.clock_pub is not None and elapsed >= next_tick:
                self._publish_clock(timeline.clock(elapsed))
                next_tick = elapsed + self.clock_period
            if elapsed >= due:
                return next_tick
            target = min(due, next_tick) if self.clock_pub is not None else due
            if target - elapsed > MIN_SLEEP:
                time.sleep(target - elapsed)

    def play(self, reader, timeline, loop):
        """
        Publish the recording (again and again if ``loop``); returns counts per topic.

        The counts are also ``self.counts`` as they grow: a replay stopped by a signal says
        what it published.
        """
        counts = self.counts
        topics = set(self.pubs)
        while True:
            w0 = time.monotonic()
            next_tick = 0.0
            for msg in reader.messages(topics):
                if timeline.skip(msg.log_time):
                    continue
                next_tick = self._wait_until(w0, timeline.due(msg.log_time), timeline,
                                             next_tick)
                self.pubs[msg.topic].publish(msg.data)
                counts[msg.topic] += 1
            if not loop or not rclpy.ok():
                return counts


def run(args, prog='replay', ros_args=None):
    """
    Replay ``args.file`` with the options of :func:`add_replay_arguments`; exit status.

    Errors the user can fix print one line ``<prog>: error: ...`` and return 2.
    """
    def error(msg):
        print(f'{prog}: error: {msg}', file=sys.stderr, flush=True)
        return 2

    def warn(msg):
        print(f'{prog}: warning: {msg}', file=sys.stderr, flush=True)

    for opt, value, ok in (('--depth', args.depth, args.depth >= 1),
                           ('--delay', args.delay, args.delay >= 0),
                           ('--clock', args.clock, args.clock >= 0),
                           ('--wait-timeout', args.wait_timeout, args.wait_timeout > 0)):
        if not ok:
            return error(f'{opt} out of range: {value}')
    try:
        reader = RecordingReader(args.file)
        summary = reader.summary()
    except (FileNotFoundError, RecordingError) as exc:
        return error(exc)
    except OSError as exc:
        return error(f'{args.file}: {exc.strerror or exc}')
    if summary.problem:
        warn(summary.problem)
    if summary.message_count == 0:
        if summary.problem:
            return error(f'{args.file}: no message could be read')
        warn(f'{args.file} holds no messages: nothing to replay')
        return 0
    playable = []
    for topic, info in sorted(summary.topics.items()):
        if info.message_encoding != MESSAGE_ENCODING:
            warn(f'not playing {topic}: message encoding {info.message_encoding!r} is not cdr')
        elif topic == topics.INJECTOR_COMMAND and remap(topic, args.prefix) == topic:
            # (older recordings hold it) replayed live, old commands would drive the team
            warn(f'not playing {topic}: recorded fault commands are never re-sent to a live '
                 'injector (use --prefix to play them under another name)')
        elif info.count > 0 and not (args.clock > 0 and topic == '/clock'):
            playable.append(topic)
    try:
        selected = select_topics(playable, args.topics, args.exclude)
        start = run_start_ns(reader.messages({START_TOPIC})) if args.clock > 0 else None
        timeline = Timeline(summary.start_ns, args.start_offset, args.rate, start)
    except PlaybackError as exc:
        return error(exc)
    if not selected:
        return error(f'no recorded topic matches --topics {args.topics!r} '
                     f'--exclude {args.exclude!r} (recorded: {", ".join(playable)})')

    use_team_profile()
    rclpy.init(args=ros_args or [prog], signal_handler_options=SignalHandlerOptions.NO)
    # both stop a replay, whatever the disposition it inherited: a shell that starts it in the
    # background without job control hands it SIGINT ignored, and Python then keeps it ignored
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, raise_stop)
    node = None
    status = 0
    stopped = False
    counts = Counter()
    try:
        node = ReplayNode(summary, selected, args, warn)
        node.wait_ready(args.delay, args.wait_subscribers, args.wait_timeout)
        counts = node.play(reader, timeline, args.loop)
    except ReplayError as exc:
        status = error(exc)
    except StopRequested:   # SIGINT/SIGTERM: the normal end of a --loop replay
        status, stopped = 0, True
        if node is not None:
            counts = node.counts
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):   # on the way out: nothing cuts it short
            signal.signal(sig, signal.SIG_IGN)
        if status != 2:   # said before the teardown, which the guard below may cut short
            print(f'{prog}: published {sum(counts.values())} messages on {len(counts)} topics'
                  + (f' (clock: {"scenario" if start is not None else "recorded"} time)'
                     if args.clock > 0 else ''), flush=True)
        if node is not None:
            # a replay the user stopped waits only a moment for the last acknowledgements
            linger(node, timeout=1.0 if stopped else LINGER_MAX)
            # the middleware's teardown must not keep the process (lifecycle.run_node)
            guard = exit_guard(status, prog, CLEANUP_LIMIT)
            node.destroy_node()
        rclpy.try_shutdown()
        if node is not None:
            guard.cancel()
    return status


def main(argv=None):
    """Console script ``replay``."""
    argv = list(sys.argv if argv is None else argv)
    parser = argparse.ArgumentParser(prog='replay', description=__doc__.strip().splitlines()[0])
    add_replay_arguments(parser)
    args = parser.parse_args(remove_ros_args(argv)[1:])
    sys.exit(run(args, prog='replay', ros_args=argv))


if __name__ == '__main__':
    main()
