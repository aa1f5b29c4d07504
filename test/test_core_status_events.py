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
from resilient_mas_ros.core.status_events import StatusEvents, summarize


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


def test_summary_per_status_counts_time_not_ok_and_the_longest_stretch():
    ev = StatusEvents()
    for t, name, level in [(None, 'inj: channel', 1), (1.0, 'f2: liveness', 1),
                           (1.5, 'f2: liveness', 0), (4.0, 'f2: liveness', 2),
                           (6.5, 'f2: liveness', 0), (9.0, 'f3: liveness', 1)]:
        ev.feed(t, name, level, f'{name} {level} {t}')
    got = {s['name']: s for s in summarize(ev.events, end_s=10.0)}
    assert list(got) == ['inj: channel', 'f2: liveness', 'f3: liveness']
    f2 = got['f2: liveness']
    assert (f2['changes'], f2['not_ok'], f2['not_ok_s'], f2['longest_s'], f2['longest_from_s']) \
        == (4, 2, 3.0, 2.5, 4.0)
    assert f2['last']['t_s'] == 6.5 and f2['last']['level'] == 'OK'
    f3 = got['f3: liveness']          # never came back: counted to the end of the run
    assert (f3['not_ok_s'], f3['longest_s'], f3['longest_from_s']) == (1.0, 1.0, 9.0)
    inj = got['inj: channel']         # before the start: a change, no time
    assert (inj['changes'], inj['not_ok'], inj['not_ok_s'], inj['longest_from_s']) == \
        (1, 1, 0.0, None)
    assert summarize(ev.events)[2]['not_ok_s'] == 0.0   # no end given: open stretches not timed


def test_the_report_prints_a_flapping_status_as_one_line():
    """More than STATUS_LINES changes: one summary line; fewer: one line per change."""
    import io
    from resilient_mas_ros.recording.report_text import _print_status, STATUS_LINES
    ev = StatusEvents()
    for k in range(2 * STATUS_LINES):
        stale = k % 2 == 0
        ev.feed(float(k), 'f2: liveness', 1 if stale else 0, 'stale' if stale else 'live')
    ev.feed(3.0, 'f4: fault estimate', 1, 'large fault estimate')
    out = io.StringIO()
    _print_status({'status_events': ev.events,
                   'status_summary': summarize(ev.events, end_s=20.0)}, out)
    lines = out.getvalue().splitlines()
    assert len(lines) == 2, lines
    assert lines[0] == ('   status f2: liveness: 6 changes, 3 of them to WARN/ERROR, 3.00 s not '
                        'OK in all, longest 1.00 s from t = 0.00 s; last OK: live (each change '
                        'in report.json)'), lines[0]
    assert lines[1] == '   status WARN at t = 3.00 s: f4: fault estimate: large fault estimate'
