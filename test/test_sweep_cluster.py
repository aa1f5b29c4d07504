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
``resilient-mas sweep --scheduler``: a real Dask scheduler and two workers, one on another host.

Two network namespaces (test/netns.py): host 1 runs the scheduler, a worker and the sweep; host
2 a worker, so runs cross a network. The rows are bit-identical to ``--jobs 1``; a worker
SIGKILLed mid-sweep loses nothing (its runs go to the other worker) and no run is stored twice.
"""
import json
from pathlib import Path
import signal
import subprocess
import sys
import time

import netns
import pytest
from resilient_mas_ros import study
from resilient_mas_ros.study_outputs import write_outputs
from ros_procs import ROOT
from sweep_helpers import stored

pytestmark = [pytest.mark.cluster, pytest.mark.slow]

SCEN = ROOT / 'config' / 'paper_theorem4.yaml'
SWEEP = ['--set', 'c=10,15', '--seeds', '1-10', '--protocols', 'theorem4,standard',
         '--duration', '2', '--dt', '0.002']
DASK = str(Path(sys.executable).parent / 'dask')
PORT = 8786


@pytest.fixture
def cluster(tmp_path):
    why = netns.unavailable()
    if why:
        pytest.skip(why)
    logs = []
    with netns.Testbed(2, logdir=tmp_path) as tb:
        addr = f'tcp://{tb.addr(1)}:{PORT}'

        def start(host, name, *argv):
            log = open(tmp_path / f'{name}.log', 'w')
            logs.append(log)
            return subprocess.Popen(tb.exec_argv(host, [DASK, *argv]), stdout=log,
                                    stderr=subprocess.STDOUT)

        procs = {'scheduler': start(1, 'scheduler', 'scheduler', '--host', tb.addr(1),
                                    '--port', str(PORT), '--no-dashboard')}
        for host in (1, 2):
            procs[f'worker{host}'] = start(host, f'worker{host}', 'worker', addr, '--nthreads',
                                           '1', '--no-nanny', '--no-dashboard', '--name',
                                           f'h{host}')
        wait = ('from distributed import Client\n'
                f'c = Client({addr!r}, timeout="120s"); c.wait_for_workers(2, timeout=120)\n'
                'print(sorted(w["name"] for w in c.scheduler_info()["workers"].values()))')
        res = subprocess.run(tb.exec_argv(1, [sys.executable, '-c', wait]), capture_output=True,
                             text=True, timeout=240)
        assert res.returncode == 0, ('the scheduler did not see two workers within 120 s: '
                                     + res.stderr[-2000:] + _logs(tmp_path))
        try:
            yield tb, addr, procs
        finally:
            for p in procs.values():
                if p.poll() is None:
                    p.terminate()
            for p in procs.values():
                try:
                    p.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
            for log in logs:
                log.close()


def _logs(path):
    return ''.join(f'\n--- {p.name}\n' + p.read_text()[-1500:] for p in sorted(path.glob('*.log')))


def _sweep_argv(tb, addr, out, *extra):
    return tb.exec_argv(1, [sys.executable, '-m', 'resilient_mas_ros.cli', 'sweep', str(SCEN),
                            *SWEEP, '--scheduler', addr, '--out', str(out), *extra])


@pytest.fixture(scope='module')
def reference(tmp_path_factory):
    rows, summary = study.sweep(SCEN, [('c', [10, 15])], seeds=list(range(1, 11)),
                                protocols=['theorem4', 'standard'], jobs=1, progress=False,
                                duration=2.0, dt=0.002)
    out = tmp_path_factory.mktemp('reference')
    write_outputs(out, rows, summary, ['c'])
    return out


def test_sweep_on_a_two_host_cluster_equals_jobs_1_also_when_a_worker_is_killed(
        cluster, reference, tmp_path):
    tb, addr, procs = cluster
    out = tmp_path / 'on_cluster'
    res = subprocess.run(_sweep_argv(tb, addr, out), capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr[-3000:] + _logs(tmp_path)
    assert '2 worker(s)' in res.stderr
    for name in ('runs.json', 'runs.csv', 'summary.json', 'summary.csv'):
        assert (out / name).read_text() == (reference / name).read_text(), name
    pids = {w.split(':')[1] for _, w in stored(out, 'key, worker')}
    assert str(procs['worker2'].pid) in pids, f'host 2 computed no run: {pids}'

    # Again; SIGKILL host 2's worker once it has computed a run: the sweep still completes.
    out = tmp_path / 'worker_killed'
    sweep = subprocess.Popen(_sweep_argv(tb, addr, out), stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 300
    victim = str(procs['worker2'].pid)
    while not any(w.endswith(':' + victim) for _, w in stored(out, 'key, worker')):
        assert sweep.poll() is None, 'the sweep ended before host 2 computed a run: ' + \
            sweep.communicate()[1][-3000:]
        assert time.monotonic() < deadline, 'host 2 computed no run within 300 s'
        time.sleep(0.05)
    procs['worker2'].send_signal(signal.SIGKILL)
    at_kill = len(stored(out, 'key, worker'))
    assert at_kill < 36, f'the sweep was nearly done ({at_kill} of 40) when host 2 was killed'
    stdout, stderr = sweep.communicate(timeout=600)
    assert sweep.returncode == 0, stderr[-3000:] + _logs(tmp_path)
    rows = stored(out, 'key, worker')
    assert len(rows) == 40 and len({k for k, _ in rows}) == 40
    assert len(json.loads((out / 'runs.json').read_text())) == 40
    for name in ('runs.json', 'summary.json'):
        assert (out / name).read_text() == (reference / name).read_text(), name
