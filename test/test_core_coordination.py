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
Coordination messages are validated against the reader's own run.

The monitor's running statistics equal the batch ones.
"""
import json

import pytest

from resilient_mas_ros.core.coordination import (Expected, MAX_START_AHEAD_NS, MAX_START_BEHIND_NS,
                                                 validate_progress, validate_ready,
                                                 validate_start)
from resilient_mas_ros.core.errors import CoordinationError

EXP = Expected(dt_ns=10**7, steps=3000, mode='realtime', num_followers=4, protocol='theorem4')
NOW = 1_700_000_000 * 10**9
GOOD = {'start_ns': NOW + 2 * 10**9, 'dt_ns': 10**7, 'steps': 3000, 'mode': 'realtime',
        'protocol': 'theorem4', 'num_followers': 4}


def _with(**kw):
    d = dict(GOOD)
    for k, v in kw.items():
        if v is KeyError:
            d.pop(k)
        else:
            d[k] = v
    return json.dumps(d)


def test_a_real_start_is_accepted():
    assert validate_start(json.dumps(GOOD), EXP, NOW)['start_ns'] == GOOD['start_ns']
    # the monitor follows any protocol
    anyp = Expected(10**7, 3000, 'realtime', 4)
    assert validate_start(_with(protocol='standard'), anyp, NOW)['protocol'] == 'standard'
    # on sim time before /clock runs the clock reads 0: the horizon check waits for a clock
    assert validate_start(json.dumps(GOOD), EXP, 0)


@pytest.mark.parametrize('text,why', [
    (_with(start_ns=KeyError), 'no start_ns'),
    (_with(start_ns='soon'), 'start_ns must be an integer'),
    (_with(start_ns=-5), 'start_ns must be > 0'),
    (_with(start_ns=True), 'start_ns must be an integer'),
    (_with(dt_ns=10**6), 'dt_ns is 1000000'),
    (_with(steps=1), 'steps is 1'),
    (_with(mode='lockstep'), "mode is 'lockstep'"),
    (_with(protocol='theorem3'), "protocol is 'theorem3'"),
    (_with(num_followers=5), 'num_followers is 5'),
    (_with(start_ns=NOW + 3600 * 10**9), '3600 s in the future'),
    ('not json', 'not JSON'),
    ('[1, 2]', 'not a JSON object'),
    ('[' * 100000 + ']' * 100000, 'bytes, more than'),
    ('{"a": ' * 2000 + '1' + '}' * 2000, 'not JSON'),
])
def test_malformed_or_implausible_start_is_rejected_with_the_reason(text, why):
    with pytest.raises(CoordinationError, match=why.replace('(', r'\(')):
        validate_start(text, EXP, NOW)


def test_start_must_name_the_readers_telemetry_rate():
    """
    A reader that publishes telemetry every 10th step refuses a start for another rate.

    A start without the field means every step; a reader with no telemetry view takes any.
    """
    ten = Expected(10**7, 3000, 'realtime', 4, 'theorem4', telemetry_every=10)
    assert validate_start(_with(telemetry_every=10), ten, NOW)['telemetry_every'] == 10
    with pytest.raises(CoordinationError, match='telemetry_every is 1, this node expects 10'):
        validate_start(json.dumps(GOOD), ten, NOW)
    with pytest.raises(CoordinationError, match="telemetry_every is '10'"):
        validate_start(_with(telemetry_every='10'), ten, NOW)
    one = Expected(10**7, 3000, 'realtime', 4, 'theorem4', telemetry_every=1)
    assert validate_start(json.dumps(GOOD), one, NOW)
    assert validate_start(_with(telemetry_every=5), EXP, NOW)


def test_start_horizon_is_the_documented_one():
    ok = _with(start_ns=NOW + MAX_START_AHEAD_NS)
    assert validate_start(ok, EXP, NOW)
    with pytest.raises(CoordinationError):
        validate_start(_with(start_ns=NOW + MAX_START_AHEAD_NS + 1), EXP, NOW)


def test_a_start_from_before_the_reader_came_up_is_refused():
    """The hijack: a stranger's latched start 25 s ago, read by a follower up for 5 s."""
    born = NOW - 5 * 10**9
    past = _with(start_ns=NOW - 25 * 10**9)
    with pytest.raises(CoordinationError, match=r'started 20\.0 s before this node came up'):
        validate_start(past, EXP, NOW, not_before_ns=born)
    assert validate_start(past, EXP, NOW)     # no bound asked for (a resuming follower)
    # a start after the reader came up, or within the clock tolerance before it, is the run's
    assert validate_start(json.dumps(GOOD), EXP, NOW, not_before_ns=born)
    edge = _with(start_ns=born - MAX_START_BEHIND_NS)
    assert validate_start(edge, EXP, NOW, not_before_ns=born)
    with pytest.raises(CoordinationError):
        validate_start(_with(start_ns=born - MAX_START_BEHIND_NS - 1), EXP, NOW,
                       not_before_ns=born)
    # on sim time before /clock a node comes up at 0: no bound
    assert validate_start(past, EXP, NOW, not_before_ns=0)


READY = {'agent': 1, 'protocol': 'theorem4', 'shared': 'xhat', 'mode': 'realtime',
         'steps': 3000, 'dt_ns': 10**7, 'ready': True}


@pytest.mark.parametrize('change,why', [
    ({'agent': 3}, 'agent is 3'),
    ({'ready': 'yes'}, 'ready must be true or false'),
    ({'dt_ns': 'fast'}, 'dt_ns must be an integer'),
    ({'protocol': 7}, 'protocol must be a name'),
])
def test_malformed_ready_is_rejected(change, why):
    with pytest.raises(CoordinationError, match=why):
        validate_ready(json.dumps(dict(READY, **change)), 1, EXP)
    assert validate_ready(json.dumps(READY), 1, EXP)['ready'] is True


def test_progress_cannot_run_ahead_of_the_window_or_back():
    assert validate_progress(50, 40, 60, 3000, 'follower_1') == 50
    with pytest.raises(CoordinationError, match='past the granted window'):
        validate_progress(3000, 40, 60, 3000, '/monitor/progress')
    with pytest.raises(CoordinationError, match='behind'):
        validate_progress(30, 40, 60, 3000, 'follower_1')
    with pytest.raises(CoordinationError, match='not an integer'):
        validate_progress(True, 0, 60, 3000, 'follower_1')


def test_running_index_statistics_equal_the_batch_ones():
    """The monitor's constant-memory statistics equal the batch functions on a whole run."""
    import numpy as np
    from resilient_mas_ros.core.metrics import (index_statistics, performance_index,
                                                RunningIndexStatistics, tracking_statistics)
    rng = np.random.default_rng(3)
    N, T, n, comps = 4, 301, 4, [0, 2]
    x, x0 = rng.normal(size=(N, T, n)), rng.normal(size=(T, n))
    t = np.arange(T) * 0.1
    run = RunningIndexStatistics(t[-1], N, comps)
    idx = [run.add(t[k], x[:, k], x0[k]) for k in range(T)]
    np.testing.assert_allclose(idx, performance_index(x, x0, comps), rtol=1e-14)
    want = index_statistics(t, performance_index(x, x0, comps))
    got = run.statistics()
    assert sorted(got) == sorted(want)
    for k in want:
        assert abs(got[k] - want[k]) <= 1e-12 * abs(want[k]), k
    for a, b in zip(run.tracking(), tracking_statistics(t, x, x0, comps)):
        np.testing.assert_allclose(a['rms_last_third'], b['rms_last_third'], rtol=1e-12)
        np.testing.assert_allclose(a['final_abs'], b['final_abs'], rtol=1e-14)
    # each follower's term of the last index: sum over the components of |x_i - x_0|
    terms = run.follower_terms()
    np.testing.assert_allclose(terms, np.abs(x[:, -1][:, comps] - x0[-1][comps]).sum(axis=1),
                               rtol=1e-15)
    assert len(terms) == N and abs(sum(terms) - idx[-1]) <= 1e-12 * idx[-1]
