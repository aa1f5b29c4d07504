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

"""core.status_events: which /diagnostics statuses are events."""
from resilient_mas_ros.core.status_events import StatusEvents


def test_changes_are_events_repeats_and_first_oks_are_not():
    ev = StatusEvents()
    assert ev.feed(0.0, '/f2: liveness', 0, 'all inputs live') is None      # first OK
    assert ev.feed(1.0, '/f2: liveness', 0, 'all inputs live') is None      # repeat
    e = ev.feed(3.2, '/f2: liveness', 1, 'follower 1 stale')
    assert e == {'t_s': 3.2, 'name': '/f2: liveness', 'level': 'WARN',
                 'message': 'follower 1 stale'}
    assert ev.feed(3.4, '/f2: liveness', 1, 'follower 1 stale') is None     # republished
    assert ev.feed(8.0, '/f2: liveness', 0, 'all inputs live')['level'] == 'OK'   # recovery
    assert ev.feed(None, '/inj: fault channel', 1, 'open')['t_s'] is None  # first, not OK
    assert [e['t_s'] for e in ev.events] == [3.2, 8.0, None]


def test_the_list_is_bounded_and_counts_the_rest():
    ev = StatusEvents(max_events=3)
    for k in range(10):
        ev.feed(float(k), 'x', k % 2 + 1, f'm{k}')
    assert len(ev.events) == 3 and ev.dropped == 7
