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
In-process simulator against docs/method.md sections 5 and 6.

Simulations are shared through module-scoped fixtures (about 2 s per 30 s run at dt = 1 ms).
The independent reference is the exact continuous-time closed loop of
test/continuous_reference.py.
"""
import math

from continuous_reference import continuous_index, window_mean
import numpy as np
from paths import CONFIG
import pytest
from resilient_mas_ros.core.design_files import compute_design, design_for
from resilient_mas_ros.core.faults import FaultChannel, make_fault
from resilient_mas_ros.core.metrics import index_statistics, performance_index
from resilient_mas_ros.core.plant import DiscretePlant
from resilient_mas_ros.core.protocols import make_protocol, PROTOCOLS
from resilient_mas_ros.core.scenario import load_scenario, parse_scenario
from resilient_mas_ros.core.simulator import simulate
import yaml


# --- shared runs ------------------------------------------------------------------------------

class Runs:
    """Scenario, design and lazily computed simulation results of one config file."""

    def __init__(self, name, duration=None):
        self.name = name
        sc = load_scenario(CONFIG / f'{name}.yaml')
        self.scenario = sc if duration is None else sc.with_overrides(duration=duration)
        self.design = compute_design(sc.plant, sc.graph, sc.design, need_hinf=True)
        self._res = {}

    def __call__(self, protocol):
        if protocol not in self._res:
            self._res[protocol] = simulate(self.scenario, self.design, protocol=protocol)
        return self._res[protocol]

    def stats(self, protocol):
        r = self(protocol)
        return index_statistics(r.t, r.index)


@pytest.fixture(scope='module')
def th3():
    return Runs('paper_theorem3')


@pytest.fixture(scope='module')
def th4():
    return Runs('paper_theorem4')


@pytest.fixture(scope='module')
def th4_long():
    return Runs('paper_theorem4', duration=45.0)


@pytest.fixture(scope='module')
def th1():
    return Runs('paper_theorem1')


@pytest.fixture(scope='module')
def th2():
    return Runs('paper_theorem2')


@pytest.fixture(scope='module')
def clean():
    return Runs('no_faults', duration=120.0)


# --- (a) docs/method.md section 5 figures -----------------------------------------------------

# docs/method.md section 5: index over the last third of the exact continuous loop.
DESIGN_FIGURES = {('paper_theorem1', 'theorem1'): 0.35, ('paper_theorem1', 'standard'): 3.13,
                  ('paper_theorem2', 'theorem2'): 3.34, ('paper_theorem2', 'standard'): 21.2,
                  ('paper_theorem3', 'theorem3'): 0.59, ('paper_theorem3', 'standard'): 2.70,
                  ('paper_theorem4', 'theorem4'): 3.43, ('paper_theorem4', 'standard'): 21.2}


@pytest.mark.parametrize('fixture, proposed', [
    ('th1', 'theorem1'), ('th2', 'theorem2'), ('th3', 'theorem3'), ('th4', 'theorem4'),
])
def test_proposed_protocol_at_most_half_of_standard(request, fixture, proposed):
    runs = request.getfixturevalue(fixture)
    p = runs.stats(proposed)['index_mean_last_third']
    s = runs.stats('standard')['index_mean_last_third']
    msg = (f'{runs.name}: index over the last third {proposed} {p:.4f}, standard {s:.4f}, '
           f'ratio {p / s:.3f} (docs/method.md 5: {DESIGN_FIGURES[(runs.name, proposed)]} / '
           f'{DESIGN_FIGURES[(runs.name, "standard")]})')
    print(msg)
    assert p <= 0.5 * s, msg


@pytest.mark.parametrize('fixture', ['th1', 'th2', 'th3', 'th4'])
@pytest.mark.parametrize('proposed', [True, False])
def test_simulator_at_1ms_within_1_percent_of_the_continuous_figures(request, fixture,
                                                                     proposed):
    """``dt`` = 1 ms within 1 % of docs/method.md section 5 and of the exact continuous loop."""
    runs = request.getfixturevalue(fixture)
    protocol = runs.name.replace('paper_', '') if proposed else 'standard'
    figure = DESIGN_FIGURES[(runs.name, protocol)]
    t, idx, _, _ = continuous_index(protocol, runs.design, runs.scenario, runs.name, 30.0)
    cont = window_mean(t, idx, 20.0, 30.0)
    sim = runs.stats(protocol)['index_mean_last_third']
    msg = (f'{runs.name} {protocol}: continuous {cont:.4f}, simulator dt=1ms {sim:.4f} '
           f'({100 * (sim / cont - 1):+.2f} %), docs/method.md {figure}')
    print(msg)
    # The reference reproduces docs/method.md's rounded figures (to their last digit) ...
    assert abs(cont - figure) <= 0.006 * max(1.0, figure) + 1e-9, msg
    # ... and the sampled loop is within 1 % of both.
    assert sim == pytest.approx(cont, rel=0.01), msg
    assert sim == pytest.approx(figure, rel=0.01), msg


# --- (b) unbounded ramp ---------------------------------------------------------------------

def test_standard_index_grows_under_the_ramp_while_theorem4_stays_bounded(th4, th4_long):
    r30s, r30p = th4('standard'), th4('theorem4')
    rs, rp = th4_long('standard'), th4_long('theorem4')
    # Causality and determinism: the first 30 s of the 45 s run are the 30 s run.
    np.testing.assert_array_equal(rs.index[:r30s.index.size], r30s.index)
    np.testing.assert_array_equal(rp.index[:r30p.index.size], r30p.index)
    s1, s2, s3 = (window_mean(rs.t, rs.index, a, a + 10) for a in (10, 20, 35))
    p1, p2, p3 = (window_mean(rp.t, rp.index, a, a + 10) for a in (10, 20, 35))
    msg = (f'standard window means [10,20] {s1:.3f} [20,30] {s2:.3f} [35,45] {s3:.3f}; '
           f'theorem4 {p1:.3f} {p2:.3f} {p3:.3f}')
    print(msg)
    assert s2 > 1.3 * s1, msg
    assert s3 > 1.3 * s2, msg
    # The growth rate is that of the exact continuous loop (independent reference).
    tc, ic, _, _ = continuous_index('standard', th4_long.design, th4_long.scenario,
                                    'paper_theorem4', 45.0)
    slope = (s3 - s2) / 15.0
    slope_c = (window_mean(tc, ic, 35, 45) - window_mean(tc, ic, 20, 30)) / 15.0
    print(f'standard index growth {slope:.4f} /s, continuous loop {slope_c:.4f} /s')
    assert slope > 0.5, msg
    assert slope == pytest.approx(slope_c, rel=0.02), (slope, slope_c)
    assert abs(p3 / p2 - 1) < 0.10 and abs(p2 / p1 - 1) < 0.10, msg
    assert p3 < 0.25 * s3, msg
    stats45 = index_statistics(rp.t, rp.index)
    stats30 = th4.stats('theorem4')
    assert stats45['index_mean_last_third'] == pytest.approx(
        stats30['index_mean_last_third'], rel=0.10), (stats45, stats30)


# --- (c) no faults ------------------------------------------------------------------------------

@pytest.mark.parametrize('protocol', PROTOCOLS)
def test_every_protocol_converges_without_faults(clean, protocol):
    """
    Exponential decay at the continuous loop's rate, no sampling floor.

    The initial index is ~4.6 and the slowest continuous mode decays as about exp(-0.09 t), so
    the exact loop itself is at ~5e-5 at t = 60 s and below 1e-6 from about t = 100 s: the
    run lasts 120 s and the index must stay <= 1e-6 over its last 10 s, at dt = 1 ms and 10 ms,
    and follow the continuous decay within 10 % (means over the 10 s windows of [30, 120] s;
    early on, the O(dt) transient error dominates).
    """
    t, idx, abscissa, _ = continuous_index(protocol, clean.design, clean.scenario,
                                           'no_faults', 120.0, h=0.1)
    assert abscissa < -0.05, abscissa
    for dt, r in ((0.001, clean(protocol)),
                  (0.01, simulate(clean.scenario, clean.design, protocol=protocol, dt=0.01))):
        every = int(round(0.1 / dt))
        sampled = r.index[::every]
        tail = float(np.max(r.index[r.t >= 110.0 - 1e-9]))
        gap = max(abs(window_mean(t, sampled, a, a + 10) / window_mean(t, idx, a, a + 10) - 1)
                  for a in range(30, 120, 10))
        at60 = float(r.index[int(round(60.0 / dt))])
        msg = (f'{protocol} dt={dt}: index at 60 s {at60:.2e} (continuous {idx[600]:.2e}), '
               f'max over [110,120] s {tail:.2e} (continuous {np.max(idx[1100:]):.2e}); '
               f'spectral abscissa {abscissa:.4f}; max relative gap to the continuous 10 s '
               f'window means over [30, 120] s {gap:.3f}')
        print(msg)
        assert tail <= 1e-6, msg
        assert gap <= 0.10, msg


@pytest.mark.parametrize('protocol', ['theorem1', 'theorem3', 'theorem4'])
def test_the_zoh_scheme_keeps_a_no_fault_floor(clean, protocol):
    """
    The alternative that integrates the protocol ODE does not converge.

    The alternative that integrates the whole protocol ODE with the samples held does not converge
    (docs/discretization.md): the check above would catch a return to it.
    """
    raw = dict(clean.scenario.raw)
    raw['simulation'] = dict(raw['simulation'], discretization='zoh', duration=60.0)
    r = simulate(parse_scenario(raw), clean.design, protocol=protocol, dt=0.01)
    tail = float(np.max(r.index[r.t >= 50.0]))
    print(f'{protocol} zoh dt=10ms: max index over [50, 60] s {tail:.3e}')
    assert tail > 0.05


@pytest.mark.parametrize('protocol', PROTOCOLS)
def test_simulator_converges_to_the_continuous_loop_at_first_order(clean, protocol):
    """
    Halving dt halves the gap to the exact continuous loop; Richardson removes it.

    Richardson extrapolation of the follower states (2 x(dt) - x(2 dt)) must leave an error an
    order of magnitude smaller: the sampled loop is a consistent discretization of section 3.
    """
    h = 0.01
    t, idx, _, xc = continuous_index(protocol, clean.design, clean.scenario, 'no_faults', 10.0,
                                     h)
    r1 = clean(protocol)                                  # dt = 1 ms (its first 10 s)
    r2 = simulate(clean.scenario, clean.design, protocol=protocol, dt=0.002, steps=5000)
    x1 = r1.x[:, :10001:10]
    x2 = r2.x[:, ::5]
    e1 = np.max(np.abs(x1 - xc))
    e2 = np.max(np.abs(x2 - xc))
    e_rich = np.max(np.abs(2 * x1 - x2 - xc))
    i_gap = np.max(np.abs(r1.index[:10001:10] - idx))
    msg = (f'{protocol}: max |x - x_continuous| over 10 s: dt=2ms {e2:.3e}, dt=1ms {e1:.3e}, '
           f'ratio {e2 / e1:.3f}, Richardson {e_rich:.2e}; index gap at 1 ms {i_gap:.3e}')
    print(msg)
    assert 1.8 < e2 / e1 < 2.2, msg
    assert e_rich < 0.1 * e1, msg
    assert i_gap < 0.1, msg


# --- (d) exchange semantics -----------------------------------------------------------------

@pytest.mark.parametrize('protocol', PROTOCOLS)
def test_hand_written_lockstep_loop_equals_simulate(th3, protocol):
    """Same classes, written out: measure, publish, then every agent uses step-k data."""
    sc, d = th3.scenario, th3.design
    steps = 50
    p = sc.plant
    dt = sc.dt
    g = sc.graph
    leader = DiscretePlant(p, dt, sc.leader_x0)
    plants = {i: DiscretePlant(p, dt, sc.followers_x0[i - 1]) for i in g.agent_ids}
    protos = {i: make_protocol(protocol, d, p, g, i, dt) for i in g.agent_ids}
    sens = {i: FaultChannel(p.n, [make_fault(f, p.n) for f in sc.faults_for(i, 'sensor')])
            for i in g.agent_ids}
    act = {i: FaultChannel(p.m, [make_fault(f, p.m) for f in sc.faults_for(i, 'actuator')])
           for i in g.agent_ids}
    N = g.num_followers
    x = np.zeros((N, steps + 1, p.n))
    xbar = np.zeros((N, steps + 1, p.n))
    u = np.zeros((N, steps, p.m))
    ubar = np.zeros((N, steps, p.m))
    da = np.zeros((N, steps, p.m))
    x0 = np.zeros((steps + 1, p.n))
    for k in range(steps + 1):
        tk = k * dt
        x0[k] = leader.x
        for i in g.agent_ids:
            x[i - 1, k] = plants[i].x
            xbar[i - 1, k] = sens[i].apply(tk, plants[i].x)[0]
        if k == steps:
            break
        shared = {i: protos[i].shared(xbar[i - 1, k]) for i in g.agent_ids}
        for i in g.agent_ids:
            nb = {j: shared[j] for j in g.in_neighbors(i)}
            ld = leader.x if g.pin(i) > 0 else None
            u[i - 1, k] = protos[i].step(xbar[i - 1, k], nb, ld)
            ubar[i - 1, k], da[i - 1, k] = act[i].apply(tk, u[i - 1, k])
            plants[i].step(ubar[i - 1, k])
        leader.step(np.zeros(p.m))
    r = simulate(sc, d, protocol=protocol, steps=steps, engine='agents')
    np.testing.assert_array_equal(r.x0, x0)
    np.testing.assert_array_equal(r.x, x)
    np.testing.assert_array_equal(r.xbar, xbar)
    np.testing.assert_array_equal(r.u[:, :steps], u)
    np.testing.assert_array_equal(r.ubar[:, :steps], ubar)
    np.testing.assert_array_equal(r.delta_a[:, :steps], da)
    assert np.any(da != 0.0)
    np.testing.assert_array_equal(r.index, performance_index(x, x0, sc.index_components))
    np.testing.assert_allclose(r.t, np.arange(steps + 1) * dt, rtol=0, atol=0)
    assert not np.allclose(x[:, -1], x[:, 0])          # the loop really moved
    # The default (batched) engine sums in another order: equal to rounding.
    b = simulate(sc, d, protocol=protocol, steps=steps)
    np.testing.assert_allclose(b.x, x, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(b.u[:, :steps], u, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(b.x0, x0, rtol=1e-13, atol=1e-14)


MIXED_FAULTS = [
    {'agents': [2], 'channel': 'sensor', 'profile': 'noise', 'std': 0.05, 'seed': 3},
    {'agents': [3], 'channel': 'sensor', 'profile': 'stuck', 'components': ['y2'],
     'onset': 0.5},
    {'agents': [1, 4], 'channel': 'sensor', 'profile': 'bias', 'value': 0.2,
     'components': [0, 1], 'onset': 0.3, 'duration': 0.6},
    {'agents': [4], 'channel': 'sensor', 'profile': 'ramp', 'slope': 0.1, 'components': [2]},
    {'agents': [1], 'channel': 'actuator', 'profile': 'loss_of_effectiveness',
     'effectiveness': 0.4, 'onset': 0.2},
    {'agents': [2, 3], 'channel': 'actuator', 'profile': 'sinusoid', 'amplitude': 0.3,
     'frequency': 4.0, 'onset': 0.1, 'relative': True},
]


@pytest.mark.parametrize('protocol', PROTOCOLS)
def test_batched_and_agent_engines_agree_under_mixed_faults(th3, protocol):
    """Signal-dependent, stateful and windowed faults on some agents only, 2 s."""
    raw = dict(th3.scenario.raw, faults=MIXED_FAULTS)
    sc = parse_scenario(raw)
    a = simulate(sc, th3.design, protocol=protocol, steps=2000, engine='agents')
    b = simulate(sc, th3.design, protocol=protocol, steps=2000, engine='batched')
    for name in ('x', 'xbar', 'delta_s', 'u', 'ubar', 'delta_a'):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=1e-11,
                                   atol=1e-12, err_msg=name)
    assert set(a.estimates) == set(b.estimates)
    for k in a.estimates:
        np.testing.assert_allclose(b.estimates[k], a.estimates[k], rtol=1e-11, atol=1e-12)
    # The faults really acted: stuck y2 of agent 3 and 40 % effectiveness on agent 1.
    k = 1500
    assert a.xbar[2, k, 2] == pytest.approx(a.x[2, 500, 2], rel=0, abs=1e-14)
    assert abs(a.x[2, k, 2] - a.x[2, 500, 2]) > 1e-3          # the true y2 did move
    np.testing.assert_allclose(a.ubar[0, k], 0.4 * a.u[0, k], rtol=1e-12)
    assert np.std(a.delta_s[1, :, 0]) == pytest.approx(0.05, rel=0.1)


def test_performance_index_is_the_paper_sum_of_absolute_errors():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(3, 5, 4))
    x0 = rng.normal(size=(5, 4))
    expected = np.array([sum(abs(x[i, k, 0] - x0[k, 0]) + abs(x[i, k, 2] - x0[k, 2])
                             for i in range(3)) for k in range(5)])
    np.testing.assert_allclose(performance_index(x, x0, (0, 2)), expected, rtol=1e-14)


def test_index_statistics_last_third():
    t = np.linspace(0, 30, 301)
    index = t.copy()
    s = index_statistics(t, index)
    assert s['index_mean_last_third'] == pytest.approx(25.0)
    assert s['index_max_last_third'] == 30.0 and s['index_final'] == 30.0
    assert s['index_initial'] == 0.0 and s['index_mean'] == pytest.approx(15.0)


def test_simulate_result_shapes_and_statistics(th3):
    r = th3('theorem3')
    T = th3.scenario.num_steps + 1
    assert r.t.shape == (T,) and r.x.shape == (4, T, 4) and r.u.shape == (4, T, 1)
    assert set(r.estimates) == {'delta_s_hat', 'd_a_hat'}
    assert r.estimates['d_a_hat'].shape == (4, T, 4)
    s = r.statistics()
    assert s['protocol'] == 'theorem3' and len(s['tracking']) == 4
    assert s['index_mean_last_third'] == th3.stats('theorem3')['index_mean_last_third']
    np.testing.assert_allclose(r.delta_s[0, 1000], 0.5 * math.sin(1.0) * np.ones(4),
                               rtol=1e-12)


# --- generated teams: the batched engine (both of its paths) against the agents engine ----------

def _team(graph, faults, protocol='theorem4'):
    raw = yaml.safe_load((CONFIG / 'scale_16.yaml').read_text())
    raw['graph'] = graph
    raw['faults'] = faults
    raw['protocol'] = protocol
    sc = parse_scenario(raw)
    return sc, design_for(sc)


TEAM_CASES = [
    # time-only faults on a seeded subset: the one-product-per-step linear path
    ('linear-grid-theorem4', {'generate': 'grid', 'followers': 16, 'seed': 1},
     [{'agents': {'random': 5, 'seed': 2}, 'channel': 'sensor', 'profile': 'ramp',
       'slope': 0.2, 'components': ['y1']},
      {'agents': [3, 9], 'channel': 'actuator', 'profile': 'sinusoid', 'amplitude': 0.3,
       'onset': 0.2, 'duration': 0.5, 'relative': True},
      {'agents': 'all', 'channel': 'sensor', 'profile': 'bias', 'value': [0.1, -0.2],
       'components': [1, 3], 'onset': 0.4}], 'theorem4'),
    ('linear-tree-theorem1', {'generate': 'random_tree', 'followers': 24, 'seed': 5,
                              'pinned': [1, 2], 'extra_edges': 0.05, 'weights': [0.5, 1.5]},
     [{'agents': {'random': 6, 'seed': 1}, 'channel': 'sensor', 'profile': 'sinusoid',
       'amplitude': 0.5}], 'theorem1'),
    ('linear-star-standard', {'generate': 'star', 'followers': 20},
     [{'agents': [1, 20], 'channel': 'actuator', 'profile': 'step', 'value': 0.5,
       'onset': 0.3}], 'standard'),
    # stateful faults on some agents: the per-step path with a sparse network matrix
    ('general-grid-theorem3', {'generate': 'grid', 'followers': 20, 'seed': 1},
     [{'agents': [4], 'channel': 'sensor', 'profile': 'stuck', 'components': ['y2'],
       'onset': 0.3},
      {'agents': {'random': 4, 'seed': 7}, 'channel': 'actuator',
       'profile': 'loss_of_effectiveness', 'effectiveness': 0.5, 'onset': 0.1},
      {'agents': [2, 7], 'channel': 'sensor', 'profile': 'noise', 'std': 0.05, 'seed': 3},
      {'agents': 'all', 'channel': 'sensor', 'profile': 'ramp', 'slope': 0.1}], 'theorem3'),
]


@pytest.mark.parametrize('graph,faults,protocol', [c[1:] for c in TEAM_CASES],
                         ids=[c[0] for c in TEAM_CASES])
def test_batched_engine_equals_agents_engine_on_generated_teams(graph, faults, protocol, request):
    """Within 1e-9 (absolute, every series) over 1,000 steps of a generated team."""
    sc, d = _team(graph, faults, protocol)
    a = simulate(sc, d, steps=1000, engine='agents')
    b = simulate(sc, d, steps=1000, engine='batched')
    assert b.meta['batched_path'] == request.node.callspec.id.split('-')[0]
    for name in ('x0', 'x', 'xbar', 'delta_s', 'u', 'ubar', 'delta_a', 'index'):
        got, want = getattr(b, name), getattr(a, name)
        assert got.shape == want.shape, name
        assert np.max(np.abs(got - want)) <= 1e-9, name
    if b.meta.get('loop') != 'compiled':      # the numpy loops step the leader identically
        np.testing.assert_array_equal(b.x0, a.x0)
    assert set(a.estimates) == set(b.estimates)
    for k in a.estimates:
        assert np.max(np.abs(b.estimates[k] - a.estimates[k])) <= 1e-9, k
    assert np.any(a.delta_s != 0) or np.any(a.delta_a != 0)         # the faults acted
    assert np.max(np.abs(a.x[:, -1] - a.x[:, 0])) > 1e-3            # the team moved


def test_a_team_of_100_runs_at_1_ms():
    """
    scale_100.yaml, 1 ms step, 1 s.

    Finite, every series of the right shape, faults on the subset only (the 30 s run and its speed
    are in benchmarks/bench_simulator.py).
    """
    sc = load_scenario(CONFIG / 'scale_100.yaml')
    d = design_for(sc)
    r = simulate(sc, d, steps=1000)
    assert r.x.shape == (100, 1001, 4) and r.u.shape == (100, 1001, 1)
    assert np.all(np.isfinite(r.x)) and np.all(np.isfinite(r.index))
    faulty = sorted({f.agent for f in sc.faults})
    clean = [i for i in range(100) if i + 1 not in faulty]
    assert np.all(r.delta_s[clean] == 0) and np.all(r.delta_a[clean] == 0)
    assert np.all(np.any(r.delta_s[[i - 1 for i in faulty], 1:, 0] != 0, axis=1))
