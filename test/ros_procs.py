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
import select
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
                raise AssertionError(f'{n} did not exit within {timeout} s; log tail (with '
                                     'its stacks):\n' + self.stacks(n)[-6000:]) from None
        return {n: self.p[n][0].returncode for n in names}

    def stacks(self, name, wait=2.0):
        """Return the log of ``name`` after asking it (SIGUSR1, faulthandler) for its stacks."""
        proc = self.p[name][0]
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGUSR1)
            time.sleep(wait)
        return self.log(name)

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


def start_team(procs, scenario, mode='lockstep', duration=1.0, protocol='', followers=None,
               injector=True, monitor=False, leader=True, extra=None, follower_extra=None,
               per_process=1, trajectory_dir=None, key=None, rate=None):
    """
    Start the team's processes of a scenario as the composer specifies them (launch_specs.specs).

    The processes ``run_scenario.sh`` and the team launch start, less what a test leaves out:
    the injector (``injector=False``: the followers then run without it), the monitor (unless
    ``monitor``: the leader then waits for no client), the leader, followers not in
    ``followers``. ``extra``: parameters of every run node; ``follower_extra``: {id: params}.
    ``per_process`` K > 1: the followers run K to a process (named ``followers_<ids>``),
    each writing ``trajectory_dir/follower_<id>.npz`` when ``trajectory_dir`` is given.
    ``key``: the run's key file (signed fault channel, authenticated team messages).
    ``rate``: the realtime step rate [Hz] (None: the scenario's).
    """
    from resilient_mas_ros.core.scenario import load_scenario
    from resilient_mas_ros.launch_specs import spec_argv, specs

    sc = load_scenario(ROOT / scenario)
    team = specs('team', {'scenario': str(ROOT / scenario), 'mode': mode,
                          'duration': float(duration), 'protocol': protocol,
                          'followers_per_process': per_process,
                          'fault_key': str(key) if key else '',
                          'rate': rate})
    ids = set(followers if followers is not None else sc.graph.agent_ids)
    if per_process > 1 and ids != set(sc.graph.agent_ids):
        raise ValueError('start_team: a subset of followers runs one to a process')
    for x in team:
        exe, params = x['executable'], x['parameters']
        if exe == 'fault_injector' and not injector or exe == 'monitor' and not monitor \
                or exe == 'leader' and not leader \
                or exe == 'follower' and params['agent_id'] not in ids:
            continue
        if exe == 'leader' and not monitor:
            del params['clients'], params['lockstep_clients']
        if exe != 'fault_injector':
            params.update(extra or {})
        if exe in ('follower', 'followers'):
            params['use_injector'] = injector
        if exe == 'follower':
            params.update((follower_extra or {}).get(params['agent_id'], {}))
        if exe == 'followers' and trajectory_dir:
            x['arguments'] += ['--trajectory-dir', str(trajectory_dir)]
        procs.start(x['name'], spec_argv(x))
    return sc


def wait_for_start(procs, timeout, name='leader'):
    """
    Wait until the leader logs the run's start; return its ``start_ns``.

    Its start line (``run_scenario.sh``'s pattern), not merely "start": the leader's line
    "the start waits for the start barrier" says it too, seconds before a start held by
    discovery. A test that waited for "start" and then killed an agent "3 s into the run"
    killed it before the run or 50 ms into it, three times in about fifteen suite runs.
    """
    from resilient_mas_ros.cli.team_run import Run

    found = []

    def started():
        m = Run.START_RE.search(procs.log(name))
        if m:
            found.append(int(m.group(1)))
        return bool(found)
    wait_until(started, timeout, f'{name} to start the run')
    return found[0]


def wait_line(pipe, want, timeout, what=None):
    """
    Return the first line of a child's text ``pipe`` that starts with ``want``.

    None when no such line came within ``timeout`` s or the child closed the pipe; with
    ``what``, assert instead, naming what did not happen.
    """
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        ready, _, _ = select.select([pipe], [], [], max(0.0, deadline - time.monotonic()))
        if not ready:
            break
        line = pipe.readline()
        if line.startswith(want):
            return line
        if not line:   # the child closed it (exited)
            break
    if what is not None:
        raise AssertionError(f'timed out after {timeout} s waiting for {what}')
    return None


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
