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
The injector's book of faults in force, and its run clock (no ROS here).

:class:`FaultBook` holds, per follower and channel, the faults in force as JSON-ready specs: the
scenario's schedule, then every validated command (:mod:`.fault_commands`) applied to it.

Fault sets
----------
:meth:`FaultBook.fault_set` gives, per follower::

    {"agent": 2, "seq": 3, "faults": {"sensor": [spec, ...], "actuator": [spec, ...]}}

where each ``spec`` is :meth:`resilient_mas_ros.core.faults.Fault.to_dict` (accepted again by
:func:`~resilient_mas_ros.core.faults.make_fault`) and ``seq`` counts the changes of that
follower's set (0 = the scenario's scheduled faults).

:class:`RunClock` is the injector's scenario time, from the start signal and the leader's
stamps.
"""
from __future__ import annotations

import copy
import math
from typing import Any, Dict, Iterable, List, Optional, Tuple, Union

from .fault_commands import ClearCommand, ListCommand, ONSET_TOLERANCE, SetCommand
from .faults import CHANNELS, replace_or_add


def _end(spec: dict) -> float:
    """End time (s) of a fault spec; inf when it lasts forever."""
    d = spec.get('duration')
    return math.inf if d is None else spec['onset'] + d


def _fault_words(f: dict) -> str:
    until = 'forever' if f.get('duration') is None else f"for {f['duration']:g} s"
    return f"{f['profile']} on components {f['components']} from t = {f['onset']:g} s, {until}"


class FaultBook:
    """
    The faults in force, per follower and channel, as JSON-ready spec dicts.

    Parameters
    ----------
    num_followers : int
        N; agents are 1..N.
    scheduled : iterable of FaultEntry, optional
        The scenario's scheduled faults (``Scenario.faults``), in file order.

    """

    def __init__(self, num_followers: int, scheduled: Iterable[Any] = ()) -> None:
        if isinstance(num_followers, bool) or not isinstance(num_followers, int) \
                or num_followers < 1:
            raise ValueError(f'num_followers must be a positive integer, got {num_followers!r}')
        self.num_followers = num_followers
        self._faults: Dict[Tuple[int, str], List[dict]] = {
            (a, ch): [] for a in self.agents for ch in CHANNELS}
        self._seq = dict.fromkeys(self.agents, 0)
        self.last_replaced: List[str] = []   # what the last ``set`` replaced, said in words
        for e in scheduled:
            if (e.agent, e.channel) not in self._faults:
                raise ValueError(f'scheduled fault for agent {e.agent} channel {e.channel!r} '
                                 f'outside 1..{num_followers} / {CHANNELS}')
            self._put(e.agent, e.channel, e.spec)

    @classmethod
    def from_scenario(cls, scenario: Any) -> 'FaultBook':
        """Book seeded with a :class:`~resilient_mas_ros.core.scenario.Scenario`'s faults."""
        return cls(scenario.num_followers, scenario.faults)

    @property
    def agents(self) -> List[int]:
        """Follower ids, 1..N."""
        return list(range(1, self.num_followers + 1))

    def _put(self, agent, channel, spec):
        # Specs may be shared between agents (scenario entries with agents: all): copy.
        spec = copy.deepcopy(spec)
        key = (agent, channel)
        self._faults[key] = replace_or_add(self._faults[key], spec, lambda s: s['components'])

    def _schedule(self, agent: int, channel: str, spec: dict, now: float) -> None:
        """Schedule a live ``set``: the fault it replaces stays until the new onset, then ends."""
        spec = copy.deepcopy(spec)
        comps, onset = set(spec['components']), spec['onset']
        kept, said = [], []
        for f in self._faults[(agent, channel)]:
            if _end(f) <= now + ONSET_TOLERANCE:
                continue                  # over: forget it
            if set(f['components']) == comps:
                if f['onset'] >= onset - ONSET_TOLERANCE:
                    said.append(f'{_fault_words(f)} (dropped)')
                    continue              # not begun before the new one: replaced
                if _end(f) > onset:
                    if onset <= now + ONSET_TOLERANCE:
                        said.append(f'{_fault_words(f)} (ended now)')
                        continue          # the new one starts now: replaced
                    said.append(f'{_fault_words(f)} (ends at t = {onset:g} s)')
                    f = dict(f, duration=onset - f['onset'])   # ends at the new onset
            kept.append(f)
        kept.append(spec)
        self._faults[(agent, channel)] = kept
        self.last_replaced = said

    def apply(self, command: Union['SetCommand', 'ClearCommand', 'ListCommand'],
              now: float = 0.0) -> List[int]:
        """
        Apply a parsed command at scenario time ``now``.

        Returns the sorted ids of the agents whose set changed.

        A ``set`` replaces the fault on the same components from its onset on (a future
        onset leaves the present fault in force until then); faults that are over by ``now``
        are dropped from the set. Every addressed agent counts as changed (its ``seq``
        increases) even when a ``clear`` had nothing to remove, so a client always sees its
        command answered on the faults topic. ``list`` changes nothing (returns []).
        """
        if isinstance(command, SetCommand):
            self._schedule(command.agent, command.channel, command.spec, float(now))
            agents = [command.agent]
        elif isinstance(command, ClearCommand):
            agents = self.agents if command.agent == 'all' else [int(command.agent)]
            channels = CHANNELS if command.channel is None else (command.channel,)
            for a in agents:
                for ch in channels:
                    self._faults[(a, ch)] = []
        elif isinstance(command, ListCommand):
            return []
        else:
            raise TypeError(f'not a fault command: {command!r}')
        for a in agents:
            self._seq[a] += 1
        return agents

    def schedule(self, now: float) -> Dict[int, dict]:
        """
        Per agent and channel, the faults in force at ``now`` and those scheduled later.

        Returns ``{agent: {'seq': int, 'in_force': {channel: [spec]},
        'scheduled': {channel: [spec]}}}`` (faults already over are left out).
        """
        out = {}
        for a in self.agents:
            in_force: Dict[str, List[dict]] = {}
            scheduled: Dict[str, List[dict]] = {}
            for ch in CHANNELS:
                specs = self.faults(a, ch)
                in_force[ch] = [f for f in specs if f['onset'] <= now + ONSET_TOLERANCE < _end(f)]
                scheduled[ch] = [f for f in specs if f['onset'] > now + ONSET_TOLERANCE]
            out[a] = {'seq': self._seq[a], 'in_force': in_force, 'scheduled': scheduled}
        return out

    def faults(self, agent: int, channel: str) -> List[dict]:
        """Copy of the fault specs in force on one agent's channel, in insertion order."""
        return copy.deepcopy(self._faults[(agent, channel)])

    def seq(self, agent: int) -> int:
        """Return number of changes of ``agent``'s fault set so far (0 = scheduled faults only)."""
        return self._seq[agent]

    def fault_set(self, agent: int) -> dict:
        """JSON-ready fault set message of one follower (see the module doc)."""
        if agent not in self._seq:
            raise KeyError(f'no follower {agent!r}; followers are 1..{self.num_followers}')
        return {'agent': agent, 'seq': self._seq[agent],
                'faults': {ch: self.faults(agent, ch) for ch in CHANNELS}}


class RunClock:
    """
    Scenario time as the injector sees it, from the start signal and the leader's stamps.

    ``now = (latest leader stamp - start_ns) / 1e9``, 0.0 before the run starts (no start
    signal, or no leader sample of this run yet). Stamps are integer nanoseconds. A start
    signal with a new ``start_ns`` (a new run) forgets the previous run's stamps.
    """

    def __init__(self) -> None:
        self.start_ns: Optional[int] = None
        self.dt_ns: Optional[int] = None
        self._stamp_ns: Optional[int] = None

    def on_start(self, obj: Dict[str, Any]) -> None:
        """
        Take a start signal, as :func:`.coordination.validate_start` returns it.

        Its integer ``start_ns`` and ``dt_ns`` are what the clock uses.

        Raises
        ------
        ValueError
            When it has no such integers.

        """
        if not isinstance(obj, dict):
            raise ValueError(f'start signal must be a JSON object, got {type(obj).__name__}')
        for k in ('start_ns', 'dt_ns'):
            v = obj.get(k)
            if isinstance(v, bool) or not isinstance(v, int):
                raise ValueError(f'start signal needs integer {k!r}, got {v!r}')
        if obj['dt_ns'] <= 0:
            raise ValueError(f"start signal dt_ns must be > 0, got {obj['dt_ns']}")
        if obj['start_ns'] != self.start_ns:
            self._stamp_ns = None
        self.start_ns, self.dt_ns = obj['start_ns'], obj['dt_ns']

    def on_leader_stamp(self, stamp_ns: int) -> None:
        """Take the stamp (integer ns) of the latest leader state sample."""
        self._stamp_ns = int(stamp_ns)

    def now(self) -> float:
        """Scenario time in s (0.0 before the run starts)."""
        if self.start_ns is None or self._stamp_ns is None or self._stamp_ns < self.start_ns:
            return 0.0
        return (self._stamp_ns - self.start_ns) / 1e9
