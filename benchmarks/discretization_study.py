#!/usr/bin/env python3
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
Compare sampled-data discretizations of the protocols (the tables of docs/discretization.md).

    python benchmarks/discretization_study.py [--quick]

Schemes: the three of ``core/discretization.py`` (``innovation_hold``, the default; ``zoh``;
``predictor``) and, for Theorems 2/4, ``error_zoh``: the observer realized so that its
no-fault error dynamics [x - xhat; delta_hat] are the exact sampling (expm) of the continuous
ones, built here only (it is not offered in the package). Prints Markdown tables: the
no-fault index (120 s), the paper scenarios at 1 ms and 10 ms against the exact continuous
loop (test/continuous_reference.py), and a constant sensor bias (where the continuous
Theorem 2/4 loop tracks exactly).
"""
import argparse
from pathlib import Path
import sys

import numpy as np
from scipy.linalg import expm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / 'test'))

from continuous_reference import continuous_index, window_mean  # noqa: E402, I100
from resilient_mas_ros.core import agents as agents_mod  # noqa: E402
from resilient_mas_ros.core.design_files import compute_design  # noqa: E402
from resilient_mas_ros.core.metrics import index_statistics  # noqa: E402
from resilient_mas_ros.core.plant import zoh_block  # noqa: E402
from resilient_mas_ros.core.protocols import make_protocol  # noqa: E402
from resilient_mas_ros.core.scenario import load_scenario, parse_scenario  # noqa: E402
from resilient_mas_ros.core.simulator import simulate  # noqa: E402

SCHEMES = ('innovation_hold', 'zoh', 'predictor', 'error_zoh')
_ERROR_ZOH = {'on': False}


def _error_zoh(proto, design, plant):
    """Replace a Theorem 2/4 protocol's step matrix by the exact-error-dynamics realization."""
    n = plant.n
    A, B = plant.A, plant.B
    F1, F12 = design.F1, design.F1 + design.F2
    Aerr = np.block([[A - F12, F12], [-F1, F1]])        # [eps; delta_hat], no faults
    E = expm(Aerr * proto.dt)
    E11, E12, E21, E22 = E[:n, :n], E[:n, n:], E[n:, :n], E[n:, n:]
    Phi, Gam = zoh_block(A, B, proto.dt)
    GcK = Gam @ (design.c * design.K)
    dg, g = proto.deg + proto.pin, proto.pin
    Z = np.zeros((n, n))
    Phid = np.block([[E11 - dg * GcK, -E12], [-E21, E22]])
    Gamd = np.block([[Phi - E11, GcK, g * GcK], [E21, Z, Z]])
    M = proto._M
    nz = proto.nz
    M[:nz, :nz] = Phid
    M[:nz, nz:] = Gamd
    return proto


def _make_protocol(name, design, plant, graph, agent_id, dt, scheme):
    p = make_protocol(name, design, plant, graph, agent_id, dt, scheme)
    if _ERROR_ZOH['on'] and name in ('theorem2', 'theorem4'):
        _error_zoh(p, design, plant)
    return p


agents_mod.make_protocol = _make_protocol


def run(sc, design, protocol, scheme, dt, duration=None):
    raw = dict(sc.raw)
    sim = dict(raw.get('simulation') or {}, dt=dt,
               discretization='zoh' if scheme == 'error_zoh' else scheme)
    if duration is not None:
        sim['duration'] = duration
    raw['simulation'] = sim
    _ERROR_ZOH['on'] = scheme == 'error_zoh'
    try:
        return simulate(parse_scenario(raw, sc.source), design, protocol=protocol)
    finally:
        _ERROR_ZOH['on'] = False


def schemes_for(protocol):
    return SCHEMES if protocol in ('theorem2', 'theorem4') else SCHEMES[:3]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='10 ms only (a few seconds)')
    args = ap.parse_args(argv)
    dts = (0.01,) if args.quick else (0.001, 0.01)
    clean = load_scenario(ROOT / 'config' / 'no_faults.yaml')
    design = compute_design(clean.plant, clean.graph, clean.design, need_hinf=True)

    print('## No faults (config/no_faults.yaml, 120 s): index at 60 s / max over [110, 120] s\n')
    print('| protocol | scheme | ' + ' | '.join(f'dt = {dt * 1e3:g} ms' for dt in dts)
          + ' | continuous |')
    print('|---|---|' + '---|' * (len(dts) + 1))
    for protocol in ('standard', 'theorem1', 'theorem2', 'theorem3'):   # theorem4 = theorem2
        sc120 = clean.with_overrides(duration=120.0)
        t, ci, _, _ = continuous_index(protocol, design, sc120, 'no_faults', 120.0, h=0.1)
        cont = f'{ci[600]:.1e} / {np.max(ci[1100:]):.1e}'
        for scheme in (schemes_for(protocol) if protocol != 'standard' else ('any',)):
            cells = []
            for dt in dts:
                r = run(sc120, design, protocol,
                        'innovation_hold' if scheme == 'any' else scheme, dt)
                k60 = int(round(60.0 / dt))
                cells.append(f'{r.index[k60]:.1e} / {np.max(r.index[r.t >= 110 - 1e-9]):.1e}')
            print(f'| {protocol} | {scheme} | ' + ' | '.join(cells) + f' | {cont} |', flush=True)

    print('\n## Paper scenarios: index mean over [20, 30] s (relative gap to the exact '
          'continuous loop)\n')
    print('| scenario | scheme | ' + ' | '.join(f'dt = {dt * 1e3:g} ms' for dt in dts)
          + ' | continuous |')
    print('|---|---|' + '---|' * (len(dts) + 1))
    for k in (1, 2, 3, 4):
        name, protocol = f'paper_theorem{k}', f'theorem{k}'
        sc = load_scenario(ROOT / 'config' / f'{name}.yaml')
        t, ci, _, _ = continuous_index(protocol, design, sc, name, 30.0)
        cont = window_mean(t, ci, 20.0, 30.0)
        for scheme in schemes_for(protocol):
            cells = []
            for dt in dts:
                r = run(sc, design, protocol, scheme, dt)
                v = index_statistics(r.t, r.index)['index_mean_last_third']
                cells.append(f'{v:.4f} ({100 * (v / cont - 1):+.1f} %)')
            print(f'| {name} | {scheme} | ' + ' | '.join(cells) + f' | {cont:.4f} |',
                  flush=True)

    print('\n## Constant sensor bias 0.5 on every component of every agent, 60 s: index at '
          '60 s\n')
    print('(Theorem 4 runs the Theorem 2 protocol. The continuous loop tracks exactly: the '
          'fault derivative is zero.)\n')
    print('| protocol | scheme | ' + ' | '.join(f'dt = {dt * 1e3:g} ms' for dt in dts) + ' |')
    print('|---|---|' + '---|' * len(dts))
    raw = dict(clean.raw, faults=[{'agents': 'all', 'channel': 'sensor', 'profile': 'bias',
                                   'value': 0.5}])
    bias = parse_scenario(raw, 'constant_bias')
    for protocol in ('theorem2',):
        for scheme in schemes_for(protocol):
            cells = []
            for dt in dts:
                r = run(bias, design, protocol, scheme, dt, duration=60.0)
                cells.append(f'{r.index[-1]:.1e}')
            print(f'| {protocol} | {scheme} | ' + ' | '.join(cells) + ' |', flush=True)


if __name__ == '__main__':
    main()
