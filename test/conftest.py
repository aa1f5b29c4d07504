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

"""Shared fixtures: ROS isolation per test, and helpers to start real processes."""
import itertools
import os
from pathlib import Path
import sys

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'test'))

# Domain ids 1..230 (233+ kill the process); spread by pid so parallel runs rarely collide.
_domains = itertools.count((os.getpid() * 7) % 100)


def _next_domain():
    return 1 + (next(_domains) % 230)


@pytest.fixture
def ros_env():
    """
    Environment for child processes: a fresh ROS_DOMAIN_ID and loopback-only discovery.

    Also applied to this process, so an in-test rclpy Context uses the same domain.
    """
    dom = _next_domain()
    env = dict(os.environ)
    env.update({
        'ROS_DOMAIN_ID': str(dom),
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
        'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp',
        'AMENT_PREFIX_PATH': env.get('AMENT_PREFIX_PATH') or sys.prefix,
        'PYTHONUNBUFFERED': '1',
    })
    old = {k: os.environ.get(k) for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE',
                                          'RMW_IMPLEMENTATION', 'AMENT_PREFIX_PATH')}
    for k in old:
        os.environ[k] = env[k]
    yield env
    for k, v in old.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v
