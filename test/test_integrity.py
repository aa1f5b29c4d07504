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

"""A run is tainted for each reason a stranger or a short score gives, and only for those."""
from resilient_mas_ros.recording.integrity import (same_name_message, same_name_publishers,
                                                   taint_reasons)

CLEAN = {'steps_scored': 3001, 'steps_expected': 3001, 'outages': [], 'status_events': [
    {'t_s': 2.0, 'name': '/follower_3/follower: liveness', 'level': 'WARN',
     'message': 'stale: follower 2 (term dropped)'},
    {'t_s': 2.5, 'name': '/follower_3/follower: liveness', 'level': 'OK', 'message': 'fresh'},
    {'t_s': 9.0, 'name': '/follower_1/follower: fault estimate', 'level': 'WARN',
     'message': 'large fault estimate'}]}


def _with(**kw):
    return dict(CLEAN, **kw)


def _ev(name, level, message, t_s=3.0):
    return {'t_s': t_s, 'name': name, 'level': level, 'message': message}


def test_a_clean_run_has_no_reason():
    assert taint_reasons(CLEAN) == []


def test_a_run_scored_nothing_is_tainted():
    got = taint_reasons(_with(steps_scored=0, outages=[
        {'from_s': 0.0, 'to_s': 30.01, 'missing': ['leader'], 'to_the_end': True}]))
    assert got[0] == 'the monitor scored none of the 3001 steps it expected'
    assert 'no data from leader from t = 0.00 s to the end (not a planned outage)' in got[1]


def test_a_planned_outage_is_no_taint_an_unplanned_one_is():
    gap = {'from_s': 9.92, 'to_s': 15.0, 'missing': ['follower 2']}
    run = _with(steps_scored=2493, outages=[gap])
    assert taint_reasons(run, planned_outages=[2]) == []
    assert taint_reasons(run, planned_outages=[3]) == [
        'no data from follower 2 from t = 9.92 s to 15.00 s (not a planned outage): those '
        'steps are not scored']


def test_strangers_rejections_and_forged_sets_are_each_a_reason_once_per_node():
    events = CLEAN['status_events'] + [
        _ev('/follower_3/follower: intruders', 'ERROR',
            'unexpected publisher on /follower_2/shared: /follower_2/follower, /test_peer'),
        _ev('/follower_3/follower: intruders', 'ERROR', 'unexpected publisher ... again', 4.0),
        _ev('/leader: rejected messages', 'WARN', 'rejected start signal: ...', None),
        _ev('/follower_2/follower: fault sets', 'ERROR', 'ignored a forged or replayed set'),
        _ev('/leader: intruders', 'OK', 'no unexpected publishers', 5.0)]
    got = taint_reasons(_with(status_events=events))
    assert got == [
        '/follower_3/follower at t = 3.00 s: intruders: unexpected publisher on '
        '/follower_2/shared: /follower_2/follower, /test_peer',
        '/leader before the start: rejected messages: rejected start signal: ...',
        '/follower_2/follower at t = 3.00 s: fault sets: ignored a forged or replayed set']


def test_same_name_publishers_taint_unless_a_planned_restart_explains_them():
    found = {'/follower_2/ready': ['/follower_2/follower'] * 2,
             '/follower_2/shared': ['/follower_2/follower'] * 2}
    msg = same_name_message(found, '/follower_2/ready', ' (and 1 more topics)')
    assert same_name_publishers(msg) == ['/follower_2/follower']
    assert same_name_publishers('unexpected publisher on /x: /y') == []
    run = _with(status_events=[_ev('/follower_3/follower: intruders', 'WARN', msg)])
    assert taint_reasons(run, planned_outages=[2]) == []
    assert len(taint_reasons(run)) == 1 and 'same-name publishers' in taint_reasons(run)[0]
    # a planned restart of follower 2 explains nothing about the leader's name
    two = same_name_message({'/leader/state': ['/leader', '/leader']}, '/leader/state', '')
    run = _with(status_events=[_ev('/follower_1/follower: intruders', 'WARN', two)])
    assert len(taint_reasons(run, planned_outages=[2])) == 1
