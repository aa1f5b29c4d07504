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
A sweep's exports: tables and box plots.

``runs`` and ``summary`` as CSV and JSON (``runs.parquet`` on request) and box plots, all made
from the rows of the run store (:mod:`.study_store`), in the sweep's order.
"""
import csv
import json
from pathlib import Path


def _write_csv(path, rows):
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with open(path, 'w', newline='') as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: ('' if r.get(k) is None else
                            (f'{r[k]:.10g}' if isinstance(r[k], float) else r[k])) for k in keys})


def write_outputs(out, rows, summary, paths, title='', parquet=False):
    """Write the tables and box plots into ``out`` (and ``runs.parquet``); return the paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, data in (('runs', rows), ('summary', summary)):
        _write_csv(out / f'{name}.csv', data)
        (out / f'{name}.json').write_text(json.dumps(data, indent=1) + '\n')
        written += [out / f'{name}.csv', out / f'{name}.json']
    if parquet:
        written.append(write_parquet(out / 'runs.parquet', rows))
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


def write_parquet(path, rows):
    """``rows`` as one Parquet table (a column per key; a value JSON cannot type is text)."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    keys = list(dict.fromkeys(k for r in rows for k in r))
    columns = {}
    for k in keys:
        vals = [r.get(k) for r in rows]
        try:
            columns[k] = pa.array(vals)
        except (pa.ArrowInvalid, pa.ArrowTypeError):   # mixed types (e.g. lists and strings)
            columns[k] = pa.array([None if v is None else json.dumps(v) for v in vals])
    pq.write_table(pa.table(columns), path)
    return path
