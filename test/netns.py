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
Hosts on a network made of Linux network namespaces (root only): a multi-host test bed.

``Testbed(3, lossy={3: (0.05, 0.02)})`` makes namespaces ``<prefix>-h1..h3``, each with an
``eth0`` (10.99.0.i/24, multicast route ``224.0.0.0/4 dev eth0`` for DDS discovery) and a
loopback, joined by a bridge in a fourth namespace ``<prefix>-br``; nothing is added to the
namespace the tests run in, so the traffic stays inside the namespaces made here. A lossy host's
link runs through ``test/helpers/lossy_link.py`` (random loss, fixed delay; the kernel here has
no netem) instead of the bridge port. Everything is deleted on exit, also after a failure, and
namespaces left by a killed earlier run (their owner pid is gone) are deleted on entry.
"""
import os
from pathlib import Path
import re
import shutil
import signal
import subprocess
import sys

from paths import ROOT

LINK = ROOT / 'test' / 'helpers' / 'lossy_link.py'
PREFIX = 'rmas8'


def unavailable():
    """Why namespaces cannot be made here (a reason to skip), or None."""
    if sys.platform != 'linux':
        return 'network namespaces need Linux'
    if os.geteuid() != 0:
        return 'making network namespaces needs root'
    if shutil.which('ip') is None:
        return 'the ip command (iproute2) is not installed'
    probe = f'{PREFIX}-probe-{os.getpid()}'
    res = subprocess.run(['ip', 'netns', 'add', probe], capture_output=True, text=True)
    if res.returncode != 0:
        return f'cannot make a network namespace: {res.stderr.strip()}'
    subprocess.run(['ip', 'netns', 'del', probe], capture_output=True)
    return None


def _ip(*args):
    res = subprocess.run(['ip', *args], capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(f'ip {" ".join(args)}: {res.stderr.strip()}')
    return res.stdout


def list_namespaces():
    """Names of the network namespaces (``ip netns list``)."""
    out = subprocess.run(['ip', 'netns', 'list'], capture_output=True, text=True).stdout
    return [ln.split()[0] for ln in out.splitlines() if ln.strip()]


def remove_leftovers():
    """Delete namespaces of earlier test beds whose owner process is gone."""
    for line in list_namespaces():
        m = re.match(rf'({PREFIX}-(\d+)-\S+)', line)
        if m and not Path(f'/proc/{m.group(2)}').exists():
            subprocess.run(['ip', 'netns', 'del', m.group(1)], capture_output=True)


class Testbed:
    """Namespaces for ``hosts`` hosts on one bridge; ``lossy = {host: (loss, delay_s)}``."""

    def __init__(self, hosts=3, lossy=None, seed=1, logdir=None):
        self.n = hosts
        self.lossy = dict(lossy or {})
        self.seed = seed
        self.prefix = f'{PREFIX}-{os.getpid()}'
        self.br = f'{self.prefix}-br'
        self.logdir = Path(logdir) if logdir else None
        self.links = {}
        self.made = []

    def ns(self, i):
        """Name of host i's namespace (1-based)."""
        return f'{self.prefix}-h{i}'

    def addr(self, i):
        return f'10.99.0.{i}'

    def __enter__(self):
        remove_leftovers()
        try:
            self._make()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc):
        self.close()

    def _make(self):
        for name in [self.br] + [self.ns(i) for i in range(1, self.n + 1)]:
            _ip('netns', 'add', name)
            self.made.append(name)
            _ip('-n', name, 'link', 'set', 'lo', 'up')
        _ip('-n', self.br, 'link', 'add', 'br0', 'type', 'bridge', 'mcast_snooping', '0')
        _ip('-n', self.br, 'link', 'set', 'br0', 'up')
        for i in range(1, self.n + 1):
            h, port = self.ns(i), f'p{i}'
            _ip('-n', self.br, 'link', 'add', port, 'type', 'veth', 'peer', 'name', 'eth0',
                'netns', h)
            _ip('-n', h, 'addr', 'add', f'{self.addr(i)}/24', 'dev', 'eth0')
            _ip('-n', h, 'link', 'set', 'eth0', 'up')
            _ip('-n', h, 'route', 'add', '224.0.0.0/4', 'dev', 'eth0')
            _ip('-n', self.br, 'link', 'set', port, 'up')
            if i in self.lossy:
                # host i -> p_i ==(lossy_link)== r_i -> q_i (bridge port)
                _ip('-n', self.br, 'link', 'add', f'r{i}', 'type', 'veth', 'peer', 'name',
                    f'q{i}')
                _ip('-n', self.br, 'link', 'set', f'q{i}', 'master', 'br0')
                for ifn in (f'r{i}', f'q{i}'):
                    _ip('-n', self.br, 'link', 'set', ifn, 'up')
                for ifn in (port, f'r{i}'):
                    _ip('-n', self.br, 'link', 'set', ifn, 'promisc', 'on')
                loss, delay = self.lossy[i]
                log = open(self.logdir / f'link_h{i}.log', 'w') if self.logdir else \
                    subprocess.DEVNULL
                self.links[i] = (subprocess.Popen(
                    ['ip', 'netns', 'exec', self.br, sys.executable, str(LINK), port, f'r{i}',
                     '--loss', repr(float(loss)), '--delay', repr(float(delay)),
                     '--seed', str(self.seed + i)],
                    stdout=log, stderr=subprocess.STDOUT), log)
            else:
                _ip('-n', self.br, 'link', 'set', port, 'master', 'br0')

    def exec_argv(self, i, argv):
        """``argv`` run inside host i's namespace."""
        return ['ip', 'netns', 'exec', self.ns(i)] + list(argv)

    def close(self):
        for proc, log in self.links.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
            if log is not subprocess.DEVNULL:
                log.close()
        self.links = {}
        # a namespace lives on while a process is inside it: kill what is left there first
        for name in reversed(self.made):
            pids = subprocess.run(['ip', 'netns', 'pids', name], capture_output=True,
                                  text=True).stdout.split()
            for pid in pids:
                try:
                    os.kill(int(pid), signal.SIGKILL)
                except (ProcessLookupError, ValueError):
                    pass
            subprocess.run(['ip', 'netns', 'del', name], capture_output=True)
        self.made = []

    def link_stats(self, i):
        """Return ``{"forwarded": n, "dropped": n}`` of host i's lossy link after :meth:`close`."""
        import json
        if not self.logdir:
            return None
        for line in reversed((self.logdir / f'link_h{i}.log').read_text().splitlines()):
            if line.startswith('{'):
                return json.loads(line)
        return None


#: where the agents of a team run: host -> [(script, args)]; followers 3 and 4 on host 3
SPLIT = {1: [('fault_injector.sh', []), ('monitor.sh', [])],
         2: [('follower.sh', ['1']), ('follower.sh', ['2'])],
         3: [('follower.sh', ['3']), ('follower.sh', ['4'])]}
LEADER_HOST = 1


def start_team_on_hosts(tb, procs, scenario, mode, duration, domain, out, trajectories=False,
                        split=SPLIT):
    """
    Start a team with the per-agent scripts and ``--network``, split over the hosts.

    The leader (on :data:`LEADER_HOST`) starts last. Returns the monitor's summary file path
    (None when no monitor is in ``split``); follower i writes ``out/f<i>.npz`` if
    ``trajectories``.
    """
    out = Path(out)
    common = [str(scenario), '--mode', mode, '--duration', str(duration), '--domain',
              str(domain), '--network']
    summary = None
    for host, agents in split.items():
        for script, pre in agents:
            extra = []
            name = script[:-3]
            if script == 'follower.sh':
                name = f'follower_{pre[0]}'
                if trajectories:
                    extra = ['-p', f'trajectory_file:={out / f"f{pre[0]}.npz"}']
            if script == 'monitor.sh':
                summary = out / 'summary.json'
                extra = ['-p', f'summary_file:={summary}']
            if script == 'fault_injector.sh':
                argv = ['bash', str(ROOT / 'scripts' / script), str(scenario), '--domain',
                        str(domain), '--network']
            else:
                argv = ['bash', str(ROOT / 'scripts' / script)] + pre + common + extra
            procs.start(name, tb.exec_argv(host, argv))
    # a monitor must get step 0 too (volatile state streams): the leader waits for it
    wait = ['--wait-for', 'monitor'] if summary is not None else []
    procs.start('leader', tb.exec_argv(LEADER_HOST, ['bash', str(ROOT / 'scripts' / 'leader.sh')]
                                       + common + wait))
    return summary
