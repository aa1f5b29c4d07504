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

"""One design per run: written once, handed to every process, checked on load."""
import json

import numpy as np
import pytest
from resilient_mas_ros.core.design_files import design_for, load_run_design, save_design
from resilient_mas_ros.core.errors import DesignError
from resilient_mas_ros.core.scenario import load_scenario, parse_scenario
from ros_procs import Procs, ROOT, start_team

SC4 = ROOT / 'config' / 'paper_theorem4.yaml'


@pytest.fixture(scope='module')
def sc4():
    """Return the paper's Theorem 4 scenario."""
    return load_scenario(SC4)


@pytest.fixture
def design_file(sc4, tmp_path):
    """Return the scenario's design written as the run's design file."""
    path = tmp_path / 'design.json'
    save_design(design_for(sc4), path)
    return path


def test_loaded_design_is_the_computed_one(sc4, design_file):
    """The handed-over design holds the very same bits as designing in the process."""
    mine, loaded = design_for(sc4), design_for(sc4, design_file=design_file)
    for k in ('K', 'F_o', 'P_s', 'F1', 'F2', 'P_F2'):
        assert np.array_equal(getattr(mine, k), getattr(loaded, k)), k
    assert loaded.fingerprint == mine.fingerprint


def test_design_of_other_settings_is_refused(sc4, design_file):
    """A design made for other settings (here another coupling gain c) is refused by name."""
    import yaml
    raw = yaml.safe_load(SC4.read_text())
    raw['design']['c'] = 20.0
    other = parse_scenario(raw, str(SC4))
    with pytest.raises(DesignError, match='was made for other settings'):
        load_run_design(design_file, other)


def test_edited_design_is_refused(sc4, design_file):
    """An edited gain (fingerprint left as it was) fails the cheap re-verification."""
    d = json.loads(design_file.read_text())
    d['K'][0][0] += 1e-3
    design_file.write_text(json.dumps(d))
    with pytest.raises(DesignError, match='K does not match the design equations'):
        load_run_design(design_file, sc4)


def test_design_without_the_protocols_gains_is_refused(sc4, design_file):
    """A design lacking the H-infinity gains cannot serve Theorem 4."""
    d = json.loads(design_file.read_text())
    d.update(F1=None, F2=None, P_F2=None, hinf_certificate=None, hinf_error='removed')
    design_file.write_text(json.dumps(d))
    with pytest.raises(DesignError, match='needs the H-infinity gains'):
        load_run_design(design_file, sc4, 'theorem4')
    assert load_run_design(design_file, sc4, 'standard').F1 is None


@pytest.mark.ros
@pytest.mark.timeout(120)
def test_follower_refuses_a_foreign_design_file(ros_env, tmp_path):
    """A follower handed the design of another scenario exits 2 with one clear line."""
    import yaml
    raw = yaml.safe_load(SC4.read_text())
    raw['design']['c'] = 20.0
    path = tmp_path / 'other.json'
    save_design(design_for(parse_scenario(raw, str(SC4))), path)
    procs = Procs(ros_env, tmp_path / 'logs')
    try:
        start_team(procs, 'config/paper_theorem4.yaml', followers=[1], injector=False,
                   leader=False, follower_extra={1: {'design_file': str(path)}})
        codes = procs.wait(['follower_1'], timeout=60)
    finally:
        procs.stop_all()
    assert codes['follower_1'] == 2, codes
    assert 'was made for other settings' in procs.log('follower_1'), procs.log('follower_1')
