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
Several follower nodes in one process (the ROS 2 composition idea, in Python).

``python -m resilient_mas_ros.nodes.followers --ids 1-16 [--trajectory-dir DIR] --ros-args
-p scenario:=... -p mode:=...``: one :class:`~.follower.FollowerNode` per id, each its own rclpy
node in its own namespace ``/follower_<id>`` with the same topics as when it runs alone, all
spun by one executor. The nodes exchange data only through their topics (a node never reads
another's memory); the run parameters on the command line apply to every node, ``agent_id``,
the namespace and (with ``--trajectory-dir``) ``trajectory_file`` are set per node. In a
realtime run they all step in the slot of the lowest id (one wake-up of the process per step).
"""
import argparse
from pathlib import Path
import sys

from .lifecycle import run_node
from .. import topics
from ..launch_specs import parse_ids


def main(args=None):
    """Console script ``followers``."""
    from rclpy.utilities import remove_ros_args

    argv = list(sys.argv if args is None else args)
    ap = argparse.ArgumentParser(prog='followers', description=__doc__.strip().split('\n\n')[0])
    ap.add_argument('--ids', required=True, help='follower ids, e.g. 1-16 or 1,3,5-7')
    ap.add_argument('--trajectory-dir', default='',
                    help='write follower_<id>.npz of every node into this folder')
    opts = ap.parse_args(remove_ros_args(argv)[1:])
    try:
        ids = parse_ids(opts.ids)
    except ValueError as exc:
        print(f'[followers] error: {exc}', file=sys.stderr)
        sys.exit(2)

    def make():
        from .follower import FollowerNode
        nodes = []
        for i in ids:
            over = []
            if opts.trajectory_dir:
                over.append(('trajectory_file',
                             str(Path(opts.trajectory_dir) / f'follower_{i}.npz')))
            nodes.append(FollowerNode(agent_id=i, namespace=topics.follower_ns(i),
                                      overrides=over, slot=min(ids)))
        return nodes

    sys.exit(run_node(make, argv))


if __name__ == '__main__':
    main()
