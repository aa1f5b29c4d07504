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
The live view of a team: a Foxglove WebSocket server of its topics, on this host.

    ros2 launch resilient_mas_ros live_view.launch.py live:=8765

Arguments: `ros2 launch resilient_mas_ros live_view.launch.py --show-args`.
"""
from resilient_mas_ros.nodes.launch_support import launch_description


def generate_launch_description():
    """Launch description of the live view."""
    return launch_description('live_view')
