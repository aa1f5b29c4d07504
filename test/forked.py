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
Many short CLI runs or fresh imports, each a process forked from one warm interpreter.

:func:`run_jobs` runs a batch in one runner process; :func:`cli` runs ``resilient-mas ARGS`` in a
runner kept for the test process's life (test/helpers/fork_runner.py ``--serve``), which costs a
fork instead of an interpreter's start and imports per call.
"""
import atexit
import json
from pathlib import Path
import subprocess
import sys
import tempfile

RUNNER = Path(__file__).resolve().parent / 'helpers' / 'fork_runner.py'
#: ROS-free packages a child may start with (importing them never loads rclpy)
THIRD_PARTY = ['numpy', 'scipy.linalg', 'scipy.sparse', 'yaml', 'tqdm']
#: what the kept runner loads once: the CLI with every verb, and matplotlib for the figures
CLI_PRELOAD = THIRD_PARTY + ['matplotlib.pyplot', 'resilient_mas_ros.plotting'] + [
    f'resilient_mas_ros.cli.{v}' for v in ('design', 'simulate', 'certify', 'sweep', 'inject',
                                           'report', 'plot', 'replay', 'repair')]
_server = []


def run_jobs(jobs, preload=THIRD_PARTY, timeout=600):
    """Run ``jobs`` (see test/helpers/fork_runner.py); return (exit statuses, stderr)."""
    res = subprocess.run([sys.executable, str(RUNNER)], capture_output=True, text=True,
                         input=json.dumps({'preload': list(preload), 'jobs': list(jobs)}),
                         timeout=timeout)
    assert res.returncode == 0, f'fork_runner failed ({res.returncode}): {res.stderr[-3000:]}'
    return json.loads(res.stdout.strip().splitlines()[-1]), res.stderr


def _runner():
    if _server and _server[0].poll() is None:
        return _server[0]
    _server[:] = [subprocess.Popen([sys.executable, str(RUNNER), '--serve', *CLI_PRELOAD],
                                   stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)]
    atexit.register(_server[0].stdin.close)
    return _server[0]


def cli(*args, cwd=None, env=None, timeout=120):
    """
    ``resilient-mas ARGS`` in a forked process: a CompletedProcess with its status and output.

    The child runs the CLI's real ``main`` in ``cwd`` (default: the repository root) with
    ``env`` as its whole environment (default: this test process's environment as the runner
    started with it). The tests' one CLI runner.
    """
    args = [str(a) for a in args]
    srv = _runner()
    with tempfile.TemporaryDirectory() as d:
        job = {'cli': args, 'cwd': str(cwd or RUNNER.parents[2]), 'stdout': f'{d}/out',
               'stderr': f'{d}/err', 'timeout': timeout}
        if env is not None:
            job['env'] = {str(k): str(v) for k, v in env.items()}
        srv.stdin.write(json.dumps(job) + '\n')
        srv.stdin.flush()
        line = srv.stdout.readline()
        assert line, f'the CLI runner died (status {srv.wait()}) running {args}'
        answer = json.loads(line)
        out, err = (Path(d, f).read_text(errors='replace') if Path(d, f).exists() else ''
                    for f in ('out', 'err'))
    assert not answer['timeout'], f'resilient-mas {" ".join(args)}: no answer in {timeout} s'
    return subprocess.CompletedProcess(['resilient-mas', *args], answer['code'], out, err)
