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
Recordings of a run: MCAP files rosbag2 accepts, written by the recorder node, read back here.

ROS-free on purpose (no rclpy import): :mod:`.msgdef` builds the ``ros2msg`` schema text of a
type from the installed ``.msg`` files, :mod:`.mcap_io` writes and reads the MCAP layout,
:mod:`.queue_writer` moves the file work off the ROS callback thread, :mod:`.playback` holds
the replay's selection and timing, :mod:`.cli` the ``resilient-mas`` subcommands on
recordings. The nodes (``nodes/recorder.py``, ``nodes/replay.py``) are plumbing around these.
"""
