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
Live fault-injection commands (no ROS here).

The fault injector receives JSON commands (``std_msgs/String``, so they work from
``ros2 topic pub``), validates them with :func:`parse_command` and applies them to a
:class:`~resilient_mas_ros.core.fault_book.FaultBook`, which yields the per-follower fault
sets the followers subscribe to.

Commands
--------
``set`` adds a fault on one agent's channel, or replaces the fault on the same component set::

    {"command": "set", "agent": 2, "channel": "sensor", "profile": "bias", "value": 0.5,
     "components": ["y1"], "onset": 12.0, "duration": 3.0}

``components`` takes 0-based indices, component names (``plant.state_names`` for the sensor
channel, ``plant.input_names`` for the actuator channel), a mix, one index/name, or ``"all"``
(the default). ``onset`` (scenario seconds) defaults to *now*; an onset in the past is
rejected. ``onset_in`` instead gives it in seconds from the injector's now (a command that
travels a while is then never late). ``duration`` (s) is optional (forever). The other keys
are the profile's parameters, see :data:`resilient_mas_ros.core.fault_profiles.PROFILES`.

``clear`` removes faults::

    {"command": "clear", "agent": 2, "channel": "sensor"}

``agent`` is an id or ``"all"`` (default); ``channel`` is ``"sensor"``, ``"actuator"`` or
``"all"`` (default: both).

``list`` asks for the injector's schedule (``{"command": "list"}``): its event carries, per
agent and channel, the faults in force and the faults scheduled for later.

A ``set`` with a future ``onset`` takes effect at its onset: until then the fault it replaces
(same agent, channel and components) stays in force; that fault then ends at the new onset.

Every command may carry ``"id"``: a client-chosen string echoed in the injector's event, so a
client can find the answer to its own command among other clients' events.

Bounded input
-------------
A command longer than :data:`MAX_COMMAND_BYTES` (UTF-8) is rejected before it is parsed, JSON
nesting deeper than :data:`MAX_NESTING` is rejected before it is parsed, and every number must
be finite. With a shared key (:mod:`resilient_mas_ros.core.fault_auth`) every command must be
signed; the ``auth`` block is checked and removed before the command itself is read.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass
from itertools import accumulate
import json
import math
import re
from typing import Any, Optional, TYPE_CHECKING, Union

from .errors import ResilientMasError
from .fault_auth import AUTH_KEY, AuthError
from .fault_profiles import FaultSpecError
from .faults import CHANNELS, make_fault, resolve_components

if TYPE_CHECKING:   # annotations only (importing them here would make cycles)
    from .fault_auth import CommandVerifier
    from .plant import Plant

COMMANDS = ('set', 'clear', 'list')
ONSET_TOLERANCE = 1e-9
"""An explicit onset earlier than ``now - ONSET_TOLERANCE`` (s) is rejected as in the past."""
MAX_COMMAND_BYTES = 65536
"""Longest command accepted (bytes of UTF-8, 64 KiB); a fault command is a few hundred."""
MAX_NESTING = 16
"""Deepest JSON nesting accepted (a fault command needs 3)."""
MAX_ID_CHARS = 200

_SET_KEYS = ('command', 'agent', 'channel', 'id')     # the rest is the fault spec
_CLEAR_KEYS = ('command', 'agent', 'channel', 'id')
_LIST_KEYS = ('command', 'id')
_STRINGS = re.compile(r'"(?:[^"\\]|\\.)*"')


class CommandError(ResilientMasError, ValueError):
    """A fault command is malformed or inconsistent; the message is the reason, for a human."""


class UnauthorizedCommand(CommandError):
    """A command refused by the signature check (unsigned, bad signature, stale, replayed)."""


@dataclass(frozen=True)
class SetCommand:
    """
    A validated ``set`` command.

    Attributes
    ----------
    agent : int
        Follower id, 1..N.
    channel : str
        ``'sensor'`` or ``'actuator'``.
    spec : dict
        The fault as :meth:`Fault.to_dict` gives it (components as 0-based indices, onset
        resolved to an absolute scenario time in s).
    id : str or None
        The client's correlation id.

    """

    agent: int
    channel: str
    spec: dict
    id: Optional[str] = None  # the command's JSON key 'id'  # noqa: A003

    def to_dict(self) -> dict:
        """Return the normalized command as a JSON-ready dict (what the events report)."""
        d = {'command': 'set', 'agent': self.agent, 'channel': self.channel}
        d.update(copy.deepcopy(self.spec))
        if self.id is not None:
            d['id'] = self.id
        return d

    def summary(self) -> str:
        """One line for logs and event reasons."""
        s = self.spec
        until = '' if s['duration'] is None else f" for {s['duration']:g} s"
        return (f"set {s['profile']} on agent {self.agent} {self.channel} components "
                f"{s['components']} from t = {s['onset']:g} s{until}")


@dataclass(frozen=True)
class ClearCommand:
    """
    A validated ``clear`` command.

    Attributes
    ----------
    agent : int or str
        Follower id 1..N, or ``'all'``.
    channel : str or None
        ``'sensor'``, ``'actuator'``, or None for both.
    id : str or None
        The client's correlation id.

    """

    agent: Union[int, str] = 'all'
    channel: Optional[str] = None
    id: Optional[str] = None  # the command's JSON key 'id'  # noqa: A003

    def to_dict(self) -> dict:
        """Return the normalized command as a JSON-ready dict (what the events report)."""
        d = {'command': 'clear', 'agent': self.agent,
             'channel': 'all' if self.channel is None else self.channel}
        if self.id is not None:
            d['id'] = self.id
        return d

    def summary(self) -> str:
        """One line for logs and event reasons."""
        who = 'every agent' if self.agent == 'all' else f'agent {self.agent}'
        what = 'sensor and actuator' if self.channel is None else self.channel
        return f'clear {what} faults of {who}'


@dataclass(frozen=True)
class ListCommand:
    """A validated ``list`` command (the injector answers with its schedule)."""

    id: Optional[str] = None  # the command's JSON key 'id'  # noqa: A003

    def to_dict(self) -> dict:
        """Return the normalized command as a JSON-ready dict."""
        d = {'command': 'list'}
        if self.id is not None:
            d['id'] = self.id
        return d

    def summary(self) -> str:
        """One line for logs and event reasons."""
        return 'list the faults in force and scheduled'


def nesting_depth(text: str) -> int:
    """Deepest ``[``/``{`` nesting of JSON text, brackets inside strings not counted."""
    bare = _STRINGS.sub('', text)
    steps = (1 if c in '[{' else -1 for c in bare if c in '[]{}')
    return max(accumulate(steps, initial=0))


def _reject_constant(name):
    raise CommandError(f'not valid JSON: {name} is not allowed, numbers must be finite')


def _finite_float(text):
    v = float(text)
    if not math.isfinite(v):
        raise CommandError(f'number {text} is not finite (out of the float range)')
    return v


def _bounded_int(text):
    v = int(text)
    try:
        float(v)
    except OverflowError:
        raise CommandError(f'integer {text[:20]}... is out of the float range') from None
    return v


def decode_json(text: Union[str, bytes, bytearray]) -> Any:
    """
    Parse command text strictly: no NaN/Infinity, no numbers beyond the float range.

    Parameters
    ----------
    text : str or bytes
        The ``data`` field of the command message.

    Returns
    -------
    object
        The decoded JSON value.

    Raises
    ------
    CommandError
        With a reason naming what is wrong (empty, too long, syntax position, ...).

    """
    if isinstance(text, (bytes, bytearray, memoryview)):
        if len(text) > MAX_COMMAND_BYTES:
            raise CommandError(f'command too long ({len(text)} bytes, at most '
                               f'{MAX_COMMAND_BYTES})')
        try:
            text = bytes(text).decode('utf-8')
        except UnicodeDecodeError:
            raise CommandError('command is not UTF-8 text') from None
    if not isinstance(text, str):
        raise CommandError(f'command must be JSON text, got {type(text).__name__}')
    if len(text) > MAX_COMMAND_BYTES or len(text.encode('utf-8', 'surrogatepass')) > \
            MAX_COMMAND_BYTES:
        raise CommandError(f'command too long ({len(text.encode("utf-8", "surrogatepass"))} '
                           f'bytes, at most {MAX_COMMAND_BYTES})')
    if not text.strip():
        raise CommandError('empty command: expected a JSON object such as '
                           '{"command": "clear", "agent": "all"}')
    depth = nesting_depth(text)
    if depth > MAX_NESTING:
        raise CommandError(f'JSON nested {depth} deep, at most {MAX_NESTING}')
    try:
        return json.loads(text, parse_constant=_reject_constant, parse_float=_finite_float,
                          parse_int=_bounded_int)
    except CommandError:
        raise
    except json.JSONDecodeError as exc:
        raise CommandError(f'not valid JSON: {exc.msg} at line {exc.lineno} column '
                           f'{exc.colno}') from None
    except (ValueError, RecursionError) as exc:
        raise CommandError(f'not valid JSON: {exc}') from None


def _command_id(obj):
    v = obj.get('id')
    if v is None:
        return None
    if not isinstance(v, str) or not v or len(v) > MAX_ID_CHARS:
        raise CommandError(f'id must be a non-empty string of at most {MAX_ID_CHARS} '
                           f'characters, got {v!r}')
    return v


def _agent(v, num_followers, allow_all):
    if allow_all and v == 'all':
        return 'all'
    if isinstance(v, bool) or not isinstance(v, int):
        extra = " or 'all'" if allow_all else ''
        raise CommandError(f'agent must be an integer follower id 1..{num_followers}{extra}, '
                           f'got {v!r}')
    if not 1 <= v <= num_followers:
        raise CommandError(f'agent {v} out of range: followers are 1..{num_followers}')
    return v


def _channel(v, allow_all):
    if allow_all and v == 'all':
        return None
    if v not in CHANNELS:
        extra = " or 'all'" if allow_all else ''
        raise CommandError(f'channel must be one of {list(CHANNELS)}{extra}, got {v!r}')
    return v


def _parse_set(obj, plant, num_followers, now, value_limit=None):
    if 'agent' not in obj:
        raise CommandError("set needs 'agent'")
    agent = _agent(obj['agent'], num_followers, allow_all=False)
    if 'channel' not in obj:
        raise CommandError("set needs 'channel'")
    channel = _channel(obj['channel'], allow_all=False)
    names, dim = ((plant.state_names, plant.n) if channel == 'sensor'
                  else (plant.input_names, plant.m))
    spec = {k: v for k, v in obj.items() if k not in _SET_KEYS}
    if 'components' in spec:
        try:
            spec['components'] = resolve_components(spec['components'], names)
        except FaultSpecError as exc:
            raise CommandError(str(exc)) from None
    if 'onset_in' in spec:   # relative to the injector's now: never in the past when it arrives
        delay = spec.pop('onset_in')
        if isinstance(delay, bool) or not isinstance(delay, (int, float)) or not delay >= 0:
            raise CommandError(f'onset_in must be a number of seconds >= 0, got {delay!r}')
        if 'onset' in spec:
            raise CommandError('give onset (scenario time) or onset_in (seconds from now), '
                               'not both')
        spec['onset'] = float(now) + float(delay)
    if 'onset' in spec:
        onset = spec['onset']
        if isinstance(onset, bool) or not isinstance(onset, (int, float)):
            raise CommandError(f'onset must be a number of scenario seconds, got {onset!r}')
        if onset < now - ONSET_TOLERANCE:
            raise CommandError(f'onset {onset:g} s is in the past (scenario time now is '
                               f'{now:.6g} s); omit onset to start now')
    else:
        spec['onset'] = float(now)
    try:
        fault = make_fault(spec, dim, value_limit=value_limit)
    except FaultSpecError as exc:
        raise CommandError(str(exc)) from None
    return SetCommand(agent, channel, fault.to_dict(), _command_id(obj))


def _parse_clear(obj, num_followers):
    extra = sorted(set(obj) - set(_CLEAR_KEYS))
    if extra:
        raise CommandError(f'unknown key(s) {extra} for clear; allowed: {sorted(_CLEAR_KEYS)}')
    agent = _agent(obj.get('agent', 'all'), num_followers, allow_all=True)
    channel = _channel(obj.get('channel', 'all'), allow_all=True)
    return ClearCommand(agent, channel, _command_id(obj))


def _parse_list(obj: dict) -> 'ListCommand':
    extra = sorted(set(obj) - set(_LIST_KEYS))
    if extra:
        raise CommandError(f'unknown key(s) {extra} for list; allowed: {sorted(_LIST_KEYS)}')
    return ListCommand(_command_id(obj))


def parse_command(text: Union[str, bytes], plant: Plant, num_followers: int, now: float,
                  verifier: Optional['CommandVerifier'] = None,
                  value_limit: Optional[float] = None
                  ) -> Union['SetCommand', 'ClearCommand', 'ListCommand']:
    """
    Validate one fault command.

    Parameters
    ----------
    text : str
        JSON command, see the module doc.
    plant : resilient_mas_ros.core.plant.Plant
        Gives the channel dimensions (n for sensor, m for actuator) and component names.
    num_followers : int
        N; agent ids are 1..N.
    now : float
        Current scenario time (s): the default onset, and the bound for explicit onsets.
    verifier : resilient_mas_ros.core.fault_auth.CommandVerifier, optional
        With a shared key: the command must be signed (checked before anything else is
        read). Without one an ``auth`` block is ignored.
    value_limit : float, optional
        Bound on the magnitude of fault parameters (the scenario's ``limits.fault_value``;
        default :data:`~resilient_mas_ros.core.fault_profiles.FAULT_VALUE_LIMIT`).

    Returns
    -------
    SetCommand, ClearCommand or ListCommand

    Raises
    ------
    CommandError
        With a human-readable reason.

    """
    obj = decode_json(text)
    if not isinstance(obj, dict):
        raise CommandError(f'command must be a JSON object, got a JSON {_json_type(obj)}')
    if verifier is not None:
        try:
            obj = verifier.verify(obj)
        except AuthError as exc:
            raise UnauthorizedCommand(str(exc)) from None
    else:
        obj = {k: v for k, v in obj.items() if k != AUTH_KEY}
    if 'command' not in obj:
        raise CommandError(f"missing 'command': must be one of {list(COMMANDS)}")
    name = obj['command']
    if name not in COMMANDS:
        raise CommandError(f'unknown command {name!r}: must be one of {list(COMMANDS)}')
    if name == 'set':
        return _parse_set(obj, plant, num_followers, float(now), value_limit)
    if name == 'list':
        return _parse_list(obj)
    return _parse_clear(obj, num_followers)


def command_id(text: Union[str, bytes]) -> Optional[str]:
    """Return the ``id`` of a command text if it has a valid one, else None (never raises)."""
    try:
        obj = decode_json(text)
        return _command_id(obj) if isinstance(obj, dict) else None
    except CommandError:
        return None


def _json_type(v):
    if isinstance(v, list):
        return 'array'
    if isinstance(v, str):
        return 'string'
    if isinstance(v, bool):
        return 'boolean'
    if v is None:
        return 'null'
    return 'number'
