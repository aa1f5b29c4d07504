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

Its protocol block, run as written, adds a sixth protocol that the whole in-process stack then
uses; its fault-profile block a ninth profile that scenario files, both engines, sweeps, fault
commands and ``inject`` then accept (both registered at test time, unregistered after).
"""
import json
import math
import re

import numpy as np
import pytest
from resilient_mas_ros import cli
from resilient_mas_ros import study
from resilient_mas_ros.core import fault_profiles, faults, protocols
from resilient_mas_ros.core.design_files import design_for
from resilient_mas_ros.core.fault_commands import parse_command
from resilient_mas_ros.core.scenario import load_scenario, parse_scenario
from resilient_mas_ros.core.simulator import simulate
from resilient_mas_ros.recording.analysis import plot, report, RunSeries
from ros_procs import ROOT
import yaml

NAME = 'integral_standard'


def docs_block(heading):
    """Return the python block under ``heading`` of docs/extending.md."""
    text = (ROOT / 'docs' / 'extending.md').read_text()
    section = text.split(heading, 1)[1].split('\n## ', 1)[0]
    blocks = re.findall(r'```python\n(.*?)```', section, re.S)
    assert len(blocks) == 1, f'the section {heading!r} should hold exactly one python block'
    return blocks[0]


def docs_class(heading, name):
    """Run the python block under ``heading`` of docs/extending.md; return its class ``name``."""
    namespace = {}
    exec(compile(docs_block(heading), 'docs/extending.md', 'exec'), namespace)
    return namespace[name]


@pytest.fixture
def toy():
    """Register the docs' protocol by running its block; unregister afterwards."""
    assert NAME not in protocols.PROTOCOLS
    yield docs_class('## A new protocol', 'IntegralStandard')
    protocols.unregister_protocol(NAME)
    assert NAME not in protocols.PROTOCOLS


def _scenario(tmp_path, duration=2.0, protocol=NAME, base='paper_theorem3'):
    """Write ``config/BASE.yaml`` with ``protocol`` and ``duration``; return its path."""
    raw = yaml.safe_load((ROOT / 'config' / f'{base}.yaml').read_text())
    raw['protocol'] = protocol
    raw['simulation']['duration'] = duration
    path = tmp_path / f'{protocol}.yaml'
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


# --- the fault profile of the docs ---------------------------------------------------------------

PROFILE = 'square_wave'


@pytest.fixture
def square():
    """Register the docs' fault profile by running its block; unregister afterwards."""
    assert PROFILE not in fault_profiles.PROFILES
    yield docs_class('## A new fault profile', 'SquareWave')
    fault_profiles.unregister_profile(PROFILE)
    assert PROFILE not in fault_profiles.PROFILES


def _square(t, onset, period, amplitude):
    return amplitude if math.floor(2.0 * (t - onset) / period) % 2 == 0 else -amplitude


def _fault_scenario(tmp_path, amplitude=0.4):
    raw = yaml.safe_load((ROOT / 'config' / 'paper_theorem3.yaml').read_text())
    raw['faults'].append({'agents': [2], 'channel': 'sensor', 'profile': PROFILE,
                          'amplitude': amplitude, 'period': 0.5, 'components': ['y1'],
                          'onset': 0.25, 'duration': 1.0})
    raw['simulation']['duration'] = 2.0
    path = tmp_path / 'square.yaml'
    path.write_text(yaml.safe_dump(raw))
    return path


def test_profile_registry_and_validation(square):
    """The class alone gives the name, the parameters, their defaults and their check."""
    assert fault_profiles.PROFILES[PROFILE] is square
    assert list(fault_profiles.PROFILES)[-1] == PROFILE
    f = faults.make_fault({'profile': PROFILE, 'amplitude': [0.1, 0.2], 'components': [0, 2]}, 4)
    assert f.params['period'] == 1.0 and f.time_only
    assert f.dense(0.6, None).tolist() == [-0.1, 0.0, -0.2, 0.0]
    with pytest.raises(fault_profiles.FaultSpecError, match='period must be > 0'):
        faults.make_fault({'profile': PROFILE, 'amplitude': 1.0, 'period': 0.0}, 4)
    with pytest.raises(fault_profiles.FaultSpecError, match='needs parameter'):
        faults.make_fault({'profile': PROFILE}, 4)


def test_profile_in_a_scenario_both_engines(square, tmp_path):
    """A scenario file schedules it; both engines apply exactly the block's square wave."""
    sc = load_scenario(_fault_scenario(tmp_path))
    d = design_for(sc)
    fast, exact = simulate(sc, d, engine='batched'), simulate(sc, d, engine='agents')
    assert np.allclose(fast.x, exact.x, rtol=0, atol=1e-12)
    sine = 0.5 * np.sin(exact.t)                    # the scenario's own sensor fault
    want = np.array([_square(t, 0.25, 0.5, 0.4) if 0.25 <= t < 1.25 else 0.0
                     for t in exact.t])
    for run in (fast, exact):
        assert np.allclose(run.delta_s[1, :, 0], sine + want, rtol=0, atol=1e-12)
        assert np.allclose(run.delta_s[1, :, 1], sine, rtol=0, atol=1e-12)
        assert np.allclose(run.delta_s[0, :, 0], sine, rtol=0, atol=1e-12)


def test_profile_in_a_sweep(square, tmp_path):
    """A sweep sets its parameter like any other: a larger square wave, a larger index."""
    path = _fault_scenario(tmp_path)
    fault = len(yaml.safe_load(path.read_text())['faults']) - 1
    key = f'faults.{fault}.amplitude'
    rows, _ = study.sweep(path, sets=[study.parse_set(f'{key}=0.0,20.0')], seeds=(1,),
                          protocols=['standard'], jobs=1, progress=False)
    rows = sorted(rows, key=lambda r: r[key])
    assert len(rows) == 2 and rows[0]['index_max'] < rows[1]['index_max']


def test_profile_in_fault_commands_and_inject(square, capsys):
    """The injector's parser and ``resilient-mas inject set --profile`` take it."""
    sc = load_scenario(ROOT / 'config' / 'paper_theorem3.yaml')
    cmd = parse_command(json.dumps({'command': 'set', 'agent': 2, 'channel': 'actuator',
                                    'profile': PROFILE, 'amplitude': 0.3, 'period': 2.0}),
                        sc.plant, sc.graph.num_followers, now=1.0)
    assert cmd.spec['profile'] == PROFILE and cmd.spec['period'] == 2.0
    assert cmd.spec['onset'] == 1.0
    assert cli.main(['inject', 'set', '--agent', '2', '--channel', 'sensor', '--profile', PROFILE,
                     '--param', 'amplitude=0.3', '--param', 'period=2', '--print-only']) == 0
    sent = json.loads(capsys.readouterr().out.splitlines()[0])
    assert sent['profile'] == PROFILE and sent['amplitude'] == 0.3 and sent['period'] == 2


# --- a toy H-infinity protocol -------------------------------------------------------------------

HINF = 'toy_hinf'


@pytest.fixture
def toy_hinf():
    """Theorem 2's observer under another name: a class that only names itself."""
    assert HINF not in protocols.PROTOCOLS

    @protocols.register_protocol
    class ToyHinf(protocols.protocol_class('theorem2')):
        """Eqs. (23)-(27) again: certified on the sensor channel, as its parent."""

        name = HINF

    yield ToyHinf
    protocols.unregister_protocol(HINF)
    assert HINF not in protocols.PROTOCOLS


def _as_recorded(result, sc, design, scenario_text):
    """Shape the in-process run as a recording's series (what report and plot read)."""
    return RunSeries(
        path='in-process', protocol=result.protocol, mode='lockstep', scenario_name=sc.name,
        start={}, t=result.t, x0=result.x0, x=result.x, xbar=result.xbar,
        delta_s=result.delta_s, delta_a=result.delta_a, estimates=result.estimates,
        index=result.index, index_components=result.index_components,
        state_names=sc.plant.state_names, input_names=sc.plant.input_names, complete=True,
        problem='', scenario_text=scenario_text,
        design=json.loads(json.dumps(design.to_dict())),
        shared=result.protocol_state[:, :, :sc.plant.n])


def test_hinf_protocol_through_design_simulate_certify_sweep_report_plot(toy_hinf, tmp_path,
                                                                         capsys):
    """
    Design, simulate, certify, sweep, report and plot take it from the class alone.

    It is Theorem 2 renamed, so each must give what it gives for Theorem 2.
    """
    assert HINF in protocols.certifiable_protocols() and toy_hinf.needs_hinf()
    path = _scenario(tmp_path, 4.0, HINF, 'paper_theorem2')
    sc = load_scenario(path)
    d = design_for(sc)
    assert d.F1 is not None and d.hinf_certificate is not None
    toy = simulate(sc, d)
    ref = simulate(sc, d, protocol='theorem2')
    assert np.array_equal(toy.x, ref.x) and np.array_equal(toy.index, ref.index)

    assert cli.main(['certify', str(path), '--length', '4', '--rise', '1', '--tail', '2',
                     '--json']) == 0
    cert = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert cert['protocol'] == HINF and cert['channel'] == 'sensor'
    assert 0 < cert['measured_ratio'] <= cert['gamma_certified']

    rows, _ = study.sweep(path, seeds=(1,), protocols=[HINF, 'theorem2'], jobs=1,
                          progress=False)
    mine, parent = ({m: r[m] for m in study.METRICS} for r in rows)
    assert mine == parent

    run = _as_recorded(toy, sc, d, path.read_text())
    rep = report(run)
    assert 'ratio' in rep['hinf_empirical'], rep['hinf_empirical']
    assert [e['truth'] for e in rep['estimates']] == ['delta_s'] * sc.num_followers
    pngs = plot([run], tmp_path / 'plots')
    assert [p.name for p in pngs] == [f'{sc.name}_{HINF}_lockstep.png',
                                      f'{sc.name}_{HINF}_estimates.png']
    assert all(p.stat().st_size > 10_000 for p in pngs)
