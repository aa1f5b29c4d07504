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
``resilient-mas replay``: republish a recording with its original timing (starts a node).

The options are defined in :mod:`resilient_mas_ros.recording.playback` (the ``replay`` node
script shares them); the node, and with it rclpy, is imported only when the verb runs.
"""
from ..recording.playback import add_replay_arguments


def _replay(args):
    from ..nodes.replay import run   # the node, and rclpy, only when the verb runs
    return run(args, prog='resilient-mas replay')


def register(subparsers):
    """Add this module's subcommands to the ``resilient-mas`` parser."""
    p = subparsers.add_parser(
        'replay', help='republish a recording with its original timing',
        description='Republish the topics of an MCAP recording with the original timing '
                    '(log-time deltas). A truncated file (killed recorder) plays up to its '
                    'last complete chunk, with a warning.')
    add_replay_arguments(p)
    p.set_defaults(func=_replay)
