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
Who sent a message that contradicts a node's configuration.

The verdict of peers.judge_contradiction on a stand-in for the ROS graph. The peer itself
stops the run (a real misconfiguration); anything that may be a stranger's is rejected, never a
stop -- also when the stranger has left before the graph learned its name.
"""
from types import SimpleNamespace

import pytest

from resilient_mas_ros.nodes import peers

PEER = '/follower_1/follower'
TOPIC = '/follower_1/shared'


class Graph:
    """A node whose ROS graph is ``self.pubs``: [(gid, namespace, name)]."""

    def __init__(self, pubs):
        self.pubs = pubs
        self.failed, self.logged = [], []
        self._logger = SimpleNamespace(error=self.logged.append)

    def get_publishers_info_by_topic(self, topic):
        assert topic == TOPIC
        return [SimpleNamespace(endpoint_gid=list(g), node_namespace=ns, node_name=n)
                for g, ns, n in self.pubs]

    def get_logger(self):
        return self._logger


PEER_EP = (b'\x01' * 16, '/follower_1', 'follower')
STRANGER_EP = (b'\x02' * 16, '/', 'stranger')
UNKNOWN_STRANGER = (b'\x02' * 16, '/', '_NODE_NAME_UNKNOWN_')
UNKNOWN_PEER = (b'\x01' * 16, '/', '_NODE_NAME_UNKNOWN_')


def judge(node):
    peers.judge_contradiction(node, TOPIC, PEER, 'shared vector of follower 1',
                              'protocols differ', node.failed.append)


def test_the_peer_alone_stops_the_run():
    node = Graph([PEER_EP])
    judge(node)
    assert node.failed == ['protocols differ'] and not node.logged


def test_a_contradiction_after_the_peer_vouched_for_the_run_is_a_strangers():
    """
    The peer's endpoint sent this run's configuration before; a contradiction now is not its own.

    A stranger that published and left before the graph listed its endpoint (measured: 1 of
    60 short-lived publishers beside CPU burners was never listed at all) leaves the peer as
    the only publisher the graph shows.
    """
    node = Graph([PEER_EP])
    peers.vouch(node, TOPIC)
    judge(node)
    assert not node.failed
    assert len(node.logged) == 1 and 'rejected shared vector of follower 1' in node.logged[0]
    other = Graph([(b'\x03' * 16, '/follower_1', 'follower')])   # a new process of the peer
    peers.vouch(other, TOPIC)
    other.pubs = [PEER_EP]            # not the endpoint that vouched: judged as before
    judge(other)
    assert other.failed == ['protocols differ']


def test_vouching_needs_a_single_publisher():
    node = Graph([PEER_EP, STRANGER_EP])
    peers.vouch(node, TOPIC, once=True)   # who sent it cannot be told: nobody vouched
    node.pubs = [PEER_EP]
    peers.vouch(node, TOPIC, once=True)   # a stream's later message: no second lookup
    judge(node)
    assert node.failed == ['protocols differ']


@pytest.mark.parametrize('pubs', [[PEER_EP, STRANGER_EP], [PEER_EP, UNKNOWN_STRANGER],
                                  [STRANGER_EP]])
def test_anyone_else_publishing_is_rejected_not_a_stop(pubs):
    node = Graph(pubs)
    judge(node)
    assert not node.failed
    assert len(node.logged) == 1 and 'rejected shared vector of follower 1' in node.logged[0]


def test_a_stranger_that_left_before_its_name_was_known_is_not_taken_for_the_peer(monkeypatch):
    node = Graph([UNKNOWN_STRANGER])     # the peer not up yet; the stranger's name not known
    judge(node)
    assert not node.failed and not node.logged      # judged again later
    node.pubs = [PEER_EP]                # the stranger left, the peer came up
    peers.rejudge_contradictions(node)
    assert not node.failed and not node.logged      # its endpoint is not the peer's
    monkeypatch.setattr(peers.time, 'monotonic',
                        lambda t=peers.time.monotonic(): t + peers.PEER_JUDGE_S + 1)
    peers.rejudge_contradictions(node)
    assert not node.failed and len(node.logged) == 1, 'undecided after the grace: rejected'


def test_the_peer_whose_name_arrives_late_is_still_the_peer():
    node = Graph([UNKNOWN_PEER])
    judge(node)
    assert not node.failed
    node.pubs = [PEER_EP]
    peers.rejudge_contradictions(node)
    assert node.failed == ['protocols differ'] and not node.logged


class Diag:
    def __init__(self):
        self.calls = []

    def warn(self, name, message, **values):
        self.calls.append((name, message, values))


def test_a_rejection_is_on_diagnostics_as_often_as_in_the_log():
    node = Graph([])
    node.diag = Diag()
    for _ in range(3):
        peers.reject(node, 'start signal', 'no start_ns')
    peers.reject(node, 'shared vector of follower 1', '2 values (want 4 finite ones)')
    assert len(node.logged) == 2, 'a repeat within REJECT_LOG_EVERY is not logged again'
    assert [c[0] for c in node.diag.calls] == ['rejected messages'] * 2
    name, message, values = node.diag.calls[-1]
    assert message == 'rejected shared vector of follower 1: 2 values (want 4 finite ones)'
    assert values == {'what': 'shared vector of follower 1', 'total': 4}
