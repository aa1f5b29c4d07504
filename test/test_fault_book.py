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
"""The injector's fault book and run clock (plain pytest, no ROS)."""
import json

import numpy as np
from paths import ROOT
import pytest
from resilient_mas_ros.core.fault_book import FaultBook, RunClock
from resilient_mas_ros.core.fault_commands import parse_command
from resilient_mas_ros.core.faults import FaultChannel, make_fault
from resilient_mas_ros.core.scenario import FaultEntry, load_scenario
from test_fault_commands import _DROP, _set, N, NOW, PLANT


def _cmd(**kw):
    return parse_command(_set(**kw), PLANT, N, NOW)


def _clear(**kw):
    return parse_command(json.dumps({'command': 'clear', **kw}), PLANT, N, NOW)


def test_book_empty_then_set_adds_and_replaces():
    book = FaultBook(N)
    assert book.fault_set(1) == {'agent': 1, 'seq': 0, 'faults': {'sensor': [], 'actuator': []}}
    assert book.apply(_cmd()) == [2]
    assert book.apply(_cmd(components=['y2'], value=0.1)) == [2]
    fs = book.fault_set(2)
    assert fs['seq'] == 2
    assert [f['components'] for f in fs['faults']['sensor']] == [[0], [2]]
    # Same component set: replaced (moves to the end), others kept.
    book.apply(_cmd(profile='ramp', value=_DROP, slope=0.2))
    fs = book.fault_set(2)
    assert fs['seq'] == 3
    assert [(f['profile'], f['components']) for f in fs['faults']['sensor']] == \
        [('bias', [2]), ('ramp', [0])]
    # A different component set that overlaps is a separate fault (contributions add up).
    book.apply(_cmd(components=[0, 2], value=[1.0, 2.0]))
    assert len(book.faults(2, 'sensor')) == 3
    assert book.fault_set(1)['seq'] == 0
    assert book.faults(2, 'actuator') == []


def test_book_clear_semantics():
    book = FaultBook(N)
    for a in (1, 2, 3):
        book.apply(_cmd(agent=a))
        book.apply(_cmd(agent=a, channel='actuator', components='all'))
    assert book.apply(_clear(agent=1, channel='sensor')) == [1]
    assert book.faults(1, 'sensor') == [] and len(book.faults(1, 'actuator')) == 1
    assert book.apply(_clear(agent=2)) == [2]
    assert book.fault_set(2)['faults'] == {'sensor': [], 'actuator': []}
    assert len(book.faults(3, 'sensor')) == 1
    assert book.apply(_clear(channel='actuator')) == [1, 2, 3, 4]
    assert book.faults(1, 'actuator') == [] and len(book.faults(3, 'sensor')) == 1
    seqs = [book.seq(a) for a in book.agents]
    assert book.apply(_clear()) == [1, 2, 3, 4]
    assert all(book.faults(a, ch) == [] for a in book.agents for ch in ('sensor', 'actuator'))
    assert [book.seq(a) for a in book.agents] == [s + 1 for s in seqs]


def test_book_returns_copies():
    book = FaultBook(N)
    book.apply(_cmd())
    book.fault_set(2)['faults']['sensor'][0]['value'] = 99.0
    book.faults(2, 'sensor')[0]['components'].append(3)
    assert book.faults(2, 'sensor')[0]['value'] == 0.5
    assert book.faults(2, 'sensor')[0]['components'] == [0]


def test_book_rejects_bad_inputs():
    with pytest.raises(ValueError):
        FaultBook(0)
    with pytest.raises(ValueError):
        FaultBook(2, [FaultEntry(3, 'sensor', {'profile': 'bias', 'components': [0]})])
    with pytest.raises(KeyError):
        FaultBook(2).fault_set(3)
    with pytest.raises(TypeError):
        FaultBook(2).apply({'command': 'clear'})


def test_book_seeded_from_scenario_schedule():
    sc = load_scenario(ROOT / 'config' / 'paper_theorem4.yaml')
    book = FaultBook.from_scenario(sc)
    assert book.num_followers == sc.num_followers == 4
    for a in book.agents:
        fs = book.fault_set(a)
        assert fs['agent'] == a and fs['seq'] == 0
        assert fs['faults']['sensor'] == [{'profile': 'ramp', 'components': [0], 'onset': 0.0,
                                           'duration': None, 'slope': 0.2, 'offset': 0.0}]
        (act,) = fs['faults']['actuator']
        assert act['profile'] == 'sinusoid' and act['amplitude'] == 0.1
        assert act['components'] == [0]
        assert fs['faults'] == json.loads(json.dumps(fs['faults']))
    # The scenario shares one spec dict between agents: changing one agent leaves the others.
    book.apply(_cmd(agent=1, profile='ramp', value=_DROP, slope=0.7), now=NOW)
    (new,) = book.faults(1, 'sensor')          # begins now: replaces the ramp at once
    assert (new['slope'], new['onset'], new['duration']) == (0.7, NOW, None)
    assert book.faults(2, 'sensor')[0]['slope'] == 0.2
    assert sc.faults_for(1, 'sensor')[0]['slope'] == 0.2


def test_scheduled_entries_on_same_components_replace_in_file_order():
    e1 = FaultEntry(1, 'sensor', {'profile': 'bias', 'components': [0], 'value': 1.0})
    e2 = FaultEntry(1, 'sensor', {'profile': 'bias', 'components': [0], 'value': 2.0})
    book = FaultBook(1, [e1, e2])
    assert [f['value'] for f in book.faults(1, 'sensor')] == [2.0]


def test_fault_set_specs_rebuild_the_same_faults():
    """What a follower does with a fault set: make_fault per spec, same delta as direct."""
    book = FaultBook(N)
    book.apply(_cmd(profile='ramp', value=_DROP, slope=[0.2, -0.1], offset=0.5,
                    components=['y1', 'y2'], onset=6.0, duration=4.0))
    wire = json.loads(json.dumps(book.fault_set(2)))
    ch = FaultChannel(PLANT.n, [make_fault(s, PLANT.n) for s in wire['faults']['sensor']])
    y = np.zeros(PLANT.n)
    assert np.allclose(ch.apply(5.0, y)[1], 0.0)
    assert np.allclose(ch.apply(8.0, y)[1], [0.5 + 0.4, 0, 0.5 - 0.2, 0])
    assert np.allclose(ch.apply(10.0, y)[1], 0.0)


def test_run_clock():
    clk = RunClock()
    assert clk.now() == 0.0
    clk.on_leader_stamp(10**9)
    assert clk.now() == 0.0                       # no start signal yet
    clk.on_start({'start_ns': 2 * 10**9, 'dt_ns': 10**6, 'mode': 'realtime'})
    assert clk.now() == 0.0                       # stamp of an earlier run forgotten
    clk.on_leader_stamp(2 * 10**9 + 1234 * 10**6)
    assert clk.now() == pytest.approx(1.234)
    clk.on_start({'start_ns': 2 * 10**9, 'dt_ns': 10**6})   # repeated: kept
    assert clk.now() == pytest.approx(1.234)
    clk.on_start({'start_ns': 9 * 10**9, 'dt_ns': 10**6})   # new run
    assert clk.now() == 0.0
    for bad in ([], {'start_ns': 1.5, 'dt_ns': 1}, {'start_ns': 1, 'dt_ns': 0},
                {'start_ns': 1, 'dt_ns': True}, 'x'):
        with pytest.raises(ValueError):
            clk.on_start(bad)
    assert clk.start_ns == 9 * 10**9


def test_future_onset_keeps_the_present_fault_until_then():
    """
    A set with a future onset replaces the fault on the same components at its onset only.

    The scenario's ramp stays until then.
    """
    sc = load_scenario(ROOT / 'config' / 'paper_theorem4.yaml')
    book = FaultBook.from_scenario(sc)
    cmd = parse_command(_set(agent=1, components=['y1'], value=0.5, onset=12.0), PLANT, N, NOW)
    assert book.apply(cmd, now=NOW) == [1]
    # said in words, for the injector's event
    assert book.last_replaced == ['ramp on components [0] from t = 0 s, forever '
                                  '(ends at t = 12 s)'], book.last_replaced
    ramp, bias = book.faults(1, 'sensor')
    assert ramp['profile'] == 'ramp' and ramp['onset'] == 0.0 and ramp['duration'] == 12.0
    assert bias['profile'] == 'bias' and bias['onset'] == 12.0
    # what the follower does with that set: the ramp until 12 s, the bias from 12 s
    ch = FaultChannel(PLANT.n)
    ch.replace_all(book.faults(1, 'sensor'))
    y = np.zeros(PLANT.n)
    assert ch.apply(11.999, y)[1][0] == pytest.approx(0.2 * 11.999)
    assert ch.apply(12.0, y)[1][0] == 0.5
    sched = book.schedule(NOW)[1]
    assert [f['profile'] for f in sched['in_force']['sensor']] == ['ramp']
    assert [f['profile'] for f in sched['scheduled']['sensor']] == ['bias']
    assert book.schedule(13.0)[1]['in_force']['sensor'][0]['profile'] == 'bias'
    assert book.schedule(13.0)[1]['scheduled']['sensor'] == []
    # A second future set with an earlier onset replaces the scheduled one (it begins later),
    # and the ramp now ends at the earlier onset.
    cmd = parse_command(_set(agent=1, components=['y1'], value=0.7, onset=8.0), PLANT, N, NOW)
    book.apply(cmd, now=NOW)
    specs = book.faults(1, 'sensor')
    assert [(f['profile'], f['onset'], f['duration']) for f in specs] == \
        [('ramp', 0.0, 8.0), ('bias', 8.0, None)]
    # Faults that are over are dropped when the set changes again.
    cmd = parse_command(_set(agent=1, components=['y2'], value=0.1), PLANT, N, 9.0)
    book.apply(cmd, now=9.0)
    assert [(f['profile'], f['components']) for f in book.faults(1, 'sensor')] == \
        [('bias', [0]), ('bias', [2])]
    # Another agent's scheduled ramp is untouched.
    assert book.faults(2, 'sensor')[0]['duration'] is None


def test_list_command_changes_nothing():
    book = FaultBook(N)
    cmd = parse_command('{"command": "list", "id": "q"}', PLANT, N, NOW)
    assert cmd.to_dict() == {'command': 'list', 'id': 'q'} and cmd.summary()
    assert book.apply(cmd) == [] and book.seq(1) == 0
