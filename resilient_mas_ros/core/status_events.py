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
