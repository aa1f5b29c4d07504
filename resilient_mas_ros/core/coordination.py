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
Validation of the coordination messages (start, ready, lockstep progress), free of ROS.

Anyone on the ROS domain can publish on the coordination topics, so every node checks what it
reads the way the fault injector checks commands: a message that is malformed or implausible
is rejected with a reason (the node logs and reports it and goes on), never adopted, never a
crash. What is plausible is fixed by the reader's own scenario and parameters (the expected
step, step count, mode, number of followers), never by the sender's word.
"""
from __future__ import annotations

from dataclasses import dataclass
import json

from typing import Any, Optional

from .errors import CoordinationError

# Largest JSON text of a coordination message (a start signal is ~400 bytes).
MAX_MESSAGE_BYTES = 16 * 1024
# A start signal lies at most this far in the reader's future (the leader's start_delay is a
# few seconds; a start an hour ahead would freeze the team without a word).
MAX_START_AHEAD_NS = 120 * 10**9
# ... and never before its reader existed, by more than this (clocks of a team's hosts agree to
# milliseconds under NTP; 2 s is far more): the leader latches the start only once every
# follower and the monitor announced ready, and a start older than the node is one of a run it
# was never part of -- another run's, or a stranger's "start 25 s ago" that would make the
# followers rush through the run before the leader exists. A restarted follower resuming a run
# it saved state of is the one exception (its caller says so).
MAX_START_BEHIND_NS = 2 * 10**9


@dataclass(frozen=True)
class Expected:
    """
    What this reader's own configuration says a run looks like.

    ``protocol`` None: any protocol (the monitor and injector follow the leader's).
    ``telemetry_every`` None: any telemetry rate (else steps between telemetry samples, see
    :mod:`.telemetry`; a start signal without it means every step). ``dt_ns``, ``steps``,
    ``mode`` None: any (a reader that is not given the run's options: the fault injector).
    """

    dt_ns: Optional[int]
    steps: Optional[int]
    mode: Optional[str]
    num_followers: int
    protocol: Optional[str] = None
    telemetry_every: Optional[int] = None


def decode_object(text: str, what: str) -> dict:
    """Return the JSON object in ``text``; :class:`CoordinationError` (one line) otherwise."""
    if not isinstance(text, str):
        raise CoordinationError(f'{what}: not text')
    if len(text) > MAX_MESSAGE_BYTES:
        raise CoordinationError(f'{what}: {len(text)} bytes, more than {MAX_MESSAGE_BYTES}')
    try:
        d = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise CoordinationError(f'{what}: not JSON ({" ".join(str(exc).split())})') from None
    if not isinstance(d, dict):
        raise CoordinationError(f'{what}: not a JSON object')
    return d


def _int(d, key, what):
    v = d.get(key)
    if isinstance(v, bool) or not isinstance(v, int):
        raise CoordinationError(f'{what}: {key} must be an integer, got {v!r:.40}')
    return v


def _same(d, key, want, what):
    if d.get(key) != want:
        raise CoordinationError(f'{what}: {key} is {d.get(key)!r:.40}, this node expects '
                                f'{want!r}')


def validate_start(text: str, expected: Expected, now_ns: int,
                   not_before_ns: Optional[int] = None) -> dict:
    """
    Check a ``/mas/start`` message against the reader's own run; returns the dict.

    :param now_ns: the reader's clock now (ROS time; sim time when used), integer ns.
    :param not_before_ns: when the reader came up (same clock; None or 0: no bound): a start
        more than :data:`MAX_START_BEHIND_NS` before it is refused.
    :raises CoordinationError: malformed or implausible, with the reason.
    """
    what = 'start signal'
    d = decode_object(text, what)
    for k in ('start_ns', 'dt_ns', 'steps', 'mode', 'protocol'):
        if k not in d:
            raise CoordinationError(f'{what}: no {k}')
    start = _int(d, 'start_ns', what)
    if start <= 0:
        raise CoordinationError(f'{what}: start_ns must be > 0, got {start}')
    for key in ('dt_ns', 'steps', 'mode'):
        if getattr(expected, key) is not None:
            _same(d, key, getattr(expected, key), what)
    if 'num_followers' in d:
        _same(d, 'num_followers', expected.num_followers, what)
    if expected.telemetry_every is not None and \
            d.get('telemetry_every', 1) != expected.telemetry_every:
        raise CoordinationError(f'{what}: telemetry_every is '
                                f'{d.get("telemetry_every", 1)!r:.40}, this node expects '
                                f'{expected.telemetry_every} (start every agent with the same '
                                'telemetry_rate)')
    if expected.protocol is not None:
        _same(d, 'protocol', expected.protocol, what)
    elif not isinstance(d['protocol'], str):
        raise CoordinationError(f'{what}: protocol must be a name')
    if now_ns > 0 and start - now_ns > MAX_START_AHEAD_NS:
        raise CoordinationError(f'{what}: starts {(start - now_ns) * 1e-9:.0f} s in the future '
                                f'(at most {MAX_START_AHEAD_NS * 1e-9:.0f} s are plausible)')
    old = start_too_old(start, not_before_ns)
    if old:
        raise CoordinationError(f'{what}: {old}')
    return d


def start_too_old(start_ns: int, not_before_ns: Optional[int]) -> Optional[str]:
    """
    Say why a start at ``start_ns`` is too old for a reader up since ``not_before_ns``.

    None when it is not (or when there is no bound: ``not_before_ns`` None or 0).
    """
    if not_before_ns and start_ns < not_before_ns - MAX_START_BEHIND_NS:
        return (f'started {(not_before_ns - start_ns) * 1e-9:.1f} s before this node came up: a '
                "run it was never part of (another run's start, or a stranger's)")
    return None


def validate_ready(text: str, agent: int, expected: Expected) -> dict:
    """
    Check follower ``agent``'s ``ready`` announcement; returns the dict.

    A ready that names another agent or another step is rejected here; whether its protocol
    matches is for the reader to judge (a real mismatch is a configuration error, reported).
    """
    what = f'ready announcement of follower {agent}'
    d = decode_object(text, what)
    if 'agent' in d:
        _same(d, 'agent', agent, what)
    for k in ('protocol', 'mode', 'dt_ns', 'ready'):
        if k not in d:
            raise CoordinationError(f'{what}: no {k}')
    if not isinstance(d['ready'], bool):
        raise CoordinationError(f'{what}: ready must be true or false')
    if not isinstance(d['protocol'], str):
        raise CoordinationError(f'{what}: protocol must be a name')
    _int(d, 'dt_ns', what)
    if 'steps' in d:
        _int(d, 'steps', what)
    return d


def validate_progress(step: Any, last: int, window: int, steps: int, who: str) -> int:
    """
    Check a lockstep progress report: ``step`` done by ``who``; returns it.

    A client can neither go back nor be past the window the leader granted (it may not compute
    beyond it) nor past the run's last step; such a report is spoofed or stale.
    """
    what = f'progress of {who}'
    if isinstance(step, bool) or not isinstance(step, int):
        raise CoordinationError(f'{what}: not an integer step')
    if step < last:
        raise CoordinationError(f'{what}: step {step} is behind its earlier report {last}')
    if step > min(window, steps):
        raise CoordinationError(f'{what}: step {step} is past the granted window {window} '
                                f'(run of {steps} steps): not from a real client')
    return step


__all__ = ['Expected', 'decode_object', 'validate_start', 'start_too_old', 'validate_ready',
           'validate_progress',
           'MAX_START_AHEAD_NS', 'MAX_START_BEHIND_NS', 'MAX_MESSAGE_BYTES']
