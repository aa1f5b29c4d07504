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
When the intruder check looks the publishers up, and when their count is enough.

A stand-in node answers the two graph queries from a list the test changes (the real graph,
real strangers: ``test_fault_channel.py``); the clock is the check's own ``time.monotonic``,
moved by the test.
"""
from types import SimpleNamespace

from resilient_mas_ros.nodes import graph_watch

TOPIC = '/follower_2/shared'
OWNER = ('/follower_2', 'follower')


class _Graph:
    def __init__(self):
        self.publishers = [OWNER]
        self.lookups = 0
        self.subscriptions = [SimpleNamespace(topic_name=TOPIC)]

    def get_fully_qualified_name(self):
        return '/follower_3/follower'

    def count_publishers(self, topic):
        return len(self.publishers) if topic == TOPIC else 0

    def get_publishers_info_by_topic(self, topic):
        self.lookups += 1
        return [SimpleNamespace(node_namespace=ns, node_name=n) for ns, n in self.publishers] \
            if topic == TOPIC else []


def _watch(node):
    w = graph_watch.GraphWatch.__new__(graph_watch.GraphWatch)   # no timer, no diagnostics
    w.node, w.reported, w._unknown, w._looked = node, {}, {}, {}
    return w


def test_an_unchanged_count_is_looked_up_again_only_after_full_lookup_every(monkeypatch):
    clock = [100.0]
    monkeypatch.setattr(graph_watch.time, 'monotonic', lambda: clock[0])
    g = _Graph()
    w = _watch(g)
    assert w.intruders() == {} and g.lookups == 1          # the first check looks
    clock[0] += 0.5
    assert w.intruders() == {} and g.lookups == 1          # same count: no lookup
    # a newcomer changes the count: looked up at once, and reported
    g.publishers.append(('/', 'stranger'))
    clock[0] += 0.5
    assert w.intruders() == {TOPIC: ['/follower_2/follower', '/stranger']}
    assert g.lookups == 2
    w.reported = {TOPIC: ['/follower_2/follower', '/stranger']}
    clock[0] += 0.5
    w.intruders()
    assert g.lookups == 3, 'a topic with an intruder is looked up at every check'
    # gone: one more lookup says so, then the count suffices again
    g.publishers.pop()
    w.reported = {}
    clock[0] += 0.5
    assert w.intruders() == {} and g.lookups == 4
    clock[0] += 0.5
    assert w.intruders() == {} and g.lookups == 4
    # a swap (the owner leaves as a stranger comes) keeps the count: found by the next lookup
    g.publishers = [('/', 'stranger')]
    clock[0] += 0.5
    assert w.intruders() == {}   # counted only, as one publisher
    clock[0] += graph_watch.FULL_LOOKUP_EVERY
    assert w.intruders() == {TOPIC: ['/stranger']} and g.lookups == 5


def test_a_nameless_publisher_is_looked_up_at_every_check_until_it_counts(monkeypatch):
    clock = [100.0]
    monkeypatch.setattr(graph_watch.time, 'monotonic', lambda: clock[0])
    g = _Graph()
    g.publishers = [OWNER, ('/', graph_watch.UNKNOWN_NAME)]
    w = _watch(g)
    for check in range(1, graph_watch.UNKNOWN_GRACE):
        assert w.intruders() == {}, check   # nameless for a moment: normal at start-up
        clock[0] += 0.5
    assert w.intruders() == {TOPIC: ['/' + graph_watch.UNKNOWN_NAME, '/follower_2/follower']}
    assert g.lookups == graph_watch.UNKNOWN_GRACE
