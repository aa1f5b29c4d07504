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
Intruder check: who publishes on the topics a node reads, from the live ROS graph.

Every ``period`` s (steady clock) the node's subscribed topics that have an expected publisher
in the topics contract (:func:`resilient_mas_ros.topics.expected_publishers`) are looked up
with ``get_publishers_info_by_topic``; a publisher from another node, or more publishers than
expected (a stranger that took a team member's name), is an intruder. A topic whose publisher
count has not changed since its last lookup, with nothing to judge there (no intruder, no
nameless publisher), is looked up again only after :data:`FULL_LOOKUP_EVERY` s: counting
costs ~4 us, a lookup ~35 us and much more on a loaded machine (with 100 follower nodes on two
cores the checks at every period took 6-7 % of the CPU, ``benchmarks/bench_distributed.py``).
A newcomer changes the count and is looked up at the next check; only a swap within one
period (a publisher leaves as another comes) waits for the next full lookup. It is reported on
/diagnostics (ERROR, with the topic, the publisher count and node names) and in the log, once
per change; with ``strict`` the node stops with a clear error instead of following the topic.
Publishers that all bear expected names, only more of them (two processes of one team member:
a restarted follower before its old process is gone, or a stranger that took the name), are
reported at WARN with the names, in the form :func:`..recording.integrity.same_name_publishers`
reads; a publisher of another name at ERROR. Both are intruders for ``strict``.
Topics republished under a prefix (``resilient-mas replay --prefix``) are other topics and are
not checked; a replay without a prefix into a live team is reported, as it should be.
"""
import time

from .stepping import watchdog_timer
from .. import topics
from ..recording.integrity import same_name_message

UNKNOWN_NAME = '_NODE_NAME_UNKNOWN_'
UNKNOWN_GRACE = 3
"""Checks in a row a publisher may stay nameless before it counts (3 x 0.5 s)."""
FULL_LOOKUP_EVERY = 2.0
"""Seconds at most between two lookups of a topic whose publisher count did not change."""


class GraphWatch:
    """
    Checks the publishers of ``node``'s subscribed topics; see the module doc.

    :param node: the rclpy node (its subscriptions are read at every check).
    :param diagnostics: a :class:`~resilient_mas_ros.nodes.diagnostics.Diagnostics`.
    :param strict: stop the node on an intruder (``on_strict(message)`` is called).
    :param on_strict: callable taking the error message (e.g. ``fail_run``).
    :param period: seconds between checks.
    """

    NAME = 'intruders'

    def __init__(self, node, diagnostics, strict=False, on_strict=None, period=0.5):
        self.node, self.diag, self.strict, self.on_strict = node, diagnostics, strict, on_strict
        self.reported = {}        # topic -> sorted unexpected publisher names (last reported)
        self.reported_readers = {}   # topic -> unexpected subscriber names (last reported)
        self._unknown = {}        # topic -> checks in a row with a nameless publisher
        self._looked = {}         # topic -> (publishers found, time.monotonic()) of its lookup
        self._timer = watchdog_timer(node, period, self.check)
        self.diag.ok(self.NAME, 'no unexpected publishers')

    def watched(self):
        """``{topic: expected node names}`` of the node's subscriptions that have a contract."""
        out = {}
        me = self.node.get_fully_qualified_name()
        # with the ones read on demand, which no executor serves (the injector's clock)
        for sub in [*self.node.subscriptions, *getattr(self.node, 'unserved_subscriptions', ())]:
            exp = topics.expected_publishers(sub.topic_name)
            # a node's own topic (a restarted follower listens on its shared vector until it
            # takes over) is for its readers to check, not for itself
            if exp is not None and me not in exp:
                out[sub.topic_name] = exp
        return out

    def intruders(self):
        """
        ``{topic: [publisher node names]}`` for every watched topic with an intruder.

        A publisher whose node is not known yet (``_NODE_NAME_UNKNOWN_``: its endpoint was
        discovered before its node's graph information, normal for a moment at start-up)
        counts only when it stays unknown for :data:`UNKNOWN_GRACE` checks in a row (a plain
        DDS writer, outside ROS, never gets a name).
        """
        found = {}
        now = time.monotonic()
        for topic, expected in self.watched().items():
            last = self._looked.get(topic)
            if last is not None and topic not in self.reported and not self._unknown.get(topic) \
                    and now - last[1] < FULL_LOOKUP_EVERY \
                    and self.node.count_publishers(topic) == last[0]:
                continue   # the publishers judged fine at the last lookup, by their count
            infos = self.node.get_publishers_info_by_topic(topic)
            self._looked[topic] = (len(infos), now)
            names = sorted(_fqn(i.node_namespace, i.node_name) for i in infos)
            unknown = sum(UNKNOWN_NAME in n for n in names)
            self._unknown[topic] = self._unknown.get(topic, 0) + 1 if unknown else 0
            if unknown and self._unknown[topic] < UNKNOWN_GRACE:
                names = [n for n in names if UNKNOWN_NAME not in n]
            strangers = [n for n in names if n not in expected]
            if strangers or len(names) > len(expected):
                found[topic] = names
        return found

    def eavesdroppers(self):
        """
        ``{topic: [subscriber node names]}`` of the node's subscribed topics read by strangers.

        For the topics with a subscriber contract (:func:`..topics.expected_subscribers`: the
        fault commands, which only the injector may read), looked up when their subscriber
        count changed (or every :data:`FULL_LOOKUP_EVERY` s).
        """
        found = {}
        now = time.monotonic()
        for sub in [*self.node.subscriptions, *getattr(self.node, 'unserved_subscriptions', ())]:
            topic = sub.topic_name
            exp = topics.expected_subscribers(topic)
            if exp is None:
                continue
            key = ('readers', topic)
            last = self._looked.get(key)
            if last is not None and topic not in self.reported_readers \
                    and now - last[1] < FULL_LOOKUP_EVERY \
                    and self.node.count_subscribers(topic) == last[0]:
                continue
            infos = self.node.get_subscriptions_info_by_topic(topic)
            self._looked[key] = (len(infos), now)
            names = sorted(_fqn(i.node_namespace, i.node_name) for i in infos)
            others = [n for n in names if n not in exp and UNKNOWN_NAME not in n]
            if others:
                found[topic] = others
        return found

    def check(self):
        """One look at the graph; reports changes (see the module doc)."""
        try:
            readers = self.eavesdroppers()
            if readers != self.reported_readers:
                self.reported_readers = readers
                for topic, names in readers.items():
                    msg = (f'unexpected subscriber on {topic}: {", ".join(names)} (it can '
                           'capture every command)')
                    self.node.get_logger().error(msg)
                    self.diag.error('eavesdroppers', msg, **{topic: ', '.join(names)})
                if not readers:
                    self.diag.ok('eavesdroppers', 'no unexpected subscribers')
            found = self.intruders()
        except Exception as exc:   # noqa: BLE001 - a graph query failing must not kill the node
            self.node.get_logger().warning(f'graph check failed: {exc!r}')
            return
        if found == self.reported:
            return
        log = self.node.get_logger()
        for topic, names in found.items():
            if self.reported.get(topic) != names:
                exp = ', '.join(sorted(topics.expected_publishers(topic)))
                log.error(f'intruder on {topic}: {len(names)} publishers {names}, expected '
                          f'only {exp}')
        for topic in set(self.reported) - set(found):
            log.info(f'{topic}: the unexpected publisher is gone')
        self.reported = found
        if found:
            values = {}
            for topic, names in sorted(found.items()):
                values[topic] = f'{len(names)} publishers: {", ".join(names)}'
            strange = {t: n for t, n in found.items()
                       if any(x not in topics.expected_publishers(t) for x in n)}
            first = sorted(strange or found)[0]
            more = f' (and {len(found) - 1} more topics)' if len(found) > 1 else ''
            if strange:
                msg = f'unexpected publisher on {first}: {", ".join(found[first])}{more}'
                self.diag.error(self.NAME, msg, **values)
            else:
                msg = same_name_message(found, first, more)
                self.diag.warn(self.NAME, msg, **values)
            if self.strict and self.on_strict is not None:
                self.on_strict(f'strict: {msg}; stopping rather than following it')
        else:
            self.diag.ok(self.NAME, 'no unexpected publishers')


def _fqn(ns, name):
    ns = ns if ns.endswith('/') else ns + '/'
    return f'{ns}{name}'
