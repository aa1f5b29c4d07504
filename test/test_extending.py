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
The "Extending" page of the docs (docs/extending.md), followed literally.

Its protocol block, run as written, adds a sixth protocol that the whole in-process stack then uses
(registered at test time).
"""
import json
import re

import numpy as np
import pytest
from resilient_mas_ros import cli
from resilient_mas_ros.core import protocols
from resilient_mas_ros.core.design import design_for
from resilient_mas_ros.core.scenario import load_scenario, parse_scenario
from resilient_mas_ros.core.simulator import simulate
from ros_procs import ROOT
import yaml

NAME = 'integral_standard'


def docs_protocol_block():
    """Return the python block under "## A new protocol" of docs/extending.md."""
    text = (ROOT / 'docs' / 'extending.md').read_text()
    section = text.split('## A new protocol', 1)[1].split('\n## ', 1)[0]
    blocks = re.findall(r'```python\n(.*?)```', section, re.S)
    assert len(blocks) == 1, 'the section should hold exactly one python block'
    return blocks[0]


@pytest.fixture
def toy():
    """Register the docs' protocol by running its block; unregister afterwards."""
    assert NAME not in protocols.PROTOCOLS
    namespace = {}
    exec(compile(docs_protocol_block(), 'docs/extending.md', 'exec'), namespace)
    yield namespace['IntegralStandard']
    protocols.unregister_protocol(NAME)
    assert NAME not in protocols.PROTOCOLS


def _scenario(tmp_path, duration=2.0):
    raw = yaml.safe_load((ROOT / 'config' / 'paper_theorem3.yaml').read_text())
    raw['protocol'] = NAME
    raw['simulation']['duration'] = duration
    path = tmp_path / 'toy.yaml'
    path.write_text(yaml.safe_dump(raw))
    return path


def test_registry_knows_it(toy):
    """Name, shared meaning, gains and estimates come from the class alone."""
    assert protocols.PROTOCOLS[-1] == NAME and len(protocols.PROTOCOLS) == 6
    assert protocols.SHARED_MEANING[NAME] == 'measurement'
    assert protocols.protocol_class(NAME) is toy and not toy.needs_hinf()
    assert toy.estimate_labels() == ['consensus_error_integral']


def test_scenario_file_and_both_engines(toy, tmp_path):
    """
    A scenario file names it; both engines run it; its state integrates the consensus error of eq.

    (5) exactly as the block says (z[k] = dt * sum of e over the steps before).
    """
    sc = load_scenario(_scenario(tmp_path))
    assert sc.protocol == NAME
    d = design_for(sc)
    fast, exact = simulate(sc, d, engine='batched'), simulate(sc, d, engine='agents')
    assert np.allclose(fast.x, exact.x, rtol=0, atol=1e-12)
    assert np.all(np.isfinite(fast.index))
    z = exact.estimates['consensus_error_integral']          # (N, T, n)
    g = sc.graph
    for i in g.agent_ids:
        e = -(sum(g.in_neighbors(i).values()) + g.pin(i)) * exact.xbar[i - 1] \
            + g.pin(i) * exact.x0
        for j, a in g.in_neighbors(i).items():
            e = e + a * exact.xbar[j - 1]
        want = np.vstack([np.zeros(sc.plant.n), np.cumsum(e[:-1], axis=0) * sc.dt])
        assert np.allclose(z[i - 1], want, rtol=1e-9, atol=1e-12), f'follower {i}'


def test_cli_simulates_it(toy, tmp_path, capsys):
    """``resilient-mas simulate`` accepts it from the file and as --protocol."""
    path = _scenario(tmp_path, duration=1.0)
    assert cli.main(['simulate', str(path), '--json']) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out['protocol'] == NAME and np.isfinite(out['index_mean_last_third'])
    other = tmp_path / 'std.yaml'
    raw = yaml.safe_load(path.read_text())
    raw['protocol'] = 'standard'
    other.write_text(yaml.safe_dump(raw))
    assert cli.main(['simulate', str(other), '--protocol', NAME, '--json']) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])['protocol'] == NAME


def test_unknown_without_registration(tmp_path):
    """Without the block the name is refused (the registry is the one home)."""
    raw = yaml.safe_load((ROOT / 'config' / 'paper_theorem3.yaml').read_text())
    raw['protocol'] = NAME
    with pytest.raises(ValueError, match='protocol'):
        parse_scenario(raw)
