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
A run node's side of the fault channel.

Its ``strict`` / ``fault_key`` parameters, its /diagnostics publisher and its intruder check (used
by leader, followers, monitor, injector).
"""
from rcl_interfaces.msg import ParameterDescriptor

from .diagnostics import Diagnostics
from .graph_watch import GraphWatch
from .lifecycle import fail_run
from ..core.fault_auth import load_key
from ..core.team_auth import team_auth


RUN_ID_DESCRIPTION = ("the run's id (run_scenario.sh's run.json): signed fault commands and "
                      "fault sets must be bound to it ('' = those of any run)")


def declare_run_id(node):
    """Declare the read-only ``run_id`` parameter (injector, followers); return it or None."""
    node.declare_parameter('run_id', '', ParameterDescriptor(description=RUN_ID_DESCRIPTION,
                                                             read_only=True))
    return node.get_parameter('run_id').value or None


def declare_channel_parameters(node, key=True):
    """
    Declare the channel parameters ``strict`` and, with ``key``, ``fault_key``.

    Declare ``strict`` (stop on an intruder) and, with ``key``, ``fault_key`` (path of the run's
    shared key: signed fault commands and fault sets, and the MACs of the team's messages, '' =
    none); returns them as a dict with the loaded key (bytes or None) under ``key``, and sets
    ``node.team_auth`` (a :class:`..core.team_auth.TeamAuth`, None without a key).

    :raises KeyFileError: a key file that is missing, too short or readable by others.
    """
    node.declare_parameter('strict', False, ParameterDescriptor(
        description='stop with an error when another node publishes on a topic this node '
        'reads', read_only=True))
    p = {'strict': bool(node.get_parameter('strict').value), 'key': None}
    if key:
        node.declare_parameter('fault_key', '', ParameterDescriptor(
            description="the run's shared key file: signed fault commands and fault sets, "
            "authenticated team messages ('' = none: an open run)", read_only=True))
        path = node.get_parameter('fault_key').value
        p['fault_key'] = path
        if path:
            p['key'] = load_key(path)
    # the run's key also authenticates the team's messages (core.team_auth): None = open run
    node.team_auth = team_auth(p['key'])
    return p


def channel_checks(node, strict):
    """
    Return the node's /diagnostics publisher and its intruder check.

    Returns ``(diag, watch)``.
    """
    diag = Diagnostics(node)
    watch = GraphWatch(node, diag, strict=strict, on_strict=lambda m: fail_run(node, m))
    return diag, watch
