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
Where a follower keeps its plant state and its published protocol state.

Where a follower keeps its plant (the robot) state, and the protocol state it published, so that a
controller crash resets neither.

On a real team the plant is physical: a controller that dies leaves the robot where it is,
still moving. Here the plant's simulation lives in the follower process, so the follower writes
the state of each realtime step to a small file (JSON, floats written exactly, replaced
atomically) right after it published that step's samples, with the protocol state of that step
(for Theorems 2-4 exactly the x_hat it shared and the estimates it published): the file only
ever holds a published state (the last one, or, killed between the two, the one before). A
restarted follower of the same run reads it once the process it replaces has stopped publishing
(:mod:`.takeover`), advances the plant open-loop over the outage
(:func:`..core.resilience.advance_open_loop`) and restarts its protocol from those last
published estimates.
"""
import json
import os
from pathlib import Path


class PlantStore:
    """
    The last published state of one follower: ``{"start_ns", "k", "x", "z"}``.

    :param path: the file ('' = none: nothing is kept).
    """

    def __init__(self, path):
        self.path = Path(path) if path else None
        self._tmp = self.path.with_name(self.path.name + '.tmp') if self.path else None

    def save(self, start_ns, k, x, z):
        """
        Keep plant state ``x`` and protocol state ``z`` at step ``k``.

        Keep plant state ``x`` (n,) and protocol state ``z`` at step ``k`` of the run started at
        ``start_ns``.
        """
        if self.path is None:
            return
        self._tmp.write_text(json.dumps({'start_ns': int(start_ns), 'k': int(k),
                                         'x': [float(v) for v in x],
                                         'z': [float(v) for v in z]}))
        os.replace(self._tmp, self.path)

    def load(self, start_ns):
        """
        Return ``(k, x, z)`` saved for the run started at ``start_ns``, or None.

        ``(k, x, z)`` saved for the run started at ``start_ns``, or None (no file, another run, or
        unreadable).
        """
        if self.path is None or not self.path.is_file():
            return None
        try:
            d = json.loads(self.path.read_text())
            if int(d['start_ns']) != int(start_ns):
                return None
            return int(d['k']), [float(v) for v in d['x']], [float(v) for v in d['z']]
        except (ValueError, KeyError, TypeError):
            return None
