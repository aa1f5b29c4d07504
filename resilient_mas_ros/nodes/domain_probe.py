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
A short-lived probe node: whether a ROS domain is free for a run (run_scenario checks it).

A domain is taken when a team's node is up on it, or any node publishes on a team topic
(``topics.is_team_topic``: a stranger's start signal, states or diagnostics would mix with the
run's). Observers are not counted: ``ros2 topic echo``, rqt, the ros2cli daemon only read, or
publish outside the team's topics; the live view publishes only its status and its clients'
fault commands (``topics.observer_publishes``).
"""
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor

from .graph_watch import UNKNOWN_NAME
from .peers import node_name
from .. import topics
from ..fastdds_profile import use_team_profile

PROBE_NODE = 'rmas_domain_probe'


def _occupants(node):
    """Return the team's nodes and the publishers of team topics ``node`` sees on its domain."""
    found = {name for name in (f'{ns.rstrip("/")}/{n}' for n, ns in
                               node.get_node_names_and_namespaces() if n != PROBE_NODE)
             if topics.is_team_node(name)}
    for topic, _ in node.get_topic_names_and_types():
        if not topics.is_team_topic(topic):
            continue
        for info in node.get_publishers_info_by_topic(topic):
            if info.node_name == PROBE_NODE or topics.observer_publishes(node_name(info), topic):
                continue
            # endpoints are discovered before the names of their nodes
            found.add(f'(a node not named yet, publishing on {topic})'
                      if info.node_name in ('', UNKNOWN_NAME) else node_name(info))
    return sorted(found)


def other_nodes(domain, window):
    """
    Return the nodes that take ``domain`` (see the module doc), seen within ``window`` seconds.

    Empty: the domain is free for a run.
    """
    use_team_profile()
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        node = rclpy.create_node(PROBE_NODE, context=ctx,
                                 enable_rosout=False, start_parameter_services=False)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        deadline = time.monotonic() + window
        names = []
        while time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.1)
            names = _occupants(node)
            if names:
                break
        node.destroy_node()
        return names
    finally:
        rclpy.try_shutdown(context=ctx)
