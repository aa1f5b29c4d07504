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
When the leader may start a run: every reader of a run stream is matched, both ways.

State streams are reliable and volatile (``nodes.qos.STATE_QOS``): a reader gets every sample
published after its subscription and the publisher's writer have matched each other, and none
from before. So no participant loses step 0 (lockstep: no step at all) if the run starts only
once every participant's needed subscriptions are matched on both sides. Every participant (each
follower, and each client the leader is told to wait for: monitor, recorder) announces, on its
latched ready topic:

* ``needs``: the topics it must receive from step 0 (a follower: its in-neighbors' shared
  vectors and the leader's state if pinned; the monitor: leader state and ground truths; the
  recorder: the run streams it records);
* ``reads``: ``{topic: publishers matched}`` of its subscriptions (the reader side);
* ``outputs``: ``{topic: [subscriptions matched, subscriptions discovered]}`` of its state
  publishers (the writer side; discovered = on the ROS graph as the publisher's node sees it).

:func:`missing` turns the announcements (and the leader's own outputs) into what is not yet
matched; the leader starts when nothing is. A writer must have matched at least as many
subscriptions as participants need it, and at least as many as its node has discovered (so an
extra reader, such as the fault injector's clock subscription or an echo, cannot stand in for a
participant that is discovered but not matched yet). Counts only grow during start-up, so an
announcement that is a moment old errs on the safe side. Plain data, no rclpy: unit-tested.
"""


def _count(v):
    """
    Return a non-negative count from an announcement, 0 for anything else.

    Return a non-negative count from an announcement, 0 for anything else (a stranger's garbage
    cannot crash the leader, nor count as a match).
    """
    return v if isinstance(v, int) and not isinstance(v, bool) and v > 0 else 0


def _writer(v):
    """Return ``(matched, discovered)`` of an ``outputs`` value (a count, or a pair of counts)."""
    if isinstance(v, (list, tuple)) and len(v) == 2:
        return _count(v[0]), _count(v[1])
    return _count(v), 0


def _mapping(v):
    return v if isinstance(v, dict) else {}


def missing(participants, leader_outputs):
    """
    Return what keeps the run from starting, as a list of short sentences (empty: start).

    Parameters
    ----------
    participants : dict of str to dict
        ``name -> {'needs': [topic], 'reads': {topic: int}, 'outputs': {topic: int or
        [matched, discovered]}}``; anything malformed counts as not matched.
    leader_outputs : dict
        The leader's own state publishers, as ``outputs``.

    """
    outputs = dict(leader_outputs)
    for p in participants.values():
        outputs.update({t: v for t, v in _mapping(p.get('outputs')).items()
                        if isinstance(t, str)})
    readers = {t: [] for t in outputs}
    out = []
    for name, p in sorted(participants.items()):
        reads = _mapping(p.get('reads'))
        needs = p.get('needs')
        for t in needs if isinstance(needs, list) else []:
            if not isinstance(t, str) or t not in outputs:
                continue   # nobody publishes it in this run (e.g. evaluation topics off)
            readers[t].append(name)
            if _count(reads.get(t)) < 1:
                out.append(f'{name} has not matched the publisher of {t} yet')
    for t, names in sorted(readers.items()):
        matched, discovered = _writer(outputs[t])
        if matched < len(names):
            out.append(f'{t} has matched {matched} of its {len(names)} readers '
                       f'({", ".join(names)})')
        elif matched < discovered:
            out.append(f'{t} has matched {matched} of the {discovered} subscriptions its '
                       'publisher discovered')
    return out
