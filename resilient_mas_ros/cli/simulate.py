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

"""``resilient-mas simulate``: run a scenario in one process (the in-process simulator)."""
import csv
import json
from pathlib import Path
import sys

import numpy as np
from tqdm import tqdm

from .progress import DesignProgress
from ..core.design_files import design_for
from ..core.metrics import ratio_to_standard
from ..core.protocols import PROTOCOLS
from ..core.sanity import check_finite_run
from ..core.scenario import load_scenario
from ..core.simulator import ENGINES, simulate


def register(sub):
    """Add the ``simulate`` subcommand."""
    p = sub.add_parser('simulate', help='run a scenario in one process (no ROS needed)')
    p.add_argument('scenario', help='scenario YAML file, or a name in config/ (paper_theorem4)')
    p.add_argument('--protocol', choices=PROTOCOLS, help='override the scenario protocol')
    p.add_argument('--compare-standard', action='store_true',
                   help='also run the standard protocol (5) with the same faults and states')
    p.add_argument('--duration', type=float, help='override simulation.duration [s]')
    p.add_argument('--dt', type=float, help='override simulation.dt [s]')
    p.add_argument('--seed', type=int, help='override initial.seed')
    p.add_argument('--engine', choices=ENGINES, default='batched',
                   help='batched (fast) or agents (one object per follower, like the nodes)')
    p.add_argument('--out', metavar='DIR', help='write time series (npz, csv) and a PNG plot')
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.set_defaults(func=cmd_simulate)


class _Bar:
    """A tqdm progress bar on a terminal, nothing otherwise."""

    def __init__(self, label):
        self.bar = None
        if sys.stderr.isatty():
            self.bar = tqdm(total=100, desc=label, unit='%', leave=False, file=sys.stderr)

    def __call__(self, k, steps):
        if self.bar is not None:
            self.bar.n = int(100 * k / max(steps, 1))
            self.bar.refresh()

    def close(self):
        if self.bar is not None:
            self.bar.close()


def _write_series(res, sc, out):
    out.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out / f'{sc.name}_{res.protocol}.npz', **res.arrays(),
                        state_names=np.array(sc.plant.state_names))
    with open(out / f'{sc.name}_{res.protocol}.csv', 'w', newline='') as fh:
        w = csv.writer(fh)
        names = sc.plant.state_names
        w.writerow(['t', 'index'] + [f'leader_{s}' for s in names]
                   + [f'follower{i + 1}_{s}' for i in range(res.x.shape[0]) for s in names])
        for k in range(len(res.t)):
            w.writerow([f'{res.t[k]:.6f}', f'{res.index[k]:.9g}']
                       + [f'{v:.9g}' for v in res.x0[k]]
                       + [f'{v:.9g}' for i in range(res.x.shape[0]) for v in res.x[i, k]])


def print_table(rows, file=sys.stdout):
    """Print index statistics, one row per protocol run."""
    print(f'{"protocol":<10} {"mean[last third]":>17} {"final":>10} {"max":>10}', file=file)
    for r in rows:
        print(f'{r["protocol"]:<10} {r["index_mean_last_third"]:>17.4f} {r["index_final"]:>10.4f}'
              f' {r["index_max"]:>10.4f}', file=file)


def cmd_simulate(args):
    """Run the in-process simulator; print a table (or JSON); optionally write files."""
    sc = load_scenario(args.scenario).with_overrides(
        protocol=args.protocol, duration=args.duration, seed=args.seed, dt=args.dt)
    protocols = [sc.protocol]
    if args.compare_standard and sc.protocol != 'standard':
        protocols.append('standard')
    with DesignProgress('simulate', sc.design.hinf_time_budget) as progress:
        d = design_for(sc, sc.protocol, progress=progress)
    results = {}
    for prot in protocols:
        bar = _Bar(f'{sc.name} {prot}')
        try:
            results[prot] = simulate(sc, d, prot, progress=bar, engine=args.engine)
        finally:
            bar.close()
        check_finite_run(results[prot], sc.dt)
    rows = [results[p].statistics() for p in protocols]
    if args.out:
        out = Path(args.out)
        for res in results.values():
            _write_series(res, sc, out)
        from ..plotting import plot_run   # matplotlib: loaded only when a figure is written

        png = plot_run(results[sc.protocol], sc.plant.state_names, sc.index_components,
                       out / f'{sc.name}_{sc.protocol}.png', standard=results.get('standard')
                       if sc.protocol != 'standard' else None,
                       title=f'{sc.name}: {sc.protocol}, dt = {sc.dt} s, seed {sc.seed}')
    if args.json:
        obj = {'scenario': sc.name, 'protocol': sc.protocol, 'dt': sc.dt,
               'duration': sc.duration, 'seed': sc.seed, 'runs': rows}
        obj.update({k: rows[0][k] for k in ('index_mean_last_third', 'index_final')})
        if len(rows) > 1:
            obj['standard'] = {k: rows[1][k] for k in ('index_mean_last_third', 'index_final')}
            obj['ratio_to_standard'] = ratio_to_standard(rows[0], rows[1])
        print(json.dumps(obj, allow_nan=False))
        return 0
    print(f'scenario {sc.name}: {sc.num_followers} followers, dt = {sc.dt} s, '
          f'{sc.duration} s, seed {sc.seed}')
    print_table(rows)
    if len(rows) > 1:
        print(f'ratio {sc.protocol} / standard (mean over last third): '
              f'{ratio_to_standard(rows[0], rows[1]):.3f}')
    if args.out:
        print(f'wrote time series and {png}')
    return 0
