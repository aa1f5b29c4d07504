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
The shipped Foxglove layout (docs/foxglove_layout.json) names what the team publishes.

Every panel's topic is one of the team's topics (or the live view's own series), every message
path's field exists in that topic's message type, and every state index is within the plant's
state: the layout then shows the same on a live team and on its recording.
"""
import json
import re

from resilient_mas_ros import topics
from resilient_mas_ros.core.scenario import load_scenario
from resilient_mas_ros.nodes.live_view import SERIES
from ros_procs import ROOT

LAYOUT = ROOT / 'docs' / 'foxglove_layout.json'
TYPES = {topics.LEADER_STATE: 'JointState', topics.MONITOR_INDEX: 'JointState',
         topics.TEAM_POSES: 'PoseArray', topics.DIAGNOSTICS: 'DiagnosticArray',
         topics.INJECTOR_EVENTS: 'String', topics.INJECTOR_COMMAND: 'String'}
FIELDS = {'JointState': {'position', 'velocity', 'effort', 'name', 'header'},
          'PoseArray': {'poses', 'header'}, 'DiagnosticArray': {'status', 'header'},
          'String': {'data'}}


def _type(topic):
    split = topics.split_follower_topic(topic)
    if split and split[1] in topics.FOLLOWER_STREAMS:
        return 'JointState'
    return TYPES[topic]


def layout_paths(doc):
    """Yield ``(panel, path, topic, field or None, index or None)`` of every panel's paths."""
    for panel, cfg in doc['configById'].items():
        paths = [p['value'] for p in cfg.get('paths', [])]
        paths += [cfg[k] for k in ('topicToRender', 'topicPath', 'topicName') if k in cfg]
        paths += list(cfg.get('topics', {}))
        assert paths, f'{panel} shows nothing'
        for path in paths:
            m = re.fullmatch(r'(/[A-Za-z0-9_/]+?)(?:\.([a-z_0-9]+)(?:\[(\d+)\])?)?', path)
            assert m, f'{panel}: {path!r} is not a topic or a message path'
            topic, field, index = m.groups()
            yield panel, path, topic, field, None if index is None else int(index)


def test_every_panel_reads_a_topic_and_field_the_team_publishes():
    doc = json.loads(LAYOUT.read_text())
    sc = load_scenario(ROOT / 'config' / 'paper_theorem4.yaml')
    n = len(sc.plant.state_names)
    seen = set()
    for panel, path, topic, field, index in layout_paths(doc):
        seen.add(topic)
        if topic == SERIES:
            split = field and re.fullmatch(r'follower_(\d+)', field)
            assert split and int(split.group(1)) in sc.graph.agent_ids, (panel, path)
            continue
        assert topics.is_team_topic(topic), f'{panel}: {topic} is no team topic'
        kind = _type(topic)
        assert field is None or field in FIELDS[kind], f'{panel}: {kind} has no {field}'
        if index is not None and topic == topics.MONITOR_INDEX:   # the index, its terms
            assert int(index) <= sc.num_followers, f'{panel}: {path}: no such follower'
        elif index is not None:
            assert int(index) < n, f'{panel}: {path}: the state has {n} entries'
    assert {topics.LEADER_STATE, topics.MONITOR_INDEX, topics.DIAGNOSTICS, topics.TEAM_POSES,
            topics.INJECTOR_EVENTS, topics.INJECTOR_COMMAND} <= seen
    # every panel is placed in the layout tree
    placed = set(re.findall(r'"([A-Za-z0-9]+![A-Za-z0-9_]+)"', json.dumps(doc['layout'])))
    assert placed == set(doc['configById'])
