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
The whole team of a scenario, one process each.

The whole team of a scenario (fault injector, monitor, followers, leader; the recorder with
record:=true), one process each. The launch ends when the run is finished.

    ros2 launch resilient_mas_ros team.launch.py mode:=realtime record:=true

Arguments: `ros2 launch resilient_mas_ros team.launch.py --show-args`.
"""
from resilient_mas_ros.nodes.launch_support import launch_description


def generate_launch_description():
    """Launch description of the team."""
    return launch_description('team')
