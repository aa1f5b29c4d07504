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
The runs the golden test fixes, and their digests (shared by the test and regenerate.py).

A digest of a run is the sha256 of the exact little-endian float64 bytes of its series plus a
few samples for diagnosis (``repr`` floats round-trip exactly through JSON).
"""
import hashlib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = Path(__file__).resolve().parent / 'golden.json'

SCENARIOS = ('paper_theorem1', 'paper_theorem2', 'paper_theorem3', 'paper_theorem4')
PROTOCOL_NAMES = ('standard', 'theorem1', 'theorem2', 'theorem3', 'theorem4')
#: the agent-by-agent engine (the nodes' code path) on a short stretch of every scenario
AGENTS_DURATION = 2.0
#: the lockstep run: real processes, every follower writes its trajectory
LOCKSTEP_SCENARIO = 'paper_theorem4'
LOCKSTEP_DURATION = 1.0
#: one diagnostic sample every this many steps
SAMPLE_EVERY = 1000


def sha(a):
    """sha256 of the exact bytes of ``a`` as contiguous little-endian float64."""
    return hashlib.sha256(np.ascontiguousarray(a, dtype='<f8').tobytes()).hexdigest()


def digest(index, others=None):
    """Digest of one run: the index series (and optionally the other series, by name)."""
    index = np.asarray(index, dtype=float)
    d = {'samples': int(index.size), 'sha256_index': sha(index),
         'every': SAMPLE_EVERY, 'index': [float(v) for v in index[::SAMPLE_EVERY]]}
    if others:
        d['sha256_series'] = {k: sha(v) for k, v in sorted(others.items())}
    return d


def _result_series(res):
    out = {'x': res.x, 'xbar': res.xbar, 'u': res.u, 'ubar': res.ubar, 'x0': res.x0}
    out.update({'est_' + k: v for k, v in res.estimates.items()})
    return out


def in_process(scenario, protocol, engine='batched', duration=None):
    """Digest of one in-process run of a paper scenario under ``protocol`` (1 ms step)."""
    from resilient_mas_ros.core.design import design_for
    from resilient_mas_ros.core.scenario import load_scenario
    from resilient_mas_ros.core.simulator import simulate

    sc = load_scenario(ROOT / 'config' / f'{scenario}.yaml').with_overrides(
        protocol=protocol, duration=duration)
    assert sc.dt == 1e-3, sc.dt
    res = simulate(sc, design_for(sc), engine=engine)
    return digest(res.index, _result_series(res))


def in_process_keys():
    """(key, scenario, protocol, engine, duration) of every in-process golden run."""
    keys = [(f'{s}/{p}/batched', s, p, 'batched', None)
            for s in SCENARIOS for p in PROTOCOL_NAMES]
    keys += [(f'{s}/{s.split("_")[1]}/agents_{AGENTS_DURATION:g}s', s, s.split('_')[1],
              'agents', AGENTS_DURATION) for s in SCENARIOS]
    return keys


def lockstep_digest(trajectories):
    """
    Digest of a lockstep run from the followers' trajectory files ``{agent: path}``.

    The index is computed from the followers' own recorded true states and the leader's
    trajectory (the leader node runs the same core LeaderAgent).
    """
    from resilient_mas_ros.core.agents import LeaderAgent
    from resilient_mas_ros.core.metrics import performance_index
    from resilient_mas_ros.core.scenario import load_scenario

    sc = load_scenario(ROOT / 'config' / f'{LOCKSTEP_SCENARIO}.yaml').with_overrides(
        duration=LOCKSTEP_DURATION)
    files = {i: np.load(p) for i, p in sorted(trajectories.items())}
    for i, f in files.items():
        assert bool(f['completed']), f'follower {i} did not complete the lockstep run'
    x = np.array([files[i]['x'] for i in files])
    leader = LeaderAgent(sc, sc.dt)
    x0 = [leader.x]
    for _ in range(x.shape[1] - 1):
        leader.advance()
        x0.append(leader.x)
    index = performance_index(x, np.array(x0), sc.index_components)
    others = {f'follower{i}_{k}': files[i][k]
              for i in files for k in ('x', 'xbar', 'delta_s', 'u', 'ubar', 'delta_a', 'z')}
    return digest(index, others)
