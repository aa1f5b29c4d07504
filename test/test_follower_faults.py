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

"""A follower's 'fault estimate' status: changes logged once, the current value every second."""
import numpy as np
from resilient_mas_ros.nodes.follower_faults import FaultEstimateStatus


class _Diag:
    def __init__(self):
        self.calls = []

    def set(self, level, name, message, **values):  # noqa: A003 - the Diagnostics API
        self.calls.append((level, name, message, values))


class _Logger:
    def __init__(self):
        self.lines = []

    def warning(self, text):
        self.lines.append(('warn', text))

    def info(self, text):
        self.lines.append(('info', text))


class _Node:
    def __init__(self):
        self.diag, self.logger = _Diag(), _Logger()

    def get_logger(self):
        return self.logger


def test_the_status_keeps_its_crossing_message_and_carries_the_current_norm():
    node = _Node()
    st = FaultEstimateStatus(node, 1, 3.0)
    st.announce(node.diag)
    assert node.diag.calls[-1][:2] == ('ok', 'fault estimate')
    norms = np.concatenate([np.linspace(0, 3.5, 36), np.linspace(3.6, 5.6, 21), [5.6] * 15])
    for k, n in enumerate(norms):   # a sample every 0.1 s
        st.update(10 * k, 0.1 * k, {'delta_s_hat': np.array([n, 0.0])})
    levels = [c[0] for c in node.diag.calls[1:]]
    assert levels.count('warn') == len(levels) - levels.index('warn')   # WARN from the crossing
    crossing = node.diag.calls[1:][levels.index('warn')]
    assert crossing[2].startswith('large fault estimate: |delta_s_hat| = 3.100')
    last = node.diag.calls[-1]
    assert last[2] == node.logger.lines[-1][1].split(': ', 1)[1]   # the last one logged
    assert last[2].startswith('large fault estimate: |delta_s_hat| = 4.700')   # grown 1.5x
    assert float(last[3]['norm']) == 4.7
    assert float(last[3]['current_norm']) > 5.0          # the values: the estimate now
    t_sets = [c[3]['current_step'] / 100 for c in node.diag.calls[1:]]
    assert all(b - a <= 1.0 + 1e-9 for a, b in zip(t_sets, t_sets[1:]))   # refreshed each 1 s
    assert len(t_sets) <= 10
    assert [lvl for lvl, _ in node.logger.lines] == ['warn', 'warn']   # 3.1, then >= 4.65
