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

r"""
Memory over a long run.

Resident memory of every process of ``run_scenario.sh``, and the peak of the end-of-run report and
plots read back from the recording.

Starts ``scripts/run_scenario.sh SCENARIO --mode realtime --duration D`` (records by default),
samples VmRSS of each of its agent processes from /proc every ``--every`` seconds, and prints
per process the RSS one minute in, at the end and at its peak, and the growth in MB per minute
after the first minute (a least-squares slope: flat memory is ~0). Then it runs
``resilient-mas report`` and ``resilient-mas plot`` on the recording in a fresh process each and
prints their peak RSS (ru_maxrss of the child). The last line is one JSON object.

Usage::

    AMENT_PREFIX_PATH=.venv PYTHONPATH=. .venv/bin/python benchmarks/bench_memory.py \
        --duration 600 --json
"""
import argparse
import json
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def rss_mb(pid):
    """Resident set size of ``pid`` in MB (None once it is gone)."""
    try:
        for line in Path(f'/proc/{pid}/status').read_text().splitlines():
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def role_of(pid):
    """'leader', 'follower_3', 'monitor', ... from the command line of an agent process."""
    try:
        argv = Path(f'/proc/{pid}/cmdline').read_bytes().split(b'\0')
    except OSError:
        return None
    argv = [a.decode(errors='replace') for a in argv]
    mod = next((a for a in argv if a.startswith('resilient_mas_ros.nodes.')), None)
    if mod is None:
        return None
    role = mod.rsplit('.', 1)[1]
    agent = next((a.split(':=', 1)[1] for a in argv if a.startswith('agent_id:=')), None)
    return f'{role}_{agent}' if agent else role


def children(pid):
    """Return the PIDs whose parent is ``pid``."""
    out = []
    for d in Path('/proc').iterdir():
        if d.name.isdigit():
            try:
                stat = (d / 'stat').read_text()
            except OSError:
                continue
            if int(stat.rsplit(')', 1)[1].split()[1]) == pid:
                out.append(int(d.name))
    return out


def peak_of(argv, env):
    """Peak RSS in MB and the exit status of ``argv`` run to completion as a child."""
    t0 = time.monotonic()
    p = subprocess.Popen(argv, env=env, cwd=ROOT, stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE)
    _, status, usage = os.wait4(p.pid, 0)
    err = p.stderr.read().decode(errors='replace')
    p.stderr.close()
    code = os.waitstatus_to_exitcode(status)
    return {'peak_mb': round(usage.ru_maxrss / 1024.0, 1), 'exit': code,
            'seconds': round(time.monotonic() - t0, 1),
            'error': err.strip().splitlines()[-1] if code else None}


def main():
    ap = argparse.ArgumentParser(description=' '.join(__doc__.strip().split('\n\n')[:2]))
    ap.add_argument('--scenario', default='config/paper_theorem4.yaml')
    ap.add_argument('--duration', type=float, default=600.0, help='run length [s]')
    ap.add_argument('--every', type=float, default=5.0, help='sampling period [s]')
    ap.add_argument('--out', help='run folder (default: a temporary one)')
    ap.add_argument('--json', action='store_true')
    args = ap.parse_args()
    out = Path(args.out or tempfile.mkdtemp(prefix='bench_memory_'))
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out.mkdir(parents=True, exist_ok=True)
    console_log = open(out / 'console.log', 'w+')
    orch = subprocess.Popen(['bash', str(ROOT / 'scripts' / 'run_scenario.sh'), args.scenario,
                             '--mode', 'realtime', '--duration', str(args.duration),
                             '--out', str(out)],
                            env=env, cwd=ROOT, stdout=console_log, stderr=subprocess.STDOUT)
    samples = {}                     # role -> [(t, rss)]
    t0 = time.monotonic()
    pids = {}
    while orch.poll() is None:
        for pid in children(orch.pid):
            if pids.get(pid) is None:     # (still the agent's shell script before its exec)
                pids[pid] = role_of(pid)
        for pid, role in pids.items():
            r = rss_mb(pid) if role else None
            if r is not None:
                samples.setdefault(role, []).append((time.monotonic() - t0, r))
        r = rss_mb(orch.pid)
        if r is not None:
            samples.setdefault('run_scenario (orchestrator)', []).append(
                (time.monotonic() - t0, r))
        el = time.monotonic() - t0
        print(f'\r{el:6.0f} s of ~{args.duration + 30:.0f} s, {len(pids)} processes',
              end='', file=sys.stderr, flush=True)
        time.sleep(args.every)
    print(file=sys.stderr)
    console_log.seek(0)
    console = console_log.read()
    if orch.returncode != 0:
        sys.exit(f'bench_memory: run_scenario.sh exited {orch.returncode}:\n{console[-2000:]}')
    rows = {}
    for role, s in sorted(samples.items()):
        t, r = np.array(s).T
        run = t >= 60.0                  # after start-up and the first minute
        slope = float(np.polyfit(t[run] / 60.0, r[run], 1)[0]) if run.sum() >= 3 else None
        at60 = float(r[run][0]) if run.any() else None
        rows[role] = {'rss_1min_mb': round(at60, 1) if at60 else None,
                      'rss_end_mb': round(float(r[-1]), 1),
                      'rss_peak_mb': round(float(r.max()), 1),
                      'growth_mb_per_min': round(slope, 2) if slope is not None else None}
    mcaps = sorted(out.rglob('*.mcap'))
    if not mcaps:
        sys.exit(f'bench_memory: no recording under {out}')
    cli = [sys.executable, '-m', 'resilient_mas_ros.cli']
    post = {'report': peak_of(cli + ['report', str(mcaps[0])], env),
            'plot': peak_of(cli + ['plot', str(mcaps[0]), '--out', str(out / 'bench_plots')],
                            env)}
    size = mcaps[0].stat().st_size / 2**20
    print(f'{"process":34s} {"RSS 1 min":>10s} {"RSS end":>9s} {"peak":>8s} {"MB/min":>8s}')
    for role, v in rows.items():
        print(f'{role:34s} {v["rss_1min_mb"] or float("nan"):10.1f} {v["rss_end_mb"]:9.1f} '
              f'{v["rss_peak_mb"]:8.1f} {v["growth_mb_per_min"] or 0.0:8.2f}')
    for k, v in post.items():
        print(f'{k} of the {size:.0f} MB recording: peak {v["peak_mb"]} MB, {v["seconds"]} s, '
              f'exit {v["exit"]}' + (f' ({v["error"]})' if v['error'] else ''))
    load = os.getloadavg()
    print(f'machine load (1/5/15 min) at the end: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}')
    if args.json:
        print(json.dumps({'duration_s': args.duration, 'processes': rows, 'post': post,
                          'recording_mb': round(size, 1), 'load': [round(x, 2) for x in load]}))
    return 0 if all(v['exit'] == 0 for v in post.values()) else 1


if __name__ == '__main__':
    sys.exit(main())
