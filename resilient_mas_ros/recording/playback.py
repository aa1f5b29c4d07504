"""Replay logic without ROS: topic selection, remapping, timing and the run's clock.

A recording is played in file order (the recorder's receive order). Message ``m`` is due at
wall time ``w0 + (m.log_time - t0) / rate`` where ``t0`` = first log time of the recording +
``start_offset``; messages before ``t0`` are skipped. The clock of the replay is the playback
position ``t0 + (w - w0) * rate`` in recorded time [ns], or in scenario time (``position -
start_ns``, clamped at 0) when the recording holds the run's start signal
(``/mas/start``, JSON ``{"start_ns": ...}``).
"""
import json
import re

from .mcap_io import cdr_string

START_TOPIC = '/mas/start'   # = topics.START; repeated here to keep this module ROS-free


class PlaybackError(ValueError):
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
    """Topics to play: those that fully match ``include`` ('' = all) and not ``exclude``.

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
    """``start_ns`` of the run from recorded ``/mas/start`` messages, or None.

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
    """Maps recorded log times to wall times of one pass over the recording.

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
        """True if a message is before the start offset."""
        return log_time < self.t0

    def due(self, log_time):
        """Seconds after the pass began at which a message is due."""
        return (log_time - self.t0) * 1e-9 / self.rate

    def position(self, elapsed):
        """Recorded time [ns] reached ``elapsed`` wall seconds into the pass."""
        return self.t0 + int(elapsed * self.rate * 1e9)

    def clock(self, elapsed):
        """The replay's clock [ns]: scenario time if the run start is known, else recorded."""
        pos = self.position(elapsed)
        if self.run_start_ns is None:
            return pos
        return max(0, pos - self.run_start_ns)
