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
Benchmark the distributed system: lockstep steps/s, realtime period statistics, memory.

Starts leader + followers + fault injector as real processes (private ROS domain, loopback):

* lockstep: paper_theorem4 (4 followers, one per process) for ``--lockstep-duration`` s of
  scenario time at dt = 1 ms; steps/s from the start signal to the leader's end.
* realtime: paper_theorem4 at 100 Hz and 1 kHz for ``--realtime-duration`` s each; from every
  follower's tick log: mean tick period, p99 |period error|, missed periods (steps that had to
  be caught up because the timer fired late), as a fraction of all steps.
* ``--scale`` adds: realtime 100 Hz with scale_16 (16 followers, one per process); lockstep
  with scale_64 (64 followers, 16 per process); realtime 100 Hz with scale_100 (100 followers,
  ``--per-process-100`` per process, 10 by default; telemetry at ``--scale-telemetry-rate``),
  whose index over the last third is compared with the in-process run at the same steps.
* resident memory (VmRSS) of the follower processes, sampled during each run: per follower
  node with one per process, and per process / per node with K per process.
* the host's costs, measured first (``host``: a timed wake-up, a pipe round trip between two
  processes, a Python loop warm and right after a sleep; :func:`host_costs`): the team's
  figures follow them.

``--json`` prints, as the last line, one object with ``lockstep_steps_per_s``,
``realtime_1khz_missed_fraction``, ``realtime_1khz_p99_period_error_ms`` and the other
figures (``cases`` holds every case). ``--cases`` picks cases by name. K followers per
process are grouped in id order, as ``run_scenario.sh`` groups them, or with
``--group-by-graph`` in depth-first graph order (an experiment: more edges inside one
process; no gain measured, see docs/benchmarks.md). Usage: python benchmarks/bench_distributed.py
[--lockstep-duration 5] [--realtime-duration 10] [--scale] [--cases NAMES]
[--group-by-graph] [--per-process-100 K] [--sched-priority P] [--cpu-dma-latency US]
[--key] [--json]. ``--key``: every run with a run key (MACs on the team's messages).
"""
import argparse
import json
import os
from pathlib import Path
import sys
import tempfile
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'test'))
from resilient_mas_ros.domain_lease import lease_random_domain  # noqa: E402
from ros_procs import cpu_seconds, Procs, start_team  # noqa: E402


REALTIME_START_DELAY = 1.0   # s, the leader's start_delay default: realtime steps begin then


LEASES = []   # the domains of this benchmark's runs, held until it exits (domain_lease)


def env_for_run():
    LEASES.append(lease_random_domain())
    env = dict(os.environ, ROS_DOMAIN_ID=str(LEASES[-1].domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    return env


def rss_mb(pid):
    try:
        for ln in Path(f'/proc/{pid}/status').read_text().splitlines():
            if ln.startswith('VmRSS:'):
                return int(ln.split()[1]) / 1024.0
    except OSError:
        pass
    return None


def cpu_s(pid):
    """User + system CPU seconds of a process so far (None once it is gone)."""
    try:
        return cpu_seconds(pid)
    except (OSError, IndexError, ValueError):
        return None


def scenario_at(tmp, scenario, rate):
    """Write a copy of the scenario with another realtime rate (a scenario setting)."""
    import yaml
    raw = yaml.safe_load((ROOT / scenario).read_text())
    raw['simulation']['realtime_rate'] = float(rate)
    path = Path(tmp) / f'{Path(scenario).stem}_{rate}hz.yaml'
    path.write_text(yaml.safe_dump(raw))
    return str(path)


def run(tmp, name, scenario, mode, duration, per_process=1, rate=None, telemetry_rate=None):
    """One run; returns (trajectories by follower id, leader log, RSS samples, run dir)."""
    graph_order = getattr(run, 'graph_order', False)
    rdir = Path(tmp) / name
    rdir.mkdir()
    procs = Procs(env_for_run(), rdir / 'logs')
    sc_path = scenario_at(tmp, scenario, rate) if rate else str(ROOT / scenario)
    from resilient_mas_ros.core.scenario import load_scenario
    N = load_scenario(sc_path).num_followers
    extra = {'start_timeout': 240.0, 'step_timeout': 120.0}
    if telemetry_rate is not None:
        extra['telemetry_rate'] = float(telemetry_rate)
    if mode == 'realtime' and getattr(run, 'sched_priority', 0):
        extra['sched_priority'] = int(run.sched_priority)
    if getattr(run, 'cpu_dma_latency', -1) >= 0:
        extra['cpu_dma_latency'] = int(run.cpu_dma_latency)
    key = None
    if getattr(run, 'keyed', False):   # the run's key: authenticated team messages
        from resilient_mas_ros.core.fault_auth import generate_key_file
        key = rdir / 'run.key'
        generate_key_file(key)
    if per_process == 1:
        fx = {i: {'trajectory_file': str(rdir / f'follower_{i}.npz')} for i in range(1, N + 1)}
        start_team(procs, sc_path, mode, duration, extra=extra, follower_extra=fx, key=key)
        fprocs = [f'follower_{i}' for i in range(1, N + 1)]
    else:
        order = graph_ordered(load_scenario(sc_path).graph) if graph_order else \
            list(range(1, N + 1))
        start_team(procs, sc_path, mode, duration, extra=extra, per_process=per_process,
                   trajectory_dir=rdir, followers=order, key=key)
        fprocs = [f'followers_{order[s]}' for s in range(0, N, per_process)]
    rss, cpu = [], []
    started = None   # when the leader said start; realtime steps begin start_delay (1 s) later
    try:
        deadline = time.monotonic() + 300 + 60 * duration
        while time.monotonic() < deadline and procs.alive('leader'):
            sample = [rss_mb(procs.p[n][0].pid) for n in fprocs]
            if all(s is not None for s in sample):
                rss.append(sample)
            # CPU of every run process (leader, followers, injector) from the start to the end
            # of the run (the leader's "finished"), without the exit work after it (trajectory
            # files, lingering for acknowledgements), which a short run would count per step
            lead = procs.log('leader')
            if started is None and ': start' in lead:
                started = time.monotonic()
            stepping = started is not None and (
                mode == 'lockstep' or time.monotonic() - started >= REALTIME_START_DELAY)
            if stepping and 'finished the run' not in lead and 'run finished' not in lead:
                c = {n: cpu_s(p.pid) for n, (p, _) in procs.p.items()}
                if all(x is not None for x in c.values()):
                    cpu.append((time.monotonic(), c))
            time.sleep(0.1)
        try:
            codes = procs.wait(['leader'] + fprocs, timeout=120)
        except AssertionError:
            # a process that finished its run but hangs on the way out is reported, not
            # hidden: its trajectory was written before it tried to exit
            stuck = [n for n in ['leader'] + fprocs if procs.alive(n)]
            print(f'bench_distributed: {name}: {stuck} did not exit 120 s after the run',
                  file=sys.stderr, flush=True)
            run.stuck = getattr(run, 'stuck', []) + [f'{name}: {n}' for n in stuck]
            codes = {n: procs.p[n][0].poll() for n in ['leader'] + fprocs if not procs.alive(n)}
        if any(codes.values()):
            raise RuntimeError(f'{name}: exit codes {codes}; logs in {rdir / "logs"}')
        log = procs.log('leader')
    finally:
        procs.stop_all()
    traj = {i: np.load(rdir / f'follower_{i}.npz') for i in range(1, N + 1)}
    run.cpu = cpu
    return traj, log, np.array(rss), N


def graph_ordered(graph):
    """
    Follower ids in depth-first order from the pinned followers along the out-edges.

    K consecutive ids of it are mostly a subtree: more of the graph's edges join two nodes
    of one process (``--group-by-graph``) than with K consecutive ids.
    """
    seen, order = set(), []
    stack = [i for i in reversed(graph.agent_ids) if graph.pin(i) <= 0] + \
        [i for i in reversed(graph.agent_ids) if graph.pin(i) > 0]   # pinned ones first
    while stack:
        i = stack.pop()
        if i in seen:
            continue
        seen.add(i)
        order.append(i)
        stack.extend(sorted(graph.out_neighbors(i), reverse=True))
    return order


def host_costs(reps=2000):
    """
    Return what this host charges for what a team's step is made of, to compare days and hosts.

    The team's figures follow these more than our code (the same code measured 1.2 and 1.9 ms
    of CPU per lockstep step two hours apart; the in-process simulator's speed did not change):

    * ``timed_wake_cpu_us``: CPU of this thread per ``time.sleep(100 us)``, the wake-up a
      realtime node pays every step (a hardware host: a few us; a virtual one: more);
    * ``pipe_round_trip_us`` / ``pipe_round_trip_cpu_us``: wall time, and this side's CPU, of a
      one-byte ping-pong with another process over pipes (two cross-process wake-ups, as a
      delivery and its answer);
    * ``loop_warm_us`` / ``loop_after_sleep_us``: CPU of one 300-iteration pure-Python loop
      run back to back, and right after a 10 ms sleep (as a 100 Hz node steps). On a host where
      a sleeping core comes back cold the second is several times the first (measured here: 6
      against 38-46 us), and every node's step pays it.
    """
    t0 = time.thread_time()
    for _ in range(reps):
        time.sleep(1e-4)
    wake = (time.thread_time() - t0) / reps * 1e6
    r1, w1 = os.pipe()
    r2, w2 = os.pipe()
    pid = os.fork()
    if pid == 0:   # the echo side: nothing but reads and writes, then out
        try:
            os.close(w1)   # so that a parent gone is an end of file here, not a hang
            os.close(r2)
            for _ in range(reps):
                if not os.read(r1, 1):
                    break
                os.write(w2, b'x')
        finally:
            os._exit(0)
    os.close(r1)
    os.close(w2)
    w0, c0 = time.perf_counter(), time.thread_time()
    for _ in range(reps):
        os.write(w1, b'x')
        os.read(r2, 1)
    trip, trip_cpu = time.perf_counter() - w0, time.thread_time() - c0
    os.waitpid(pid, 0)
    os.close(w1)
    os.close(r2)
    warm = _loop_cpu(reps, 0.0)
    cold = _loop_cpu(reps // 10, 0.01)
    return {'timed_wake_cpu_us': round(wake, 1),
            'pipe_round_trip_us': round(trip / reps * 1e6, 1),
            'pipe_round_trip_cpu_us': round(trip_cpu / reps * 1e6, 1),
            'loop_warm_us': round(warm, 1), 'loop_after_sleep_us': round(cold, 1)}


def _loop_cpu(reps, sleep_s):
    """Return the median CPU us of a 300-iteration Python loop, with ``sleep_s`` before each."""
    cpu = []
    for _ in range(reps):
        if sleep_s:
            time.sleep(sleep_s)
        t0 = time.thread_time()
        acc = 0
        for i in range(300):
            acc += i
        cpu.append(time.thread_time() - t0)
    return float(np.median(cpu)) * 1e6


def cpu_per_step(elapsed, steps):
    """
    Return the CPU ms all run processes spent per step, over the sampled part of the run.

    With the same per process (us; CPU time has 10 ms ticks, so a short run's per-process
    figures are rough). Less dependent on how busy the machine is than steps/s, not
    independent of it (a loaded machine costs more per context switch).
    """
    if len(run.cpu) < 2:
        return {}
    (t0, c0), (t1, c1) = run.cpu[0], run.cpu[-1]
    done = steps * min(1.0, (t1 - t0) / elapsed)
    if not done:
        return {}
    per = {n: round(1e6 * (c1[n] - c0[n]) / done, 1) for n in sorted(c0)}
    return {'cpu_ms_per_step_all_processes': round(1e3 * sum(c1[n] - c0[n] for n in c0) / done,
                                                   3),
            'cpu_us_per_step_by_process': per}


def leader_elapsed(log):
    """Seconds from the start signal to the end of the run, from the leader's log stamps."""
    stamps = [float(ln.split('[')[2].split(']')[0]) for ln in log.splitlines()
              if ': start' in ln or 'finished the run' in ln or 'run finished' in ln]
    return stamps[-1] - stamps[0]


def periods(traj, rate):
    per, caught, steps = [], 0, 0
    for d in traj.values():
        t = d['tick_ns'].astype(float) * 1e-9
        per.append(np.diff(t))
        caught += int(np.sum(d['tick_steps'] - 1))
        steps += len(d['x']) - 1
    per = np.concatenate(per)
    err = np.abs(per - 1.0 / rate)
    return {'rate_hz': rate, 'ticks': int(sum(len(d['tick_ns']) for d in traj.values())),
            'mean_period_ms': round(1e3 * per.mean(), 4),
            'p99_period_error_ms': round(1e3 * np.percentile(err, 99), 4),
            'missed_periods': caught, 'missed_fraction': round(caught / steps, 6)}


def memory(rss, per_process):
    peak = rss.max(axis=0) if len(rss) else np.array([np.nan])
    return {'rss_mb_per_process_median': round(float(np.median(peak)), 1),
            'rss_mb_per_follower_node': round(float(np.median(peak)) / per_process, 1)}


def index_check(traj, scenario, rate):
    """Index over the last third from the followers' trajectories vs the in-process run."""
    from resilient_mas_ros.core.design_files import design_for
    from resilient_mas_ros.core.metrics import index_statistics, performance_index
    from resilient_mas_ros.core.scenario import load_scenario
    from resilient_mas_ros.core.simulator import simulate
    sc = load_scenario(ROOT / scenario)
    T = min(len(d['x']) for d in traj.values())
    ref = simulate(sc, design_for(sc), dt=1.0 / rate, steps=T - 1)
    x = np.array([traj[i]['x'][:T] for i in sorted(traj)])
    idx = performance_index(x, ref.x0[:T], sc.index_components)
    got = index_statistics(ref.t[:T], idx)['index_mean_last_third']
    want = index_statistics(ref.t[:T], ref.index[:T])['index_mean_last_third']
    return {'index_mean_last_third': round(got, 4), 'in_process': round(want, 4),
            'relative_difference': round(abs(got - want) / want, 4)}


CASES_4 = ('lockstep4', 'realtime4_100', 'realtime4_1000')
CASES_SCALE = ('realtime16', 'lockstep64', 'realtime100')


def main():
    ap = argparse.ArgumentParser(description=__doc__.strip(),
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--lockstep-duration', type=float, default=5.0)
    ap.add_argument('--realtime-duration', type=float, default=10.0)
    ap.add_argument('--scale', action='store_true', help='add the 16/64/100-follower cases')
    ap.add_argument('--cases', default='',
                    help='run only these cases, instead of the default ones and --scale '
                         '(comma-separated, of '
                         f'{", ".join(CASES_4 + CASES_SCALE)})')
    ap.add_argument('--scale-telemetry-rate', type=float, default=10.0,
                    help='telemetry rate [Hz] of the 100-follower realtime case (default 10)')
    ap.add_argument('--telemetry-rate-16', type=float, default=None,
                    help='telemetry rate [Hz] of the 16-follower realtime case (default: '
                         'every step)')
    ap.add_argument('--per-process-100', type=int, default=10, metavar='K',
                    help='followers per process in the 100-follower case (10 to 100: the '
                    'target allows at most 10 processes)')
    ap.add_argument('--group-by-graph', action='store_true',
                    help='K followers per process in depth-first graph order (default: id '
                         'order)')
    ap.add_argument('--sched-priority', type=int, default=0, metavar='P',
                    help="realtime cases: SCHED_FIFO priority P of the leader's and followers' "
                         'executor threads (default 0: the normal scheduler; needs root)')
    ap.add_argument('--cpu-dma-latency', type=int, default=-1, metavar='US',
                    help="the run nodes' cpu_dma_latency: 0 keeps idle CPUs polling while a "
                    'run goes on (default -1: the kernel chooses; needs root)')
    ap.add_argument('--key', action='store_true',
                    help="every run with a run key: the team's messages carry MACs and are "
                    'checked (core.team_auth), the fault sets are signed')
    ap.add_argument('--json', action='store_true', help='print one JSON object as the last line')
    args = ap.parse_args()
    cases = [c.strip() for c in args.cases.split(',') if c.strip()] or \
        list(CASES_4 + (CASES_SCALE if args.scale else ()))
    unknown = [c for c in cases if c not in CASES_4 + CASES_SCALE]
    if not 10 <= args.per_process_100 <= 100:
        ap.error(f'--per-process-100 {args.per_process_100}: give 10 to 100 (at most 10 '
                 'processes)')
    if unknown:
        ap.error(f'--cases: unknown {unknown}; choose from {", ".join(CASES_4 + CASES_SCALE)}')
    run.graph_order = args.group_by_graph
    run.sched_priority = args.sched_priority
    run.cpu_dma_latency = args.cpu_dma_latency
    run.keyed = args.key
    out = {'keyed': args.key, 'load_average_start': [round(x, 2) for x in os.getloadavg()],
           'grouping': 'graph order' if args.group_by_graph else 'id order',
           'sched_priority': args.sched_priority, 'cpu_dma_latency': args.cpu_dma_latency,
           'host': host_costs(), 'cases': []}
    print(json.dumps({'host': out['host']}), flush=True)

    def report(case, **figures):
        out['cases'].append(case)
        for key, field in figures.items():
            out[key] = case[field]
        print(json.dumps(case), flush=True)

    def lockstep(tmp, name, scenario, label, per_process):
        traj, log, rss, _ = run(tmp, name, scenario, 'lockstep', args.lockstep_duration,
                                per_process=per_process)
        steps = len(traj[1]['x']) - 1
        el = leader_elapsed(log)
        return {'case': label, 'steps': steps, 'elapsed_s': round(el, 3),
                'steps_per_s': round(steps / el, 1), **cpu_per_step(el, steps),
                **memory(rss, per_process)}

    with tempfile.TemporaryDirectory() as tmp:
        if 'lockstep4' in cases:
            report(lockstep(tmp, 'lockstep4', 'config/paper_theorem4.yaml',
                            'lockstep, 4 followers, 1 per process, 1 ms', 1),
                   lockstep_steps_per_s='steps_per_s',
                   rss_mb_per_follower_node_1_per_process='rss_mb_per_follower_node')
        for rate in (100, 1000):
            if f'realtime4_{rate}' not in cases:
                continue
            traj, _, rss, _ = run(tmp, f'realtime4_{rate}', 'config/paper_theorem4.yaml',
                                  'realtime', args.realtime_duration, rate=rate)
            tag = '1khz' if rate == 1000 else '100hz'
            report({'case': f'realtime {rate} Hz, 4 followers, 1 per process',
                    **periods(traj, rate), **memory(rss, 1),
                    **cpu_per_step(args.realtime_duration, rate * args.realtime_duration)},
                   **{f'realtime_{tag}_missed_fraction': 'missed_fraction',
                      f'realtime_{tag}_p99_period_error_ms': 'p99_period_error_ms'})
        if 'realtime16' in cases:
            traj, _, rss, _ = run(tmp, 'realtime16', 'config/scale_16.yaml', 'realtime',
                                  args.realtime_duration, rate=100,
                                  telemetry_rate=args.telemetry_rate_16)
            tel = '' if args.telemetry_rate_16 is None else \
                f', telemetry {args.telemetry_rate_16:g} Hz'
            report({'case': f'realtime 100 Hz, 16 followers, 1 per process{tel}',
                    **periods(traj, 100), **memory(rss, 1),
                    **cpu_per_step(args.realtime_duration, 100 * args.realtime_duration)},
                   realtime_16_missed_fraction='missed_fraction')
        if 'lockstep64' in cases:
            report(lockstep(tmp, 'lockstep64', 'config/scale_64.yaml',
                            'lockstep, 64 followers, 16 per process (4 processes), 1 ms', 16),
                   lockstep_64_steps_per_s='steps_per_s',
                   rss_mb_per_follower_node_16_per_process='rss_mb_per_follower_node')
        if 'realtime100' in cases:
            k = args.per_process_100
            traj, _, rss, _ = run(tmp, 'realtime100', 'config/scale_100.yaml', 'realtime',
                                  args.realtime_duration, per_process=k, rate=100,
                                  telemetry_rate=args.scale_telemetry_rate)
            report({'case': f'realtime 100 Hz, 100 followers, {k} per process '
                            f'({-(-100 // k)} processes), '
                            f'telemetry {args.scale_telemetry_rate:g} Hz',
                    **periods(traj, 100), **memory(rss, k),
                    **cpu_per_step(args.realtime_duration, 100 * args.realtime_duration),
                    **index_check(traj, 'config/scale_100.yaml', 100)},
                   realtime_100_missed_fraction='missed_fraction',
                   realtime_100_index_relative_difference='relative_difference',
                   rss_mb_per_follower_node_100_followers='rss_mb_per_follower_node')
    out['load_average_end'] = [round(x, 2) for x in os.getloadavg()]
    out['stuck_on_exit'] = getattr(run, 'stuck', [])
    if args.json:
        print(json.dumps(out))


if __name__ == '__main__':
    main()
