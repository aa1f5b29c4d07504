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
Whether a run's result can be trusted: the reasons it cannot (a *tainted* run).

A run is tainted when one of its nodes saw a stranger (a publisher of another name on a team
topic; same-name publishers not explained by a planned restart), rejected coordination or data
messages (forged, malformed, of another run), ignored a forged fault set, or when the monitor
scored fewer steps than it expected for another reason than a planned outage (nothing at all,
an agent missing for a while, the run cut short). The orchestrator judges the monitor's summary
with :func:`taint_reasons` and the report a recording, with the same function. ROS-free.
"""
from typing import Iterable, List

from .. import topics

SAME_NAME = 'same-name publishers:'
"""How an intruder check's WARN begins when every publisher bears an expected name."""

# status names (after '<node>: ') that say a node took in something a run must not
INTEGRITY_STATUSES = ('intruders', 'eavesdroppers', 'rejected messages', 'fault sets')


def same_name_message(found, first, more):
    """Return the WARN text for ``found`` topics whose publishers all bear expected names."""
    names = sorted({n for ns in found.values() for n in ns})
    return (f'{SAME_NAME} {", ".join(names)} (a restarted process, or a stranger under its '
            f'name) on {first}: {len(found[first])} publishers{more}')


def same_name_publishers(message: str) -> List[str]:
    """Return the node names of a same-name intruder WARN (``nodes.graph_watch``), else []."""
    if not message.startswith(SAME_NAME):
        return []
    names = message[len(SAME_NAME):].split(' (a restarted process', 1)[0]
    return [n.strip() for n in names.split(',') if n.strip()]


def when(t_s):
    """Return ``'at t = X s'`` for a run time, ``'before the start'`` for None."""
    return 'before the start' if t_s is None else f'at t = {t_s:.2f} s'


def taint_reasons(summary: dict, planned_outages: Iterable[int] = ()) -> List[str]:
    """
    Return why the run of ``summary`` cannot be trusted ([]: nothing found).

    :param summary: a monitor summary or a report of a recording: ``steps_scored``,
        ``steps_expected``, ``outages`` (``[{'from_s', 'to_s', 'missing', ...}]``) and
        ``status_events`` (``core.status_events``).
    :param planned_outages: followers whose outage (and restart) the run planned: their gaps
        and their two processes during the takeover are part of the run.
    """
    planned = {int(i) for i in planned_outages}
    restarts = {f'{topics.follower_ns(i)}/{topics.FOLLOWER_NODE}' for i in planned}
    gap_ok = {f'follower {i}' for i in planned}
    reasons = []
    if not summary.get('steps_scored'):
        reasons.append(f'the monitor scored none of the {summary.get("steps_expected", "?")} '
                       'steps it expected')
    for gap in summary.get('outages') or []:
        unplanned = [w for w in gap.get('missing', []) if w not in gap_ok]
        if unplanned:
            end = 'the end' if gap.get('to_the_end') else f'{gap["to_s"]:.2f} s'
            reasons.append(f'no data from {", ".join(unplanned)} from t = {gap["from_s"]:.2f} s '
                           f'to {end} (not a planned outage): those steps are not scored')
    seen = set()
    for e in summary.get('status_events') or []:
        node, _, check = e['name'].rpartition(': ')
        if check not in INTEGRITY_STATUSES or e['level'] == 'OK':
            continue
        if check == 'intruders':
            names = same_name_publishers(e['message'])
            if names and set(names) <= restarts:
                continue
        key = (node, check)
        if key in seen:   # the first report of each node's check (the summary counts changes)
            continue
        seen.add(key)
        reasons.append(f'{node} {when(e["t_s"])}: {check}: {e["message"]}')
    return reasons


__all__ = ['SAME_NAME', 'INTEGRITY_STATUSES', 'same_name_message', 'same_name_publishers',
           'taint_reasons', 'when']
