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
from resilient_mas_ros.domain_lease import lease_domain, MAX_DOMAIN

sys.path.insert(0, str(Path(__file__).resolve().parent))   # the helpers beside this file

# Domain ids 1..232 (233+ kill the process), each held by a lease (an flock'ed file per domain,
# resilient_mas_ros/domain_lease.py) while a test uses it, so that suites running at the same
# time in several checkouts never share one. Each process walks the range from a point spread
# by its pid, so a domain just released is not the next one it takes.
_domains = itertools.count((os.getpid() * 7) % MAX_DOMAIN)


def lease_test_domain():
    """Return a :class:`DomainLease` of a domain no other process on the machine holds."""
    first = next(_domains)
    return lease_domain(1 + (first + j) % MAX_DOMAIN for j in range(MAX_DOMAIN))


@pytest.fixture
def ros_env():
    """
    Environment for child processes: a fresh ROS_DOMAIN_ID and loopback-only discovery.

    Also applied to this process, so an in-test rclpy Context uses the same domain.
    """
    lease = lease_test_domain()
    dom = lease.domain
    env = dict(os.environ)
    env.update({
        'ROS_DOMAIN_ID': str(dom),
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
        'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp',
        'AMENT_PREFIX_PATH': env.get('AMENT_PREFIX_PATH') or sys.prefix,
        'PYTHONUNBUFFERED': '1',
        'PYTHONFAULTHANDLER': '1',   # a node that crashes (SIGSEGV...) logs its Python stack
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
    lease.release()


@pytest.fixture
def procs(ros_env, tmp_path):
    """Named child processes on the test's domain (:class:`ros_procs.Procs`), stopped after."""
    from ros_procs import Procs
    p = Procs(ros_env, tmp_path / 'logs')
    yield p
    p.stop_all()
