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

"""Scenario files: every malformed entry is one ScenarioError naming its key."""
import copy
import dataclasses
from pathlib import Path
import re
import warnings

import numpy as np
from paths import CONFIG
import pytest
from resilient_mas_ros.core.design import CouplingWarning
from resilient_mas_ros.core.design_files import compute_design
from resilient_mas_ros.core.errors import DesignError, ScenarioError
from resilient_mas_ros.core.protocols import PROTOCOLS
from resilient_mas_ros.core.scenario import load_scenario, parse_scenario
import yaml

CONFIG_FILES = sorted(CONFIG.glob('*.yaml'))
DELETE = object()


@pytest.fixture(scope='module')
def base_raw():
    return yaml.safe_load((CONFIG / 'paper_theorem3.yaml').read_text())


def mutated(raw, path, value):
    raw = copy.deepcopy(raw)
    node = raw
    for k in path[:-1]:
        node = node[k]
    if value is DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return raw


NAN = float('nan')
LINEAR_2 = {'model': 'linear', 'A': [[0, 1], [-1, 0]], 'B': [[0], [1]]}

# (id, path into the paper_theorem3 dict, new value, key the error must name)
MALFORMED = [
    ('unknown top-level key', ('bogus',), 1, '(top level)'),
    ('plant not a mapping', ('plant',), 'two_mass_spring', 'plant'),
    ('unknown plant model', ('plant', 'model'), 'three_mass', 'plant.model'),
    ('negative spring constant', ('plant', 'params', 'k1'), -3.0, 'plant.params.k1'),
    ('spring constant as text', ('plant', 'params', 'm2'), 'heavy', 'plant.params.m2'),
    ('unknown plant parameter', ('plant', 'params', 'k3'), 1.0, 'plant.params'),
    ('linear plant without B', ('plant',), {'model': 'linear', 'A': [[0, 1], [-1, 0]]},
     'plant.B'),
    ('linear plant with non-square A', ('plant',),
     {'model': 'linear', 'A': [[0, 1, 0], [-1, 0, 0]], 'B': [[0], [1]]}, 'plant.A'),
    ('linear plant with B of wrong rows', ('plant',),
     {'model': 'linear', 'A': [[0, 1], [-1, 0]], 'B': [[0], [1], [2]]}, 'plant.B'),
    ('linear plant with text matrix', ('plant',), dict(LINEAR_2, A='abc'), 'plant'),
    ('graph missing pinning', ('graph', 'pinning'), DELETE, 'graph.pinning'),
    ('graph adjacency of wrong size', ('graph', 'adjacency'), [[0, 1], [1, 0]], 'graph'),
    ('graph without spanning tree', ('graph', 'adjacency'),
     [[0, 0, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1], [0, 0, 1, 0]], 'graph'),
    ('graph with self loop', ('graph', 'adjacency'),
     [[1, 0, 0, 1], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]], 'graph'),
    ('graph with unknown key', ('graph', 'weights'), [1], 'graph'),
    ('bad protocol name', ('protocol',), 'theorem5', 'protocol'),
    ('Q of wrong shape', ('design', 'Q'), [[1, 0], [0, 1]], 'design.Q'),
    ('Q not positive definite', ('design', 'Q'), [1, 1, -1, 1], 'design.Q'),
    ('Q not symmetric', ('design', 'Q'),
     [[1, 0.5, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], 'design.Q'),
    ('Q with nan', ('design', 'Q'), [1, NAN, 1, 1], 'design.Q'),
    ('R zero', ('design', 'R'), 0, 'design.R'),
    ('R as text', ('design', 'R'), 'one', 'design.R'),
    ('Q_s of the state size instead of 2n', ('design', 'Q_s'), [1, 1, 1, 1], 'design.Q_s'),
    ('Qbar negative definite', ('design', 'hinf', 'Qbar'), -1.0, 'design.hinf.Qbar'),
    ('c as text', ('design', 'c'), 'fifteen', 'design.c'),
    ('c negative', ('design', 'c'), -15, 'design.c'),
    ('c boolean', ('design', 'c'), True, 'design.c'),
    ('a_s zero', ('design', 'a_s'), 0.0, 'design.a_s'),
    ('allow_low_coupling not boolean', ('design', 'allow_low_coupling'), 'yes',
     'design.allow_low_coupling'),
    ('unknown design key', ('design', 'K'), [1, 2, 3, 4], 'design'),
    ('unknown hinf method', ('design', 'hinf', 'method'), 'magic', 'design.hinf.method'),
    ('unknown hinf start', ('design', 'hinf', 'start'), 'random', 'design.hinf.start'),
    ('hinf maxiter zero', ('design', 'hinf', 'maxiter'), 0, 'design.hinf.maxiter'),
    ('hinf gamma as text', ('design', 'hinf', 'gamma'), 'x', 'design.hinf.gamma'),
    ('gains_file not a string', ('design', 'gains_file'), 3, 'design.gains_file'),
    ('faults not a list', ('faults',), {'channel': 'sensor'}, 'faults'),
    ('fault entry not a mapping', ('faults', 0), 'sinusoid', 'faults[0]'),
    ('unknown fault channel', ('faults', 0, 'channel'), 'radio', 'faults[0].channel'),
    ('unknown fault profile', ('faults', 1, 'profile'), 'gremlin', 'faults[1]'),
    ('fault amplitude as text', ('faults', 0, 'amplitude'), 'big', 'faults[0]'),
    ('fault with negative duration', ('faults', 0, 'duration'), -1.0, 'faults[0]'),
    ('unknown sensor component name', ('faults', 0, 'components'), ['y3'],
     'faults[0].components'),
    ('actuator component named like a state', ('faults', 1, 'components'), ['y1'],
     'faults[1].components'),
    ('sensor component index out of range', ('faults', 0, 'components'), [4], 'faults[0]'),
    ('fault agent out of range', ('faults', 0, 'agents'), [5], 'faults[0].agents'),
    ('fault agents empty', ('faults', 0, 'agents'), [], 'faults[0].agents'),
    ('duration not a multiple of dt', ('simulation', 'duration'), 30.0005,
     'simulation.duration'),
    ('duration shorter than dt', ('simulation', 'duration'), 0.0001, 'simulation.duration'),
    ('negative dt', ('simulation', 'dt'), -0.001, 'simulation.dt'),
    ('zero dt', ('simulation', 'dt'), 0, 'simulation.dt'),
    ('dt as text', ('simulation', 'dt'), '1ms', 'simulation.dt'),
    ('zero realtime rate', ('simulation', 'realtime_rate'), 0, 'simulation.realtime_rate'),
    ('unknown simulation key', ('simulation', 'steps'), 10, 'simulation'),
    ('negative seed', ('initial', 'seed'), -1, 'initial.seed'),
    ('fractional seed', ('initial', 'seed'), 1.5, 'initial.seed'),
    ('boolean seed', ('initial', 'seed'), True, 'initial.seed'),
    ('low not below high', ('initial', 'high'), -1.0, 'initial.high'),
    ('leader state of wrong size', ('initial', 'leader'), [0, 0, 0], 'initial.leader'),
    ('leader state with nan', ('initial', 'leader'), [0, 0, 0, NAN], 'initial.leader'),
    ('three follower states for four followers', ('initial', 'followers'),
     [[0, 0, 0, 0]] * 3, 'initial.followers'),
    ('one follower state of wrong size', ('initial', 'followers'),
     [[0, 0, 0, 0], [0, 0, 0, 0], [0, 0], [0, 0, 0, 0]], 'initial.followers[2]'),
    ('unknown initial key', ('initial', 'x0'), [0, 0, 0, 0], 'initial'),
    ('unknown index component', ('metrics', 'index_components'), ['z'],
     'metrics.index_components'),
    ('index component out of range', ('metrics', 'index_components'), [7],
     'metrics.index_components'),
    ('metrics not a mapping', ('metrics',), ['y1'], 'metrics'),
]


@pytest.mark.parametrize('label, path, value, key', MALFORMED, ids=[c[0] for c in MALFORMED])
def test_malformed_scenario_raises_scenario_error_naming_the_key(base_raw, label, path, value,
                                                                 key):
    raw = mutated(base_raw, path, value)
    with pytest.raises(ScenarioError) as info:
        parse_scenario(raw, 'case.yaml')
    assert info.value.key == key, str(info.value)
    assert str(info.value).startswith(key + ':'), str(info.value)
    assert isinstance(info.value, ValueError)


def test_malformed_case_list_is_large_and_covers_every_section():
    assert len(MALFORMED) >= 20
    sections = {c[1][0] for c in MALFORMED}
    assert {'plant', 'graph', 'protocol', 'design', 'faults', 'initial', 'simulation',
            'metrics', 'bogus'} <= sections


def test_graph_errors_keep_the_graph_message(base_raw):
    raw = mutated(base_raw, ('graph', 'adjacency'),
                  [[0, 0, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1], [0, 0, 1, 0]])
    with pytest.raises(ScenarioError, match=r'spanning tree.*3, 4 cannot be reached'):
        parse_scenario(raw)


@pytest.mark.parametrize('text, message', [
    ('plant: {model: two_mass_spring\n', 'not valid YAML'),
    ('- just\n- a list\n', 'top level must be a mapping'),
    ('42\n', 'top level must be a mapping'),
    ('', 'top level must be a mapping'),
])
def test_bad_yaml_text_is_a_scenario_error(tmp_path, text, message):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(ScenarioError, match=message):
        load_scenario(path)


def test_missing_file_is_a_scenario_error(tmp_path):
    with pytest.raises(ScenarioError, match='cannot read scenario file'):
        load_scenario(tmp_path / 'nope.yaml')


def test_non_mapping_top_level_dict_api():
    with pytest.raises(ScenarioError, match='top level must be a mapping'):
        parse_scenario(['plant'])


@pytest.mark.parametrize('path', CONFIG_FILES, ids=[p.name for p in CONFIG_FILES])
def test_every_shipped_config_loads_and_designs(path):
    sc = load_scenario(path)
    assert sc.protocol in PROTOCOLS
    assert sc.num_steps * sc.dt == pytest.approx(sc.duration)
    d = compute_design(sc.plant, sc.graph, sc.design,
                       need_hinf=sc.protocol in ('theorem2', 'theorem3', 'theorem4'))
    assert d.c > d.c_min


def test_shipped_configs_exist():
    names = {p.stem for p in CONFIG_FILES}
    assert {'paper_theorem1', 'paper_theorem2', 'paper_theorem3', 'paper_theorem4',
            'no_faults'} <= names


def test_paper_theorem3_values_are_the_design_defaults(base_raw):
    sc = parse_scenario(base_raw, 'paper_theorem3.yaml')
    assert sc.name == 'paper_theorem3' and sc.protocol == 'theorem3'
    assert sc.dt == 0.001 and sc.duration == 30.0 and sc.num_steps == 30000
    assert sc.seed == 1
    assert sc.index_components == (0, 2)                    # y1, y2
    s = sc.design
    assert s.c == 15.0 and s.a_s == 0.1 and s.a_d == 0.1
    for M in (s.Q, s.Q_o, s.R_o, s.Q_s, s.Q_F2, s.Qbar, s.Rbar, s.R):
        np.testing.assert_array_equal(M, np.eye(M.shape[0]))
    assert (s.hinf_method, s.hinf_omega, s.hinf_zeta) == ('pole_placement', 1.0, 0.9)
    np.testing.assert_array_equal(sc.graph.adjacency, [[0, 0, 0, 1], [1, 0, 0, 0],
                                                       [0, 1, 0, 0], [0, 0, 1, 0]])
    np.testing.assert_array_equal(sc.graph.pinning, [1, 0, 0, 0])


def test_initial_states_are_uniform_from_the_seeded_generator(base_raw):
    """Leader first, then followers 1..N, each uniform in [low, high] (documented order)."""
    sc = parse_scenario(base_raw)
    rng = np.random.default_rng(1)
    np.testing.assert_array_equal(sc.leader_x0, rng.uniform(-1.0, 1.0, 4))
    np.testing.assert_array_equal(sc.followers_x0, rng.uniform(-1.0, 1.0, (4, 4)))
    other = parse_scenario(mutated(base_raw, ('initial', 'seed'), 2))
    assert not np.array_equal(other.leader_x0, sc.leader_x0)


def test_explicit_initial_states_override_the_draw(base_raw):
    raw = mutated(base_raw, ('initial', 'leader'), [0.5, 0, -0.5, 0])
    raw['initial']['followers'] = [[k, 0, 0, 0] for k in range(4)]
    sc = parse_scenario(raw)
    np.testing.assert_array_equal(sc.leader_x0, [0.5, 0, -0.5, 0])
    np.testing.assert_array_equal(sc.followers_x0[:, 0], [0, 1, 2, 3])


def test_matrix_shorthands(base_raw):
    raw = mutated(base_raw, ('design', 'Q'), 2.0)
    raw['design']['Q_o'] = [1, 2, 3, 4]
    s = parse_scenario(raw).design
    np.testing.assert_array_equal(s.Q, 2.0 * np.eye(4))
    np.testing.assert_array_equal(s.Q_o, np.diag([1.0, 2, 3, 4]))


def test_fault_components_by_name_map_to_indices(base_raw):
    raw = mutated(base_raw, ('faults', 0, 'components'), ['y2', 'y1_dot'])
    sc = parse_scenario(raw)
    assert sc.faults_for(1, 'sensor')[0]['components'] == [2, 1]
    assert len(sc.faults_for(1, 'actuator')) == 1


def test_with_overrides_revalidates(base_raw):
    sc = parse_scenario(base_raw)
    o = sc.with_overrides(protocol='standard', duration=2.0, seed=5, dt=0.002)
    got = (o.protocol, o.duration, o.seed, o.dt, o.num_steps)
    assert got == ('standard', 2.0, 5, 0.002, 1000)
    with pytest.raises(ScenarioError, match='simulation.duration'):
        sc.with_overrides(duration=1.0005)


# --- coupling bound (14) --------------------------------------------------------------------

def test_c_below_the_bound_is_a_design_error(base_raw):
    sc = parse_scenario(mutated(base_raw, ('design', 'c'), 2.0))       # bound is 2.765
    with pytest.raises(DesignError, match='allow_low_coupling'):
        compute_design(sc.plant, sc.graph, sc.design)


def test_c_below_the_bound_warns_when_allowed(base_raw):
    raw = mutated(base_raw, ('design', 'c'), 2.0)
    raw['design']['allow_low_coupling'] = True
    sc = parse_scenario(raw)
    with pytest.warns(CouplingWarning, match=r'bound \(14\)'):
        d = compute_design(sc.plant, sc.graph, sc.design)
    assert d.c == 2.0 and d.c_min == pytest.approx(2.76507, abs=1e-5)


def test_c_just_above_the_bound_is_accepted_without_warning(base_raw):
    sc = parse_scenario(base_raw)
    s = dataclasses.replace(sc.design, c=sc.graph.coupling_bound() * 1.001)
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        compute_design(sc.plant, sc.graph, s)


# --- defects found by these tests, fixed -------------------------------------------------

def test_duplicate_fault_agents_are_rejected(base_raw):
    raw = mutated(base_raw, ('faults', 0, 'agents'), [1, 1])
    with pytest.raises(ScenarioError) as info:
        parse_scenario(raw)
    assert info.value.key == 'faults[0].agents'


def test_empty_index_components_are_rejected(base_raw):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(mutated(base_raw, ('metrics', 'index_components'), []))
    assert info.value.key == 'metrics.index_components'


def test_duplicate_index_components_are_rejected(base_raw):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(mutated(base_raw, ('metrics', 'index_components'), ['y1', 'y1']))
    assert info.value.key == 'metrics.index_components'


def test_linear_plant_without_inputs_is_a_scenario_error(base_raw):
    raw = mutated(base_raw, ('plant',), {'model': 'linear', 'A': [[0, 1], [-1, 0]],
                                         'B': [[], []]})
    raw['metrics'] = {'index_components': 'all'}
    raw['faults'] = []
    with pytest.raises(ScenarioError) as info:
        parse_scenario(raw)
    assert info.value.key.startswith('plant')


@pytest.mark.parametrize('names', [5, 'ab'])
def test_state_names_must_be_a_list(base_raw, names):
    raw = mutated(base_raw, ('plant',), dict(LINEAR_2, state_names=names))
    raw['metrics'] = {'index_components': 'all'}
    raw['faults'] = []
    with pytest.raises(ScenarioError) as info:
        parse_scenario(raw)
    assert info.value.key == 'plant.state_names'


# --- generated graphs and fault subsets -----------------------------------------------------

def _generated(base_raw, graph, faults=None):
    raw = copy.deepcopy(base_raw)
    raw['graph'] = graph
    if faults is not None:
        raw['faults'] = faults
    return raw


def test_a_generated_graph_gives_the_team_states_from_the_seed(base_raw):
    raw = _generated(base_raw, {'generate': 'random_tree', 'followers': 40, 'seed': 3})
    sc = parse_scenario(raw)
    assert sc.num_followers == 40 and sc.followers_x0.shape == (40, 4)
    again = parse_scenario(copy.deepcopy(raw))
    np.testing.assert_array_equal(sc.graph.adjacency, again.graph.adjacency)
    np.testing.assert_array_equal(sc.followers_x0, again.followers_x0)
    rng = np.random.default_rng(sc.seed)                 # documented order: leader, followers
    np.testing.assert_array_equal(sc.leader_x0, rng.uniform(-1, 1, 4))
    np.testing.assert_array_equal(sc.followers_x0, rng.uniform(-1, 1, (40, 4)))
    # 'all' faults reach every generated follower
    assert {f.agent for f in sc.faults} == set(range(1, 41))


def test_the_ring_generator_reproduces_the_paper_file(base_raw):
    gen = parse_scenario(_generated(base_raw, {'generate': 'ring', 'followers': 4}))
    paper = parse_scenario(base_raw)
    np.testing.assert_array_equal(gen.graph.adjacency, paper.graph.adjacency)
    np.testing.assert_array_equal(gen.graph.pinning, paper.graph.pinning)


def test_faults_on_a_seeded_random_subset_or_a_list(base_raw):
    subset = {'random': 5, 'seed': 11}
    faults = [{'agents': subset, 'channel': 'sensor', 'profile': 'bias', 'value': 1.0},
              {'agents': [2, 30], 'channel': 'actuator', 'profile': 'bias', 'value': 1.0}]
    raw = _generated(base_raw, {'generate': 'line', 'followers': 30}, faults)
    sc = parse_scenario(raw)
    sensor = sorted(f.agent for f in sc.faults if f.channel == 'sensor')
    assert len(sensor) == 5 and len(set(sensor)) == 5 and all(1 <= a <= 30 for a in sensor)
    expected = sorted(int(a) + 1 for a in np.random.default_rng(11).choice(30, 5, replace=False))
    assert sensor == expected
    assert sorted(f.agent for f in sc.faults if f.channel == 'actuator') == [2, 30]
    assert sensor == sorted(f.agent for f in parse_scenario(copy.deepcopy(raw)).faults
                            if f.channel == 'sensor')
    faults[0]['agents'] = {'random': 5, 'seed': 12}
    other = sorted(f.agent for f in parse_scenario(raw).faults if f.channel == 'sensor')
    assert other != sensor


# (id, graph mapping, faults or None, key the error must name, text)
BAD_GENERATED = [
    ('unknown generator', {'generate': 'torus', 'followers': 4}, None, 'graph.generate',
     'must be one of'),
    ('no followers', {'generate': 'line'}, None, 'graph.followers', 'is required'),
    ('huge team', {'generate': 'line', 'followers': 10 ** 9}, None, 'graph', 'at most'),
    ('adjacency beside generate', {'generate': 'line', 'followers': 4, 'adjacency': [[0]]},
     None, 'graph', 'unknown key'),
    ('bad pinned', {'generate': 'star', 'followers': 4, 'pinned': [9]}, None, 'graph',
     'out of range'),
    ('unrooted random graph', {'generate': 'erdos_renyi', 'followers': 30, 'p': 0.01}, None,
     'graph', 'cannot be reached'),
    ('subset larger than the team', {'generate': 'line', 'followers': 4},
     [{'agents': {'random': 5}, 'channel': 'sensor', 'profile': 'bias', 'value': 1}],
     'faults[0].agents.random', 'in 1..4'),
    ('subset with a bad seed', {'generate': 'line', 'followers': 4},
     [{'agents': {'random': 2, 'seed': 'x'}, 'channel': 'sensor', 'profile': 'bias',
       'value': 1}], 'faults[0].agents.seed', 'non-negative integer'),
    ('subset with an unknown key', {'generate': 'line', 'followers': 4},
     [{'agents': {'count': 2}, 'channel': 'sensor', 'profile': 'bias', 'value': 1}],
     'faults[0].agents', 'unknown key'),
    ('fault on an agent beyond the team', {'generate': 'line', 'followers': 4},
     [{'agents': [5], 'channel': 'sensor', 'profile': 'bias', 'value': 1}],
     'faults[0].agents', 'out of range 1..4'),
]


@pytest.mark.parametrize('graph,faults,key,text', [c[1:] for c in BAD_GENERATED],
                         ids=[c[0] for c in BAD_GENERATED])
def test_bad_generated_scenarios_name_the_key(base_raw, graph, faults, key, text):
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(_generated(base_raw, graph, faults))
    msg = str(exc.value)
    assert msg.startswith(key + ':') and text in msg and '\n' not in msg


def test_c_against_the_bound_of_the_generated_graph(base_raw):
    """A long directed ring has a large bound (14): c = 15 is refused, naming c_min."""
    sc = parse_scenario(_generated(base_raw, {'generate': 'ring', 'followers': 100}))
    c_min = sc.graph.coupling_bound()
    assert c_min > 15
    with pytest.raises(DesignError, match=rf'c_min = {c_min:.4g}'):
        compute_design(sc.plant, sc.graph, sc.design)
    raw = _generated(base_raw, {'generate': 'ring', 'followers': 100})
    raw['design']['c'] = float(np.ceil(c_min + 1))
    d = compute_design(parse_scenario(raw).plant, sc.graph, parse_scenario(raw).design)
    assert d.c_min == pytest.approx(c_min, rel=1e-15)


@pytest.mark.parametrize('N', (16, 64, 100))
def test_scale_configs_are_theorem4_with_faults_on_a_subset(N):
    sc = load_scenario(CONFIG / f'scale_{N}.yaml')
    assert sc.num_followers == N and sc.protocol == 'theorem4'
    faulty = {f.agent for f in sc.faults}
    assert 0 < len(faulty) < N
    assert sc.raw['graph']['generate'] in ('grid', 'random_tree', 'erdos_renyi', 'ring',
                                           'line', 'star')


# --- noise streams ------------------------------------------------------------------------------

def _noise_scenario(shared=None, agents='all'):
    raw = yaml.safe_load((CONFIG / 'no_faults.yaml').read_text())
    entry = {'agents': agents, 'channel': 'sensor', 'profile': 'noise', 'std': 0.1, 'seed': 7}
    if shared is not None:
        entry['shared'] = shared
    raw['faults'] = [entry]
    return parse_scenario(raw)


def _noise_samples(sc, agent, steps=200):
    from resilient_mas_ros.core.agents import FollowerAgent
    from resilient_mas_ros.core.design_files import compute_design
    d = compute_design(sc.plant, sc.graph, sc.design)
    a = FollowerAgent(sc, d, agent, protocol='standard')
    return np.array([a.sensor.apply(k * sc.dt, np.zeros(4))[1] for k in range(steps)])


def test_noise_streams_differ_between_agents_and_are_reproducible():
    sc = _noise_scenario()
    seeds = [sc.faults_for(i, 'sensor')[0]['seed'] for i in (1, 2, 3, 4)]
    assert len(set(seeds)) == 4 and 7 not in seeds
    s = [_noise_samples(sc, i) for i in (1, 2, 3, 4)]
    for i in range(4):
        for j in range(i + 1, 4):
            c = np.corrcoef(s[i].ravel(), s[j].ravel())[0, 1]
            assert abs(c) < 0.25, (i, j, c)            # independent streams, not copies
    np.testing.assert_array_equal(_noise_samples(_noise_scenario(), 2), s[1])   # same again
    # The seed of agent i depends on the entry's seed and i only, not on who else is listed.
    assert _noise_scenario(agents=[3]).faults_for(3, 'sensor')[0]['seed'] == seeds[2]


def test_shared_noise_reproduces_one_stream_for_all_agents():
    from resilient_mas_ros.core.faults import make_fault
    sc = _noise_scenario(shared=True)
    assert [sc.faults_for(i, 'sensor')[0]['seed'] for i in (1, 2, 3, 4)] == [7] * 4
    s = [_noise_samples(sc, i) for i in (1, 2, 3, 4)]
    for other in s[1:]:
        np.testing.assert_array_equal(other, s[0])
    # ... and it is the stream the entry's seed gives (the behaviour before per-agent streams)
    f = make_fault({'profile': 'noise', 'std': 0.1, 'seed': 7}, 4)
    np.testing.assert_array_equal(s[0], [f.dense(k * sc.dt, np.zeros(4)) for k in range(200)])


@pytest.mark.parametrize('entry, msg', [
    ({'profile': 'noise', 'std': 0.1, 'shared': 'yes'}, 'faults[0].shared: must be true or'),
    ({'profile': 'bias', 'value': 0.1, 'shared': True}, 'only a random fault (noise) has a'),
])
def test_bad_shared_key(entry, msg):
    raw = yaml.safe_load((CONFIG / 'no_faults.yaml').read_text())
    raw['faults'] = [dict(entry, channel='sensor')]
    with pytest.raises(ScenarioError, match=re.escape(msg)):
        parse_scenario(raw)


def test_bare_scenario_names_resolve_in_config(tmp_path, monkeypatch):
    from resilient_mas_ros.core.scenario import resolve_scenario

    monkeypatch.chdir(tmp_path)   # not the checkout: names must not depend on the cwd
    want = (CONFIG / 'paper_theorem4.yaml').resolve()
    assert resolve_scenario('paper_theorem4').resolve() == want
    assert resolve_scenario('paper_theorem4.yaml').resolve() == want
    assert load_scenario('paper_theorem4').name == load_scenario(want).name
    # a file in the cwd wins over a name; a path with directories is never rewritten
    (tmp_path / 'paper_theorem4.yaml').write_text('x')
    assert resolve_scenario('paper_theorem4.yaml') == Path('paper_theorem4.yaml')
    assert resolve_scenario('sub/paper_theorem4') == Path('sub/paper_theorem4')


def test_unknown_scenario_name_is_one_error_naming_where_it_looked(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ScenarioError) as err:
        load_scenario('paper_theorem9')
    msg = str(err.value)
    assert "'paper_theorem9'" in msg and str(CONFIG) in msg
    assert 'known: ' in msg and 'paper_theorem4' in msg and '\n' not in msg


def test_follower_agent_estimates_are_the_protocols_estimate_slices():
    """``FollowerAgent.estimates()``: {label: z slice} in the protocol's layout (none: empty)."""
    from resilient_mas_ros.core.agents import FollowerAgent
    from resilient_mas_ros.core.design_files import design_for

    sc = load_scenario(CONFIG / 'paper_theorem4.yaml')
    agent = FollowerAgent(sc, design_for(sc), 2, dt=sc.dt)
    agent.protocol.z = np.arange(len(agent.protocol.z), dtype=float)
    got = agent.estimates()
    layout = agent.protocol.estimate_layout
    assert list(got) == [label for label, _ in layout] and got
    for label, sl in layout:
        assert got[label].tolist() == agent.protocol.z[sl].tolist()
    std = FollowerAgent(sc.with_overrides(protocol='standard'), design_for(sc), 2, dt=sc.dt)
    assert std.estimates() == {}
