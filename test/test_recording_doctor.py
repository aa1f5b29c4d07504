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
A recording from scripts/run_scenario.sh is one that rosbag2's tools accept without a warning.

``pymcap-cli doctor`` finds 0 errors and 0 warnings, publish_time is never later than log_time,
ros_distro is filled, every channel carries its QoS profiles and type hash.
"""
import json
import os
import subprocess

from mcap.reader import make_reader
import pytest
from recording_helpers import assert_doctor_clean
from resilient_mas_ros.recording.bag_metadata import parse_qos_yaml
from ros_procs import ROOT
import yaml

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(400)]


@pytest.mark.realtime
def test_run_scenario_recording_is_doctor_clean(tmp_path):
    from conftest import lease_test_domain
    from resilient_mas_ros.domain_lease import LEASED_ENV
    out = tmp_path / 'run'
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    # a bare scenario name, from another directory: names work for run_scenario.sh too
    with lease_test_domain() as lease:   # no other process takes it meanwhile
        env[LEASED_ENV] = str(lease.domain)   # held for the run
        res = subprocess.run(
            ['bash', str(ROOT / 'scripts' / 'run_scenario.sh'), 'paper_theorem4', '--mode',
             'realtime', '--duration', '2', '--json', '--domain', str(lease.domain),
             '--out', str(out)],
            cwd=tmp_path, env=env, capture_output=True, text=True, timeout=360)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    mcap = out / 'paper_theorem4_theorem4.mcap'
    assert json.loads(res.stdout.strip().splitlines()[-1])['runs'][0]['mcap'] == str(mcap)
    assert_doctor_clean(mcap)
    with open(mcap, 'rb') as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        late = sum(1 for _, _, m in reader.iter_messages() if m.publish_time > m.log_time)
        assert late == 0
    bag = yaml.safe_load(meta['rosbag2']['serialized_metadata'])
    assert bag['ros_distro'] == (os.environ.get('ROS_DISTRO') or 'kilted')
    channels = list(summary.channels.values())
    assert len(channels) > 20, [c.topic for c in channels]
    for c in channels:
        assert c.metadata['topic_type_hash'].startswith('RIHS01_'), c.topic
        assert parse_qos_yaml(c.metadata['offered_qos_profiles']), c.topic
