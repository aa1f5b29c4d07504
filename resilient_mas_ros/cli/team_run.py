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
One protocol run of a team on this machine: its processes, started, watched and stopped.

:class:`Run` starts the team's specs (:func:`resilient_mas_ros.launch_specs.specs`) as child
processes that die with this one, echoes the monitor's progress, carries out the ``--outage``
schedule on the run's clock, and stops every child cleanly at the end (SIGINT, then SIGKILL
after a grace); :func:`run_one` runs one protocol and returns the monitor's summary, with the
run's verdict (tainted or not). The command line around it: :mod:`.orchestrate`.
"""
import json
import math
import os
import re
import shlex
import signal
import subprocess
import sys
import time

from ..children import dies_with_this_process
from ..launch_specs import enclave_args, spec_argv, specs
from ..recording.integrity import taint_reasons
from ..run_options import RUN_OPTIONS


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
# s a child may take to stop after SIGINT before it is killed: the recorder writes what it has
# queued and finalizes its file (beside CPU burners a lagging recorder outlasted 15 s)
STOP_GRACE = {'recorder': 60.0, None: 15.0}
# the long-lived processes of a run beside the run nodes: they must outlive it
HELPERS = ('recorder', 'fault_injector', 'live_view')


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
        self.first_progress = None        # (monotonic s, step) of the first progress line
        self.console_is_terminal = sys.stderr.isatty()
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
        args = {o.name: getattr(a, o.name) for o in RUN_OPTIONS if o.run_scenario}
        args.update(scenario=a.scenario, protocol=self.protocol, strict=bool(a.strict))
        args.update({'fault_key': getattr(a, 'key_file', None) or '',
                     'run_id': getattr(a, 'run_id', None) or '',
                     'design_file': self.out / 'design.json',
                     'followers_per_process': a.followers_per_process,
                     # a follower with an --outage runs alone: its process is the one killed
                     # and restarted, keeping its plant's state in its own file for its comeback
                     'alone': sorted(self.outages),
                     'plant_state_files': {i: self.plant_file(i) for i in self.outages},
                     'summary_file': self.summary, 'command_journal': self.journal,
                     'record': record, 'live': a.live or 0, 'live_host': a.live_host})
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
        """
        Echo the monitor's progress lines (every tenth of the run, with an ETA) on the console.

        Only on a terminal: a console that is a file or a pipe (CI, a caller that parses it)
        gets none of them.
        """
        if 'monitor' not in self.procs or not self.console_is_terminal:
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
                print(f'[run_scenario] {self.protocol}: {ln[i + 10:]}{self.eta(ln)}',
                      file=sys.stderr, flush=True)

    def eta(self, line):
        """', ETA N s' for a progress line, at the pace since the first one ('' before)."""
        m = re.search(r'step (\d+) of (\d+)', line)
        if m is None:
            return ''
        k, n, now = int(m.group(1)), int(m.group(2)), time.monotonic()
        if self.first_progress is None:
            self.first_progress = (now, k)
            return ''
        t1, k1 = self.first_progress
        return f', ETA {(now - t1) / (k - k1) * (n - k):.0f} s' if k > k1 else ''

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
        helpers = [n for n in HELPERS if n in self.procs]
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
    return sorted(bad, key=lambda n: (exited_at.get(n, math.inf), n not in HELPERS))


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
