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
Replay logic without ROS: topic selection, remapping, timing and the run's clock.

A recording is played in file order (the recorder's receive order). Message ``m`` is due at
wall time ``w0 + (m.log_time - t0) / rate`` where ``t0`` = first log time of the recording +
``start_offset``; messages before ``t0`` are skipped. The clock of the replay is the playback
position ``t0 + (w - w0) * rate`` in recorded time [ns], or in scenario time (``position -
start_ns``, clamped at 0) when the recording holds the run's start signal
(``/mas/start``, JSON ``{"start_ns": ...}``).
"""
import json
import re

from .cdr import cdr_string
from .. import topics
from ..core.errors import ResilientMasError

START_TOPIC = topics.START


class PlaybackError(ResilientMasError, ValueError):
    """Options that cannot be played (bad regex, rate <= 0, no topic left)."""


def compile_regex(pattern, what):
    """``re`` pattern or None for ''; PlaybackError naming the option if malformed."""
    if not pattern:
        return None
    try:
        return re.compile(pattern)
    except re.error as exc:
        raise PlaybackError(f'{what}: bad regular expression {pattern!r}: {exc}') from None


def select_topics(topics, include='', exclude=''):
    """
    Topics to play: those that fully match ``include`` ('' = all) and not ``exclude``.

    Parameters
    ----------
    topics : iterable of str
        Recorded topic names.
    include, exclude : str
        Regular expressions, full match (as rosbag2's ``--regex`` / ``--exclude-regex``).

    """
    inc = compile_regex(include, '--topics')
    exc = compile_regex(exclude, '--exclude')
    return sorted(t for t in topics
                  if (inc is None or inc.fullmatch(t)) and not (exc and exc.fullmatch(t)))


def remap(topic, prefix):
    """``prefix + topic`` (``/replay`` + ``/js`` = ``/replay/js``); ``topic`` if no prefix."""
    prefix = prefix.strip()
    if not prefix or prefix == '/':
        return topic
    return '/' + prefix.strip('/') + topic


def run_start_ns(messages):
    """
    ``start_ns`` of the run from recorded ``/mas/start`` messages, or None.

    Parameters
    ----------
    messages : iterable of RecordedMessage
        E.g. ``reader.messages(topics={START_TOPIC})``; the first decodable one wins.

    """
    for msg in messages:
        if msg.topic != START_TOPIC:
            continue
        try:
            return int(json.loads(cdr_string(msg.data))['start_ns'])
        except (ValueError, KeyError, TypeError):
            continue
    return None


class Timeline:
    """
    Maps recorded log times to wall times of one pass over the recording.

    Parameters
    ----------
    first_ns : int
        First log time of the recording [ns].
    start_offset : float
        Seconds after ``first_ns`` where playback starts (>= 0).
    rate : float
        Playback speed factor (> 0; 2 = twice as fast).
    run_start_ns : int or None
        The run's ``start_ns``: the clock then counts scenario time from it.

    """

    def __init__(self, first_ns, start_offset=0.0, rate=1.0, run_start_ns=None):
        if not rate > 0:
            raise PlaybackError(f'--rate must be > 0, got {rate}')
        if start_offset < 0:
            raise PlaybackError(f'--start-offset must be >= 0, got {start_offset}')
        self.t0 = int(first_ns) + int(round(start_offset * 1e9))
        self.rate = float(rate)
        self.run_start_ns = run_start_ns

    def skip(self, log_time):
        """Return True if a message is before the start offset."""
        return log_time < self.t0

    def due(self, log_time):
        """Seconds after the pass began at which a message is due."""
        return (log_time - self.t0) * 1e-9 / self.rate

    def position(self, elapsed):
        """Return the recorded time [ns] reached ``elapsed`` wall seconds into the pass."""
        return self.t0 + int(elapsed * self.rate * 1e9)

    def clock(self, elapsed):
        """
        Return the replay's clock [ns].

        Scenario time if the run start is known, else recorded.
        """
        pos = self.position(elapsed)
        if self.run_start_ns is None:
            return pos
        return max(0, pos - self.run_start_ns)


def add_replay_arguments(parser):
    """Options of ``replay`` (shared by ``resilient-mas replay`` and the ``replay`` script)."""
    parser.add_argument('file', metavar='FILE.mcap', help='recording to play')
    parser.add_argument('--rate', type=float, default=1.0,
                        help='speed factor (2 = twice as fast; default 1)')
    parser.add_argument('--start-offset', type=float, default=0.0, metavar='SECONDS',
                        help='start this many seconds after the first recorded message')
    parser.add_argument('--loop', action='store_true', help='play again and again')
    parser.add_argument('--topics', default='', metavar='REGEX',
                        help='play only topics that fully match (default: all)')
    parser.add_argument('--exclude', default='', metavar='REGEX',
                        help='do not play topics that fully match')
    parser.add_argument('--prefix', default='', metavar='NS',
                        help='publish /t as NS/t (e.g. /replay), next to a live system')
    parser.add_argument('--clock', type=float, nargs='?', const=40.0, default=0.0,
                        metavar='HZ', help='publish /clock (rosgraph_msgs/Clock) at HZ '
                        '(default 40 if given): scenario time if the recording holds the '
                        'run start (/mas/start), else recorded time')
    parser.add_argument('--delay', type=float, default=1.0, metavar='SECONDS',
                        help='wait after creating the publishers, for discovery (default 1)')
    parser.add_argument('--wait-subscribers', type=int, default=0, metavar='N',
                        help='before playing, wait until every publisher has N subscribers')
    parser.add_argument('--wait-timeout', type=float, default=20.0, metavar='SECONDS',
                        help='give up waiting for subscribers after this long (error)')
    parser.add_argument('--depth', type=int, default=10000,
                        help='publisher history depth (default 10000)')
