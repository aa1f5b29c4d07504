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
config/diagnostics/analyzers.yaml groups every status the team publishes.

The aggregator is not installable here, so its GenericAnalyzer rule (a status belongs to an
analyzer when its name starts with one of ``startswith`` or contains one of ``contains``) is
applied to every status name the nodes can publish: ``<node>: <check>``, the checks read from
the package's source.
"""
import re

from resilient_mas_ros import topics
from ros_procs import ROOT
import yaml

CONFIG = ROOT / 'config' / 'diagnostics' / 'analyzers.yaml'
NODES = ['/' + topics.LEADER_NODE, f'/follower_3/{topics.FOLLOWER_NODE}',
         '/' + topics.INJECTOR_NODE, '/' + topics.MONITOR_NODE, '/' + topics.RECORDER_NODE]


def _checks():
    """Every check name the package sets on a Diagnostics object."""
    names = set()
    for path in (ROOT / 'resilient_mas_ros').rglob('*.py'):
        text = path.read_text()
        names |= set(re.findall(r"diag\.(?:ok|warn|error)\(\s*'([^']+)'", text))
        names |= set(re.findall(r"^\s+(?:STATUS|NAME) = '([^']+)'", text, re.M))
        names |= set(re.findall(r"level, '([^']+)', message", text))
        names |= set(re.findall(r"diag\.set\([^,()]+(?:\([^()]*\))?[^,()]*,\s*'([^']+)'", text))
    return names


def _leaves(analyzers, path=()):
    for key, a in analyzers.items():
        if not isinstance(a, dict):
            continue
        if a['type'] == 'diagnostic_aggregator/AnalyzerGroup':
            yield from _leaves(a['analyzers'], path + (a['path'],))
        else:
            assert a['type'] == 'diagnostic_aggregator/GenericAnalyzer', (key, a)
            yield path + (a['path'],), a


def _matches(a, name):
    return any(name.startswith(s) for s in a.get('startswith', [])) or \
        any(s in name for s in a.get('contains', []))


def test_every_status_has_its_agent_and_its_concern():
    params = yaml.safe_load(CONFIG.read_text())['analyzers']['ros__parameters']
    leaves = list(_leaves(params))
    checks = _checks()
    assert {'intruders', 'eavesdroppers', 'rejected messages', 'fault channel', 'fault sets',
            'fault estimate', 'liveness', 'commands'} <= checks, checks
    for node in NODES:
        for check in checks:
            name = f'{node}: {check}'
            groups = [p for p, a in leaves if _matches(a, name)]
            assert [p[0] for p in groups] == ['Agents', 'Concerns'], (name, groups)
    # the live view serves a run, it is not of it: a tool, its status a fault-channel concern
    name = f'/{topics.LIVE_VIEW_NODE}: live view'
    assert 'live view' in checks
    groups = [p for p, a in leaves if _matches(a, name)]
    assert groups == [('Tools', 'Live view'), ('Concerns', 'Fault channel')], groups
