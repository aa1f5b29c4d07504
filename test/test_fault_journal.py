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

"""The injector's command journal: a restarted injector's book equals the one it replaces."""
import json
import os

from paths import ROOT
import pytest
from resilient_mas_ros.core.fault_book import FaultBook
from resilient_mas_ros.core.fault_commands import parse_command
from resilient_mas_ros.core.fault_journal import CommandJournal, JournalError, restore
from resilient_mas_ros.core.scenario import load_scenario

SC = load_scenario(ROOT / 'config' / 'paper_theorem4.yaml')


def _accept(book, journal, d, t):
    cmd = parse_command(json.dumps(d), SC.plant, SC.num_followers, t)
    book.apply(cmd, t)
    journal.append(t, cmd)


def test_restored_book_is_the_book_it_replaces(tmp_path):
    journal = CommandJournal(tmp_path / 'j.jsonl')
    live = FaultBook.from_scenario(SC)
    _accept(live, journal, {'command': 'set', 'agent': 2, 'channel': 'actuator',
                            'profile': 'bias', 'value': 2.0}, 4.75)
    _accept(live, journal, {'command': 'set', 'agent': 3, 'channel': 'sensor', 'profile': 'bias',
                            'value': 0.5, 'onset': 20.0, 'duration': 2.0}, 5.0)
    _accept(live, journal, {'command': 'clear', 'agent': 1}, 6.0)
    assert os.stat(journal.path).st_mode & 0o777 == 0o600
    again = FaultBook.from_scenario(SC)
    lines = restore(journal, again, SC.plant, SC.num_followers)
    assert len(lines) == 3 and lines[0].startswith('set bias on agent 2 actuator'), lines
    for t in (7.0, 21.0, 30.0):   # in force now, scheduled, and after
        assert again.schedule(t) == live.schedule(t)
    for a in live.agents:
        assert again.fault_set(a)['faults'] == live.fault_set(a)['faults']


def test_no_file_restores_nothing_a_cut_last_line_is_left_a_bad_line_is_an_error(tmp_path):
    journal = CommandJournal(tmp_path / 'none.jsonl')
    assert restore(journal, FaultBook.from_scenario(SC), SC.plant, SC.num_followers) == []
    path = tmp_path / 'cut.jsonl'
    good = json.dumps({'t': 1.0, 'command': {'command': 'clear', 'agent': 'all',
                                             'channel': 'all'}})
    path.write_text(good + '\n' + good[:20])    # killed in the middle of its last write
    assert len(CommandJournal(path).entries()) == 1
    path.write_text('not json\n' + good + '\n')
    with pytest.raises(JournalError, match='line 1 is not a journal entry'):
        CommandJournal(path).entries()
    path.write_text(json.dumps({'t': 1.0, 'command': {'command': 'set', 'agent': 9,
                                                      'channel': 'sensor'}}) + '\n')
    with pytest.raises(JournalError, match='not valid here'):
        restore(CommandJournal(path), FaultBook.from_scenario(SC), SC.plant, SC.num_followers)
