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
Finite-run checks: a run whose numbers blow up is reported, never printed as an index.

A diverging closed loop (a coupling gain or weights so large that the sampled loop is unstable
at the run's step, or a fault value that overflows) ends in inf/NaN; printing its index and
exiting 0 would pass a broken run off as a result.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from .errors import ScenarioError

# Beyond this magnitude a state is treated as diverged (inf is reached a few steps later).
DIVERGED_ABS = 1e150


class RunDivergedError(ScenarioError):
    """A run's state became non-finite (or astronomically large); names step, agent, cause."""

    def __init__(self, message: str) -> None:
        super().__init__('', message)


def _first_bad(arr, step_axis):
    """(step, index tuple) of the first non-finite or huge entry along ``step_axis``."""
    finite = np.nan_to_num(arr, nan=0.0, posinf=0.0, neginf=0.0)
    bad = ~np.isfinite(arr) | (np.abs(finite) > DIVERGED_ABS)
    if not bad.any():
        return None
    steps = np.moveaxis(bad, step_axis, 0).reshape(bad.shape[step_axis], -1).any(axis=1)
    k = int(np.argmax(steps))
    where = np.argwhere(np.take(bad, k, axis=step_axis))[0]
    return k, tuple(int(w) for w in where)


def check_finite_run(result: Any, dt: float) -> None:
    """
    Raise :class:`RunDivergedError` if any state of ``result`` (a SimResult) diverged.

    :param dt: the run's step in seconds (for the time in the message).
    """
    hits = []
    for name, arr, axis, agent_axis in (('state x', result.x, 1, 0),
                                        ('measurement', result.xbar, 1, 0),
                                        ('input', result.ubar, 1, 0)):
        b = _first_bad(np.asarray(arr), axis)
        if b is not None:
            hits.append((b[0], name, b[1][agent_axis] + 1))
    b = _first_bad(np.asarray(result.x0), 0)
    if b is not None:
        hits.append((b[0], 'leader state', 0))
    idx = np.asarray(result.index)
    if not hits and not np.all(np.isfinite(idx)):
        hits.append((int(np.argmax(~np.isfinite(idx))), 'performance index', None))
    if not hits:
        return
    k, what, agent = min(hits, key=lambda h: h[0])
    who = 'the leader' if agent == 0 else ('the team' if agent is None else f'follower {agent}')
    raise RunDivergedError(
        f'the run diverged: the {what} of {who} became non-finite or larger than '
        f'{DIVERGED_ABS:g} at step {k} (t = {k * dt:.6g} s); likely cause: the sampled loop is '
        f'unstable at dt = {dt:g} s (coupling gain c or design weights too large) or a fault '
        'value too large')


__all__ = ['RunDivergedError', 'check_finite_run', 'DIVERGED_ABS']
