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
Which steps of a run carry telemetry (measured state, inputs, evaluation topics).

The control path (each follower's shared vector, the leader state) runs every step; telemetry
runs at ``telemetry_rate``, a divisor of the step rate: every ``every``-th step, plus the
last sample K so every run ends on a recorded step. The default, 100 Hz, is every step of the
100 Hz realtime mode and every 10th step of the 1 ms lockstep mode.
"""
from __future__ import annotations

import numpy as np

DEFAULT_RATE = 100.0    # Hz


def telemetry_every(step_ns: int, rate_hz: float) -> int:
    """
    Return the steps between telemetry samples for a step of ``step_ns`` and a rate in Hz.

    ``rate_hz <= 0`` or at least the step rate: every step (1). Otherwise the step rate must
    be a whole multiple of ``rate_hz``; raises ValueError (one line) when it is not.
    """
    step_rate = 1e9 / step_ns
    if rate_hz <= 0 or rate_hz >= step_rate * (1 - 1e-9):
        return 1
    ratio = step_rate / rate_hz
    every = int(round(ratio))
    if abs(ratio - every) > 1e-6 * ratio:
        divisors = [step_rate / d for d in range(1, 21)
                    if abs(step_rate / d - round(step_rate / d)) < 1e-9]
        raise ValueError(f'telemetry_rate {rate_hz:g} Hz must divide the step rate '
                         f'{step_rate:g} Hz (e.g. ' + ', '.join(f'{r:g}' for r in divisors[:5])
                         + ' Hz)')
    return every


def is_telemetry_step(k: int, every: int, K: int) -> bool:
    """Tell whether step k publishes state telemetry: k % every == 0, and the last, K."""
    return k % every == 0 or k == K


def telemetry_steps(K: int, every: int) -> np.ndarray:
    """All state-telemetry steps of a run of K steps (samples 0..K), ascending."""
    steps = np.arange(0, K + 1, every)
    return steps if steps[-1] == K else np.append(steps, K)
