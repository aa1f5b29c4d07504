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
The batched engine's compiled loop (core/kernels.py) against the agents engine and its numpy loop.

Within 1e-12 of the agents engine (the nodes' code) over the paper runs, on every series the
result holds; the stretches it is called in (for progress) do not change a bit; its bits do not
depend on the CPU numba compiles for.
"""
import hashlib
import os
import subprocess
import sys

import numpy as np
from paths import CONFIG, ROOT
import pytest
from resilient_mas_ros.core.design_files import design_for
from resilient_mas_ros.core.scenario import load_scenario, parse_scenario
from resilient_mas_ros.core.simulator import simulate

SERIES = ('x0', 'x', 'xbar', 'delta_s', 'u', 'ubar', 'delta_a', 'index', 'protocol_state')
PAPER = [f'paper_theorem{k}' for k in (1, 2, 3, 4)]


def _worst(a, b):
    """Largest absolute difference over every series and estimate of two results."""
    worst = 0.0
    for name in SERIES:
        got, want = getattr(a, name), getattr(b, name)
        assert got.shape == want.shape, name
        worst = max(worst, float(np.max(np.abs(got - want))))
    assert set(a.estimates) == set(b.estimates)
    for k in a.estimates:
        worst = max(worst, float(np.max(np.abs(a.estimates[k] - b.estimates[k]))))
    return worst


def _paper(name):
    sc = load_scenario(CONFIG / f'{name}.yaml')
    return sc, design_for(sc)


@pytest.mark.parametrize('name', PAPER)
def test_compiled_loop_equals_the_agents_engine_to_rounding(name):
    """3 s of each paper run: within 1e-12 of the agents engine, as the numpy loop is."""
    sc, d = _paper(name)
    fast = simulate(sc, d, steps=3000)
    assert fast.meta['loop'] == 'compiled'
    agents = simulate(sc, d, steps=3000, engine='agents')
    numpy_loop = simulate(sc, d, steps=3000, compiled=False)
    assert numpy_loop.meta['loop'] == 'numpy'
    assert _worst(fast, agents) <= 1e-12
    assert _worst(numpy_loop, agents) <= 1e-12
    assert np.max(np.abs(agents.x[:, -1] - agents.x[:, 0])) > 1e-3     # the team moved
    assert np.any(agents.delta_s != 0) or np.any(agents.delta_a != 0)  # the faults acted


@pytest.mark.slow
@pytest.mark.parametrize('name', PAPER)
def test_compiled_loop_within_1e_12_over_the_whole_paper_runs(name):
    """The scenario's own duration (30 s at 1 ms)."""
    sc, d = _paper(name)
    assert _worst(simulate(sc, d), simulate(sc, d, engine='agents')) <= 1e-12


#: faults beyond functions of time: noise (drawn ahead) and loss of effectiveness (a gain on the
#: signal), alone, in windows and beside additive faults on the same channel
STREAM_AND_GAIN = {
    'actuator_loe': None,
    'sensor_noise': None,
    'mixed': [
        {'agents': [1, 3], 'channel': 'sensor', 'profile': 'loss_of_effectiveness',
         'effectiveness': [0.3, 0.8], 'components': ['y1', 'y2'], 'onset': 0.4,
         'duration': 1.1},
        {'agents': 'all', 'channel': 'sensor', 'profile': 'sinusoid', 'amplitude': 0.2},
        {'agents': [2], 'channel': 'actuator', 'profile': 'noise', 'std': 0.1, 'seed': 5,
         'onset': 0.2},
        {'agents': [2, 4], 'channel': 'actuator', 'profile': 'loss_of_effectiveness',
         'effectiveness': 0.4, 'onset': 1.0},
        {'agents': [4], 'channel': 'actuator', 'profile': 'bias', 'value': 0.3}],
}


def _study(name):
    if STREAM_AND_GAIN[name] is None:
        sc = load_scenario(CONFIG / 'studies' / f'{name}.yaml')
    else:
        raw = dict(load_scenario(CONFIG / 'paper_theorem4.yaml').raw,
                   faults=STREAM_AND_GAIN[name])
        sc = parse_scenario(raw)
    return sc, design_for(sc)


@pytest.mark.parametrize('protocol', ['theorem3', 'theorem4'])
@pytest.mark.parametrize('name', list(STREAM_AND_GAIN))
def test_noise_and_loss_of_effectiveness_take_the_compiled_loop(name, protocol):
    """3 s: within 1e-12 of the agents engine (its noise drawn step by step, its gains live)."""
    sc, d = _study(name)
    fast = simulate(sc, d, protocol, steps=3000)
    assert (fast.meta['batched_path'], fast.meta['loop']) == ('linear', 'compiled')
    agents = simulate(sc, d, protocol, steps=3000, engine='agents')
    assert _worst(fast, agents) <= 1e-12
    assert np.any(agents.delta_s != 0) or np.any(agents.delta_a != 0)  # the faults acted
    gains = any(f['profile'] == 'loss_of_effectiveness' for f in sc.raw['faults'])
    slow = simulate(sc, d, protocol, steps=3000, compiled=False)
    # without the compiled loop: noise alone on the numpy linear loop, a gain on the general path
    assert slow.meta['batched_path'] == ('general' if gains else 'linear')
    assert _worst(slow, agents) <= 1e-12


@pytest.mark.slow
@pytest.mark.parametrize('name', ['actuator_loe', 'sensor_noise'])
def test_noise_and_loss_of_effectiveness_within_1e_12_over_30_s(name):
    sc, d = _study(name)
    assert _worst(simulate(sc, d), simulate(sc, d, engine='agents')) <= 1e-12


def test_progress_stretches_do_not_change_a_bit():
    """Called in ~100 stretches (progress) or in one: the same result, bit for bit."""
    sc, d = _paper('paper_theorem4')
    seen = []
    a = simulate(sc, d, steps=1234, progress=lambda k, n: seen.append(k))
    b = simulate(sc, d, steps=1234)
    assert _worst(a, b) == 0.0
    assert seen[0] == 0 and seen[-1] == 1234 and len(seen) > 50


def test_each_estimate_is_one_block_of_the_protocol_state():
    sc, d = _paper('paper_theorem3')
    r = simulate(sc, d, steps=500)
    n, blocks = sc.plant.n, len(r.protocol_blocks)
    assert r.estimates and blocks > 1
    for label, est in r.estimates.items():
        hits = [b for b in range(blocks)
                if np.array_equal(est, r.protocol_state[:, :, b * n:(b + 1) * n])]
        assert len(hits) == 1, label


def _sha_of_a_run(env):
    code = ('import hashlib; from resilient_mas_ros.core.design_files import design_for; '
            'from resilient_mas_ros.core.scenario import load_scenario; '
            'from resilient_mas_ros.core.simulator import simulate; '
            f'sc = load_scenario({str(CONFIG / "paper_theorem4.yaml")!r}); '
            'r = simulate(sc, design_for(sc), steps=2000); assert r.meta["loop"] == "compiled"; '
            'print(hashlib.sha256(r.x.tobytes() + r.u.tobytes()).hexdigest())')
    res = subprocess.run([sys.executable, '-c', code], env=env, cwd=ROOT, capture_output=True,
                         text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    return res.stdout.strip()


@pytest.mark.slow
def test_the_bits_do_not_depend_on_the_cpu_numba_compiles_for(tmp_path):
    """The loop compiled for this CPU and for a generic x86-64 one: the same bits."""
    sc, d = _paper('paper_theorem4')
    r = simulate(sc, d, steps=2000)
    here = hashlib.sha256(r.x.tobytes() + r.u.tobytes()).hexdigest()
    generic = _sha_of_a_run(dict(os.environ, NUMBA_CPU_NAME='generic',
                                 NUMBA_CACHE_DIR=str(tmp_path / 'numba')))
    assert generic == here
