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
The team's Fast DDS profile, config/fastdds_team.xml, for every process that joins a domain.

Each of them (the nodes through :func:`.nodes.lifecycle.run_node`, the recorder, replay, the live
view, ``inject``, ``watch``, the domain probe) calls :func:`use_team_profile` before it
creates its participant. The file says what it changes and why: mainly, a participant
announces itself once as it starts instead of six times in its first half second, the time
in which Fast DDS 3.2.3's announcement deadlock (eProsima/Fast-DDS#6502) struck most. A profile
file the user set (FASTDDS_DEFAULT_PROFILES_FILE; runs across hosts set
config/fastdds_network.xml) is left alone. Plain environment handling, no rclpy.
"""
import os

#: the profile's file name, looked up in the scenario directories (the checkout's config/ or
#: the installed package's share/resilient_mas_ros/config)
PROFILE_FILE = 'fastdds_team.xml'
#: the profile of runs across hosts (``agent --network``), looked up the same way
NETWORK_PROFILE_FILE = 'fastdds_network.xml'
#: where Fast DDS reads the profile file's path, when it creates its first participant
ENV = 'FASTDDS_DEFAULT_PROFILES_FILE'


def shipped_profile(name):
    """Return the path of the shipped profile file ``name`` (config/), or None if absent."""
    from .core.scenario import scenario_dirs
    own = [d / name for d in scenario_dirs() if (d / name).is_file()]
    return str(own[0]) if own else None


def team_profile():
    """Return the path of config/fastdds_team.xml, or None if it is not installed."""
    return shipped_profile(PROFILE_FILE)


def use_network_profile(env):
    """
    Point ``env`` at config/fastdds_network.xml unless the user set a profile file of their own.

    An inherited team profile (:func:`use_team_profile`'s) is not the user's: it is replaced.
    :returns: the profile file in force afterwards.
    :raises FileNotFoundError: the network profile is not installed.
    """
    if env.get(ENV) not in (None, '', team_profile()):
        return env[ENV]
    path = shipped_profile(NETWORK_PROFILE_FILE)
    if path is None:
        from .core.scenario import scenario_dirs
        raise FileNotFoundError(f'{NETWORK_PROFILE_FILE} not found in '
                                f'{", ".join(map(str, scenario_dirs()))}')
    env[ENV] = path
    return path


def use_team_profile(env=os.environ):
    """
    Point ``env`` at the team's profile unless a profile file is already set.

    :param env: the environment to set (default this process's, read by Fast DDS when the
        process creates its first participant).
    :returns: the profile file in force afterwards, or None (none set, none installed).
    """
    if env.get(ENV):
        return env[ENV]
    path = team_profile()
    if path is not None:
        env[ENV] = path
    return path
