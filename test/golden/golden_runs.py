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
The runs the golden test fixes, their digests, and the tolerance they are compared with.

A digest holds what a comparison on another machine needs: the index series every
``INDEX_EVERY`` steps, and for every other series (states, inputs, estimates) thirteen evenly
spaced time samples plus the sum of |v| and of v² over all of it (so a change between the
samples shows too). ``repr`` floats round-trip exactly through JSON.

Bits are compared only where they mean something: on one machine, in one run (the lockstep run
against the in-process agents engine, a run against its rerun). Against the stored file the
series are compared with ``RTOL``, relative to each series' largest magnitude: the last digits
of a float64 series depend on which BLAS kernel and SIMD level run (the CPU picks them), a
deliberate numerical change does not hide in them.
"""
import hashlib
import json
import os
from pathlib import Path
import platform as _platform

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
#: one stored index sample every this many steps
INDEX_EVERY = 100
#: time samples stored of every other series (evenly spaced, first and last included)
SERIES_SAMPLES = 13
#: The comparison tolerance against the stored file, relative to each series' largest
#: magnitude. Measured spread over the kernels an AMD AVX2 host can run (OPENBLAS_CORETYPE =
#: Prescott, Nehalem, Haswell, Zen; NPY_DISABLE_CPU_FEATURES = X86_V3): at most 6.4e-14, and the
#: file made on an Intel AVX-512 host agreed with that host to 4.4e-14 (golden.json's ``spread``
#: records the figure of the last regeneration). 1e-10 is over a thousand times that, and ten
#: million times below a deliberate change tried (Theorem 1 stepped by the exact zero-order hold
#: instead of the innovation hold moves its index by 2.6e-3).
RTOL = 1e-10
#: The kernels a portability test runs the comparison under: (label, environment). A kernel
#: the CPU cannot run (OpenBLAS dies with SIGILL) is reported as not loadable.
KERNELS = (
    ('default', {}),
    ('openblas-Prescott', {'OPENBLAS_CORETYPE': 'Prescott'}),
    ('openblas-Nehalem', {'OPENBLAS_CORETYPE': 'Nehalem'}),
    ('openblas-Haswell', {'OPENBLAS_CORETYPE': 'Haswell'}),
    ('openblas-Zen', {'OPENBLAS_CORETYPE': 'Zen'}),
    ('openblas-SkylakeX', {'OPENBLAS_CORETYPE': 'SkylakeX'}),
    ('numpy-no-X86_V3', {'NPY_DISABLE_CPU_FEATURES': 'X86_V3'}),
)


#: The runs the portability test compares under each kernel: every protocol on the Theorem 4
#: scenario and the agents engine (all the code paths; the default kernel runs every key, and
#: regenerate.py measures the spread over every key under every kernel).
KERNEL_KEYS = tuple([f'paper_theorem4/{p}/batched' for p in PROTOCOL_NAMES] +
                    [f'paper_theorem4/theorem4/agents_{AGENTS_DURATION:g}s'])


def sha(a):
    """sha256 of the exact bytes of ``a`` as contiguous little-endian float64."""
    return hashlib.sha256(np.ascontiguousarray(a, dtype='<f8').tobytes()).hexdigest()


def _time_samples(n):
    return np.unique(np.linspace(0, n - 1, SERIES_SAMPLES).round().astype(int))


def digest(index, others, time_axis):
    """
    Digest of one run.

    ``index``: (T,); ``others``: name -> array whose axis ``time_axis[name]`` (default 0) is
    time. The sha256 of every series is kept for information (same platform, same bits).
    """
    index = np.asarray(index, dtype=float)
    d = {'samples': int(index.size), 'index_every': INDEX_EVERY,
         'index': [float(v) for v in index[::INDEX_EVERY]],
         'index_last': float(index[-1]),
         'sha256_index': sha(index), 'series': {}}
    for name, v in sorted(others.items()):
        v = np.asarray(v, dtype=float)
        ax = time_axis.get(name, 0)
        picks = _time_samples(v.shape[ax])
        d['series'][name] = {
            'shape': list(v.shape), 'time_axis': ax, 'at': [int(k) for k in picks],
            'values': [float(x) for x in np.take(v, picks, axis=ax).ravel()],
            'abs_sum': float(np.abs(v).sum()), 'sq_sum': float(np.square(v).sum()),
            'sha256': sha(v)}
    return d


def _rel(got, want):
    """Return max |got - want| relative to max |want| (absolute where ``want`` is all zero)."""
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    if got.shape != want.shape:
        return float('inf')
    scale = float(np.abs(want).max()) if want.size else 0.0
    err = float(np.abs(got - want).max()) if want.size else 0.0
    return err / scale if scale > 0 else err


def compare(got, want, rtol=RTOL):
    """
    Compare two digests: ``(worst relative deviation, [what differs beyond rtol])``.

    Every stored item is checked (index samples, series samples and sums); the messages name
    the item, its deviation and its first differing sample.
    """
    bad, worst = [], 0.0
    if got['samples'] != want['samples']:
        return float('inf'), [f'{got["samples"]} samples, golden {want["samples"]}']
    items = [('index', got['index'] + [got['index_last']], want['index'] + [want['index_last']])]
    for name, w in want['series'].items():
        g = got['series'].get(name)
        if g is None or g['shape'] != w['shape']:
            bad.append(f'series {name}: shape {g and g["shape"]}, golden {w["shape"]}')
            worst = float('inf')
            continue
        items += [(f'{name} samples', g['values'], w['values']),
                  (f'{name} sum |v|', [g['abs_sum']], [w['abs_sum']]),
                  (f'{name} sum v^2', [g['sq_sum']], [w['sq_sum']])]
    for what, g, w in items:
        r = _rel(g, w)
        worst = max(worst, r)
        if not r <= rtol:
            k = int(np.flatnonzero(np.asarray(g) != np.asarray(w))[0]) if len(g) == len(w) else 0
            bad.append(f'{what}: deviates by {r:.3g} (relative; tolerance {rtol:g}); '
                       f'first differing stored value #{k}: {g[k]!r} vs golden {w[k]!r}')
    return worst, bad


def _result_series(res):
    out = {'x': res.x, 'xbar': res.xbar, 'u': res.u, 'ubar': res.ubar, 'x0': res.x0}
    out.update({'est_' + k: v for k, v in res.estimates.items()})
    return out


def in_process_result(scenario, protocol, engine='batched', duration=None):
    """Return the SimResult of one in-process run of a paper scenario under ``protocol``."""
    from resilient_mas_ros.core.design_files import design_for
    from resilient_mas_ros.core.scenario import load_scenario
    from resilient_mas_ros.core.simulator import simulate

    sc = load_scenario(ROOT / 'config' / f'{scenario}.yaml').with_overrides(
        protocol=protocol, duration=duration)
    assert sc.dt == 1e-3, sc.dt
    return simulate(sc, design_for(sc), engine=engine)


def in_process(scenario, protocol, engine='batched', duration=None):
    """Digest of one in-process run of a paper scenario under ``protocol`` (1 ms step)."""
    res = in_process_result(scenario, protocol, engine, duration)
    series = _result_series(res)
    # x0 is (T, n); the per-follower series are (N, T, ...)
    return digest(res.index, series, {k: (0 if k == 'x0' else 1) for k in series})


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
    return digest(index, others, {})


def load():
    """Return the stored golden file."""
    return json.loads(GOLDEN.read_text())


def platform_record():
    """Return what the last digits depend on: CPU, kernels, library versions, OS kernel."""
    import scipy

    cpu, flags = _platform.processor() or '', []
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            key, _, val = line.partition(':')
            if key.strip() == 'model name' and not cpu:
                cpu = val.strip()
            if key.strip() == 'flags':
                flags = sorted(f for f in val.split()
                               if f.startswith(('avx', 'sse', 'fma')) or f in ('f16c',))
                break
    except OSError:
        pass
    try:
        from threadpoolctl import threadpool_info
        blas = [{k: i.get(k) for k in ('internal_api', 'version', 'architecture')}
                for i in threadpool_info() if i.get('user_api') == 'blas']
    except ImportError:
        blas = []
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as feats
        from numpy._core._multiarray_umath import __cpu_dispatch__ as dispatch
        simd = [d for d in dispatch if feats.get(d)]
    except ImportError:
        simd = []
    return {'cpu': cpu, 'cpu_flags': flags, 'machine': _platform.machine(),
            'os_kernel': _platform.release(), 'python': _platform.python_version(),
            'numpy': np.__version__, 'scipy': scipy.__version__, 'blas': blas,
            'numpy_simd_dispatch': simd,
            'env': {k: os.environ[k] for k in ('OPENBLAS_CORETYPE', 'NPY_DISABLE_CPU_FEATURES')
                    if k in os.environ}}
