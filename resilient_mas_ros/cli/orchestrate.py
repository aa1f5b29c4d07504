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
Start a whole scenario as separate processes (scripts/run_scenario.sh is the front end).

Every agent is started as the process the team's composer specifies
(:func:`resilient_mas_ros.launch_specs.specs`, as the team launch does; one process each, with
``--followers-per-process K`` K follower nodes to a process), in one private ROS domain with
loopback-only discovery. Waits for the
run, stops the long-lived nodes cleanly (SIGINT), prints the index summary; ``--json`` makes
the last line one JSON object.

SIGINT, SIGTERM and SIGHUP all stop the run the same way (every child stopped, the recording
finalized; exit status 128 + the signal), also when SIGINT was ignored at start (a job started
with ``&`` from a script). Before starting, the ROS domain is checked for a team's nodes and
publishers of team topics: another run there would mix its data with this one (observers such
as ``ros2 topic echo`` do not count).

A run whose nodes saw a stranger (an intruder, rejected or forged messages) or that scored
fewer steps than expected (other than a planned ``--outage``) is *tainted*: its summary and
report say why, the last console lines too, and the exit status is 4 (``--strict``: the nodes
stop at the first intruder instead, exit status 1).
"""
import argparse
import json
import math
import os
from pathlib import Path
import random
import re
import shlex
import signal
import subprocess
import sys
import tempfile
import time
from typing import NamedTuple

from .progress import DesignProgress
from .simulate import print_table
from ..children import dies_with_this_process
from ..core.design_files import design_for, save_design
from ..core.metrics import ratio_to_standard
from ..core.protocols import PROTOCOLS
from ..core.scenario import load_scenario, resolve_scenario
from ..domain_lease import LEASED_ENV, try_lease
from ..launch_specs import enclave_args, spec_argv, specs
from ..recording.analysis import load_run, plot, print_progress, report
from ..recording.integrity import taint_reasons
from ..recording.report_text import print_report
from ..run_dir import RUN_FILE, write_run_file


def positive_float(text):
    """``argparse`` type: a finite number > 0 (``--rate abc``, ``--rate 0`` get a clear error)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'must be a number, got {text!r}') from None
    if not (v > 0 and math.isfinite(v)):
        raise argparse.ArgumentTypeError(f'must be a finite number > 0, got {text!r}')
    return v


class Outage(NamedTuple):
    """
    ``--outage follower_I@T:D``.

    Follower ``agent`` down from run time ``at`` for ``length`` seconds.
    """

    agent: int
    at: float
    length: float


def outage_spec(text):
    """Parse ``follower_I@T:D`` (argparse type)."""
    m = re.fullmatch(r'follower_(\d+)@([0-9.]+(?:[eE][-+]?\d+)?):([0-9.]+(?:[eE][-+]?\d+)?)',
                     text.strip())
    try:
        o = Outage(int(m.group(1)), float(m.group(2)), float(m.group(3)))
    except (AttributeError, ValueError):
        raise argparse.ArgumentTypeError(
            f'expected follower_I@T:D (kill follower I at run time T s, back at T + D s), '
            f'got {text!r}') from None
    if not (o.agent >= 1 and o.at > 0 and o.length > 0):
        raise argparse.ArgumentTypeError(f'{text!r}: I >= 1, T > 0 and D > 0 are needed')
    return o


def check_outages(outages, sc, mode):
    """One-line error for outages this run cannot have, else None."""
    if outages and mode != 'realtime':
        return '--outage needs --mode realtime (a lockstep team waits for every follower)'
    for o in outages:
        if o.agent > sc.num_followers:
            return (f'--outage follower_{o.agent}: the scenario has {sc.num_followers} '
                    'followers')
        if o.at + o.length >= sc.duration:
            return (f'--outage follower_{o.agent}@{o.at:g}:{o.length:g} ends at '
                    f'{o.at + o.length:g} s, not before the end of the {sc.duration:g} s run')
    if len({o.agent for o in outages}) < len(outages):
        return '--outage: at most one outage per follower'
    return None


def build_parser():
    """Return the argparse parser of scripts/run_scenario.sh (also read by the docs)."""
    ap = argparse.ArgumentParser(prog='run_scenario.sh', description=__doc__.strip())
    ap.add_argument('scenario', help='scenario YAML file, or a name in config/ (paper_theorem4)')
    ap.add_argument('--mode', choices=('lockstep', 'realtime'), default='lockstep')
    ap.add_argument('--protocol', choices=PROTOCOLS)
    ap.add_argument('--seed', type=int)
    ap.add_argument('--duration', type=positive_float)
    ap.add_argument('--rate', type=positive_float,
                    help='realtime step rate [Hz] (default: scenario)')
    ap.add_argument('--compare-standard', action='store_true',
                    help='then run the standard protocol (5) with the same faults and states')
    ap.add_argument('--json', action='store_true', help='last output line: one JSON object')
    ap.add_argument('--out', metavar='DIR', help='logs, summaries (and recordings) go here')
    ap.add_argument('--domain', type=int, help='ROS_DOMAIN_ID (default: a random one in 1..200)')
    ap.add_argument('--no-record', action='store_true', help='do not start the recorder')
    ap.add_argument('--outage', action='append', default=[], type=outage_spec,
                    metavar='follower_I@T:D',
                    help='realtime: SIGKILL follower I at run time T s and start it again with '
                    'its script, rejoining at T + D s (its plant resumes from its last '
                    'published state); repeatable, e.g. follower_3@10:5')
    ap.add_argument('--timeout', type=positive_float,
                    help='give up after this many seconds per run')
    ap.add_argument('--strict', action='store_true',
                    help='every node stops with an error at the first stranger publishing on a '
                    'topic it reads (default: report it; the run is then tainted, exit 4)')
    key = ap.add_mutually_exclusive_group()
    key.add_argument('--fault-key', metavar='FILE',
                     help='shared key of signed fault commands (default: a fresh one per run, '
                     'DIR/fault.key, mode 0600)')
    key.add_argument('--open-channel', action='store_true',
                     help='no key: unsigned fault commands and fault sets (an open channel)')
    ap.add_argument('--followers-per-process', type=int, default=1, metavar='K',
                    help='follower nodes per process (default 1: one process per follower)')
    ap.add_argument('--telemetry-rate', type=float, metavar='HZ',
                    help='rate of the telemetry topics, a divisor of the step rate (default '
                    '100 Hz; 0: every step)')
    ap.add_argument('--sched-priority', type=int, default=0, metavar='P',
                    help="realtime: SCHED_FIFO priority P (1-99) of the leader's and "
                    "followers' executor threads (default 0: the normal scheduler; needs root "
                    'or ulimit -r P)')
    ap.add_argument('--cpu-dma-latency', type=int, default=-1, metavar='US',
                    help="hold the CPUs' wake-up latency at US microseconds while the run "
                    'goes on (/dev/cpu_dma_latency, as cyclictest does; 0: idle CPUs poll '
                    'instead of sleeping; default -1: the kernel chooses; needs root)')
    return ap


def parse_args(argv):
    """Command line of scripts/run_scenario.sh: parsed and checked."""
    ap = build_parser()
    args = ap.parse_args(argv)
    if args.cpu_dma_latency < -1:
        ap.error('--cpu-dma-latency must be -1 (the kernel chooses) or >= 0 us')
    if not 0 <= args.sched_priority <= 99:
        ap.error('--sched-priority must be 0 (the normal scheduler) or 1-99')
    if args.followers_per_process < 1:
        ap.error('--followers-per-process must be >= 1')
    return args


class Stopped(Exception):
    """A stop signal (SIGINT, SIGTERM, SIGHUP) arrived; the run is wound down."""

    def __init__(self, signum):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _on_signal(signum, frame):
    raise Stopped(signum)


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
# s a child may take to stop after SIGINT before it is killed: the recorder writes what it has
# queued and finalizes its file (beside CPU burners a lagging recorder outlasted 15 s)
STOP_GRACE = {'recorder': 60.0, None: 15.0}

# How long the domain is watched for other nodes before a run (discovery takes up to ~3 s on
# loopback; absence cannot be waited for as an event, so this is a fixed observation window).
DOMAIN_PROBE_S = 3.0


def other_nodes_on_domain(domain, window=DOMAIN_PROBE_S):
    """Names of the ROS nodes seen on ``domain`` within ``window`` seconds (empty: free)."""
    from ..nodes.domain_probe import other_nodes   # a short-lived rclpy node: ROS side

    return other_nodes(domain, window)


def choose_domain(requested, probe=other_nodes_on_domain, attempts=8, rng=random,
                  lease=try_lease, leased_by_caller=None):
    """
    Return ``(domain, lease)`` for this run: ``requested`` if free, else a free random one.

    A domain is one that no other process on this machine has leased (:mod:`..domain_lease`:
    other runs of this script, test suites) and on which no node is seen; its lease is returned,
    to be held for the whole run, so that a second run on this machine is refused at once even
    before the first one's nodes are up. A random domain is drawn from 1..200. A requested
    domain whose lease the caller holds for this run (``leased_by_caller``) is only probed
    (lease None).

    :raises RuntimeError: the requested domain is held or busy, or no free one was found.
    """
    if requested is not None:
        held = None
        if leased_by_caller != requested:
            held = lease(requested)
            if held is None:
                raise RuntimeError(f'ROS domain {requested} is held by another run of '
                                   'run_scenario.sh or a test suite on this machine: choose '
                                   'another --domain, or wait until that run ends')
        busy = probe(requested)
        if busy:
            if held is not None:
                held.release()
            raise RuntimeError(f'ROS domain {requested} is in use by {len(busy)} other node(s) '
                               f'({", ".join(busy[:5])}); another run there would mix its data '
                               'with this one: choose another --domain or stop them')
        return requested, held
    tried = []
    for _ in range(attempts):
        dom = rng.randint(1, 200)
        if dom in tried:
            continue
        tried.append(dom)
        held = lease(dom)
        if held is None:
            print(f'[run_scenario] ROS domain {dom} is held by another run or test suite on '
                  'this machine; trying another', file=sys.stderr, flush=True)
            continue
        busy = probe(dom)
        if not busy:
            return dom, held
        held.release()
        print(f'[run_scenario] ROS domain {dom} is in use ({", ".join(busy[:3])}); trying '
              'another', file=sys.stderr, flush=True)
    raise RuntimeError(f'no free ROS domain found (tried {tried}); give one with --domain')


def _killpg(proc, sig):
    """Send ``sig`` to the process group of ``proc`` (each agent runs in its own session)."""
    try:
        os.killpg(proc.pid, sig)
    except ProcessLookupError:
        pass


class Run:
    """The processes of one protocol run."""

    def __init__(self, args, scenario, protocol, out, env):
        self.args, self.sc, self.protocol, self.out, self.env = args, scenario, protocol, out, env
        self.procs = {}
        self.timed_out = False
        self.exited_at = {}   # name -> monotonic time its exit was first seen
        self.outages = {o.agent: o for o in args.outage}
        self.outage_phase = dict.fromkeys(self.outages, 'armed')   # -> 'started' -> 'done'
        self.victims = {}                 # agent -> (process, log) an outage is to kill
        self.progress_pos = 0             # how far show_progress has read the monitor's log
        self.start_ns = None              # the run's start, from the leader's log
        # DIR/logs for the run asked for; the --compare-standard run's own DIR/logs/standard
        self.logs = out / 'logs' if protocol == args.protocol else out / 'logs' / protocol
        self.logs.mkdir(parents=True, exist_ok=True)
        self.summary = out / f'summary_{protocol}.json'
        self.journal = out / f'fault_commands_{protocol}.jsonl'
        self.mcap = None
        self.specs = {}                   # process name -> its spec (launch_specs.specs)

    def team_args(self, record):
        """Return the composer's arguments of this run (launch_specs.specs)."""
        a = self.args
        args = {'scenario': a.scenario, 'mode': a.mode, 'protocol': self.protocol,
                'seed': a.seed, 'duration': a.duration, 'rate': a.rate,
                'telemetry_rate': a.telemetry_rate, 'strict': bool(a.strict),
                'sched_priority': a.sched_priority or None,
                'cpu_dma_latency': a.cpu_dma_latency if a.cpu_dma_latency >= 0 else None,
                'fault_key': a.key_file or '', 'design_file': self.out / 'design.json',
                'followers_per_process': a.followers_per_process,
                # a follower with an --outage runs alone: its process is the one killed and
                # restarted, keeping its plant's state in its own file for its comeback
                'alone': sorted(self.outages),
                'plant_state_files': {i: self.plant_file(i) for i in self.outages},
                'summary_file': self.summary, 'command_journal': self.journal,
                'record': record}
        if record:
            args.update(output=self.mcap, run_command=self.run_command(),
                        planned_outages=','.join(map(str, sorted(self.outages))))
        return args

    def run_command(self):
        """Return the whole run's command line and this run's protocol (the recording's)."""
        text = shlex.join(['scripts/run_scenario.sh'] + list(self.args.argv))
        return text + f'  (this run: protocol {self.protocol}, mode {self.args.mode})'

    def start(self, name, argv, log_name=None):
        log = open(self.logs / f'{log_name or name}.log', 'w')
        argv = list(argv) + enclave_args(self.specs[name], self.env)
        self.procs[name] = (subprocess.Popen([str(a) for a in argv], env=self.env,
                                             stdout=log, stderr=subprocess.STDOUT,
                                             start_new_session=True,
                                             preexec_fn=dies_with_this_process()), log)

    def follower_argv(self, i):
        return spec_argv(self.specs[f'follower_{i}'])

    def plant_file(self, i):
        return self.out / f'plant_{i}_{self.protocol}.json'

    # the replacement starts this long before the kill (or at the start), so that its start-up
    # (up to 20 s seen on a loaded 2-core machine) does not lengthen the outage: it waits for
    # its resume_at, publishing nothing but its ready announcement (the intruder checks report
    # the two processes of one follower meanwhile), and takes over only once the process it
    # replaces has stopped publishing (nodes/takeover.py)
    OUTAGE_LEAD_S = 10.0

    def show_progress(self):
        """Echo the monitor's progress lines (every tenth of the run) on the console."""
        if 'monitor' not in self.procs:
            return
        try:
            with open(self.logs / 'monitor.log', errors='replace') as f:
                f.seek(self.progress_pos)
                text = f.read()
        except OSError:
            return
        cut = text.rfind('\n') + 1       # whole lines only
        self.progress_pos += len(text[:cut].encode())
        for ln in text[:cut].splitlines():
            i = ln.find('progress: step ')
            if i >= 0:
                print(f'[run_scenario] {self.protocol}: {ln[i + 10:]}', file=sys.stderr,
                      flush=True)

    START_RE = re.compile(r'\): start \(start_ns=(\d+)\)')

    def run_start_ns(self):
        """
        Return the run's start (ns, the leader's latched start signal), None before it.

        Read from the leader's log line, so the outage schedule keeps the run's own clock
        ``t = (now - start_ns) / 1e9`` whatever any follower's progress says (a starved victim
        is still killed at its time).
        """
        if self.start_ns is None:
            try:
                text = (self.logs / 'leader.log').read_text(errors='replace')
            except OSError:
                return None
            m = self.START_RE.search(text)
            if m:
                self.start_ns = int(m.group(1))
        return self.start_ns

    def saved_step(self, i):
        """Return the step of follower ``i``'s plant store (what it last published), or None."""
        try:
            return int(json.loads(self.plant_file(i).read_text())['k'])
        except (OSError, ValueError, KeyError, TypeError):
            return None

    def outage_tick(self):
        """Carry out the --outage schedule on the run's clock (since the latched start)."""
        if not self.outages or self.run_start_ns() is None:
            return
        t = (time.time_ns() - self.start_ns) * 1e-9
        for i, o in self.outages.items():
            phase = self.outage_phase[i]
            name = f'follower_{i}'
            if phase == 'armed' and t >= o.at - self.OUTAGE_LEAD_S:
                self.victims[i] = self.procs[name]
                self.start(name, self.follower_argv(i)
                           + ['-p', f'resume_at:={o.at + o.length}'],
                           log_name=f'{name}.restarted')
                self.outage_phase[i] = phase = 'started'
            if phase == 'started' and t >= o.at:
                victim, log = self.victims.pop(i)
                _killpg(victim, signal.SIGKILL)
                victim.wait()
                log.close()
                self.outage_phase[i] = 'done'
                k = self.saved_step(i)
                step_s = self.sc.step_ns('realtime', self.args.rate) * 1e-9
                last = 'none' if k is None else f'step {k}, t = {k * step_s:.2f} s'
                print(f'[run_scenario] outage: follower {i} killed (SIGKILL) at t = {t:.2f} s '
                      f'(run clock; its last published state: {last}); its new process '
                      f'rejoins at t = {o.at + o.length:g} s (log '
                      f'{self.logs / (name + ".restarted.log")})', file=sys.stderr,
                      flush=True)

    def launch(self, record):
        """Start the run's processes: the team's specs (launch_specs.specs), the leader last."""
        for i in self.outages:   # no state of an earlier run in this folder (kept per run start)
            self.plant_file(i).unlink(missing_ok=True)
        # its record of the live commands, for a restart (none of an earlier run in this folder)
        self.journal.unlink(missing_ok=True)
        if record:
            self.mcap = self.out / f'{self.sc.name}_{self.protocol}.mcap'
        team = specs('team', self.team_args(record))
        self.specs = {x['name']: x for x in team}
        for x in team:
            self.start(x['name'], spec_argv(x))

    def wait(self, timeout):
        """
        Wait for leader, followers and monitor; returns {name: exit code}.

        The long-lived helpers (injector, recorder) must outlive the run: one that exits
        early is a failure of the run too (a recorder that died of a full disk, say), and its
        exit code is returned with the others.
        """
        helpers = [n for n in ('fault_injector', 'recorder') if n in self.procs]
        run_nodes = [n for n in self.procs if n not in helpers]
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.outage_tick()
            self.show_progress()
            codes = {n: self.procs[n][0].poll() for n in run_nodes}
            early = {n: self.procs[n][0].poll() for n in helpers
                     if self.procs[n][0].poll() is not None}
            self.note_exits({**codes, **early})
            if early:
                return {**codes, **{n: 'exited' if c == 0 else c for n, c in early.items()}}
            if any(c not in (None, 0) for c in codes.values()) or \
                    all(c is not None for c in codes.values()):
                break
            time.sleep(0.2)
        else:
            self.timed_out = True
        codes = {n: self.procs[n][0].poll() for n in run_nodes}
        self.note_exits(codes)
        return codes

    def note_exits(self, codes):
        """Remember when each process of ``codes`` (name -> status or None) was seen exited."""
        now = time.monotonic()
        for n, c in codes.items():
            if c is not None:
                self.exited_at.setdefault(n, now)

    def stop(self):
        """
        SIGINT everything still running (the recorder finalizes its file), then wait.

        Runs to the end even if another stop signal arrives meanwhile (they are held off), so
        no child is ever left behind.
        """
        old = {sig: signal.signal(sig, signal.SIG_IGN) for sig in STOP_SIGNALS}
        try:
            for i, pl in self.victims.items():   # an outage's victim, if not killed yet
                self.procs[f'follower_{i} (before its outage)'] = pl
            for name, (p, _) in self.procs.items():
                if p.poll() is None:
                    _killpg(p, signal.SIGINT)
            for name, (p, log) in self.procs.items():
                grace = STOP_GRACE.get(name, STOP_GRACE[None])
                try:
                    p.wait(timeout=grace)
                except subprocess.TimeoutExpired:
                    _killpg(p, signal.SIGKILL)
                    p.wait()
                    print(f'[run_scenario] {name} did not stop within {grace} s of SIGINT: killed'
                          + (f'; {self.mcap} may be unfinished (resilient-mas repair)'
                             if name == 'recorder' else ''), file=sys.stderr, flush=True)
                log.close()
        finally:
            for sig, h in old.items():
                signal.signal(sig, h)

    def tail(self, name, n=6):
        try:
            text = (self.logs / f'{name}.log').read_text(errors='replace')
        except OSError as exc:
            return f'    (its log cannot be read: {exc})'
        lines = [ln for ln in text.splitlines() if ln.strip()]
        if not lines:
            return '    (its log is empty)'
        return '\n'.join('    ' + ln for ln in lines[-n:])

    def cause(self, name):
        """
        Return the most telling line of a failed process's log.

        An error line, else the last.
        """
        try:
            lines = [ln.strip() for ln in (self.logs / f'{name}.log').read_text(
                errors='replace').splitlines() if ln.strip()]
        except OSError:
            return ''
        for ln in reversed(lines):
            if 'No space left' in ln or 'error' in ln.lower():
                return ln
        return lines[-1] if lines else ''


def failure_order(bad, exited_at):
    """
    Order the failed processes of a run for its report: the first to fail first.

    ``bad``: name -> exit status (None: still running, stopped by us); ``exited_at``: name ->
    when its exit was first seen. The first to exit is the likeliest cause (a follower killed,
    then the monitor that lost it); among those seen at once, a helper (recorder, injector)
    first, whose death explains the others'; the processes we stopped last.
    """
    helpers = ('recorder', 'fault_injector')
    return sorted(bad, key=lambda n: (exited_at.get(n, math.inf), n not in helpers))


def run_one(args, sc, protocol, out, env):
    """One run of ``protocol``; returns the monitor summary dict (raises RuntimeError)."""
    run = Run(args, sc, protocol, out, env)
    record = not args.no_record
    duration = args.duration or sc.duration
    timeout = args.timeout or (90 + 20 * duration)
    print(f'[run_scenario] {sc.name}: protocol {protocol}, mode {args.mode}, {duration:g} s, '
          f'{sc.num_followers} followers ({args.followers_per_process} per process), '
          f'ROS_DOMAIN_ID {env["ROS_DOMAIN_ID"]}, logs in '
          f'{run.logs}', file=sys.stderr, flush=True)
    t0 = time.monotonic()
    try:
        run.launch(record)
        codes = run.wait(timeout)
    finally:
        run.stop()
    bad = {n: c for n, c in codes.items() if c != 0}
    if bad:
        lines = []
        order = failure_order(bad, run.exited_at)
        for n in order:
            c = bad[n]
            state = (('still running at the timeout' if run.timed_out else
                      'stopped: still running when the run failed') if c is None else
                     'exited before the end of the run' if c == 'exited' else f'exit status {c}')
            lines.append(f'  {n}: {state}; last log lines:\n{run.tail(n)}')
        first = order[0]
        why = run.cause(first)
        raise RuntimeError(f'run of {protocol} failed: {first} died'
                           + (f' ({why})' if why else '') + ':\n' + '\n'.join(lines))
    summary = json.loads(run.summary.read_text())
    summary['wall_time_s'] = round(time.monotonic() - t0, 2)
    if record:
        summary['mcap'] = str(run.mcap)
    # the run's verdict, in its summary file too: a planned outage (and its restart) is the plan
    summary['taint_reasons'] = taint_reasons(summary, run.outages)
    summary['tainted'] = bool(summary['taint_reasons'])
    summary['planned_outages'] = sorted(run.outages)
    run.summary.write_text(json.dumps(summary) + '\n')
    print(f'[run_scenario] {protocol}: done in {summary["wall_time_s"]:.1f} s', file=sys.stderr)
    return summary


def write_report(mcaps, out):
    """Report and figures from the recordings into ``out``; returns the report path."""
    runs = [load_run(m, progress=print_progress(m)) for m in mcaps]
    reps = [report(r) for r in runs]
    (out / 'report.json').write_text(json.dumps({'runs': reps}, indent=1))
    with open(out / 'report.txt', 'w') as fh:
        print_report(reps, file=fh)
    for p in plot(runs, out):
        print(f'figure: {p}')
    print(f'report (from the recordings): {out / "report.txt"}')
    return str(out / 'report.json')


def main(argv=None):
    """Entry point of scripts/run_scenario.sh."""
    args = parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    # Explicit handlers: SIGINT may have been ignored at start (a background job of a script),
    # SIGTERM/SIGHUP would otherwise kill only this process and orphan the children (each in
    # its own session); the children get default dispositions back at exec.
    for sig in STOP_SIGNALS:
        signal.signal(sig, _on_signal)
    try:
        return _main(args)
    except Stopped as stop:
        print(f'run_scenario: stopped by {stop}: every process of the run was stopped and the '
              'recording finalized', file=sys.stderr)
        return 128 + stop.signum


def _leased_by_caller():
    """Return the domain whose lease the parent holds for this run (LEASED_ENV), or None."""
    value = os.environ.get(LEASED_ENV, '').strip()
    return int(value) if value.isdigit() else None


def _main(args):
    try:
        sc = load_scenario(args.scenario)
        # every agent gets the same file, whatever directory its script runs in
        args.scenario = str(resolve_scenario(args.scenario).resolve())
        sc = sc.with_overrides(protocol=args.protocol, seed=args.seed, duration=args.duration)
    except ValueError as exc:
        print(f'run_scenario: error: {exc}', file=sys.stderr)
        return 2
    args.protocol = sc.protocol
    problem = check_outages(args.outage, sc, args.mode)
    if problem:
        print(f'run_scenario: error: {problem}', file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix=f'rmas_{sc.name}_'))
    out.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    source = '--domain'
    exported = os.environ.get('ROS_DOMAIN_ID', '').strip()
    if args.domain is None and exported:   # the user's domain: honoured like --domain
        source = 'the exported ROS_DOMAIN_ID'
        try:
            args.domain = int(exported)
        except ValueError:
            print(f'run_scenario: error: {source} must be an integer 0..232, got {exported!r}',
                  file=sys.stderr)
            return 2
        print(f'[run_scenario] ROS domain {args.domain} from {source} (unset it for a free '
              'random one)', file=sys.stderr, flush=True)
    if args.domain is not None and not 0 <= args.domain <= 232:
        print(f'run_scenario: error: {source} must be 0..232, got {args.domain}', file=sys.stderr)
        return 2
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')   # probe like the run
    try:
        dom, lease = choose_domain(args.domain, leased_by_caller=_leased_by_caller())
    except RuntimeError as exc:
        print(f'run_scenario: error: {exc}', file=sys.stderr)
        return 2
    try:
        return _run_on_domain(args, sc, out, env, dom)
    finally:
        if lease is not None:
            lease.release()


def _run_on_domain(args, sc, out, env, dom):
    env['ROS_DOMAIN_ID'] = str(dom)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    try:   # the run's one design: handed to every follower, stored in every recording
        with DesignProgress('run_scenario: design', sc.design.hinf_time_budget) as progress:
            save_design(design_for(sc, progress=progress), out / 'design.json')
    except ValueError as exc:
        print(f'run_scenario: error: {exc}', file=sys.stderr)
        return 2
    args.key_file = None
    if args.fault_key:
        from ..core.fault_auth import KeyFileError, load_key
        try:
            load_key(args.fault_key)
        except KeyFileError as exc:
            print(f'run_scenario: error: {exc}', file=sys.stderr)
            return 2
        args.key_file = str(Path(args.fault_key).resolve())
    elif not args.open_channel:
        from ..core.fault_auth import generate_key_file
        key_path = out / 'fault.key'
        if key_path.exists():
            key_path.unlink()
        generate_key_file(key_path)
        args.key_file = str(key_path.resolve())
    write_run_file(out, dom, env, args.key_file)
    how = f'--run-dir {out}' if args.key_file else f'--run-dir {out} (open channel: unsigned)'
    print(f'[run_scenario] ROS_DOMAIN_ID {dom}; fault commands: resilient-mas inject {how} ... '
          f'(the domain and key are in {out / RUN_FILE})', file=sys.stderr, flush=True)
    protocols = [sc.protocol]
    if args.compare_standard and sc.protocol != 'standard':
        protocols.append('standard')
    results = []
    try:
        for prot in protocols:
            results.append(run_one(args, sc, prot, out, env))
    except RuntimeError as exc:
        print(f'run_scenario: error: {exc}', file=sys.stderr)
        return 1
    for r in results:   # a diverged run has no index worth printing (and inf is not JSON)
        bad = [k for k in ('index_mean_last_third', 'index_final', 'index_max')
               if not math.isfinite(r.get(k, 0.0))]
        if bad:
            print(f'run_scenario: error: the {r.get("protocol")} run diverged: {", ".join(bad)} '
                  'non-finite (coupling gain, weights or a fault value too large?)',
                  file=sys.stderr)
            return 1
    print(f'scenario {sc.name}, mode {args.mode}, seed {sc.seed}: index over the run')
    print_table(results)
    obj = {'scenario': sc.name, 'protocol': sc.protocol, 'mode': args.mode, 'seed': sc.seed,
           'out': str(out)}
    for k in ('index_mean_last_third', 'index_final', 'index_max', 'steps_scored'):
        obj[k] = results[0].get(k)
    if len(results) > 1:
        std = results[1]
        obj['standard'] = {k: std.get(k) for k in ('index_mean_last_third', 'index_final')}
        obj['ratio_to_standard'] = ratio_to_standard(results[0], std)
        print(f'ratio {sc.protocol} / standard (mean over last third): '
              f'{obj["ratio_to_standard"]:.3f}')
    obj['runs'] = results
    mcaps = [r['mcap'] for r in results if 'mcap' in r]
    if mcaps:
        obj['report'] = write_report(mcaps, out)
    print(f'outputs in {out}')
    tainted = [r for r in results if r['tainted']]
    obj['tainted'] = bool(tainted)
    if args.json:
        print(json.dumps(obj, allow_nan=False), flush=True)
    for r in tainted:   # the last lines on the console
        print(f'run_scenario: TAINTED: the {r["protocol"]} run cannot be trusted '
              f'({len(r["taint_reasons"])} reasons; also in its summary and report):',
              file=sys.stderr)
        for why in r['taint_reasons'][:10]:
            print(f'  - {why}', file=sys.stderr)
    return 4 if tainted else 0


if __name__ == '__main__':
    sys.exit(main())
