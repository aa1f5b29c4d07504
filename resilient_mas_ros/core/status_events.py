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
Events from the /diagnostics convention: when a node's named status changes.

Every node republishes all its statuses every second (``nodes.diagnostics``); an *event* is a
status whose level or message differs from the last one seen under its name, leaving out a
status's first report when it is OK (every node starts that way: not news). The monitor turns
its live /diagnostics into events, and the report does the same from a recording, so both list
the same events with their run times. Plain data, no ROS.
"""
from typing import Dict, List, Optional, Tuple

LEVEL_NAMES = {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}
MAX_EVENTS = 1000      # kept per run (the rest are counted): memory stays bounded


class StatusEvents:
    """The changes of named statuses, in the order fed."""

    def __init__(self, max_events: int = MAX_EVENTS) -> None:
        self.last: Dict[str, Tuple[int, str]] = {}
        self.events: List[dict] = []
        self.dropped = 0
        self.max_events = int(max_events)

    def feed(self, t_s: Optional[float], name: str, level: int, message: str) -> Optional[dict]:
        """
        Return a status seen at run time ``t_s`` (None: before the start).

        Returns the event it makes (``{'t_s', 'name', 'level', 'message'}``) or None.
        """
        level = int(level)
        old = self.last.get(name)
        self.last[name] = (level, message)
        if old == (level, message) or (old is None and level == 0):
            return None
        ev = {'t_s': t_s, 'name': name, 'level': LEVEL_NAMES.get(level, str(level)),
              'message': message}
        if len(self.events) < self.max_events:
            self.events.append(ev)
        else:
            self.dropped += 1
        return ev


def summarize(events: List[dict], end_s: Optional[float] = None) -> List[dict]:
    """
    Return one summary per status name of ``events`` (as :class:`StatusEvents` makes them).

    Each: ``{'name', 'changes', 'not_ok', 'not_ok_s', 'longest_s', 'longest_from_s', 'last'}``:
    how many events, how many of them left OK (WARN, ERROR or STALE), the run time spent not OK
    (from such an event to the next OK; to ``end_s`` if it never came back, when given) and the
    longest such stretch with its start, and the last event. Events before the start
    (``t_s`` None) count as changes only. In the order the names first appear.
    """
    out: Dict[str, dict] = {}
    since: Dict[str, float] = {}

    def close(s, name, t):
        dt = t - since.pop(name)
        s['not_ok_s'] += dt
        if dt > s['longest_s']:
            s['longest_s'], s['longest_from_s'] = dt, t - dt

    for e in events:
        name, t = e['name'], e['t_s']
        s = out.setdefault(name, {'name': name, 'changes': 0, 'not_ok': 0, 'not_ok_s': 0.0,
                                  'longest_s': 0.0, 'longest_from_s': None, 'last': None})
        s['changes'] += 1
        s['last'] = e
        if e['level'] != 'OK':
            s['not_ok'] += 1
        if t is None:
            continue
        if e['level'] == 'OK':
            if name in since:
                close(s, name, t)
        elif name not in since:
            since[name] = t
    if end_s is not None:
        for name in list(since):
            close(out[name], name, max(end_s, since[name]))
    return list(out.values())
