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
                      --protocols theorem4,standard [--jobs 2 | --scheduler ADDRESS] --out DIR
                      [--resume | --fresh] [--parquet]

Every combination of the ``--set`` values, every seed and every protocol is one run of
:func:`~resilient_mas_ros.core.simulator.simulate`, computed in a pool of ``--jobs`` local
processes or on a Dask cluster (``--scheduler``; :mod:`.study_executors`). A ``--set`` path is
a dotted path into the scenario file (``faults.0.value``, ``design.hinf.omega``; list entries
by index) or one of the short names of :data:`ALIASES` (``c`` = ``design.c``); values are YAML
scalars separated by commas. A seed sets ``initial.seed`` and re-seeds every noise fault (from
the fault's seed and the run's), so each (combination, seed, protocol) is reproducible on its
own, in any order, with any executor and any number of workers: the rows are bit-identical.

Each finished run is committed at once to the run store ``DIR/runs.sqlite``
(:mod:`.study_store`): a sweep stopped by anything loses only the runs in flight, and
``--resume`` computes only the missing (or failed) runs. A run that raises is stored with its
error, reported at the end (exit status 1) and never stops the sweep.

``DIR`` gets, exported from the store: ``runs.csv`` / ``runs.json`` (one row per run: index
mean over the last third, final, max; ratio to the standard protocol of the same combination
and seed; ``error`` for a failed run), ``summary.csv`` / ``summary.json`` (per combination and
protocol: mean, std and the 5/25/50/75/95th percentiles over the seeds), box plots
``box_<metric>.png`` and, with ``--parquet``, ``runs.parquet`` (:mod:`.study_outputs`).
"""
import copy
import itertools
import json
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
    """Worker: one run -> ``(k, result)``; never raises (an error is the result, with its text)."""
    import socket
    import time
    k, raw, source, protocol = task
    cpu = time.process_time()
    try:
        metrics = _metrics(raw, source, protocol)
    except Exception as exc:  # a run that raises is a result to store, not the sweep's end
        return k, {'error': f'{type(exc).__name__}: {exc}'.splitlines()[0][:500],
                   'worker': f'{socket.gethostname()}:{os.getpid()}'}
    return k, {'metrics': metrics, 'cpu_s': time.process_time() - cpu,
               'worker': f'{socket.gethostname()}:{os.getpid()}'}


def _metrics(raw, source, protocol):
    from .core.design_files import compute_design
    from .core.metrics import index_statistics
    from .core.scenario import parse_scenario
    from .core.simulator import simulate

    sc = parse_scenario(raw, source)
    key = (sc.design.fingerprint(sc.plant.A, sc.plant.B, 0.0), sc.graph.adjacency.tobytes(),
           sc.graph.pinning.tobytes(), protocol_class(protocol).needs_hinf())
    d = _DESIGNS.get(key)
    if d is None:
        d = compute_design(sc.plant, sc.graph, sc.design, need_hinf=key[-1])
        _DESIGNS[key] = d
    r = simulate(sc, d, protocol=protocol)
    s = index_statistics(r.t, r.index)
    return {m: s[m] for m in METRICS}


def _failed(task, reason):
    return task[0], {'error': reason}


def sweep(scenario_path, sets=(), seeds=(1,), protocols=None, jobs=None, progress=True,
          duration=None, dt=None, store=None, resume=False, fresh=False, scheduler=None,
          say=None):
    """
    Run the study; returns ``(rows, summary)`` (lists of dicts, see the module doc).

    A failed run's row has ``error`` (its text) instead of the metrics. With ``store`` (a
    directory) every run is committed to its run store as it finishes (:mod:`.study_store`;
    ``resume``: compute only the runs it lacks; ``fresh``: start it again); ``scheduler``: a
    Dask scheduler's address instead of the local ``jobs``. ``say`` prints status lines
    (stderr by default).
    """
    from .core.scenario import load_scenario, parse_scenario
    import warnings

    say = say or (lambda text: print(text, file=sys.stderr, flush=True))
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
    results = [None] * len(tasks)
    db = None
    if store is not None:
        from . import __version__
        from .study_store import run_key, RunStore, scenario_hash
        db = RunStore(store, scenario_hash(base), __version__, resume=resume, fresh=fresh)
        done = db.finished()
        for k, (_, combo, seed, p) in enumerate(meta):
            hit = done.get(run_key(combo, seed, p))
            if hit is not None:
                results[k] = {'metrics': hit['metrics']}
        have = sum(r is not None for r in results)
        if resume:
            say(f'sweep: resuming {db.path}: {have} of {len(tasks)} runs stored, computing '
                f'{len(tasks) - have}')
    todo = [t for t in tasks if results[t[0]] is None]
    try:
        _compute(todo, results, meta, db, jobs, scheduler, progress, say)
    finally:
        if db is not None:
            db.close()
    rows = []
    for (ci, combo, seed, p), res in zip(meta, results):
        row = {'combination': ci}
        row.update(dict(combo))
        row.update({'seed': seed, 'protocol': p})
        row.update(res['metrics'] if res.get('error') is None else {'error': res['error']})
        rows.append(row)
    std = {(r['combination'], r['seed']): r for r in rows if r['protocol'] == 'standard'}
    for r in rows:
        s = std.get((r['combination'], r['seed']))
        if 'error' in r:
            continue
        r['ratio_to_standard'] = (r['index_mean_last_third'] / s['index_mean_last_third']
                                  if s is not None and 'error' not in s
                                  and s['index_mean_last_third'] > 0 else None)
    return rows, summarize(rows, paths)


def _compute(todo, results, meta, db, jobs, scheduler, progress, say):
    """Run ``todo``, filling ``results`` and committing each finished run to ``db``."""
    from .study_executors import run_dask, run_local
    if not todo:
        return
    if scheduler:
        it = run_dask(_one, todo, scheduler, _failed, say)
    else:
        it = run_local(_one, todo, max(1, min(int(jobs or os.cpu_count() or 1), len(todo))))
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(todo), desc='sweep', unit='run', file=sys.stderr)
    failures = 0
    try:
        for k, res in it:
            results[k] = res
            if db is not None:
                _, combo, seed, p = meta[k]
                db.commit(combo, seed, p, res)
            if res.get('error') is not None:
                failures += 1
                if bar is not None:
                    bar.set_postfix(failed=failures)
            if bar is not None:
                bar.update()
    finally:
        if bar is not None:
            bar.close()


def summarize(rows, paths):
    """Per combination and protocol: n, and mean/std/percentiles of each metric and ratio."""
    out = []
    groups = {}
    for r in rows:
        groups.setdefault((r['combination'], r['protocol']), []).append(r)
    for (ci, p), rs in sorted(groups.items(), key=lambda kv: kv[0][0]):
        s = {'combination': ci}
        s.update({path: rs[0][path] for path in paths})
        ok = [r for r in rs if 'error' not in r]
        s.update({'protocol': p, 'runs': len(ok)})
        if len(ok) < len(rs):
            s['failed'] = len(rs) - len(ok)
        for m in METRICS + ('ratio_to_standard',):
            v = np.array([r[m] for r in rs if r.get(m) is not None], dtype=float)
            if not v.size:
                continue
            s[f'{m}_mean'] = float(v.mean())
            s[f'{m}_std'] = float(v.std())
            for q in PERCENTILES:
                s[f'{m}_p{q}'] = float(np.percentile(v, q))
        out.append(s)
    return out


# --- command line ---------------------------------------------------------------------------

def register_sweep(sub):
    """Add the ``sweep`` subcommand to an argparse subparsers object."""
    p = sub.add_parser('sweep', help='parameter study: every combination, seed and protocol, '
                       'on all cores or a Dask cluster, each run stored as it finishes')
    p.add_argument('scenario', help='scenario YAML file')
    p.add_argument('--set', dest='sets', action='append', default=[], metavar='PATH=V1,V2',
                   help='values of one scenario entry (dotted path or short name: '
                   + ', '.join(sorted(ALIASES)) + '); repeat for a grid')
    p.add_argument('--seeds', default='1', help="seeds, e.g. '1-20' or '1,4,9' (default 1)")
    p.add_argument('--protocols', help="comma-separated protocols (default: the scenario's); "
                   'include standard for the ratio')
    p.add_argument('--jobs', type=int, help='local worker processes (default: all cores)')
    p.add_argument('--scheduler', metavar='ADDRESS',
                   help='run on the Dask cluster of this scheduler (e.g. tcp://host:8786) '
                   'instead of local processes')
    p.add_argument('--duration', type=float, help='override simulation.duration [s]')
    p.add_argument('--dt', type=float, help='override simulation.dt [s]')
    p.add_argument('--title', default='', help='title of the box plots')
    p.add_argument('--out', metavar='DIR', required=True,
                   help='output directory: the run store runs.sqlite and its exports')
    again = p.add_mutually_exclusive_group()
    again.add_argument('--resume', action='store_true',
                       help="continue DIR's run store: compute only the runs it lacks (or that "
                       'failed)')
    again.add_argument('--fresh', action='store_true',
                       help="delete DIR's run store first and compute every run")
    p.add_argument('--parquet', action='store_true',
                   help='also export runs.parquet (needs pyarrow)')
    p.add_argument('--json', action='store_true', help='print the summary as one JSON object')
    p.set_defaults(func=cmd_sweep)


def cmd_sweep(args):
    """Run a sweep from parsed arguments; prints the summary table (exit 1 if a run failed)."""
    from .study_outputs import write_outputs
    sets = [parse_set(s) for s in args.sets]
    seeds = parse_seeds(args.seeds)
    protocols = parse_protocols(args.protocols) if args.protocols else None
    if args.jobs is not None and args.jobs < 1:
        raise ScenarioError('--jobs', f'must be >= 1, got {args.jobs}')
    if args.jobs is not None and args.scheduler:
        raise ScenarioError('--jobs', 'the Dask cluster has its own workers: give --jobs or '
                            '--scheduler, not both')
    for name in ('duration', 'dt'):
        v = getattr(args, name)
        if v is not None and not v > 0:
            raise ScenarioError(f'--{name}', f'must be > 0, got {v}')
    if args.parquet:
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise ScenarioError('--parquet', 'needs pyarrow (pip install pyarrow)') from None
    try:
        rows, summary = sweep(args.scenario, sets, seeds, protocols, args.jobs,
                              progress=True, duration=args.duration, dt=args.dt,
                              store=args.out, resume=args.resume, fresh=args.fresh,
                              scheduler=args.scheduler)
    except KeyboardInterrupt:
        print(f'resilient-mas sweep: interrupted; the finished runs are stored in '
              f'{Path(args.out) / "runs.sqlite"}: --resume continues', file=sys.stderr)
        return 130
    paths = [p for p, _ in sets]
    written = write_outputs(args.out, rows, summary, paths, args.title, parquet=args.parquet)
    failed = [r for r in rows if 'error' in r]
    if args.json:
        print(json.dumps(summary))
    else:
        _print_summary(rows, summary, paths, len(seeds))
        print('wrote ' + ', '.join(str(p) for p in written))
    if failed:
        print(f'resilient-mas sweep: {len(failed)} of {len(rows)} runs failed (stored with '
              'their errors; --resume retries them):', file=sys.stderr)
        for r in failed[:10]:
            label = ', '.join(f'{p}={r[p]}' for p in paths)
            print(f'  {label + ", " if label else ""}seed {r["seed"]}, {r["protocol"]}: '
                  f'{r["error"]}', file=sys.stderr)
        if len(failed) > 10:
            print(f'  ... and {len(failed) - 10} more (runs.csv, column error)', file=sys.stderr)
        return 1
    return 0


def _print_summary(rows, summary, paths, n_seeds):
    print(f'{len(rows)} runs; index mean over the last third, median [p5, p95] over '
          f'{n_seeds} seed(s):')
    for s in summary:
        label = ', '.join(f'{p}={s[p]}' for p in paths)
        if 'index_mean_last_third_p50' not in s:
            print(f'  {label + "  " if label else ""}{s["protocol"]:<9} every run failed')
            continue
        ratio = ''
        if 'ratio_to_standard_p50' in s and s['protocol'] != 'standard':
            ratio = (f'   ratio to standard {s["ratio_to_standard_p50"]:.3f} '
                     f'[{s["ratio_to_standard_p5"]:.3f}, {s["ratio_to_standard_p95"]:.3f}]')
        print(f'  {label + "  " if label else ""}{s["protocol"]:<9} '
              f'{s["index_mean_last_third_p50"]:.4f} [{s["index_mean_last_third_p5"]:.4f}, '
              f'{s["index_mean_last_third_p95"]:.4f}]{ratio}')
