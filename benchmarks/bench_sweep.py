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
A sweep locally and on a Dask cluster on this machine: the cluster's overhead.

A 200-run sweep (paper_theorem4, ``--set c=10,15``, seeds 1-50, theorem4 and standard, 2 s at
``--dt``, 0.5 ms) as ``resilient-mas sweep --jobs 2`` and as ``--scheduler`` on a cluster of a
scheduler and two one-thread workers started here beforehand (their start-up is not timed).
Each sweep is a fresh process with a fresh run store; the wall times (process start to exit)
and the overhead ``cluster / local - 1`` are printed; the rows of both are checked equal.

    python benchmarks/bench_sweep.py [--dt 0.0005] [--reps 2] [--json]
"""
import argparse
import json
from pathlib import Path
import socket
import subprocess
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parents[1]
SWEEP = ['-m', 'resilient_mas_ros.cli', 'sweep', str(ROOT / 'config' / 'paper_theorem4.yaml'),
         '--set', 'c=10,15', '--seeds', '1-50', '--protocols', 'theorem4,standard',
         '--duration', '2']
DASK = str(Path(sys.executable).parent / 'dask')


def _port():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def timed_sweep(out, dt, *extra):
    t0 = time.monotonic()
    res = subprocess.run([sys.executable, *SWEEP, '--dt', str(dt), '--out', str(out), *extra],
                         capture_output=True, text=True, timeout=3600)
    wall = time.monotonic() - t0
    if res.returncode != 0:
        raise SystemExit(f'bench_sweep: the sweep failed: {res.stderr[-2000:]}')
    return wall


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--dt', type=float, default=0.0005)
    ap.add_argument('--reps', type=int, default=2)
    ap.add_argument('--json', action='store_true')
    args = ap.parse_args()
    port = _port()
    addr = f'tcp://127.0.0.1:{port}'
    procs = [subprocess.Popen([DASK, 'scheduler', '--host', '127.0.0.1', '--port', str(port),
                               '--no-dashboard'], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)]
    procs += [subprocess.Popen([DASK, 'worker', addr, '--nthreads', '1', '--no-nanny',
                                '--no-dashboard'], stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL) for _ in range(2)]
    cases = []
    try:
        wait = (f'from distributed import Client; c = Client({addr!r}, timeout="120s"); '
                'c.wait_for_workers(2, timeout=120)')
        subprocess.run([sys.executable, '-c', wait], check=True, timeout=240)
        with tempfile.TemporaryDirectory() as tmp:
            for r in range(args.reps):
                local = timed_sweep(Path(tmp) / f'local{r}', args.dt, '--jobs', '2')
                cluster = timed_sweep(Path(tmp) / f'cluster{r}', args.dt, '--scheduler', addr)
                same = (Path(tmp) / f'local{r}' / 'runs.json').read_text() == \
                    (Path(tmp) / f'cluster{r}' / 'runs.json').read_text()
                cases.append({'local_jobs2_s': round(local, 2), 'dask_2_workers_s':
                              round(cluster, 2), 'overhead': round(cluster / local - 1, 4),
                              'rows_equal': same})
                print(f'rep {r}: local --jobs 2 {local:.1f} s, Dask 2 workers {cluster:.1f} s, '
                      f'overhead {100 * (cluster / local - 1):+.1f} %, rows equal: {same}',
                      file=sys.stderr, flush=True)
    finally:
        for p in reversed(procs):          # the workers, then the scheduler
            p.terminate()
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
    if args.json:
        print(json.dumps({'runs': 200, 'dt': args.dt, 'cases': cases}))


if __name__ == '__main__':
    main()
