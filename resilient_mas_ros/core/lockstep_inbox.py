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
The step data a lockstep follower waits for, per step: a pure inbox, no ROS.

In lockstep, follower i computes step k only once it holds step k's shared vector of every
in-neighbor, the leader's state x_0[k] when it is pinned, and the leader's window reaches k
(the leader bounds how far the team may run ahead of its slowest member). Samples come in any
order and ahead of need; each is kept under its step until that step is taken.
"""
from __future__ import annotations

from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np


class LockstepInbox:
    """Step data of one lockstep follower: in-neighbors' shared vectors, leader state, window."""

    def __init__(self, neighbors: Sequence[int], pinned: bool) -> None:
        self.neighbors = tuple(neighbors)
        self.pinned = bool(pinned)
        self._shared: Dict[int, Dict[int, np.ndarray]] = {j: {} for j in self.neighbors}
        self._leader: Dict[int, np.ndarray] = {}
        self.window = -1   # the last step the leader lets the team compute

    def put_shared(self, j: int, k: int, value: np.ndarray) -> None:
        """Keep in-neighbor j's shared vector of step k."""
        self._shared[j][k] = value

    def put_leader(self, k: int, value: np.ndarray) -> None:
        """Keep the leader's state of step k."""
        self._leader[k] = value

    def open_window(self, k: int) -> None:
        """Let the follower compute up to step k, as the leader says (a window never closes)."""
        self.window = max(self.window, int(k))

    def missing(self, k: int) -> List[str]:
        """Return what step k still lacks, in words (empty: it can be computed)."""
        out = [f'follower {j}' for j in self.neighbors if k not in self._shared[j]]
        if self.pinned and k not in self._leader:
            out.append('the leader')
        if k > self.window:
            out.append('the lockstep window from the leader (a slower agent holds it)')
        return out

    def take(self, k: int) -> Optional[Tuple[Dict[int, np.ndarray], Optional[np.ndarray]]]:
        """
        Return and forget step k's inputs (shared vectors by neighbor, leader state).

        None (and nothing forgotten) while step k is incomplete; the leader state is None
        for a follower that is not pinned.
        """
        if k > self.window or self.pinned and k not in self._leader or \
                any(k not in self._shared[j] for j in self.neighbors):
            return None
        shared = {j: self._shared[j].pop(k) for j in self.neighbors}
        return shared, (self._leader.pop(k) if self.pinned else None)
