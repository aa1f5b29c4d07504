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

"""The team's Fast DDS profile (config/fastdds_team.xml): who takes it, and what it does."""
from pathlib import Path
import socket
import subprocess
import sys
import time

import pytest
from resilient_mas_ros.fastdds_profile import ENV, team_profile, use_team_profile

ROOT = Path(__file__).resolve().parents[1]
TEAM = str(ROOT / 'config' / 'fastdds_team.xml')


def test_the_team_profile_is_taken_when_none_is_set_and_a_set_one_stays():
    env = {}
    assert use_team_profile(env) == TEAM and env == {ENV: TEAM}
    assert team_profile() == TEAM
    mine = {ENV: '/somewhere/mine.xml'}
    assert use_team_profile(mine) == '/somewhere/mine.xml' and mine == {ENV: '/somewhere/mine.xml'}


def test_the_network_profile_replaces_none_or_the_team_profile_and_must_exist(monkeypatch):
    from resilient_mas_ros import fastdds_profile
    network = str(ROOT / 'config' / 'fastdds_network.xml')
    for env in ({}, {ENV: ''}, {ENV: TEAM}):
        assert fastdds_profile.use_network_profile(env) == network and env == {ENV: network}
    mine = {ENV: '/somewhere/mine.xml'}
    assert fastdds_profile.use_network_profile(mine) == '/somewhere/mine.xml'
    monkeypatch.setattr(fastdds_profile, 'NETWORK_PROFILE_FILE', 'no_such_profile.xml')
    with pytest.raises(FileNotFoundError, match='no_such_profile.xml not found in .*config'):
        fastdds_profile.use_network_profile({})


ANNOUNCER = ('import rclpy, time; rclpy.init(); n = rclpy.create_node("announcer"); '
             'print("up", flush=True); time.sleep(2.5)')


def _announcements(ros_env, profile):
    """
    Return the arrival times (s, from the first) of a new participant's discovery messages.

    A socket on participant id 1's metatraffic port of the domain, on loopback, receives what
    a participant (id 0, the domain's first) sends to its localhost initial peers.
    """
    dom = int(ros_env['ROS_DOMAIN_ID'])
    env = dict(ros_env, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.pop(ENV, None)
    if profile:
        env[ENV] = profile
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(('127.0.0.1', 7410 + 250 * dom + 2))
        s.settimeout(0.05)
        proc = subprocess.Popen([sys.executable, '-c', ANNOUNCER], env=env)
        got, deadline = [], time.monotonic() + 60
        try:
            while proc.poll() is None and time.monotonic() < deadline:
                try:
                    data = s.recv(65536)
                except socket.timeout:
                    continue
                if data[:4] == b'RTPS':
                    got.append(time.monotonic())
        finally:
            proc.kill()
            proc.wait()
    assert got, 'the participant sent nothing to its localhost initial peers'
    return [t - got[0] for t in got]


@pytest.mark.ros
def test_a_participant_of_the_team_announces_itself_once_as_it_starts(ros_env):
    """
    With config/fastdds_team.xml: one announcement in the first 1.5 s (then the 3 s period).

    Fast DDS's default, measured beside it so that the check can fail: the first and 5 more
    0.1 s apart. The fewer announcements, the fewer chances of eProsima/Fast-DDS#6502.
    """
    team = _announcements(ros_env, TEAM)
    default = _announcements(ros_env, None)
    assert len([t for t in team if t < 1.5]) == 1, team
    assert len([t for t in default if t < 1.5]) >= 4, default
