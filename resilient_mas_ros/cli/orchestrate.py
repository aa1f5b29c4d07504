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
as ``ros2 topic echo`` or the live view do not count).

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
import secrets
import signal
import sys
import tempfile
from typing import NamedTuple

from .progress import DesignProgress
from .simulate import print_table
from .team_run import run_one, STOP_SIGNALS
from ..core.design_files import design_for, save_design
from ..core.metrics import ratio_to_standard
from ..core.scenario import load_scenario, resolve_scenario
from ..domain_lease import LEASED_ENV, try_lease
from ..recording.analysis import load_run, plot, print_progress, report
from ..recording.report_text import print_report
from ..run_dir import RUN_FILE, write_run_file
from ..run_options import add_run_options, arg_type, positive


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
    add_run_options(ap, 'run_scenario')   # mode, protocol, seed, duration, rate, ...
    ap.add_argument('--compare-standard', action='store_true',
                    help='then run the standard protocol (5) with the same faults and states')
    ap.add_argument('--json', action='store_true', help='last output line: one JSON object')
    ap.add_argument('--out', metavar='DIR', help='logs, summaries (and recordings) go here')
    ap.add_argument('--domain', type=int, help='ROS_DOMAIN_ID (default: a random one in 1..200)')
    ap.add_argument('--no-record', action='store_true', help='do not start the recorder')
    ap.add_argument('--live', type=int, metavar='PORT',
                    help='serve the team live on ws://127.0.0.1:PORT (Foxglove WebSocket; the '
                    "clients' fault commands are signed with the run's key)")
    ap.add_argument('--live-host', default='127.0.0.1', metavar='ADDRESS',
                    help='address the live view binds (default 127.0.0.1, this machine only; '
                    'another one opens the team to that network: a warning says so)')
    ap.add_argument('--outage', action='append', default=[], type=outage_spec,
                    metavar='follower_I@T:D',
                    help='realtime: SIGKILL follower I at run time T s and start it again with '
                    'its script, rejoining at T + D s (its plant resumes from its last '
                    'published state); repeatable, e.g. follower_3@10:5')
    ap.add_argument('--timeout', type=arg_type(positive),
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
    return ap


def parse_args(argv):
    """Command line of scripts/run_scenario.sh: parsed and checked."""
    ap = build_parser()
    args = ap.parse_args(argv)
    if args.followers_per_process < 1:
        ap.error('--followers-per-process must be >= 1')
    if args.live is not None and not 1 <= args.live <= 65535:
        ap.error(f'--live must be a TCP port 1..65535, got {args.live}')
    return args


class Stopped(Exception):
    """A stop signal (SIGINT, SIGTERM, SIGHUP) arrived; the run is wound down."""

    def __init__(self, signum):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _on_signal(signum, frame):
    raise Stopped(signum)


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
    # the run's signed commands are bound to it; a letter first: a ROS parameter value is read
    # as YAML, and hex digits alone can be a number
    args.run_id = 'r' + secrets.token_hex(8)
    write_run_file(out, dom, env, args.key_file, args.run_id)
    how = f'--run-dir {out}' if args.key_file else f'--run-dir {out} (open channel: unsigned)'
    print(f'[run_scenario] ROS_DOMAIN_ID {dom}; fault commands: resilient-mas inject {how} ... '
          f'(the domain and key are in {out / RUN_FILE})', file=sys.stderr, flush=True)
    if args.live:
        print(f'[run_scenario] live view: ws://{args.live_host}:{args.live} (Foxglove: open '
              'connection, Foxglove WebSocket; layout docs/foxglove_layout.json)',
              file=sys.stderr, flush=True)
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
