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
A follower's whole run, step by step, kept only when asked for (a node's trajectory_file).

What one follower measured, estimated, applied and received at every step it computed, and in
realtime when each tick came and how many steps it did: the arrays of an .npz file that the
tests compare with the in-process simulator (same names as its histories).
"""
from __future__ import annotations

from typing import Any, Dict, List, Optional, Tuple

import numpy as np

#: the per-step series, in the order they are kept
SERIES = ('x', 'xbar', 'delta_s', 'z', 'u', 'ubar', 'delta_a', 'leader')


class TrajectoryLog:
    """The per-step series of one follower (n states) and its realtime ticks."""

    def __init__(self, n: int) -> None:
        self.n = int(n)
        self.series: Dict[str, List[np.ndarray]] = {k: [] for k in SERIES}
        self.ticks: List[Tuple[int, int]] = []   # (clock ns of a tick, steps done in it)

    def measured(self, x: np.ndarray, xbar: np.ndarray, delta_s: np.ndarray,
                 z: np.ndarray) -> None:
        """Keep a step's plant state, measurement, sensor fault and protocol state (copied)."""
        s = self.series
        s['x'].append(np.array(x, dtype=float))
        s['xbar'].append(np.array(xbar, dtype=float))
        s['delta_s'].append(np.array(delta_s, dtype=float))
        s['z'].append(np.array(z, dtype=float))

    def stepped(self, u: np.ndarray, ubar: np.ndarray, delta_a: np.ndarray,
                leader: Optional[np.ndarray]) -> None:
        """Keep a step's inputs, actuator fault and the leader state it used (NaN: none)."""
        s = self.series
        s['u'].append(np.array(u, dtype=float))
        s['ubar'].append(np.array(ubar, dtype=float))
        s['delta_a'].append(np.array(delta_a, dtype=float))
        s['leader'].append(np.full(self.n, np.nan) if leader is None else
                           np.array(leader, dtype=float))

    def tick(self, clock_ns: int, steps: int) -> None:
        """Keep a realtime tick: when it came and how many steps it did."""
        self.ticks.append((int(clock_ns), int(steps)))

    def arrays(self, k_first: int, step_ns: int) -> Dict[str, np.ndarray]:
        """Return the series as arrays, with t [s] of each measured step from k_first."""
        out = {k: np.array(v) for k, v in self.series.items()}
        out['t'] = (k_first + np.arange(len(self.series['x']))) * step_ns * 1e-9
        out['tick_ns'] = np.array([t for t, _ in self.ticks], dtype=np.int64)
        out['tick_steps'] = np.array([n for _, n in self.ticks], dtype=np.int64)
        return out

    def save(self, path: str, k_first: int, step_ns: int, **meta: Any) -> None:
        """
        Write :meth:`arrays` to ``path`` (npz) with ``k_first``, ``dt_ns`` and ``meta``.

        ``meta``: what the follower adds (its agent id, protocol, whether it completed, ...).
        """
        data: Dict[str, Any] = dict(self.arrays(k_first, step_ns), k_first=k_first,
                                    dt_ns=step_ns)
        data.update(meta)
        np.savez(path, **data)
