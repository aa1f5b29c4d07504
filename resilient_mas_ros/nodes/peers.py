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
Who is on the graph, and what a node does about messages it must not use.

Publishers and subscribers of a topic by node name, the verdict on a contradicting
message (the peer itself, or a stranger: :func:`judge_contradiction`), rejected
messages (logged at most every few seconds, counted on /diagnostics: :func:`reject`; a ready
announcement checked: :func:`checked_ready`),
the start-barrier announcement and the readers a publisher is compatible with.
"""
import time

from .. import topics
from ..core.coordination import validate_ready
from ..core.errors import CoordinationError


def writer_gid(info):
    """Return the writer GID (bytes) of a sample's MessageInfo; empty when none is given."""
    gid = (info or {}).get('publisher_gid') or {}
    return bytes(gid.get('data') or b'')


def node_name(info):
    """``'/ns/name'`` of the node of an endpoint (``TopicEndpointInfo``)."""
    return f'{info.node_namespace.rstrip("/")}/{info.node_name}'


def publishers_of(node, topic):
    """``['/ns/name', ...]`` of the nodes publishing ``topic`` now (from the ROS graph)."""
    return sorted(node_name(i) for i in node.get_publishers_info_by_topic(topic))


def subscribers_of(node, topic):
    """``['/ns/name', ...]`` of the nodes subscribed to ``topic`` now (from the ROS graph)."""
    return sorted(node_name(i) for i in node.get_subscriptions_info_by_topic(topic))


def only_publisher_is(node, topic, expected):
    """
    Return True if the ROS graph shows exactly one publisher of ``topic``, the node ``expected``.

    Decides whether a message that contradicts this node's configuration comes from the peer
    itself (a real misconfiguration: stop with an error) or from someone else (reject, report,
    go on): a single message from a stranger must never stop a node.
    """
    return publishers_of(node, topic) == [expected]


REJECT_LOG_EVERY = 5.0   # s between log lines about the same kind of rejected message


# The ROS graph learns node names a moment after data can flow (rmw_fastrtps sends them on a
# discovery topic of its own), so a contradiction is judged again for this long before the
# sender is taken for a stranger.
PEER_JUDGE_S = 5.0


def _endpoints(node, topic):
    """
    Return {endpoint gid: '/ns/name'} of the publishers of ``topic`` now.

    {endpoint gid: '/ns/name'} of the publishers of ``topic`` now (names may still be unknown: they
    contain ``_UNKNOWN_``).
    """
    return {bytes(i.endpoint_gid): node_name(i) for i in node.get_publishers_info_by_topic(topic)}


def vouch(node, topic, once=False):
    """
    Note that a message consistent with this node's configuration arrived on ``topic``.

    When the graph lists exactly one publisher of ``topic`` now, that endpoint has sent this
    run's configuration: a peer cannot change its protocol or mode without a new process (a new
    endpoint), so a contradiction later received while that endpoint is the only one listed is
    a stranger's whose endpoint the graph has not learned (or never will: one that published
    and left at once). Cheap enough for every announcement; a stream passes ``once=True``: the
    graph is looked up at its first message only, whatever that lookup found.
    """
    book = node.__dict__.setdefault('_vouched', {})
    if once and topic in book:
        return
    pubs = _endpoints(node, topic)
    book.setdefault(topic, set()).update(pubs if len(pubs) == 1 else ())


def _verdict(node, topic, expected, at_receipt):
    """
    Classify the sender of a message as 'peer', 'stranger' or None.

    'peer', 'stranger' or None (not known yet) for a message that arrived while the publishers
    ``at_receipt`` ({gid: name}) were on ``topic``.

    It is the peer's only if the peer was the sole publisher when it arrived and had not sent
    this run's configuration before from that endpoint (:func:`vouch`): with several
    publishers nobody can tell who sent it, and a message that may be a stranger's never stops
    a node. A sole publisher whose name the graph did not know yet is looked up again by its
    endpoint, so a stranger that has left meanwhile is not taken for the peer.
    """
    if len(at_receipt) > 1:
        return 'stranger'
    if not at_receipt:
        return None
    (gid, name), = at_receipt.items()
    if '_UNKNOWN_' in name:
        name = _endpoints(node, topic).get(gid, name)
    if '_UNKNOWN_' in name:
        return None
    if gid in node.__dict__.get('_vouched', {}).get(topic, ()):
        return 'stranger'   # this endpoint said the opposite before: someone the graph missed
    return 'peer' if name == expected else 'stranger'


def judge_contradiction(node, topic, expected, what, problem, fail):
    """
    Judge a message on ``topic`` that contradicts this node's configuration: decide who sent it.

    If ``expected`` (``/ns/name``) was the only publisher of ``topic`` when it arrived, the
    peer itself says so: ``fail(problem)`` (a real misconfiguration). If anyone else published
    there too, the message is rejected as possibly a stranger's (logged with the publishers),
    never a stop. If the graph does not know the sole publisher's name yet, the case is judged
    again by :func:`rejudge_contradictions` for up to PEER_JUDGE_S, then rejected.
    """
    at_receipt = _endpoints(node, topic)
    verdict = _verdict(node, topic, expected, at_receipt)
    if verdict == 'peer':
        fail(problem)
    elif verdict == 'stranger':
        _reject_stranger(node, expected, what, problem, at_receipt)
    else:
        book = node.__dict__.setdefault('_contradictions', {})
        book.setdefault(topic, (expected, what, problem, fail, at_receipt,
                                time.monotonic() + PEER_JUDGE_S))


def _reject_stranger(node, expected, what, problem, at_receipt):
    names = ', '.join(sorted(at_receipt.values())) or 'none known'
    reject(node, what, f'{problem} -- but it does not come from {expected} alone '
           f'(publishers: {names})')


def rejudge_contradictions(node):
    """Judge the kept contradictions again (call it from a periodic timer)."""
    book = node.__dict__.get('_contradictions') or {}
    for topic, (expected, what, problem, fail, at_receipt, deadline) in list(book.items()):
        verdict = _verdict(node, topic, expected, at_receipt)
        if verdict == 'peer':
            del book[topic]
            fail(problem)
        elif verdict == 'stranger' or time.monotonic() > deadline:
            del book[topic]
            _reject_stranger(node, expected, what, problem, at_receipt)


class LogThrottle:
    """
    At most one log line per key every ``every`` s (steady clock); the lines held are counted.

    For streams of the same news (rejected messages, an input that flaps): the log must not
    flood, nor cost a loaded node its CPU (an rclpy log call is 1-2 ms there), and the count
    says what was not written.
    """

    def __init__(self, every):
        self.every = float(every)
        self._book = {}   # key -> (time.monotonic() of its last line or None, lines held since)

    def admit(self, key):
        """Return None to hold this line (it is counted), else the count held since the last."""
        now = time.monotonic()
        last, held = self._book.get(key, (None, 0))
        if last is not None and now - last < self.every:
            self._book[key] = (last, held + 1)
            return None
        self._book[key] = (now, 0)
        return held

    def take_held(self):
        """Return ``{key: lines held}`` of the keys holding any, and count them as written."""
        out = {k: n for k, (_, n) in self._book.items() if n}
        for k in out:
            self._book[k] = (None, 0)
        return out


def checked_ready(node, agent, text, expected):
    """
    Return follower ``agent``'s ready announcement ``text``, checked, or None (rejected).

    Checked by :func:`..core.coordination.validate_ready` against the reader's ``expected`` run;
    a malformed one is rejected (:func:`reject`), and so is one without its MAC when the reader
    has the run's key (``node.team_auth``, :mod:`..core.team_auth`).
    """
    auth = getattr(node, 'team_auth', None)
    try:
        if auth is not None:
            auth.check_json(topics.follower_topic(agent, topics.READY), text)
        return validate_ready(text, agent, expected)
    except CoordinationError as exc:
        reject(node, f'ready announcement of follower {agent}', str(exc))
        return None


def reject(node, what, reason):
    """
    Report a rejected coordination or data message, in the log and on /diagnostics.

    The same rejection (``what`` and ``reason``) is logged at most once every
    REJECT_LOG_EVERY seconds (a stream must not flood the log), with the count of the repeats
    in between. A node with a :class:`.diagnostics.Diagnostics` (``node.diag``: every run
    node) also shows the status ``rejected messages`` at WARN with the latest rejection and
    the total count, updated as often as the log.
    """
    book = node.__dict__.setdefault('_rejections', LogThrottle(REJECT_LOG_EVERY))
    node.__dict__['_rejected_total'] = node.__dict__.get('_rejected_total', 0) + 1
    skipped = book.admit((what, reason))
    if skipped is None:
        return
    more = f' ({skipped} more since the last report)' if skipped else ''
    node.get_logger().error(f'rejected {what}: {reason}{more}')
    diag = node.__dict__.get('diag')
    if diag is not None:
        diag.warn('rejected messages', f'rejected {what}: {reason}'[:400], what=what,
                  total=node.__dict__['_rejected_total'])


def barrier_announcement(node, needs, subscriptions, publishers):
    """
    Return the start-barrier part of a ready announcement (see :mod:`..start_barrier`).

    ``needs`` (topics), ``reads`` {topic: publishers matched} of ``subscriptions`` and ``outputs``
    {topic: [subscriptions matched, discovered]} of ``publishers``, with absolute names.
    """
    return {'needs': list(needs),
            'reads': {s.topic_name: s.get_publisher_count() for s in subscriptions},
            'outputs': {p.topic_name: [p.get_subscription_count(), compatible_readers(node, p)]
                        for p in publishers}}


def compatible_readers(node, pub):
    """Subscriptions of ``pub``'s topic on the graph that can match it (QoS compatible)."""
    from rclpy.qos import qos_check_compatible, QoSCompatibility
    n = 0
    for info in node.get_subscriptions_info_by_topic(pub.topic_name):
        if qos_check_compatible(pub.qos_profile, info.qos_profile)[0] != \
                QoSCompatibility.ERROR:
            n += 1
    return n
