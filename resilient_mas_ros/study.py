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
``resilient-mas sweep``: parameter studies of the in-process simulator.

    resilient-mas sweep SCENARIO --set c=5,10,15 --set faults.0.value=0.1,0.5 --seeds 1-20
                      --protocols theorem4,standard --jobs 2 --out DIR

Every combination of the ``--set`` values, every seed and every protocol is one run of
:func:`~resilient_mas_ros.core.simulator.simulate` (a process pool of ``--jobs`` workers). A
``--set`` path is a dotted path into the scenario file (``faults.0.value``,
``design.hinf.omega``; list entries by index) or one of the short names of :data:`ALIASES`
(``c`` = ``design.c``); values are YAML scalars separated by commas. A seed sets
``initial.seed`` and re-seeds every noise fault (from the fault's seed and the run's), so each
(combination, seed, protocol) is reproducible on its own, in any order and with any ``--jobs``.

``DIR`` gets ``runs.csv`` / ``runs.json`` (one row per run: index mean over the last third,
final, max; ratio to the standard protocol of the same combination and seed),
``summary.csv`` / ``summary.json`` (per combination and protocol: mean, std and the 5/25/50/
75/95th percentiles over the seeds) and box plots ``box_<metric>.png``.
"""
import copy
import csv
import itertools
import json
import multiprocessing
import os
from pathlib import Path
import sys

import numpy as np
import yaml

from .core.errors import ScenarioError
from .core.protocols import protocol_class, PROTOCOLS

ALIASES = {
    'c': 'design.c', 'a_s': 'design.a_s', 'a_d': 'design.a_d',
    'allow_low_coupling': 'design.allow_low_coupling',
    'omega': 'design.hinf.omega', 'zeta': 'design.hinf.zeta',
    'dt': 'simulation.dt', 'duration': 'simulation.duration',
    'discretization': 'simulation.discretization', 'seed': 'initial.seed',
}
METRICS = ('index_mean_last_third', 'index_final', 'index_max')
PERCENTILES = (5, 25, 50, 75, 95)
_SECTIONS = ('plant', 'graph', 'design', 'faults', 'initial', 'simulation', 'metrics')


# --- command-line values -----------------------------------------------------------------------

def _split_values(text):
    """Split on commas outside brackets: ``1,[1,2],3`` -> ``['1', '[1,2]', '3']``."""
    out, depth, cur = [], 0, ''
    for ch in text:
        if ch in '[{':
            depth += 1
        elif ch in ']}':
            depth -= 1
        if ch == ',' and depth == 0:
            out.append(cur)
            cur = ''
        else:
            cur += ch
    out.append(cur)
    return out


def parse_set(text):
    """``'PATH=V1,V2'`` -> ``(PATH, [v1, v2])`` (YAML scalars); raises ScenarioError."""
    if '=' not in text:
        raise ScenarioError('--set', f'expected PATH=VALUE[,VALUE...], got {text!r}')
    path, vals = text.split('=', 1)
    path = path.strip()
    if not path:
        raise ScenarioError('--set', f'empty path in {text!r}')
    items = [v.strip() for v in _split_values(vals)]
    if not items or any(v == '' for v in items):
        raise ScenarioError(f'--set {path}', f'needs one or more comma-separated values, got '
                            f'{vals!r}')
    try:
        return path, [yaml.safe_load(v) for v in items]
    except yaml.YAMLError:
        raise ScenarioError(f'--set {path}', f'values are not valid YAML: {vals!r}') from None


def parse_seeds(text):
    """``'1-20'``, ``'3'`` or ``'1,4,9'`` (ranges allowed in a list) -> list of ints."""
    seeds = []
    for part in str(text).split(','):
        part = part.strip()
        try:
            if '-' in part:
                a, b = part.split('-', 1)
                a, b = int(a), int(b)
                if b < a:
                    raise ValueError
                seeds.extend(range(a, b + 1))
            else:
                seeds.append(int(part))
        except ValueError:
            raise ScenarioError('--seeds', f"expected e.g. '1-20' or '1,4,9' (non-negative "
                                f'integers), got {text!r}') from None
    if any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        raise ScenarioError('--seeds', f'seeds must be distinct non-negative integers: {text!r}')
    return seeds


def parse_protocols(text):
    """Comma-separated protocol names -> list (each checked)."""
    names = [p.strip() for p in str(text).split(',') if p.strip()]
    for p in names:
        if p not in PROTOCOLS:
            raise ScenarioError('--protocols', f'unknown protocol {p!r}; choose from {PROTOCOLS}')
    if not names or len(set(names)) != len(names):
        raise ScenarioError('--protocols', f'need distinct protocol names, got {text!r}')
    return names


# --- scenario edits -------------------------------------------------------------------------

def set_path(raw, path, value):
    """
    Set ``path`` (dotted, or an alias) in the scenario dict ``raw`` (in place).

    Intermediate mappings of the scenario schema are created when missing; a list index must
    exist. Raises ScenarioError naming the ``--set`` path when the path cannot be followed.
    """
    full = ALIASES.get(path, path)
    parts = full.split('.')
    key = f'--set {path}'
    if parts[0] not in _SECTIONS + ('protocol', 'name', 'description'):
        raise ScenarioError(key, f'unknown key {parts[0]!r}: a path starts with one of '
                            f'{sorted(_SECTIONS + ("protocol",))} or is a short name '
                            f'{sorted(ALIASES)}')
    node = raw
    for i, part in enumerate(parts[:-1]):
        where = '.'.join(parts[:i + 1])
        nxt = parts[i + 1]
        if isinstance(node, list):
            node = node[_index(part, node, key, '.'.join(parts[:i]))]
            continue
        if not isinstance(node, dict):
            raise ScenarioError(key, f'{".".join(parts[:i])} is not a mapping or a list')
        if node.get(part) is None:
            node[part] = [] if part == 'faults' else {}
            if part == 'faults':
                raise ScenarioError(key, f'the scenario has no faults to index with {nxt!r}')
        node = node[part]
        if isinstance(node, list) and not nxt.lstrip('-').isdigit():
            raise ScenarioError(key, f'{where} is a list: index it with a number, got {nxt!r}')
    last = parts[-1]
    if isinstance(node, list):
        node[_index(last, node, key, '.'.join(parts[:-1]))] = value
    elif isinstance(node, dict):
        node[last] = value
    else:
        raise ScenarioError(key, f'{".".join(parts[:-1])} is not a mapping or a list')


def _index(part, lst, key, where):
    try:
        i = int(part)
    except ValueError:
        raise ScenarioError(key, f'{where} is a list: index it with a number, got {part!r}') \
            from None
    if not 0 <= i < len(lst):
        raise ScenarioError(key, f'{where} has {len(lst)} entries (0..{len(lst) - 1}), no '
                            f'entry {i}')
    return i


def run_raw(base, combo, seed):
    """Scenario dict of one run: ``base`` with the ``combo`` values set and the seed applied."""
    from .core.fault_profiles import is_seeded
    from .core.faults import agent_noise_seed
    raw = copy.deepcopy(base)
    for path, value in combo:
        set_path(raw, path, value)
    raw['initial'] = dict(raw.get('initial') or {}, seed=int(seed))
    for f in raw.get('faults') or []:
        if isinstance(f, dict) and is_seeded(f.get('profile')):
            f['seed'] = agent_noise_seed(int(f.get('seed', 0)), 1_000_000 + int(seed))
    return raw


# --- the runs ---------------------------------------------------------------------------------

_DESIGNS = {}


def _one(task):
    """Worker: one run -> its row (index statistics)."""
    from .core.design_files import compute_design
    from .core.metrics import index_statistics
    from .core.scenario import parse_scenario
    from .core.simulator import simulate

    k, raw, source, protocol = task
    sc = parse_scenario(raw, source)
    key = (sc.design.fingerprint(sc.plant.A, sc.plant.B, 0.0), sc.graph.adjacency.tobytes(),
           sc.graph.pinning.tobytes(), protocol_class(protocol).needs_hinf())
    d = _DESIGNS.get(key)
    if d is None:
        d = compute_design(sc.plant, sc.graph, sc.design, need_hinf=key[-1])
        _DESIGNS[key] = d
    r = simulate(sc, d, protocol=protocol)
    s = index_statistics(r.t, r.index)
    return k, {m: s[m] for m in METRICS}


def sweep(scenario_path, sets=(), seeds=(1,), protocols=None, jobs=None, progress=True,
          duration=None, dt=None):
    """Run the study; returns ``(rows, summary)`` (lists of dicts, see the module doc)."""
    from .core.scenario import load_scenario, parse_scenario
    import warnings

    base_sc = load_scenario(scenario_path)
    base = copy.deepcopy(base_sc.raw)
    if duration is not None:
        set_path(base, 'duration', float(duration))
    if dt is not None:
        set_path(base, 'dt', float(dt))
    protocols = list(protocols or [base_sc.protocol])
    paths = [p for p, _ in sets]
    if len(set(paths)) != len(paths):
        raise ScenarioError('--set', f'a path is given twice: {paths}')
    combos = [tuple(zip(paths, vals)) for vals in itertools.product(*[v for _, v in sets])]
    # Validate every combination before any run: a bad key or value fails at once.
    for combo in combos:
        raw = run_raw(base, combo, seeds[0])
        try:
            with warnings.catch_warnings():
                warnings.simplefilter('ignore')
                parse_scenario(raw, str(scenario_path))
        except ScenarioError as exc:
            label = ', '.join(f'{p}={v}' for p, v in combo) or 'the scenario'
            raise ScenarioError(f'--set ({label})', str(exc)) from None
    tasks, meta = [], []
    for ci, combo in enumerate(combos):
        for seed in seeds:
            raw = run_raw(base, combo, seed)
            for p in protocols:
                meta.append((ci, combo, seed, p))
                tasks.append((len(tasks), raw, str(scenario_path), p))
    jobs = max(1, min(int(jobs or os.cpu_count() or 1), len(tasks)))
    results = [None] * len(tasks)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(tasks), desc='sweep', unit='run', file=sys.stderr)
    try:
        if jobs == 1:
            it = map(_one, tasks)
            for k, res in it:
                results[k] = res
                if bar is not None:
                    bar.update()
        else:
            ctx = multiprocessing.get_context('spawn')
            with ctx.Pool(jobs) as pool:
                for k, res in pool.imap_unordered(_one, tasks):
                    results[k] = res
                    if bar is not None:
                        bar.update()
    finally:
        if bar is not None:
            bar.close()
    rows = []
    for (ci, combo, seed, p), res in zip(meta, results):
        row = {'combination': ci}
        row.update(dict(combo))
        row.update({'seed': seed, 'protocol': p})
        row.update(res)
        rows.append(row)
    std = {(r['combination'], r['seed']): r for r in rows if r['protocol'] == 'standard'}
    for r in rows:
        s = std.get((r['combination'], r['seed']))
        r['ratio_to_standard'] = (r['index_mean_last_third'] / s['index_mean_last_third']
                                  if s is not None and s['index_mean_last_third'] > 0
                                  else None)
    return rows, summarize(rows, paths)


def summarize(rows, paths):
    """Per combination and protocol: n, and mean/std/percentiles of each metric and ratio."""
    out = []
    groups = {}
    for r in rows:
        groups.setdefault((r['combination'], r['protocol']), []).append(r)
    for (ci, p), rs in sorted(groups.items(), key=lambda kv: kv[0][0]):
        s = {'combination': ci}
        s.update({path: rs[0][path] for path in paths})
        s.update({'protocol': p, 'runs': len(rs)})
        for m in METRICS + ('ratio_to_standard',):
            v = np.array([r[m] for r in rs if r[m] is not None], dtype=float)
            if not v.size:
                continue
            s[f'{m}_mean'] = float(v.mean())
            s[f'{m}_std'] = float(v.std())
            for q in PERCENTILES:
                s[f'{m}_p{q}'] = float(np.percentile(v, q))
        out.append(s)
    return out


# --- output -------------------------------------------------------------------------------------

def _write_csv(path, rows):
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with open(path, 'w', newline='') as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: ('' if r.get(k) is None else
                            (f'{r[k]:.10g}' if isinstance(r[k], float) else r[k])) for k in keys})


def write_outputs(out, rows, summary, paths, title=''):
    """Write the tables and box plots into ``out``; returns the written paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, data in (('runs', rows), ('summary', summary)):
        _write_csv(out / f'{name}.csv', data)
        (out / f'{name}.json').write_text(json.dumps(data, indent=1) + '\n')
        written += [out / f'{name}.csv', out / f'{name}.json']
    for m in ('index_mean_last_third', 'ratio_to_standard'):
        p = box_plot(rows, paths, m, out / f'box_{m}.png', title)
        if p is not None:
            written.append(p)
    return written


def _label(row, paths):
    return '\n'.join(f'{p}={row[p]}' for p in paths) or 'scenario'


def box_plot(rows, paths, metric, path, title=''):
    """One box per (combination, protocol) over the seeds; None if the metric is empty."""
    from .plotting import plt
    protos = list(dict.fromkeys(r['protocol'] for r in rows if r.get(metric) is not None))
    if metric == 'ratio_to_standard':
        protos = [p for p in protos if p != 'standard']
    if not protos:
        return None
    combos = sorted({r['combination'] for r in rows})
    labels = {r['combination']: _label(r, paths) for r in rows}
    fig, ax = plt.subplots(figsize=(max(6.0, 1.2 * len(combos) * len(protos) ** 0.5 + 2), 4.2))
    width = 0.8 / len(protos)
    colors = plt.rcParams['axes.prop_cycle'].by_key()['color']
    for j, p in enumerate(protos):
        data = [[r[metric] for r in rows if r['combination'] == c and r['protocol'] == p
                 and r.get(metric) is not None] for c in combos]
        pos = [i + (j - (len(protos) - 1) / 2) * width for i in range(len(combos))]
        bp = ax.boxplot(data, positions=pos, widths=width * 0.9, patch_artist=True,
                        manage_ticks=False, showfliers=False)
        for b in bp['boxes']:
            b.set_facecolor(colors[j % len(colors)])
            b.set_alpha(0.6)
        for x, vals in zip(pos, data):                      # every run, as a dot
            ax.plot([x] * len(vals), vals, 'o', ms=3, color=colors[j % len(colors)],
                    markeredgecolor='k', markeredgewidth=0.4)
        ax.plot([], [], 's', color=colors[j % len(colors)], label=p)
    ax.set_xticks(range(len(combos)))
    ax.set_xticklabels([labels[c] for c in combos], fontsize=8)
    if metric == 'ratio_to_standard':
        ax.axhline(1.0, color='k', lw=0.8, ls='--')
        ax.set_ylabel('index / standard (mean over last third)')
    else:
        ax.set_ylabel('index, mean over last third')
        ax.set_yscale('log')
    ax.set_title(title or metric, fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# --- command line ---------------------------------------------------------------------------

def register_sweep(sub):
    """Add the ``sweep`` subcommand to an argparse subparsers object."""
    p = sub.add_parser('sweep', help='parameter study: every combination, seed and protocol '
                       'in-process, on all cores')
    p.add_argument('scenario', help='scenario YAML file')
    p.add_argument('--set', dest='sets', action='append', default=[], metavar='PATH=V1,V2',
                   help='values of one scenario entry (dotted path or short name: '
                   + ', '.join(sorted(ALIASES)) + '); repeat for a grid')
    p.add_argument('--seeds', default='1', help="seeds, e.g. '1-20' or '1,4,9' (default 1)")
    p.add_argument('--protocols', help="comma-separated protocols (default: the scenario's); "
                   'include standard for the ratio')
    p.add_argument('--jobs', type=int, help='worker processes (default: all cores)')
    p.add_argument('--duration', type=float, help='override simulation.duration [s]')
    p.add_argument('--dt', type=float, help='override simulation.dt [s]')
    p.add_argument('--title', default='', help='title of the box plots')
    p.add_argument('--out', metavar='DIR', required=True, help='output directory')
    p.add_argument('--json', action='store_true', help='print the summary as one JSON object')
    p.set_defaults(func=cmd_sweep)


def cmd_sweep(args):
    """Run a sweep from parsed arguments; prints the summary table."""
    sets = [parse_set(s) for s in args.sets]
    seeds = parse_seeds(args.seeds)
    protocols = parse_protocols(args.protocols) if args.protocols else None
    if args.jobs is not None and args.jobs < 1:
        raise ScenarioError('--jobs', f'must be >= 1, got {args.jobs}')
    for name in ('duration', 'dt'):
        v = getattr(args, name)
        if v is not None and not v > 0:
            raise ScenarioError(f'--{name}', f'must be > 0, got {v}')
    rows, summary = sweep(args.scenario, sets, seeds, protocols, args.jobs,
                          progress=True, duration=args.duration, dt=args.dt)
    paths = [p for p, _ in sets]
    written = write_outputs(args.out, rows, summary, paths, args.title)
    if args.json:
        print(json.dumps(summary))
        return 0
    print(f'{len(rows)} runs; index mean over the last third, median [p5, p95] over '
          f'{len(seeds)} seed(s):')
    for s in summary:
        label = ', '.join(f'{p}={s[p]}' for p in paths)
        ratio = ''
        if 'ratio_to_standard_p50' in s and s['protocol'] != 'standard':
            ratio = (f'   ratio to standard {s["ratio_to_standard_p50"]:.3f} '
                     f'[{s["ratio_to_standard_p5"]:.3f}, {s["ratio_to_standard_p95"]:.3f}]')
        print(f'  {label + "  " if label else ""}{s["protocol"]:<9} '
              f'{s["index_mean_last_third_p50"]:.4f} [{s["index_mean_last_third_p5"]:.4f}, '
              f'{s["index_mean_last_third_p95"]:.4f}]{ratio}')
    print('wrote ' + ', '.join(str(p) for p in written))
    return 0
