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

"""The start barrier: the leader starts only when every needed stream is matched both ways."""
import json

import pytest

from resilient_mas_ros.start_barrier import missing
from ros_procs import node_cmd, Procs, ROOT, start_team, wait_until

SCENARIO = 'config/paper_theorem4.yaml'

S1, S2, L = '/follower_1/shared', '/follower_2/shared', '/leader/state'


def _f(needs, reads, outputs):
    return {'needs': needs, 'reads': reads, 'outputs': outputs}


def test_all_matched_starts():
    parts = {'follower 1': _f([L], {L: 1}, {S1: 1}),
             'follower 2': _f([S1], {S1: 1}, {S2: 1}),
             'monitor': _f([L, S2], {L: 1, S2: 1}, {})}
    assert missing(parts, {L: 2}) == []


def test_reader_side_and_writer_side_are_both_required():
    parts = {'follower 1': _f([L], {L: 1}, {S1: 0}),
             'follower 2': _f([S1], {S1: 1}, {})}
    # follower 2 sees follower 1's writer, but that writer has not matched it yet
    assert missing(parts, {L: 1}) == [f'{S1} has matched 0 of its 1 readers (follower 2)']
    parts['follower 1']['outputs'][S1] = 1
    parts['follower 2']['reads'][S1] = 0
    assert missing(parts, {L: 1}) == [f'follower 2 has not matched the publisher of {S1} yet']


def test_extra_readers_count_and_unpublished_needs_are_ignored():
    parts = {'follower 1': _f([L], {L: 1}, {S1: 3}),
             'recorder': _f([S1, '/follower_1/eval/estimates'], {S1: 1}, {})}
    # /leader/state: follower 1 and nobody else needs it; the leader has 1 match
    assert missing(parts, {L: 1}) == []
    assert missing(parts, {L: 0}) == [f'{L} has matched 0 of its 1 readers (follower 1)']


def test_a_discovered_but_unmatched_reader_holds_the_start():
    """An extra reader (the injector's clock, an echo) cannot stand in for a participant."""
    parts = {'follower 1': _f([L], {L: 1}, {}), 'monitor': _f([L], {L: 1}, {})}
    assert missing(parts, {L: [2, 3]}) == [
        f'{L} has matched 2 of the 3 subscriptions its publisher discovered']
    assert missing(parts, {L: [3, 3]}) == []
    assert missing(parts, {L: [1, 1]}) == [
        f'{L} has matched 1 of its 2 readers (follower 1, monitor)']


def test_malformed_announcements_count_as_not_matched():
    """A stranger's garbage on a ready topic neither crashes the leader nor opens the gate."""
    for bad in ({'needs': 'x', 'reads': [], 'outputs': 3},
                {'needs': [L, 7, None], 'reads': {L: True}, 'outputs': {S1: ['a', None]}},
                {'needs': [L], 'reads': {L: -4}, 'outputs': {S1: [1, 2, 3]}}):
        got = missing({'follower 1': _f([L], {L: 1}, {S1: 1}), 'stranger': bad}, {L: 2})
        assert isinstance(got, list)
    got = missing({'follower 1': _f([L], {L: 1}, {S1: 1}),
                   'follower 2': _f([S1], {S1: True}, {})}, {L: 1})
    assert got == [f'follower 2 has not matched the publisher of {S1} yet']


@pytest.mark.ros
@pytest.mark.timeout(240)
def test_leader_waits_for_a_late_monitor_which_scores_every_step(ros_env, tmp_path):
    """
    A monitor started after the leader's barrier message still scores every step.

    Lockstep, the leader told to wait for the monitor (clients), the monitor started only after the
    leader said every follower is ready and the start waits for the barrier: the run had not
    started then, and the monitor scores every (telemetry) step from step 0 (volatile streams:
    without the barrier the first steps would have gone out before it matched).
    """
    procs = Procs(ros_env, tmp_path / 'logs')
    try:
        start_team(procs, SCENARIO, 'lockstep', 0.5, leader=False)
        start_team(procs, SCENARIO, 'lockstep', 0.5, followers=[], injector=False,
                   extra={'lockstep_clients': ['/monitor/progress'],
                          'clients': ['/monitor/ready']})
        wait_until(lambda: 'the start waits for the start barrier' in procs.log('leader'), 90,
                   'the leader to wait for the barrier with every follower ready')
        assert 'no announcement on /monitor/ready yet' in procs.log('leader')
        assert '): start' not in procs.log('leader'), procs.log('leader')[-2000:]
        procs.start('monitor', node_cmd('monitor', {'scenario': str(ROOT / SCENARIO),
                                                    'mode': 'lockstep', 'duration': 0.5}))
        names = ['leader', 'monitor'] + [f'follower_{i}' for i in range(1, 5)]
        codes = procs.wait(names, timeout=150)
        assert all(c == 0 for c in codes.values()), (codes, procs.log('monitor')[-2000:])
        line = [ln for ln in procs.log('monitor').splitlines()
                if ln.startswith('MONITOR_SUMMARY')][-1]
        s = json.loads(line.split(' ', 1)[1])
        # every telemetry step (default 100 Hz: every 10th of the 500 1 ms steps, 0..500)
        assert s['telemetry_every'] == 10, s
        assert s['steps_scored'] == s['steps_expected'] == 51, s
    finally:
        procs.stop_all()
