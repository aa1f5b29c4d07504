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

"""Fault profiles, windows, channels and validation (paper eqs. 3, 4; docs/method.md section 5)."""
import math
from pathlib import Path

import numpy as np
from paths import CONFIG
import pytest

from resilient_mas_ros.core.agents import FollowerAgent
from resilient_mas_ros.core.design_files import compute_design
from resilient_mas_ros.core.fault_profiles import FaultSpecError
from resilient_mas_ros.core.faults import FaultChannel, make_fault
from resilient_mas_ros.core.scenario import load_scenario

Y = np.array([0.3, -1.2, 2.5, 0.7])


def delta(spec, t, y=Y, dim=4):
    """Channel delta of a single fault at time t."""
    ch = FaultChannel(dim, [make_fault(spec, dim)])
    ybar, d = ch.apply(t, y)
    np.testing.assert_array_equal(ybar, y + d)
    return d


# --- profile values -----------------------------------------------------------------------

def test_bias_and_step_add_a_constant():
    np.testing.assert_array_equal(delta({'profile': 'bias', 'value': 0.4}, 3.0),
                                  [0.4, 0.4, 0.4, 0.4])
    np.testing.assert_array_equal(
        delta({'profile': 'step', 'value': [1.0, -2.0], 'components': [1, 3], 'onset': 2.0}, 5.0),
        [0.0, 1.0, 0.0, -2.0])
    np.testing.assert_array_equal(
        delta({'profile': 'step', 'value': 1.0, 'onset': 2.0}, 1.999), np.zeros(4))


def test_ramp_is_offset_plus_slope_times_time_since_onset():
    spec = {'profile': 'ramp', 'slope': 0.2, 'offset': 0.1, 'onset': 1.5, 'components': [0]}
    for t in (1.5, 2.0, 10.0, 29.999):
        assert delta(spec, t)[0] == pytest.approx(0.1 + 0.2 * (t - 1.5), rel=1e-14)
        np.testing.assert_array_equal(delta(spec, t)[1:], 0.0)
    assert delta(spec, 1.4)[0] == 0.0


def test_sinusoid_absolute_and_relative_time():
    spec = {'profile': 'sinusoid', 'amplitude': 0.5, 'frequency': 2.0, 'phase': 0.3,
            'offset': 0.05, 'onset': 1.0}
    t = 2.7
    np.testing.assert_allclose(delta(spec, t), 0.05 + 0.5 * math.sin(2.0 * t + 0.3), rtol=1e-14)
    rel = dict(spec, relative=True)
    np.testing.assert_allclose(delta(rel, t), 0.05 + 0.5 * math.sin(2.0 * (t - 1.0) + 0.3),
                               rtol=1e-14)
    assert delta(rel, 1.0)[0] == pytest.approx(0.05 + 0.5 * math.sin(0.3))
    # Defaults: frequency 1 rad/s, phase 0, offset 0.
    np.testing.assert_allclose(delta({'profile': 'sinusoid', 'amplitude': 0.5}, t),
                               0.5 * math.sin(t), rtol=1e-14)


def test_sinusoid_with_one_amplitude_per_component():
    d = delta({'profile': 'sinusoid', 'amplitude': [1.0, 2.0], 'components': [0, 2]}, 0.4)
    np.testing.assert_allclose(d, [math.sin(0.4), 0.0, 2 * math.sin(0.4), 0.0], rtol=1e-14)


def test_stuck_holds_the_value_at_onset():
    ch = FaultChannel(4, [make_fault({'profile': 'stuck', 'components': [1, 2], 'onset': 1.0},
                                     4)])
    y_before = np.array([1.0, 2.0, 3.0, 4.0])
    ybar, d = ch.apply(0.5, y_before)
    np.testing.assert_array_equal(ybar, y_before)
    y_onset = np.array([1.1, 2.1, 3.1, 4.1])
    ybar, _ = ch.apply(1.0, y_onset)
    np.testing.assert_array_equal(ybar, y_onset)
    y_later = np.array([9.0, -5.0, 7.0, 8.0])
    ybar, d = ch.apply(3.0, y_later)
    np.testing.assert_allclose(ybar, [9.0, 2.1, 3.1, 8.0], rtol=1e-15)
    np.testing.assert_allclose(d, [0.0, 2.1 - (-5.0), 3.1 - 7.0, 0.0], rtol=1e-15)


def test_loss_of_effectiveness_scales_the_signal():
    y = np.array([2.0])
    loe = {'profile': 'loss_of_effectiveness', 'effectiveness': 0.25}
    ybar, d = FaultChannel(1, [make_fault(loe, 1)]).apply(0.0, y)
    np.testing.assert_allclose(ybar, [0.5])
    np.testing.assert_allclose(d, [-1.5])
    ybar, _ = FaultChannel(1, [make_fault({'profile': 'loss_of_effectiveness',
                                           'effectiveness': 0.0}, 1)]).apply(0.0, y)
    np.testing.assert_array_equal(ybar, [0.0])


def test_noise_is_seeded_reproducible_and_has_the_right_moments():
    spec = {'profile': 'noise', 'std': 0.3, 'mean': 0.1, 'seed': 42, 'components': [0, 3]}
    a = make_fault(spec, 4)
    b = make_fault(spec, 4)
    c = make_fault(dict(spec, seed=43), 4)
    n = 20000
    sa = np.array([a.value(k * 0.001, Y) for k in range(n)])
    sb = np.array([b.value(k * 0.001, Y) for k in range(n)])
    sc = np.array([c.value(k * 0.001, Y) for k in range(n)])
    np.testing.assert_array_equal(sa, sb)
    assert not np.allclose(sa, sc)
    # 5-sigma sampling bounds: mean error std/sqrt(n), std error ~ std/sqrt(2n).
    assert np.all(np.abs(sa.mean(axis=0) - 0.1) < 5 * 0.3 / math.sqrt(n)), sa.mean(axis=0)
    assert np.all(np.abs(sa.std(axis=0) - 0.3) < 5 * 0.3 / math.sqrt(2 * n)), sa.std(axis=0)
    # The two components get independent draws.
    assert abs(np.corrcoef(sa.T)[0, 1]) < 5 / math.sqrt(n)
    d = delta({'profile': 'noise', 'std': 0.3, 'components': [0, 3]}, 0.0)
    assert d[1] == 0.0 and d[2] == 0.0 and d[0] != 0.0


# --- windows, components, channel --------------------------------------------------------

def test_onset_and_duration_window_is_half_open():
    spec = {'profile': 'bias', 'value': 1.0, 'onset': 2.0, 'duration': 3.0}
    f = make_fault(spec, 4)
    assert not f.active(1.999)
    assert f.active(2.0)
    assert f.active(4.999)
    assert not f.active(5.0)
    assert not f.active(100.0)
    forever = make_fault({'profile': 'bias', 'value': 1.0, 'onset': 2.0}, 4)
    assert forever.duration is None and forever.active(1e6)


def test_components_by_index_and_all():
    assert make_fault({'profile': 'bias', 'value': 1.0}, 4).components == (0, 1, 2, 3)
    assert make_fault({'profile': 'bias', 'value': 1.0, 'components': 'all'},
                      3).components == (0, 1, 2)
    assert make_fault({'profile': 'bias', 'value': 1.0, 'components': 2}, 4).components == (2,)
    np.testing.assert_array_equal(
        delta({'profile': 'bias', 'value': 1.0, 'components': [3, 0]}, 0.0), [1, 0, 0, 1])


def test_channel_sums_faults_and_set_replaces_the_same_components():
    ch = FaultChannel(4)
    ch.set(make_fault({'profile': 'bias', 'value': 1.0, 'components': [0]}, 4))
    ch.set(make_fault({'profile': 'bias', 'value': 2.0, 'components': [1, 2]}, 4))
    np.testing.assert_array_equal(ch.apply(0.0, np.zeros(4))[1], [1, 2, 2, 0])
    ch.set(make_fault({'profile': 'bias', 'value': 5.0, 'components': [0]}, 4))   # replaces
    np.testing.assert_array_equal(ch.apply(0.0, np.zeros(4))[1], [5, 2, 2, 0])
    ch.set(make_fault({'profile': 'bias', 'value': 3.0, 'components': [2, 1]}, 4))  # same set
    np.testing.assert_array_equal(ch.apply(0.0, np.zeros(4))[1], [5, 3, 3, 0])
    ch.set(make_fault({'profile': 'bias', 'value': 1.0, 'components': [0, 1]}, 4))  # overlap adds
    np.testing.assert_array_equal(ch.apply(0.0, np.zeros(4))[1], [6, 4, 3, 0])
    assert len(ch.faults) == 3
    ch.clear()
    assert ch.faults == []
    y = np.array([1.0, 2.0, 3.0, 4.0])
    ybar, d = ch.apply(0.0, y)
    np.testing.assert_array_equal(ybar, y)
    np.testing.assert_array_equal(d, np.zeros(4))


def test_channel_returns_a_copy_of_delta():
    ch = FaultChannel(2, [make_fault({'profile': 'bias', 'value': 1.0}, 2)])
    _, d1 = ch.apply(0.0, np.zeros(2))
    d1[:] = 99.0
    _, d2 = ch.apply(0.0, np.zeros(2))
    np.testing.assert_array_equal(d2, [1.0, 1.0])


def test_to_dict_round_trips_through_make_fault():
    spec = {'profile': 'sinusoid', 'amplitude': [0.5, 0.2], 'components': [0, 2],
            'frequency': 3.0, 'onset': 1.0, 'duration': 2.0, 'relative': True}
    f = make_fault(spec, 4)
    g = make_fault(f.to_dict(), 4)
    assert g.to_dict() == f.to_dict()
    for t in (0.5, 1.2, 2.9, 3.1):
        np.testing.assert_array_equal(delta(f.to_dict(), t), delta(spec, t))


INVALID = [
    ('unknown profile', {'profile': 'gremlin'}, 'profile must be one of'),
    ('missing profile', {'value': 1.0}, 'profile must be one of'),
    ('missing parameter', {'profile': 'ramp'}, "needs parameter 'slope'"),
    ('unknown key', {'profile': 'bias', 'value': 1.0, 'slope': 2.0},
     r"unknown key\(s\) \['slope'\]"),
    ('component out of range', {'profile': 'bias', 'value': 1.0, 'components': [4]},
     'component 4 out of range'),
    ('negative component', {'profile': 'bias', 'value': 1.0, 'components': [-1]},
     'component -1 out of range'),
    ('boolean component', {'profile': 'bias', 'value': 1.0, 'components': [True]},
     'component True'),
    ('component name in the core', {'profile': 'bias', 'value': 1.0, 'components': ['y1']},
     "component 'y1'"),
    ('duplicate components', {'profile': 'bias', 'value': 1.0, 'components': [1, 1]},
     'duplicates'),
    ('empty components', {'profile': 'bias', 'value': 1.0, 'components': []},
     'non-empty list'),
    ('nan value', {'profile': 'bias', 'value': float('nan')}, 'value must be finite'),
    ('infinite amplitude', {'profile': 'sinusoid', 'amplitude': float('inf')},
     'amplitude must be finite'),
    ('nan in a vector', {'profile': 'bias', 'value': [1.0, float('nan')], 'components': [0, 1]},
     'value must be finite'),
    ('string value', {'profile': 'bias', 'value': 'big'}, 'value must be a number'),
    ('negative duration', {'profile': 'bias', 'value': 1.0, 'duration': -1.0},
     'duration must be > 0'),
    ('zero duration', {'profile': 'bias', 'value': 1.0, 'duration': 0.0}, 'duration must be > 0'),
    ('negative onset', {'profile': 'bias', 'value': 1.0, 'onset': -0.5}, 'onset must be >= 0'),
    ('vector length mismatch', {'profile': 'bias', 'value': [1.0, 2.0, 3.0], 'components': [0, 1]},
     'value has 3 entries but 2 components'),
    ('effectiveness above 1', {'profile': 'loss_of_effectiveness', 'effectiveness': 1.5},
     r'effectiveness must lie in \[0, 1\]'),
    ('effectiveness below 0', {'profile': 'loss_of_effectiveness', 'effectiveness': -0.1},
     r'effectiveness must lie in \[0, 1\]'),
    ('negative noise std', {'profile': 'noise', 'std': -0.1}, 'std must be >= 0'),
    ('bad seed', {'profile': 'noise', 'std': 0.1, 'seed': -3}, 'seed must be a non-negative'),
    ('relative not boolean', {'profile': 'sinusoid', 'amplitude': 1.0, 'relative': 'yes'},
     'relative must be true or false'),
    ('not a mapping', ['bias', 1.0], 'must be a mapping'),
]


@pytest.mark.parametrize('label, spec, message', INVALID, ids=[c[0] for c in INVALID])
def test_invalid_fault_specs_raise_with_a_reason(label, spec, message):
    with pytest.raises(FaultSpecError, match=message):
        make_fault(spec, 4)


def test_fault_spec_error_is_a_value_error():
    assert issubclass(FaultSpecError, ValueError)


# --- the paper's scenarios ----------------------------------------------------------------

@pytest.fixture(scope='module')
def theorem3():
    return load_scenario(CONFIG / 'paper_theorem3.yaml')


@pytest.fixture(scope='module')
def theorem4():
    return load_scenario(CONFIG / 'paper_theorem4.yaml')


TIMES = (0.0, 0.7, 3.3, 12.345, 29.9)


def channels(scenario, agent):
    p = scenario.plant
    s = FaultChannel(p.n, [make_fault(f, p.n) for f in scenario.faults_for(agent, 'sensor')])
    a = FaultChannel(p.m, [make_fault(f, p.m) for f in scenario.faults_for(agent, 'actuator')])
    return s, a


def test_paper_theorem3_faults_are_half_sin_t_everywhere(theorem3):
    for agent in theorem3.graph.agent_ids:
        s, a = channels(theorem3, agent)
        for t in TIMES:
            np.testing.assert_allclose(s.apply(t, Y)[1], np.full(4, 0.5 * math.sin(t)),
                                       rtol=1e-14, atol=1e-15)
            np.testing.assert_allclose(a.apply(t, np.zeros(1))[1], [0.5 * math.sin(t)],
                                       rtol=1e-14, atol=1e-15)


def test_paper_theorem4_faults_are_a_ramp_on_y1_and_a_tenth_sin_t(theorem4):
    for agent in theorem4.graph.agent_ids:
        s, a = channels(theorem4, agent)
        for t in TIMES:
            np.testing.assert_allclose(s.apply(t, Y)[1], [0.2 * t, 0.0, 0.0, 0.0],
                                       rtol=1e-14, atol=1e-15)
            np.testing.assert_allclose(a.apply(t, np.zeros(1))[1], [0.1 * math.sin(t)],
                                       rtol=1e-14, atol=1e-15)


def test_follower_agent_applies_the_scenario_faults_at_step_time(theorem4):
    d = compute_design(theorem4.plant, theorem4.graph, theorem4.design)
    agent = FollowerAgent(theorem4, d, 3)
    k = 12345
    t = k * theorem4.dt
    xbar = agent.measure(k)
    np.testing.assert_allclose(xbar - agent.plant.x, [0.2 * t, 0, 0, 0], rtol=1e-13, atol=1e-15)
    np.testing.assert_array_equal(agent.delta_s, xbar - agent.plant.x)
    u, ubar, da = agent.advance(k, {2: agent.shared()})
    np.testing.assert_allclose(da, [0.1 * math.sin(t)], rtol=1e-14)
    np.testing.assert_allclose(ubar, u + da, rtol=1e-15)


def test_agent_fault_set_is_all_or_nothing():
    """
    FollowerAgent.set_faults validates both channels before changing either.

    An unchanged spec keeps its fault object (a stuck fault keeps the value it holds).
    """
    from resilient_mas_ros.core.design_files import design_for

    sc = load_scenario(Path(__file__).resolve().parents[1] / 'config' / 'paper_theorem3.yaml')
    agent = FollowerAgent(sc, design_for(sc), 1)
    before_s, before_a = list(agent.sensor.faults), list(agent.actuator.faults)
    stuck = {'profile': 'stuck', 'components': [0], 'onset': 0.0}
    with pytest.raises(FaultSpecError):
        agent.set_faults([stuck], [{'profile': 'bias', 'value': 1.0, 'components': [3]}])
    assert agent.sensor.faults == before_s and agent.actuator.faults == before_a
    agent.set_faults([stuck], [])
    held = agent.sensor.faults[0]
    agent.set_faults([stuck], [{'profile': 'bias', 'value': 0.5}])
    assert agent.sensor.faults[0] is held and len(agent.actuator.faults) == 1


def test_samples_profile_interpolates_linearly_and_holds_the_last_value():
    f = make_fault({'profile': 'samples', 'times': [0.0, 1.0, 3.0],
                    'values': [[0.0, 1.0], [2.0, 1.0], [2.0, -3.0]], 'components': [1, 3],
                    'onset': 0.5}, 4)
    assert f.time_only
    np.testing.assert_allclose(f.dense(1.0, None), [0, 1.0, 0, 1.0])        # t' = 0.5
    np.testing.assert_allclose(f.dense(2.5, None), [0, 2.0, 0, -1.0])       # t' = 2
    np.testing.assert_allclose(f.dense(9.0, None), [0, 2.0, 0, -3.0])       # held
    g = make_fault(f.to_dict(), 4)                                           # round trip
    np.testing.assert_array_equal(g.dense(2.5, None), f.dense(2.5, None))
    one = make_fault({'profile': 'samples', 'times': [0, 2], 'values': [0, 4]}, 2)
    np.testing.assert_allclose(one.dense(1.0, None), [2.0, 2.0])             # one for all


@pytest.mark.parametrize('spec, msg', [
    ({'times': [0, 1, 1], 'values': [0, 1, 2]}, 'strictly increasing'),
    ({'times': [0, 1], 'values': [0, 1, 2]}, 'values has 3 rows but times has 2'),
    ({'times': [0, 1], 'values': [[0, 1, 2], [0, 1, 2]]}, 'rows must have 1 or 2'),
    ({'times': [0, 'a'], 'values': [0, 1]}, 'times must be a list of numbers'),
    ({'times': [0, 1]}, "needs parameter 'values'"),
])
def test_bad_samples_specs(spec, msg):
    with pytest.raises(FaultSpecError, match=msg):
        make_fault(dict(spec, profile='samples', components=[0, 1]), 2)


def test_samples_series_equals_the_step_by_step_values():
    f = make_fault({'profile': 'samples', 'times': [0.0, 0.3, 1.1, 2.0],
                    'values': [[0.0, 1.0], [2.0, 1.5], [2.0, -3.0], [0.1, 0.2]],
                    'components': [0, 2], 'onset': 0.25, 'duration': 2.0}, 3)
    t = np.arange(0, 3.0, 0.001)
    series = f.dense_series(t)
    step = np.array([f.dense(tk, None) if f.active(tk) else np.zeros(3) for tk in t])
    np.testing.assert_array_equal(series, step)


def test_noise_drawn_ahead_equals_one_evaluation_per_active_step():
    """The series draws the active steps' terms in order: the floats apply gives, bit for bit."""
    spec = {'profile': 'noise', 'std': [0.3, 0.05], 'mean': [0.1, -0.2], 'seed': 7,
            'components': [1, 3], 'onset': 0.5, 'duration': 1.2}
    t = np.arange(3001) * 0.001
    step_by_step = FaultChannel(4, [make_fault(spec, 4)])
    want = np.array([step_by_step.apply(tk, Y)[1] for tk in t])
    ahead = FaultChannel(4, [make_fault(spec, 4)])
    assert ahead.ahead and not ahead.time_only
    got = ahead.delta_series(t)
    np.testing.assert_array_equal(got, want)
    assert np.count_nonzero(got[:, 1]) == 1200 and not np.any(got[:, [0, 2]])


def test_loss_of_effectiveness_is_a_gain_in_its_window():
    spec = {'profile': 'loss_of_effectiveness', 'effectiveness': [0.25, 0.5],
            'components': [0, 2], 'onset': 0.1, 'duration': 0.2}
    ch = FaultChannel(4, [make_fault(spec, 4), make_fault({'profile': 'bias', 'value': 1.0,
                                                           'components': [1]}, 4)])
    assert ch.linear and not ch.ahead
    t = np.arange(500) * 0.001
    g = ch.gain_series(t)
    want = np.array([ch.apply(tk, Y)[1] for tk in t])
    np.testing.assert_array_equal(g * Y + ch.delta_series(t), want)
    assert set(np.unique(g[:, 0])) == {0.0, -0.75} and np.count_nonzero(g[:, 0]) == 200
    assert FaultChannel(4, [make_fault({'profile': 'bias', 'value': 1.0}, 4)]).gain_series(
        t) is None
    stuck = FaultChannel(4, [make_fault({'profile': 'stuck'}, 4)])
    assert not stuck.linear and not stuck.ahead
