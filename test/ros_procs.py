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

"""Start real node processes for integration tests, and wait on real events with timeouts."""
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from paths import ROOT
from resilient_mas_ros.children import dies_with_this_process

PY = sys.executable


def cpu_seconds(pid):
    """User + system CPU seconds of every thread of process ``pid`` so far (/proc, Linux)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def node_cmd(module, params, ns=None):
    """Return the argv of ``python -m module --ros-args [-r __ns:=ns] -p k:=v ...``."""
    argv = [PY, '-m', f'resilient_mas_ros.nodes.{module}', '--ros-args']
    if ns:
        argv += ['-r', f'__ns:={ns}']
    for k, v in params.items():
        if isinstance(v, bool):
            v = 'true' if v else 'false'
        elif isinstance(v, float):
            v = repr(v)
        argv += ['-p', f'{k}:={v}']
    return argv


class Procs:
    """A set of named child processes, each logging to its own file under ``logdir``."""

    def __init__(self, env, logdir):
        self.env = env
        self.cwd = ROOT   # the checkout whose package `python -m` runs
        self.logdir = Path(logdir)
        self.logdir.mkdir(parents=True, exist_ok=True)
        self.p = {}

    def start(self, name, argv):
        log = open(self.logdir / f'{name}.log', 'w')
        proc = subprocess.Popen(argv, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                cwd=self.cwd, start_new_session=True,
                                preexec_fn=dies_with_this_process())
        self.p[name] = (proc, log)
        return proc

    def log(self, name):
        return (self.logdir / f'{name}.log').read_text(errors='replace')

    def alive(self, name):
        return self.p[name][0].poll() is None

    def wait(self, names, timeout):
        """Wait for the named processes to exit; returns {name: code}; asserts on timeout."""
        deadline = time.monotonic() + timeout
        for n in names:
            left = max(0.1, deadline - time.monotonic())
            try:
                self.p[n][0].wait(timeout=left)
            except subprocess.TimeoutExpired:
                raise AssertionError(f'{n} did not exit within {timeout} s; log tail:\n'
                                     + self.log(n)[-2000:]) from None
        return {n: self.p[n][0].returncode for n in names}

    def signal(self, name, sig=signal.SIGINT):
        proc = self.p[name][0]
        if proc.poll() is None:
            os.killpg(proc.pid, sig)

    def stop_all(self):
        for n in list(self.p):
            self.signal(n, signal.SIGINT)
        for n, (proc, log) in self.p.items():
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
            log.close()


def followers_cmd(ids, params, trajectory_dir=None):
    """Return the argv of one process hosting the follower nodes ``ids`` (nodes/followers.py)."""
    spec = ','.join(str(i) for i in ids)
    argv = [PY, '-m', 'resilient_mas_ros.nodes.followers', '--ids', spec]
    if trajectory_dir:
        argv += ['--trajectory-dir', str(trajectory_dir)]
    return argv + node_cmd('follower', params)[3:]


def start_team(procs, scenario, mode='lockstep', duration=1.0, protocol='', followers=None,
               injector=True, monitor=False, leader=True, extra=None, follower_extra=None,
               per_process=1, trajectory_dir=None):
    """
    Start injector, followers and leader (and monitor) of a scenario as real processes.

    ``per_process`` K > 1: the followers run K to a process (named ``followers_<first>``),
    each writing ``trajectory_dir/follower_<id>.npz`` when ``trajectory_dir`` is given.
    """
    from resilient_mas_ros.core.scenario import load_scenario

    sc = load_scenario(ROOT / scenario)
    common = {'scenario': str(ROOT / scenario), 'mode': mode, 'duration': float(duration)}
    if protocol:
        common['protocol'] = protocol
    common.update(extra or {})
    if injector:
        procs.start('fault_injector', node_cmd('fault_injector', {'scenario': common['scenario']}))
    if monitor:
        procs.start('monitor', node_cmd('monitor', common))
    ids = list(followers if followers is not None else sc.graph.agent_ids)
    if per_process > 1:
        params = dict(common, use_injector=injector)
        for s in range(0, len(ids), per_process):
            group = ids[s:s + per_process]
            procs.start(f'followers_{group[0]}', followers_cmd(group, params, trajectory_dir))
        ids = []
    for i in ids:
        params = dict(common, agent_id=i, use_injector=injector)
        params.update((follower_extra or {}).get(i, {}))
        procs.start(f'follower_{i}', node_cmd('follower', params, ns=f'/follower_{i}'))
    if leader:
        lp = dict(common)
        if monitor:
            lp['lockstep_clients'] = "['/monitor/progress']"
            lp['clients'] = "['/monitor/ready']"
        procs.start('leader', node_cmd('leader', lp))
    return sc


def wait_for_start(procs, timeout, name='leader'):
    """
    Wait until the leader logs the run's start; return its ``start_ns``.

    Its start line (``run_scenario.sh``'s pattern), not merely "start": the leader's line
    "the start waits for the start barrier" says it too, seconds before a start held by
    discovery. A test that waited for "start" and then killed an agent "3 s into the run"
    killed it before the run or 50 ms into it, three times in about fifteen suite runs.
    """
    from resilient_mas_ros.cli.orchestrate import Run

    found = []

    def started():
        m = Run.START_RE.search(procs.log(name))
        if m:
            found.append(int(m.group(1)))
        return bool(found)
    wait_until(started, timeout, f'{name} to start the run')
    return found[0]


def wait_until(pred, timeout, what, spin=None, poll=0.05):
    """Poll ``pred()`` (spinning ``spin()`` between polls) until true; assert with ``what``."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if spin is not None:
            spin()
        elif pred():
            return
        else:
            time.sleep(poll)
        if pred():
            return
    raise AssertionError(f'timed out after {timeout} s waiting for {what}')
