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

"""A short-lived probe node: which ROS nodes are on a domain (run_scenario checks it is free)."""
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor


def _nameless(node):
    """Return a node whose endpoints are on the graph while its name is not (yet), else []."""
    own = '/parameter_events'   # the probe's only endpoint
    others = sorted(t for t, _ in node.get_topic_names_and_types() if t != own)
    if others or node.count_publishers(own) > 1:
        return [f'(a node not named yet, on {", ".join(others[:3]) or own})']
    return []


def other_nodes(domain, window):
    """Names of the ROS nodes seen on ``domain`` within ``window`` seconds (empty: free)."""
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        node = rclpy.create_node('rmas_domain_probe', context=ctx,
                                 enable_rosout=False, start_parameter_services=False)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        deadline = time.monotonic() + window
        names = []
        while time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.1)
            names = sorted({f'{ns.rstrip("/")}/{n}' for n, ns in
                            node.get_node_names_and_namespaces() if n != 'rmas_domain_probe'})
            if not names:   # endpoints are discovered before the names of their nodes
                names = _nameless(node)
            if names:
                break
        node.destroy_node()
        return names
    finally:
        rclpy.try_shutdown(context=ctx)
